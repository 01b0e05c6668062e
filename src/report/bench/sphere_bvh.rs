//! The hand-written sphere kernels' BVH: what a Vulkan engineer writing the scaled scenes by hand
//! for speed would build on the host for a wall of hundreds or thousands of spheres, instead of
//! a loop over every sphere — median splits on the longest axis of the centres' box, leaves of
//! at most [`LEAF_SPHERES`], nodes in depth-first order (a node's left child follows it), every
//! box grown by [`BOX_GROWTH`] so that rounding cannot cull a sphere that is nearer than the
//! best distance found. `shaders/bench/baseline_spheres.comp` (with `SPHERE_BVH`) and the CPU
//! port ([`super::CpuPort`]) walk it near child first, with a stack, skipping a subtree whose
//! box is farther than the best distance so far: the minimum of the same spheres' distances as
//! the loop (bit for bit: the tests below), so the same picture up to how a driver contracts
//! the two kernels' arithmetic (`tests/bench.rs`). Written for the bench,
//! sharing nothing with the renderer's plan (`crate::plan::cull`): a baseline of its own.

use glam::Vec3;

/// Most spheres in a leaf.
pub const LEAF_SPHERES: usize = 4;

/// How much every box is grown, in world units: far more than the rounding of an f32 distance
/// in scenes of a few units (~1e-6), so a sphere whose box is culled is farther than the best
/// distance by at least this much.
pub const BOX_GROWTH: f32 = 1e-4;

/// Deepest stack the walk needs: the tree's depth, which median splits keep at
/// `log2(spheres / LEAF_SPHERES) + 1`; [`SphereBvh::build`] refuses a deeper tree.
pub const STACK_DEPTH: usize = 32;

/// One node: its box and either its right child (an inner node; the left child is the next
/// node) or its spheres (a leaf: `count > 0` spheres from `first`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhNode {
    /// Lower corner of the box, grown.
    pub lo: [f32; 3],
    /// Upper corner of the box, grown.
    pub hi: [f32; 3],
    /// The right child of an inner node, the first sphere of a leaf.
    pub right_or_first: u32,
    /// Spheres of a leaf; 0 for an inner node.
    pub count: u32,
}

/// The tree and the spheres in its leaves' order.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereBvh {
    /// The nodes, depth first; node 0 is the root.
    pub nodes: Vec<BvhNode>,
    /// Centre and radius of every sphere, in leaf order.
    pub spheres: Vec<[f32; 4]>,
}

impl SphereBvh {
    /// The tree over `spheres` (centre, radius). `None` when there are none or the tree would
    /// be deeper than [`STACK_DEPTH`].
    pub fn build(spheres: &[[f32; 4]]) -> Option<SphereBvh> {
        if spheres.is_empty() {
            return None;
        }
        let mut order: Vec<usize> = (0..spheres.len()).collect();
        let mut bvh = SphereBvh {
            nodes: Vec::with_capacity(2 * spheres.len() / LEAF_SPHERES + 1),
            spheres: Vec::with_capacity(spheres.len()),
        };
        let depth = bvh.split(spheres, &mut order, 1);
        (depth <= STACK_DEPTH).then_some(bvh)
    }

    /// Adds the subtree of `items` and returns its depth.
    fn split(&mut self, all: &[[f32; 4]], items: &mut [usize], depth: usize) -> usize {
        let (lo, hi) = sphere_box(all, items);
        let at = self.nodes.len();
        self.nodes.push(BvhNode {
            lo: (lo - BOX_GROWTH).to_array(),
            hi: (hi + BOX_GROWTH).to_array(),
            right_or_first: self.spheres.len() as u32,
            count: items.len() as u32,
        });
        if items.len() <= LEAF_SPHERES {
            self.spheres.extend(items.iter().map(|&i| all[i]));
            return depth;
        }
        let centre = |i: usize| Vec3::new(all[i][0], all[i][1], all[i][2]);
        let (clo, chi) = items.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(a, b), &i| (a.min(centre(i)), b.max(centre(i))),
        );
        let extent = chi - clo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        items.sort_by(|&a, &b| all[a][axis].total_cmp(&all[b][axis]).then(a.cmp(&b)));
        let (left, right) = items.split_at_mut(items.len() / 2);
        let dl = self.split(all, left, depth + 1);
        self.nodes[at].right_or_first = self.nodes.len() as u32;
        self.nodes[at].count = 0;
        let dr = self.split(all, right, depth + 1);
        dl.max(dr)
    }

    /// The nodes as the kernel reads them: two `vec4`s each, `(lo, right_or_first)` and
    /// `(hi, count)`, the integers' bits in the `w`s (std430, little-endian).
    pub fn node_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.nodes.len() * 32);
        for n in &self.nodes {
            for v in n.lo {
                out.extend(v.to_le_bytes());
            }
            out.extend(n.right_or_first.to_le_bytes());
            for v in n.hi {
                out.extend(v.to_le_bytes());
            }
            out.extend(n.count.to_le_bytes());
        }
        out
    }

    /// The spheres as the kernel reads them: a `vec4` each (centre, radius).
    pub fn sphere_bytes(&self) -> Vec<u8> {
        self.spheres
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect()
    }

    /// The union's distance at `p`, as the kernel's `map` walks the tree: near child first, a
    /// subtree skipped when its box is farther than the best distance so far.
    pub fn distance(&self, p: Vec3) -> f32 {
        let mut d = 1e30f32;
        let mut stack = [(0u32, 0f32); STACK_DEPTH];
        let mut sp = 0;
        let mut node = 0u32;
        loop {
            let n = &self.nodes[node as usize];
            let mut next = None;
            if n.count > 0 {
                let first = n.right_or_first as usize;
                for s in &self.spheres[first..first + n.count as usize] {
                    let (x, y, z) = (p.x - s[0], p.y - s[1], p.z - s[2]);
                    d = d.min((x * x + y * y + z * z).sqrt() - s[3]);
                }
            } else {
                let (l, r) = (node + 1, n.right_or_first);
                let dl = self.box_d2(l, p);
                let dr = self.box_d2(r, p);
                let (near, dn, far, df) = if dl <= dr {
                    (l, dl, r, dr)
                } else {
                    (r, dr, l, dl)
                };
                let lim = d.max(0.0) * d.max(0.0);
                if df <= lim {
                    stack[sp] = (far, df);
                    sp += 1;
                }
                if dn <= lim {
                    next = Some(near);
                }
            }
            node = match next {
                Some(n) => n,
                None => loop {
                    if sp == 0 {
                        return d;
                    }
                    sp -= 1;
                    let (n, d2) = stack[sp];
                    if d2 <= d.max(0.0) * d.max(0.0) {
                        break n;
                    }
                },
            };
        }
    }

    /// Squared distance from `p` to the box of node `i` (0 inside).
    fn box_d2(&self, i: u32, p: Vec3) -> f32 {
        let n = &self.nodes[i as usize];
        let q = (Vec3::from(n.lo) - p)
            .max(p - Vec3::from(n.hi))
            .max(Vec3::ZERO);
        q.dot(q)
    }
}

/// The box of the spheres `items` of `all`.
fn sphere_box(all: &[[f32; 4]], items: &[usize]) -> (Vec3, Vec3) {
    items.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &i| {
            let [x, y, z, r] = all[i];
            let c = Vec3::new(x, y, z);
            (lo.min(c - r), hi.max(c + r))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(k: u32) -> Vec<[f32; 4]> {
        let (spheres, _) = super::super::scaled_spheres(k * k).expect("a square");
        spheres.iter().map(|s| s.map(|v| v as f32)).collect()
    }

    fn brute(spheres: &[[f32; 4]], p: Vec3) -> f32 {
        spheres.iter().fold(1e30f32, |d, s| {
            let (x, y, z) = (p.x - s[0], p.y - s[1], p.z - s[2]);
            d.min((x * x + y * y + z * z).sqrt() - s[3])
        })
    }

    #[test]
    fn the_tree_holds_every_sphere_once_in_small_leaves() {
        let spheres = wall(64);
        let bvh = SphereBvh::build(&spheres).unwrap();
        let mut held: Vec<[u32; 4]> = bvh.spheres.iter().map(|s| s.map(f32::to_bits)).collect();
        let mut given: Vec<[u32; 4]> = spheres.iter().map(|s| s.map(f32::to_bits)).collect();
        held.sort_unstable();
        given.sort_unstable();
        assert_eq!(held, given);
        let leaves: Vec<&BvhNode> = bvh.nodes.iter().filter(|n| n.count > 0).collect();
        assert!(leaves.iter().all(|n| n.count as usize <= LEAF_SPHERES));
        assert_eq!(
            leaves.iter().map(|n| n.count as usize).sum::<usize>(),
            spheres.len()
        );
        // Every node's box holds its spheres' boxes, grown.
        for n in &leaves {
            let first = n.right_or_first as usize;
            for s in &bvh.spheres[first..first + n.count as usize] {
                for a in 0..3 {
                    assert!(n.lo[a] < s[a] - s[3] && n.hi[a] > s[a] + s[3]);
                }
            }
        }
        assert_eq!(bvh.node_bytes().len(), bvh.nodes.len() * 32);
        assert_eq!(bvh.sphere_bytes().len(), spheres.len() * 16);
        assert!(SphereBvh::build(&[]).is_none());
    }

    /// What the walk's culling rests on: no box is farther from a point than a sphere it
    /// holds, as both distances round.
    #[test]
    fn no_box_is_farther_than_a_sphere_it_holds() {
        let mut rng = crate::rng::Rng::new(11);
        let bvh = SphereBvh::build(&wall(16)).unwrap();
        // The spheres under each node.
        let mut under = vec![(0usize, 0usize); bvh.nodes.len()];
        for i in (0..bvh.nodes.len()).rev() {
            let n = &bvh.nodes[i];
            under[i] = if n.count > 0 {
                let first = n.right_or_first as usize;
                (first, first + n.count as usize)
            } else {
                let (l, r) = (under[i + 1], under[n.right_or_first as usize]);
                (l.0.min(r.0), l.1.max(r.1))
            };
        }
        for _ in 0..300 {
            let s = bvh.spheres[rng.below(bvh.spheres.len() as u32) as usize];
            let off = s[3] * rng.range(0.9, 1.1) as f32;
            let p = Vec3::new(s[0], s[1], s[2]) + rng.unit_vec().as_vec3() * off;
            for (i, &(a, b)) in under.iter().enumerate() {
                let nearest = brute(&bvh.spheres[a..b], p);
                assert!(
                    bvh.box_d2(i as u32, p) <= nearest.max(0.0) * nearest.max(0.0),
                    "node {i} at {p}: box farther than its nearest sphere ({nearest})"
                );
            }
        }
    }

    #[test]
    fn the_walk_finds_the_loops_distance_bit_for_bit() {
        let mut rng = crate::rng::Rng::new(7);
        for k in [1, 4, 16, 64] {
            let spheres = wall(k);
            let bvh = SphereBvh::build(&spheres).unwrap();
            for i in 0..6000 {
                // Points about the wall (far, and at the heights of the AO's samples), and
                // points just off, on and inside the spheres' surfaces, where the nearest
                // sphere and its neighbours are nearly as far.
                let p = if i % 2 == 0 {
                    Vec3::new(
                        rng.range(-3.0, 3.0) as f32,
                        rng.range(-3.0, 3.0) as f32,
                        (rng.range(-1.0, 1.0) as f32).powi(3) * 2.0,
                    )
                } else {
                    let s = spheres[rng.below(spheres.len() as u32) as usize];
                    let off = s[3] * (1.0 + rng.range(-0.2, 0.2).powi(3) as f32);
                    Vec3::new(s[0], s[1], s[2]) + rng.unit_vec().as_vec3() * off
                };
                let (a, b) = (bvh.distance(p), brute(&spheres, p));
                assert_eq!(a.to_bits(), b.to_bits(), "{k}x{k} at {p}: {a} vs {b}");
            }
        }
    }
}

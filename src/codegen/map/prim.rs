//! Primitives in the generated `map`, from their description alone ([`Prim::kind`],
//! [`Prim::args`]): the call `sd_NAME(p, args…)` of `shaders/lib/sdf_NAME.glsl`, and a group's
//! items in the scene data — offset and first scalar in one element, the other arguments packed
//! in order into a second — with the call that reads them back.

use super::Gen;
use crate::scene::{Arg, Prim};

/// Components of an item's second element, in packing order.
const SLOTS: [&str; 4] = ["x", "y", "z", "w"];

/// A group primitive's arguments as item data: the first scalar (`a.w`, beside the offset), the
/// others packed into `b`, and the call's argument expressions on `a{tag}` and `b{tag}`.
pub(super) struct Packed {
    /// The first scalar argument (0 when there is none).
    pub first: f64,
    /// The other arguments' components, at most 4.
    pub rest: Vec<f64>,
    /// The call's arguments after the point, in order.
    pub call_args: Vec<String>,
}

/// Packs a primitive's arguments for a group item (see [`Packed`]).
pub(super) fn pack(prim: &Prim<f64>, tag: &str) -> Packed {
    let mut first = None;
    let mut rest = Vec::new();
    let mut call_args = Vec::new();
    for a in prim.args() {
        let at = rest.len();
        match a {
            Arg::Scalar(v) if first.is_none() => {
                first = Some(v);
                call_args.push(format!("a{tag}.w"));
            }
            Arg::Scalar(v) => {
                call_args.push(format!("b{tag}.{}", SLOTS[at]));
                rest.push(v);
            }
            Arg::Vector(v) => {
                call_args.push(format!("b{tag}.{}", SLOTS[at..at + 3].concat()));
                rest.extend([v.x, v.y, v.z]);
            }
        }
        assert!(
            rest.len() <= SLOTS.len(),
            "a {} has more arguments than a group item holds",
            prim.kind().name
        );
    }
    Packed {
        first: first.unwrap_or(0.0),
        rest,
        call_args,
    }
}

impl Gen<'_> {
    /// A primitive leaf: `real dN = sd_NAME(p, args…);` with the leaf's material literal.
    pub(super) fn primitive(
        &mut self,
        i: usize,
        prim: &Prim<f64>,
        mat: u32,
        p: &str,
    ) -> (String, String) {
        let kind = prim.kind();
        self.prims.insert(kind);
        let args: Vec<String> = prim
            .args()
            .into_iter()
            .map(|a| match a {
                Arg::Scalar(v) => self.s(v),
                Arg::Vector(v) => self.v(v),
            })
            .collect();
        self.line(format!(
            "PRECISE real d{i} = sd_{}({p}, {});",
            kind.name,
            args.join(", ")
        ));
        (format!("d{i}"), format!("{mat}u"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::precision::vec3::V3;

    #[test]
    fn a_group_item_packs_the_first_scalar_beside_the_offset_and_the_rest_in_order() {
        let b = V3::new(0.5, 0.25, 0.125);
        let p = pack(&Prim::Cuboid { b, r: 0.1 }, "7");
        assert_eq!(p.first, 0.1);
        assert_eq!(p.rest, vec![0.5, 0.25, 0.125]);
        assert_eq!(p.call_args, vec!["b7.xyz", "a7.w"]);
        let p = pack(
            &Prim::Torus {
                major: 1.0,
                minor: 0.2,
            },
            "3",
        );
        assert_eq!((p.first, p.rest), (1.0, vec![0.2]));
        assert_eq!(p.call_args, vec!["a3.w", "b3.x"]);
        let p = pack(&Prim::Sphere { r: 2.0 }, "1");
        assert!(p.rest.is_empty());
        assert_eq!(p.call_args, vec!["a1.w"]);
    }

    #[test]
    fn every_primitive_has_its_library_file_and_fits_a_group_item() {
        for n in crate::scene::primitive::one_of_each() {
            let prim = Prim::<f64>::of(&n).expect("a primitive");
            let name = prim.kind().name;
            let file = format!("sdf_{name}.glsl");
            let text = crate::codegen::library_source(&file).expect("the primitive's file");
            assert!(
                text.contains(&format!("sd_{name}(")),
                "{file} defines sd_{name}"
            );
            if prim.groupable() {
                assert!(pack(&prim, "0").rest.len() <= 4);
            }
        }
    }
}

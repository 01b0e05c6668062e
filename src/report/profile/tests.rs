use super::*;

#[test]
fn default_tiles_run_from_64_to_the_whole_image() {
    assert_eq!(
        default_tiles(1024, 768),
        vec![[64, 64], [128, 128], [256, 256], [512, 512], [1024, 768]]
    );
    assert_eq!(default_tiles(41, 29), vec![[41, 29]]);
    assert_eq!(default_tiles(128, 128), vec![[64, 64], [128, 128]]);
}

#[test]
fn stats_are_median_min_max() {
    let s = Stats::of(&[3.0, 1.0, 2.0]);
    assert_eq!((s.median_ns, s.min_ns, s.max_ns), (2.0, 1.0, 3.0));
    assert_eq!(Stats::of(&[4.0, 1.0, 2.0, 3.0]).median_ns, 2.5);
    assert_eq!(s.samples_ns, vec![3.0, 1.0, 2.0]);
}

fn entry(wg: [u32; 2], tiles: usize, wall_ms: f64) -> Entry {
    let wall = Stats::of(&[wall_ms * 1e6]);
    Entry {
        config: Configuration {
            workgroup: wg,
            tile: [tiles as u32, 1],
        },
        tiles,
        batches: 1,
        on_grid: true,
        is_default: false,
        gpu: None,
        kernel: None,
        wall_rays_per_s: 1.0,
        wall,
        gpu_rays_per_s: None,
        host_overhead_per_dispatch_ns: None,
        gpu_gap_per_dispatch_ns: None,
        speedup: 1.0,
        speedup_wall: 1.0,
        differing_pixels: 0,
        loop_limited_pixels: 0,
    }
}

#[test]
fn overhead_fit_is_the_median_of_per_workgroup_slopes() {
    // Two workgroups, 10 ms and 20 ms base, 0.05 ms (50 µs) per dispatch.
    let mut es = Vec::new();
    for (wg, base) in [([8, 8], 10.0), ([16, 16], 20.0)] {
        for tiles in [1, 4, 12, 48] {
            es.push(entry(wg, tiles, base + 0.05 * tiles as f64));
        }
    }
    // A third workgroup with a wild slope does not move the median.
    for tiles in [1, 4, 12, 48] {
        es.push(entry([1, 1], tiles, 100.0 + 3.0 * tiles as f64));
    }
    let f = overhead_fit(&es, |e| Some(e.wall.median_ns)).unwrap();
    assert!((f.ns_per_dispatch - 50_000.0).abs() < 1e-6, "{f:?}");
    assert_eq!(f.per_workgroup.len(), 3);
    let s = &f.per_workgroup[1];
    assert_eq!((s.workgroup, s.points), ([8, 8], 4));
    assert!((s.intercept_ns - 10e6).abs() < 1e-3 && (s.r_squared - 1.0).abs() < 1e-9);
    // One tile count per workgroup: no slope to fit.
    assert!(overhead_fit(&es[..1], |e| Some(e.wall.median_ns)).is_none());
}

#[test]
fn differing_pixels_compares_the_bits_of_colour_steps_and_outcome() {
    let a = crate::frame::Frame::colour_only(4, 1);
    let mut b = a.clone();
    assert_eq!(differing_pixels(&a, &b), 0);
    b.color[1][0] = -0.0;
    b.steps[3] = 1;
    assert_eq!(differing_pixels(&a, &b), 2);
    b.outcome[2] = crate::frame::Outcome::Hit;
    assert_eq!(differing_pixels(&a, &b), 3);
    assert_eq!(
        differing_pixels(&a, &crate::frame::Frame::colour_only(2, 1)),
        4
    );
}

//! How close the scene-aware march and the naive one come to the oracle
//! (`cargo run --release --example oracle_closeness [WxH] [scene.ron | scaled-N ...]`): each scene
//! (the seed when none is given; `scaled-N`: the bench's wall of N spheres) rendered by the CPU reference in f32 with both algorithms and judged
//! against the oracle (`sdfmarch::oracle::check`): agreeing pixels, near misses, material edges,
//! rays out of steps, wrong pixels, the largest depth error where they agree, and the mean march
//! steps.
use sdfmarch::Precision;
use sdfmarch::oracle::Oracle;
use sdfmarch::oracle::check::{self, Tolerance};
use sdfmarch::plan::march::Algorithm;
use sdfmarch::scene::Scene;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let (w, h) = match args.first().and_then(|a| a.split_once('x')) {
        Some((w, h)) if w.parse::<u32>().is_ok() && h.parse::<u32>().is_ok() => {
            let size = (w.parse().unwrap(), h.parse().unwrap());
            args.remove(0);
            size
        }
        _ => (160, 120),
    };
    let scenes: Vec<(String, Scene)> = if args.is_empty() {
        vec![("seed".into(), Scene::seed())]
    } else {
        args.iter()
            .map(|p| {
                let scene = match p.strip_prefix("scaled-") {
                    // The bench's scaled scenes (`scaled-16`: a wall of 16 spheres).
                    Some(n) => sdfmarch::report::bench::scaled_scene(n.parse().expect("a count"))
                        .expect("a positive square"),
                    None => Scene::from_ron_file(p).expect("a scene"),
                };
                (p.clone(), scene)
            })
            .collect()
    };
    for (name, scene) in scenes {
        let oracle = Oracle::new(&scene).expect("the oracle takes the scene");
        let image = oracle.render(w, h, false);
        let analysis = scene.analyse();
        let tol = Tolerance {
            lipschitz: if scene.settings.lipschitz {
                analysis.lipschitz()
            } else {
                1.0
            },
            machine_epsilon: f64::from(f32::EPSILON),
        };
        for algorithm in [Algorithm::Naive, Algorithm::SceneAware] {
            let f = sdfmarch::cpu::render_with(&scene, w, h, Precision::F32, algorithm, &|_| {});
            let r = check::against(&oracle, &image, &f, &analysis.materials.materials, &tol);
            let steps: f64 = f.steps.iter().map(|&s| f64::from(s)).sum::<f64>() / f.len() as f64;
            println!(
                "{name} {w}x{h} {algorithm:?}: {} agree, {} near misses, {} material edges, {} out \
                 of steps, {} wrong, largest depth error {:.3e}, {steps:.1} steps per pixel",
                r.agree,
                r.near_miss,
                r.material_edge,
                r.out_of_steps.len(),
                r.failures.len(),
                r.max_depth_error
            );
        }
    }
}

//! The `sdfmarch` command line.
use sdfmarch::{Precision, cpu, scene::Scene};
fn main() {
    let scene = Scene::seed();
    let t = std::time::Instant::now();
    let f = cpu::render(&scene, 1024, 768, Precision::F32, &|_| {});
    eprintln!("{:?}", t.elapsed());
    sdfmarch::output::write_image(&f, scene.exposure as f32, std::path::Path::new("/tmp/seed.png")).unwrap();
}

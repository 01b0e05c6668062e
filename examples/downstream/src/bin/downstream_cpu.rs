//! A scene built in code and rendered with the CPU reference: `downstream_cpu [OUT.png]`.

use sdfmarch::builder::{plane, rounded_box, sphere, union};
use sdfmarch::{Axis, CheckerAxes, Material, Outcome, Precision, Scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "downstream-cpu.png".into());
    let floor = plane([0.0, 1.0, 0.0], 0.0).material(
        Material::new([0.9, 0.9, 0.9], 8.0, 0.1).with_checker([0.1; 3], 1.0, CheckerAxes::XZ),
    );
    let column = rounded_box([0.4, 1.5, 0.4], 0.05)
        .twist(Axis::Y, 1.0)
        .translate([0.0, 1.5, 0.0])
        .material(Material::new([0.4, 0.7, 1.0], 2.0, 0.5));
    let ball = sphere(0.6)
        .translate([1.4, 0.6, -0.5])
        .material(Material::new([1.0, 0.2, 0.1], 20.0, 0.8));
    let scene = Scene::new(union([column, ball, floor])).with_camera(
        [0.0, 2.0, -6.0],
        [0.0, 1.0, 0.0],
        40.0,
    );
    scene.validate()?;
    let (w, h) = (96, 72);
    let r = sdfmarch::render_cpu(&scene, w, h, Precision::F32, &|_row| {})?;
    let hits = r
        .frame
        .outcome
        .iter()
        .filter(|&&o| o == Outcome::Hit)
        .count();
    if r.frame.non_finite_count() != 0 || hits < r.frame.len() / 4 {
        return Err(format!(
            "unexpected frame: {} non-finite values, {hits} of {} pixels hit",
            r.frame.non_finite_count(),
            r.frame.len()
        )
        .into());
    }
    sdfmarch::frame::output::write_image(&r.frame, scene.exposure as f32, out.as_ref())?;
    println!(
        "cpu: {w}x{h}, {hits} of {} pixels hit, in {:.3} s -> {out}",
        r.frame.len(),
        r.wall.as_secs_f64()
    );
    Ok(())
}

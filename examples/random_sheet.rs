//! Renders a contact sheet of random scenes (`cargo run --release --example random_sheet`), to
//! eyeball what the random-scene generator of the GPU tests produces.
fn main() {
    let (w, h) = (160u32, 120u32);
    let n = 12;
    let mut sheet = image::RgbImage::new(w * 4, h * (n / 4));
    for seed in 0..n {
        let scene = sdfmarch::testing::random::random_scene(u64::from(seed), 4);
        let f = sdfmarch::cpu::render(&scene, w, h, sdfmarch::Precision::F32, &|_| {});
        let img = sdfmarch::frame::output::to_rgb8(&f, scene.exposure as f32);
        image::imageops::replace(
            &mut sheet,
            &img,
            i64::from((seed % 4) * w),
            i64::from((seed / 4) * h),
        );
    }
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "random-scenes.png".into());
    sheet.save(&out).expect("write the sheet");
    println!("wrote {out}");
}

//! The scene format: parsing, error messages with locations, validation with node paths.

use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Axis, Material, Scene, SceneError};

mod common;

const HEADER: &str = "Scene(camera: (eye: (0.0, 1.0, -5.0), target: (0.0, 0.0, 0.0)), lights: [Point(position: (1.0, 5.0, -3.0))],\n";

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_ron_str(text, "test.ron")
}

fn with_root(root: &str) -> String {
    format!("{HEADER}root: {root})")
}

fn invalid_message(root: &str) -> String {
    match parse(&with_root(root)) {
        Err(SceneError::Invalid { path, message }) => format!("{path}: {message}"),
        Err(e) => panic!("expected a validation error, got: {e}"),
        Ok(_) => panic!("expected a validation error for {root}"),
    }
}

#[test]
fn seed_and_examples_parse() {
    let seed = Scene::seed();
    assert!(seed.root.primitive_count() >= 4);
    let scenes = common::example_scenes();
    assert!(
        scenes.len() >= 5,
        "scenes/ should hold the seed and the examples"
    );
    assert!(scenes.iter().any(|(n, s)| n == "seed" && *s == seed));
}

#[test]
fn syntax_error_names_file_line_and_column() {
    // Line 2, column 14 is where the bad token starts.
    let text = format!("{HEADER}root: Sphere(radius: ))");
    let e = parse(&text).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("test.ron:2:"), "{msg}");
    match e {
        SceneError::Syntax { line, col, .. } => {
            assert_eq!(line, 2);
            assert!((14..=22).contains(&col), "column {col}");
        }
        other => panic!("not a syntax error: {other}"),
    }
}

#[test]
fn unknown_field_and_unknown_node_are_named() {
    let e = parse(&with_root("Sphere(radius: 1.0, colour: 3.0)")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("test.ron:2:"), "{msg}");
    assert!(msg.contains("colour"), "{msg}");

    let e = parse(&with_root("Spheer(radius: 1.0)")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("Spheer") && msg.starts_with("test.ron:2:"),
        "{msg}"
    );
}

#[test]
fn invalid_values_name_the_node_path() {
    assert_eq!(
        invalid_message(
            "Union([Sphere(radius: 1.0), Sphere(radius: 2.0), Twist(axis: Y, rate: inf, child: Sphere(radius: 1.0))])"
        ),
        "root.union[2].twist.rate: must be finite"
    );
    assert_eq!(
        invalid_message("Translate(offset: (0.0, 1.0, 0.0), child: Sphere(radius: -1.0))"),
        "root.translate.sphere.radius: must be > 0 (got -1)"
    );
    assert_eq!(
        invalid_message("Union([Sphere(radius: NaN)])"),
        "root.union[0].sphere.radius: must be finite"
    );
    assert_eq!(
        invalid_message("Rotate(axis: (0.0, 0.0, 0.0), degrees: 10.0, child: Sphere(radius: 1.0))"),
        "root.rotate.axis: must be longer than 1e-12 (its length is 0e0): a direction needs a length"
    );
    assert_eq!(
        invalid_message("Union([])"),
        "root.union: must have at least one child"
    );
    assert_eq!(
        invalid_message(
            "Repeat(period: (1.0, 0.0, 1.0), count: (3, 0, 2), child: Sphere(radius: 0.2))"
        ),
        "root.repeat.count: must be >= 1 on every axis (got 0)"
    );
    assert_eq!(
        invalid_message(
            "Subtract(base: Sphere(radius: 1.0), cut: Material(material: (color: (1.0, -0.5, 0.0)), child: Sphere(radius: 0.5)))"
        ),
        "root.subtract.cut.material.material.color: colour components must be >= 0"
    );
    assert_eq!(
        invalid_message("SmoothUnion(k: 0.0, children: [Sphere(radius: 1.0)])"),
        "root.smooth_union.k: must be > 0 (got 0)"
    );
    assert_eq!(
        invalid_message("Plane(normal: (0.0, 0.0, 0.0))"),
        "root.plane.normal: must be longer than 1e-12 (its length is 0e0): a direction needs a length"
    );
    // A short vector that is not zero is named by its length, not called zero.
    assert_eq!(
        invalid_message("Plane(normal: (0.0, 1e-25, 0.0))"),
        "root.plane.normal: must be longer than 1e-12 (its length is 1e-25): a direction needs a length"
    );
}

#[test]
fn invalid_camera_and_settings_are_named() {
    let text = "Scene(camera: (eye: (0.0, 0.0, 0.0), target: (0.0, 0.0, 0.0)), lights: [Point(position: (1.0, 1.0, 1.0))], root: Sphere(radius: 1.0))";
    assert_eq!(
        parse(text).unwrap_err().to_string(),
        "camera.target: must differ from camera.eye"
    );
    let text = format!("{HEADER}settings: (max_steps: 0), root: Sphere(radius: 1.0))");
    assert_eq!(
        parse(&text).unwrap_err().to_string(),
        "settings.max_steps: must be in 1..=1000000"
    );
    let text = "Scene(camera: (eye: (0.0, 0.0, -3.0), target: (0.0, 0.0, 0.0)), lights: [], root: Sphere(radius: 1.0))";
    assert_eq!(
        parse(text).unwrap_err().to_string(),
        "lights: at least one light is needed"
    );
}

#[test]
fn missing_file_is_reported_with_its_path() {
    let e = Scene::from_ron_file("no/such/scene.ron").unwrap_err();
    assert!(e.to_string().contains("no/such/scene.ron"), "{e}");
}

#[test]
fn no_input_prefix_panics() {
    // Every prefix of the seed file, and a few mangled variants, give Ok or an error: never a panic.
    let text = Scene::SEED_RON;
    for end in (0..text.len()).step_by(7) {
        if text.is_char_boundary(end) {
            let _ = parse(&text[..end]);
        }
    }
    for bad in [
        "",
        "(",
        "Scene(",
        "Scene(root: Union([Union([Union([",
        "\u{0}",
        "Scene(camera: 5)",
    ] {
        assert!(parse(bad).is_err(), "{bad:?} should not parse");
    }
    let deep = format!(
        "{HEADER}root: {}Sphere(radius: 1.0){})",
        "Round(radius: 0.0, child: ".repeat(400),
        ")".repeat(400)
    );
    assert!(parse(&deep).is_err(), "a tree 400 levels deep is refused");
}

#[test]
fn builder_scenes_round_trip_through_ron() {
    let scene = Scene::new(union([
        rounded_box([0.4, 1.0, 0.4], 0.05)
            .twist(Axis::Y, 1.0)
            .material(Material::new([0.4, 0.7, 1.0], 2.0, 0.5)),
        sphere(0.5).translate([1.0, 0.5, 0.0]).displace(0.02, 8.0),
        torus(1.0, 0.2)
            .repeat_n([3.0, 0.0, 3.0], [2, 1, 2])
            .mirror(Axis::X),
        cylinder(0.3, 0.5).onion(0.05).subtract(capsule(0.2, 0.5)),
        plane([0.0, 1.0, 0.0], 0.0),
    ]));
    scene.validate().unwrap();
    let text = scene.to_ron();
    let back = Scene::from_ron_str(&text, "round-trip").unwrap();
    assert_eq!(back, scene);
    assert_eq!(back.content_hash(), scene.content_hash());
    assert_eq!(back.content_key(), scene.content_key());
}

#[test]
fn the_kernel_cache_key_tells_every_two_scenes_apart() {
    let seed = Scene::seed();
    let key = seed.content_key();
    assert_eq!(key, Scene::seed().content_key());
    // Values a text form may write alike: NaN and the infinities, -0 and 0, the last bit.
    let with_radius = |r: f64| Scene::new(sphere(r));
    let radii = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        1.0,
        1.0 + f64::EPSILON,
    ];
    let keys: Vec<_> = radii
        .iter()
        .map(|&r| with_radius(r).content_key())
        .collect();
    for (i, a) in keys.iter().enumerate() {
        for (j, b) in keys.iter().enumerate().skip(i + 1) {
            assert_ne!(a, b, "radius {} and {} share a key", radii[i], radii[j]);
        }
    }
    // The same children in another order, or one more level, is another scene.
    let ab = Scene::new(union(vec![sphere(1.0), sphere(2.0)]));
    let ba = Scene::new(union(vec![sphere(2.0), sphere(1.0)]));
    assert_ne!(ab.content_key(), ba.content_key());
    let nested = Scene::new(union(vec![union(vec![sphere(1.0)]), sphere(2.0)]));
    assert_ne!(ab.content_key(), nested.content_key());
    let mut steps = Scene::seed();
    steps.settings.max_steps += 1;
    assert_ne!(steps.content_key(), key);
}

#[test]
fn a_tree_too_deep_to_render_still_has_a_key() {
    // Deeper than any scene that can be read or rendered: keyed by its text (or its debug
    // form), not by a recursive walk that could overflow the stack.
    let mut node = sphere(1.0);
    for _ in 0..sdfmarch::scene::MAX_DEPTH + 5 {
        node = node.translate([0.0, 0.0, 0.0]);
    }
    let deep = Scene::new(node);
    assert_eq!(deep.content_key(), deep.content_key());
    assert_ne!(deep.content_key(), Scene::new(sphere(1.0)).content_key());
}

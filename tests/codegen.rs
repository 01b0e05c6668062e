//! Codegen tests (no device needed): every generated kernel compiles with shaderc, specialised
//! kernels hold only the code their scene uses, compile errors name their line, and the SPIR-V
//! reflection finds the workgroup-size specialization constants.

use sdfmarch::codegen::{self, CodegenError, Kernel, Variant};
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{
    AoSettings, Axis, Background, CheckerAxes, Feature, Light, Material, Node, NormalMethod, Scene,
    Settings, ShadowSettings,
};
use sdfmarch::{Precision, abi};

const PRECISIONS: [Precision; 2] = [Precision::F32, Precision::F64];
const VARIANTS: [Variant; 2] = [Variant::Specialised, Variant::AllFeatures];

fn kernel(scene: &Scene, precision: Precision, variant: Variant) -> Kernel {
    scene.validate().expect("test scene is valid");
    codegen::generate(scene, &scene.analyse(), precision, variant)
}

/// Compiles the kernels of a scene in both precisions and both variants.
fn compiles_all_ways(name: &str, scene: &Scene) {
    for p in PRECISIONS {
        for v in VARIANTS {
            let k = kernel(scene, p, v);
            if let Err(e) = codegen::compile(&k) {
                panic!(
                    "{name} ({p}, {v:?}) does not compile:\n{e}\n--- source ---\n{}",
                    k.source
                );
            }
        }
    }
}

/// A plain material: no specular, no checker.
fn matte() -> Material {
    Material::new([0.7, 0.6, 0.5], 8.0, 0.0)
}

/// Settings with every optional shading feature off.
fn plain_settings() -> Settings {
    Settings {
        ao: None,
        shadows: None,
        ..Settings::default()
    }
}

fn scene_of(root: Node) -> Scene {
    Scene::new(root.material(matte())).with_settings(plain_settings())
}

#[test]
fn every_scene_file_compiles() {
    let mut n = 0;
    let mut paths: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))
        .expect("scenes/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    paths.sort();
    for path in paths {
        let scene =
            Scene::from_ron_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        compiles_all_ways(&path.display().to_string(), &scene);
        n += 1;
    }
    assert!(n >= 1, "no scene files found");
}

fn primitives() -> Vec<(&'static str, Node)> {
    vec![
        ("sphere", sphere(0.8)),
        ("box", cuboid([0.5, 0.7, 0.3])),
        ("rounded_box", rounded_box([0.5, 0.7, 0.3], 0.1)),
        ("plane", plane([0.0, 1.0, 0.2], 0.5)),
        ("torus", torus(0.8, 0.25)),
        ("cylinder", cylinder(0.4, 0.9)),
        ("capsule", capsule(0.3, 0.6)),
    ]
}

#[test]
fn each_primitive_alone_compiles() {
    for (name, node) in primitives() {
        compiles_all_ways(name, &scene_of(node));
    }
}

fn operators() -> Vec<(&'static str, Node)> {
    let a = || sphere(0.7);
    let b = || cuboid([0.5, 0.5, 0.5]).translate([0.4, 0.0, 0.0]);
    vec![
        ("union", union([a(), b()])),
        ("union_of_one", union([a()])),
        ("intersection", intersection([a(), b(), sphere(0.6)])),
        ("subtract", a().subtract(b())),
        ("smooth_union", smooth_union(0.2, [a(), b(), sphere(0.3)])),
        ("smooth_intersection", smooth_intersection(0.2, [a(), b()])),
        ("smooth_subtract", a().smooth_subtract(0.15, b())),
    ]
}

#[test]
fn each_operator_alone_compiles() {
    for (name, node) in operators() {
        compiles_all_ways(name, &scene_of(node));
    }
}

fn warps() -> Vec<(&'static str, Node)> {
    let c = || cuboid([0.3, 0.8, 0.3]);
    vec![
        ("translate", c().translate([0.5, -0.25, 1.0])),
        ("rotate", c().rotate([1.0, 1.0, 0.0], 30.0)),
        ("scale", c().scale(1.7)),
        ("twist_x", c().twist(Axis::X, 1.5)),
        ("twist_y", c().twist(Axis::Y, -0.7)),
        ("twist_z", c().twist(Axis::Z, 2.0)),
        ("twist_zero", c().twist(Axis::Y, 0.0)),
        ("bend", c().bend(0.4)),
        ("repeat", sphere(0.3).repeat([1.0, 0.0, 1.5])),
        (
            "repeat_limited",
            sphere(0.3).repeat_n([1.0, 2.0, 0.0], [3, 2, 1]),
        ),
        ("mirror", c().translate([0.6, 0.0, 0.0]).mirror(Axis::X)),
        ("round", c().round(0.1)),
        ("onion", sphere(0.7).onion(0.05)),
        ("displace", sphere(0.7).displace(0.05, 8.0)),
        (
            "material",
            sphere(0.7).material(Material::new([1.0, 0.0, 0.0], 4.0, 0.0)),
        ),
    ]
}

#[test]
fn each_warp_alone_compiles() {
    for (name, node) in warps() {
        compiles_all_ways(name, &scene_of(node));
    }
}

#[test]
fn each_shading_feature_compiles() {
    let base = || sphere(0.8);
    let checker = |axes| {
        Scene::new(base().material(matte().with_checker([0.1, 0.1, 0.1], 0.5, axes)))
            .with_settings(plain_settings())
    };
    let mut scenes = vec![
        ("checker_xz", checker(CheckerAxes::XZ)),
        ("checker_xy", checker(CheckerAxes::XY)),
        ("checker_yz", checker(CheckerAxes::YZ)),
        ("checker_xyz", checker(CheckerAxes::XYZ)),
        (
            "specular",
            Scene::new(base().material(Material::new([0.5; 3], 0.0, 0.5)))
                .with_settings(plain_settings()),
        ),
        (
            "two_materials",
            scene_of(union([
                base().material(Material::new([1.0, 0.0, 0.0], 8.0, 0.0)),
                plane([0.0, 1.0, 0.0], 1.0),
            ])),
        ),
    ];
    let mut s = plain_settings();
    s.ao = Some(AoSettings::default());
    scenes.push(("ao", scene_of(base()).with_settings(s)));
    let mut s = plain_settings();
    s.shadows = Some(ShadowSettings::default());
    scenes.push(("shadows", scene_of(base()).with_settings(s)));
    let mut s = plain_settings();
    s.normals = NormalMethod::Tetrahedron;
    scenes.push(("tetrahedron", scene_of(base()).with_settings(s)));
    let mut s = plain_settings();
    s.relaxation = 1.6;
    s.lipschitz = false;
    scenes.push(("relaxed", scene_of(base()).with_settings(s)));
    let mut directional = scene_of(base()).with_light(Light::Directional {
        direction: [0.3, -1.0, 0.2].into(),
        color: [1.0, 0.9, 0.8].into(),
        intensity: 2.0,
    });
    directional = directional.add_light(Light::default());
    directional.settings.shadows = Some(ShadowSettings::default());
    scenes.push(("lights", directional));
    let mut gradient = scene_of(base());
    gradient.background = Background::Gradient {
        top: [0.3, 0.4, 0.9].into(),
        bottom: [0.0, 0.0, 0.1].into(),
    };
    scenes.push(("gradient", gradient));
    for (name, scene) in &scenes {
        compiles_all_ways(name, scene);
    }
}

/// A kitchen-sink scene: every node kind at once, with several materials.
#[test]
fn everything_at_once_compiles() {
    let mut kids: Vec<Node> = Vec::new();
    for (i, (_, n)) in primitives()
        .into_iter()
        .chain(operators())
        .chain(warps())
        .enumerate()
    {
        let n = if i % 3 == 0 {
            n.material(Material::new([0.1 * (i % 10) as f64, 0.5, 0.5], 4.0, 0.3))
        } else {
            n
        };
        kids.push(n.translate([i as f64 * 0.1, 0.0, 0.0]));
    }
    let mut scene = Scene::new(union(kids));
    scene.settings.shadows = Some(ShadowSettings::default());
    compiles_all_ways("everything", &scene);
}

#[test]
fn catalogue_and_random_scenes_compile() {
    for (name, scene) in sdfmarch::testing::catalog::single_feature_scenes() {
        compiles_all_ways(name, &scene);
    }
    for seed in 0..4 {
        let scene = sdfmarch::testing::random::random_scene(seed, 4);
        compiles_all_ways(&format!("random scene {seed}"), &scene);
    }
}

#[test]
fn out_of_range_literals_compile() {
    // 1e39 is finite in f64 but infinite in f32: the literal becomes a constant division.
    let scene = scene_of(sphere(1e-50).translate([1e39, 0.0, 0.0]).scale(1e-40));
    let k = kernel(&scene, Precision::F32, Variant::Specialised);
    assert!(k.source.contains("(1.0 / 0.0)"), "{}", k.source);
    compiles_all_ways("out_of_range", &scene);
}

#[test]
fn contraction_can_be_allowed() {
    let k = kernel(&Scene::seed(), Precision::F32, Variant::Specialised);
    assert!(k.is_precise());
    let fused = k.clone().with_contraction();
    assert!(!fused.is_precise());
    assert_ne!(fused.source, k.source);
    codegen::compile(&fused).unwrap();
}

/// The sphere-only scene with every optional feature off.
fn sphere_only() -> Scene {
    scene_of(sphere(1.0))
}

const SHADING_MARKERS: [&str; 6] = [
    "ambient_occlusion(",
    "soft_shadow(",
    "specular_term(",
    "checker_odd(",
    "mid_",
    "switch (mat)",
];

#[test]
fn specialised_sphere_kernel_holds_only_what_it_uses() {
    let scene = sphere_only();
    let k = kernel(&scene, Precision::F32, Variant::Specialised);
    let text = k.expanded_source();
    for absent in SHADING_MARKERS.iter().chain(&[
        "twist",
        "bend",
        "checker",
        "specular",
        "rpow",
        "pow(",
        "double",
        "dvec3",
        "dsin",
        "dcos",
        "dpow",
        "lf",
        "FLAG_",
        "pc.flags",
        "sd_box",
        "sd_plane",
        "sd_torus",
        "smooth_",
        "repeat",
        "noise3",
        "RELAXATION",
        "omega",
        "SHADOW_",
        "AO_",
        "ray_cylinder",
    ]) {
        assert!(
            !text.contains(absent),
            "sphere-only kernel contains '{absent}':\n{text}"
        );
    }
    assert!(text.contains("sd_sphere("));
    assert_eq!(k.features, scene.analyse().features);
    assert!(!k.includes().contains(&"dtrig.glsl"));

    let k64 = kernel(&scene, Precision::F64, Variant::Specialised);
    let text = k64.expanded_source();
    assert!(text.contains("#define real double"));
    for absent in [
        "dsin",
        "dcos",
        "dpow",
        "dtrig",
        "ambient_occlusion(",
        "mid_",
    ] {
        assert!(
            !text.contains(absent),
            "f64 sphere-only kernel contains '{absent}'"
        );
    }
}

#[test]
fn all_features_kernel_holds_every_shading_feature() {
    let scene = sphere_only();
    for p in PRECISIONS {
        let k = kernel(&scene, p, Variant::AllFeatures);
        let text = k.expanded_source();
        // The material switch is a table read at run time, as are the other shading parameters.
        let markers = SHADING_MARKERS
            .iter()
            .filter(|m| **m != "mid_" && **m != "switch (mat)");
        let run_time = [
            "FLAG_AO",
            "FLAG_MATERIALS",
            "pc.flags",
            "#define AO_SAMPLES uint(PARAM(",
            "#define AMBIENT PARAM(",
            "li < LIGHT_COUNT",
            "PARAM(MATERIALS_AT",
        ];
        assert!(
            !text.contains("const real3 LIGHT0_POS"),
            "lights compiled in"
        );
        assert!(!k.data.is_empty(), "no run-time parameters");
        for present in markers.chain(&run_time) {
            assert!(
                text.contains(present),
                "all-features kernel lacks '{present}'"
            );
        }
        for f in [
            Feature::AmbientOcclusion,
            Feature::SoftShadows,
            Feature::Specular,
            Feature::Checker,
            Feature::Materials,
        ] {
            assert!(k.features.contains(&f), "{f} not listed");
        }
        if p == Precision::F64 {
            assert!(text.contains("dpow("), "f64 all-features kernel lacks dpow");
        }
    }
    // Two surfaces of one material: material ids are tracked per node only in the all-features
    // kernel.
    let two = scene_of(union([sphere(0.5), sphere(0.5).translate([1.0, 0.0, 0.0])]));
    assert!(!two.analyse().uses(Feature::Materials));
    assert!(
        !kernel(&two, Precision::F32, Variant::Specialised)
            .source
            .contains("mid_")
    );
    assert!(
        kernel(&two, Precision::F32, Variant::AllFeatures)
            .source
            .contains("mid_")
    );
    // A scene with trig-based warps pulls in the double sin/cos only in f64.
    let seed = Scene::seed();
    let k = kernel(&seed, Precision::F64, Variant::Specialised);
    assert!(k.includes().contains(&"dtrig.glsl"));
    assert!(k.expanded_source().contains("twist_point("));
    let k = kernel(&seed, Precision::F32, Variant::Specialised);
    assert!(!k.expanded_source().contains("dsin"));
    assert!(k.includes().contains(&"fsincos.glsl"));
}

#[test]
fn seed_kernel_specialises_and_literals_are_exact() {
    let seed = Scene::seed();
    let a = seed.analyse();
    let k = kernel(&seed, Precision::F32, Variant::Specialised);
    let text = &k.source;
    // The seed has AO, a checker floor, glossy materials and four materials, but no shadows.
    for present in [
        "ambient_occlusion(",
        "checker_odd(",
        "specular_term(",
        "mid_",
        "twist_point(",
    ] {
        assert!(k.expanded_source().contains(present), "{present}");
    }
    assert!(!k.expanded_source().contains("soft_shadow("));
    // Parameters print as the shortest f32 round trip (0.55, not 0.550000011920929).
    assert!(text.contains("sd_sphere(p9, 0.55)"), "{text}");
    assert!(!text.contains("lf"));
    let k64 = kernel(&seed, Precision::F64, Variant::Specialised);
    assert!(k64.source.contains("sd_sphere(p9, 0.55lf)"));
    // Flags reproduce the specialised kernel: AO, specular, checker and materials.
    assert_eq!(
        codegen::runtime_flags(&a, &seed),
        abi::flags::AO | abi::flags::SPECULAR | abi::flags::CHECKER | abi::flags::MATERIALS
    );
    assert_eq!(
        codegen::runtime_flags(&sphere_only().analyse(), &sphere_only()),
        0
    );
}

#[test]
fn kernel_does_not_depend_on_image_size() {
    // The generator takes no image size; the kernel reads it from the push constants.
    let k = kernel(&Scene::seed(), Precision::F32, Variant::Specialised);
    assert!(
        k.expanded_source()
            .contains("ray_dir(pixel, pc.image_size)")
    );
}

#[test]
fn a_kernel_whose_scene_does_not_fit_is_refused_with_the_reason() {
    let mut k = kernel(&sphere_only(), Precision::F32, Variant::Specialised);
    assert!(k.too_large.is_none(), "one sphere fits");
    k.too_large = Some("a sphere group of 2000000 primitives needs ...".into());
    match codegen::compile(&k) {
        Err(e @ CodegenError::TooLarge(_)) => {
            let e = e.to_string();
            assert!(
                e.starts_with("the scene is too large for a kernel: a sphere group"),
                "{e}"
            );
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn glsl_error_names_the_generated_line() {
    let mut k = kernel(&sphere_only(), Precision::F32, Variant::Specialised);
    let mut lines: Vec<&str> = k.source.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("Sample map("))
        .expect("map is generated")
        + 1;
    lines.insert(at, "    this_is_not_glsl = 1;");
    k.source = lines.join("\n");
    let bad_line = at as u32 + 1;
    match codegen::compile(&k) {
        Err(CodegenError::Compile {
            file,
            line,
            context,
            message,
            ..
        }) => {
            assert_eq!(file, Kernel::NAME);
            assert_eq!(line, bad_line, "{message}\n{context}");
            assert!(context.contains("this_is_not_glsl"), "{context}");
            assert!(
                context.contains("Sample map("),
                "context has the lines around: {context}"
            );
        }
        other => panic!("expected a compile error, got {other:?}"),
    }
    let e = codegen::compile(&k).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:{bad_line}", Kernel::NAME)), "{e}");
    assert!(e.contains("this_is_not_glsl"), "{e}");
}

#[test]
fn glsl_error_in_a_library_file_names_that_file() {
    // Without the EPS_FLOOR constant the error is in common.glsl's hit_epsilon.
    let mut k = kernel(&sphere_only(), Precision::F32, Variant::Specialised);
    k.source = k
        .source
        .lines()
        .filter(|l| !l.contains("EPS_FLOOR"))
        .collect::<Vec<_>>()
        .join("\n");
    match codegen::compile(&k) {
        Err(CodegenError::Compile { file, context, .. }) => {
            assert_eq!(file, "common.glsl");
            assert!(context.contains("EPS_FLOOR"), "{context}");
        }
        other => panic!("expected a compile error, got {other:?}"),
    }
}

#[test]
fn reflection_finds_the_workgroup_spec_ids() {
    for p in PRECISIONS {
        for v in VARIANTS {
            let spirv = codegen::compile(&kernel(&Scene::seed(), p, v)).unwrap();
            let ids = codegen::spirv_local_size_ids(&spirv).unwrap();
            assert_eq!(
                ids.spec_ids,
                [
                    Some(abi::SPEC_LOCAL_SIZE_X),
                    Some(abi::SPEC_LOCAL_SIZE_Y),
                    None
                ]
            );
            assert_eq!(ids.defaults[2], 1);
        }
    }
    // A literal local size has no spec ids.
    let spirv = codegen::compile_glsl("dtrig_test.comp", codegen::DTRIG_TEST_COMP).unwrap();
    let ids = codegen::spirv_local_size_ids(&spirv).unwrap();
    assert_eq!(ids.spec_ids, [None, None, None]);
    assert_eq!(ids.defaults, [64, 1, 1]);
    assert!(codegen::spirv_local_size_ids(&[1, 2, 3]).is_err());
    assert!(codegen::spirv_local_size_ids(&[0x0723_0203, 0, 0, 0, 0, 0xffff_0001]).is_err());
}

#[test]
fn dtrig_and_dpow_test_entry_points_compile() {
    // Device-free: the double sin/cos and pow library compiles standalone.
    for (name, src) in [
        ("dtrig_test.comp", codegen::DTRIG_TEST_COMP),
        ("dpow_test.comp", codegen::DPOW_TEST_COMP),
    ] {
        let spirv = codegen::compile_glsl(name, src).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(spirv[0], 0x0723_0203);
    }
    let on_disk = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/shaders/test/dtrig_test.comp"
    ))
    .unwrap();
    assert_eq!(on_disk, codegen::DTRIG_TEST_COMP);
}

#[test]
fn library_is_embedded_and_matches_the_files() {
    let lib = codegen::library_sources();
    assert!(lib.len() > 20);
    for (name, text) in lib {
        let path = format!("{}/shaders/lib/{name}", env!("CARGO_MANIFEST_DIR"));
        let disk = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(&disk, text, "{name}");
    }
    // Every shaders/lib/*.glsl file is embedded.
    for e in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/lib")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "glsl") {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            assert!(
                codegen::library_source(&name).is_some(),
                "{name} is not embedded"
            );
        }
    }
    let k = kernel(&Scene::seed(), Precision::F64, Variant::AllFeatures);
    assert!(!k.expanded_source().contains("#include"));
}

#[test]
fn kernel_sizes() {
    // Not an assertion of sizes: prints them (run with --nocapture) so they can be tracked.
    let seed = Scene::seed();
    for (name, scene) in [("seed", &seed), ("sphere-only", &sphere_only())] {
        for p in PRECISIONS {
            for v in VARIANTS {
                let k = kernel(scene, p, v);
                let spirv = codegen::compile(&k).unwrap();
                println!(
                    "{name:12} {p} {v:?}: {} GLSL lines ({} expanded), {} SPIR-V bytes",
                    k.source.lines().count(),
                    k.expanded_source().lines().count(),
                    spirv.len() * 4
                );
            }
        }
    }
}

/// `info --emit glsl`'s text ([`Kernel::standalone_source`]) of every example scene, in both
/// precisions and variants, compiles with shaderc given no include callback: it needs no file
/// beside it.
#[test]
fn the_standalone_source_compiles_without_includes() {
    let compiler = shaderc::Compiler::new().unwrap();
    let mut options = shaderc::CompileOptions::new().unwrap();
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_1 as u32,
    );
    for name in ["seed", "primitives", "operators", "warps", "repeat"] {
        let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::from_ron_file(std::path::Path::new(&path)).unwrap();
        for p in PRECISIONS {
            for v in VARIANTS {
                let source = kernel(&scene, p, v).standalone_source();
                assert!(
                    !source.contains("#include"),
                    "{name} {p} {v:?}: an #include is left"
                );
                let r = compiler.compile_into_spirv(
                    &source,
                    shaderc::ShaderKind::Compute,
                    "standalone.comp",
                    "main",
                    Some(&options),
                );
                assert!(r.is_ok(), "{name} {p} {v:?}: {}", r.err().unwrap());
            }
        }
    }
}

/// SPIR-V compiled with debug information names the kernel's variables and points into its
/// source (`OpName` = opcode 5, `OpLine` = 8); the plain compile has no `OpLine`.
#[test]
fn debug_info_names_and_lines() {
    let k = kernel(&Scene::seed(), Precision::F32, Variant::Specialised);
    let opcodes = |words: &[u32]| -> Vec<u32> {
        let mut ops = Vec::new();
        let mut i = 5;
        while i < words.len() {
            let (count, op) = (words[i] >> 16, words[i] & 0xffff);
            ops.push(op);
            i += count.max(1) as usize;
        }
        ops
    };
    let debug = opcodes(&codegen::compile_with_debug_info(&k).unwrap());
    let plain = opcodes(&codegen::compile(&k).unwrap());
    let count = |ops: &[u32], op: u32| ops.iter().filter(|&&o| o == op).count();
    assert!(
        count(&debug, 5) > 50,
        "{} OpName with --debug-info",
        count(&debug, 5)
    );
    assert!(
        count(&debug, 8) > 50,
        "{} OpLine with --debug-info",
        count(&debug, 8)
    );
    assert_eq!(count(&plain, 8), 0, "OpLine without debug info");
}

/// Ambient occlusion over a field that is one group of primitives walks the group once for all
/// its samples (src/codegen/map/ao.rs; tests/culling.rs checks the picture is the same); with
/// more samples than it unrolls, more items than it walks once, with the run-time parameters'
/// kernel, or beside other children of the union, each sample evaluates the field (ao.glsl).
#[test]
fn ambient_occlusion_over_one_group_walks_it_once() {
    const SHARED: &str = "in one walk of the group's BVH";
    const PER_SAMPLE: &str = "PRECISE real d = map(q).d;";
    const LISTS: &str = "the list of the cell under each sample";
    let wall = sdfmarch::report::bench::scaled_scene(256).expect("a square");
    for p in PRECISIONS {
        let text = kernel(&wall, p, Variant::Specialised).expanded_source();
        assert!(text.contains(SHARED) && !text.contains(PER_SAMPLE), "{p}");
        // The wall's group has cell lists: each sample takes its cell's list first.
        assert!(text.contains(LISTS), "{p}");
        let text = kernel(&wall, p, Variant::AllFeatures).expanded_source();
        assert!(!text.contains(SHARED) && text.contains(PER_SAMPLE), "{p}");
    }
    let mut many = wall.clone();
    many.settings.ao = Some(AoSettings {
        samples: codegen::AO_WALK_MAX_SAMPLES + 1,
        ..AoSettings::default()
    });
    let text = kernel(&many, Precision::F32, Variant::Specialised).expanded_source();
    assert!(!text.contains(SHARED) && text.contains(PER_SAMPLE));
    let dense = sdfmarch::report::bench::scaled_scene(16384).expect("a square");
    const { assert!(16384 > codegen::AO_WALK_MAX_ITEMS) };
    let text = kernel(&dense, Precision::F32, Variant::Specialised).expanded_source();
    assert!(!text.contains(SHARED) && text.contains(PER_SAMPLE));
    let Node::Material { child, .. } = &wall.root else {
        panic!("the scaled scene is a material over a union")
    };
    let Node::Union(spheres) = child.as_ref() else {
        panic!("the scaled scene is a union of spheres")
    };
    let mut mixed = wall.clone();
    let mut children = spheres.clone();
    children.push(torus(0.5, 0.1));
    mixed.root = union(children);
    let text = kernel(&mixed, Precision::F32, Variant::Specialised).expanded_source();
    assert!(!text.contains(SHARED) && text.contains(PER_SAMPLE));
}

/// Where the build script links glslang's own SPIR-V archive (Debian's split shaderc), it
/// leaves out glslang's disassembler and its opcode tables, whose static initialiser ran in
/// every process (build.rs `trimmed_spirv`): this test binary, linked like every other, holds
/// none of their symbols, and shaderc still compiles (the tests above).
#[test]
fn glslangs_disassembler_is_not_linked_where_the_build_trims_it() {
    let how = env!("SDFMARCH_GLSLANG_SPIRV");
    assert!(["trimmed", "whole", "bundled"].contains(&how), "{how}");
    if how != "trimmed" {
        eprintln!("glslang's SPIR-V archive is linked {how}: nothing to check");
        return;
    }
    let me = std::fs::read(std::env::current_exe().unwrap()).unwrap();
    // spv::Parameterize(), which doc.cpp's initialiser calls (so no linker drops it).
    let symbol = b"_ZN3spv12ParameterizeEv";
    let found = me.windows(symbol.len()).any(|w| w == symbol);
    assert!(!found, "glslang's doc.cpp is linked");
}

#[test]
fn the_compiler_starts_once_a_process() {
    // glslang's built-in tables live while a compiler does: the process keeps one, started at
    // its first compile, so later compiles (every kernel of a sweep) do not build them again.
    let seed = Scene::seed();
    codegen::compile(&kernel(&seed, Precision::F32, Variant::Specialised)).unwrap();
    let first = codegen::compiler_startup().expect("started by the first compile");
    codegen::compile_glsl(
        "again",
        "#version 430\nlayout(local_size_x = 1) in;\nvoid main() {}\n",
    )
    .unwrap();
    codegen::compile(&kernel(&seed, Precision::F64, Variant::AllFeatures)).unwrap();
    assert_eq!(codegen::compiler_startup(), Some(first), "started again");
}

/// A kernel made to write colour records says so, compiles in both precisions, and keeps its
/// full record when it carries diagnostics (written to the full record's alpha); a GLSL kernel of
/// the caller's gets the define after its `#version` line.
#[test]
fn the_colour_record_is_one_define_and_diagnostics_keep_the_full_record() {
    for p in PRECISIONS {
        let full = kernel(&Scene::seed(), p, Variant::Specialised);
        assert_eq!(full.record_layout(), abi::RecordLayout::Full);
        let colour = full.clone().with_colour_record();
        assert_eq!(colour.record_layout(), abi::RecordLayout::Colour);
        assert_eq!(colour.clone().with_colour_record(), colour, "applied once");
        assert_eq!(
            full.clone().with_record_layout(abi::RecordLayout::Full),
            full
        );
        let words = codegen::compile(&colour).unwrap_or_else(|e| panic!("{p}: {e}"));
        assert_ne!(words, codegen::compile(&full).unwrap());
        let diagnostics = full.with_diagnostics().with_colour_record();
        assert_eq!(diagnostics.record_layout(), abi::RecordLayout::Full);
    }
    let source = "// a comment\n#version 430\nvoid main() {}\n";
    assert_eq!(
        codegen::source_with_record_layout(source, abi::RecordLayout::Colour),
        "// a comment\n#version 430\n#define SDF_COLOUR_RECORD\nvoid main() {}\n"
    );
    assert_eq!(
        codegen::source_with_record_layout(source, abi::RecordLayout::Full),
        source
    );
}

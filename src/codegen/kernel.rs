//! Assembly of the whole kernel: header and precision macros, the ABI, the scene's constants
//! (settings, camera basis, lights, background), the distance function, the library pieces in
//! use, the material functions and the shading of `Shader::shade` with the scene's lights
//! unrolled.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use super::literal::Lit;
use super::map::{MapCode, generate_map};
use super::params;
use super::{Kernel, Variant};
use crate::abi::flags;
use crate::frame::{NO_MATERIAL, Outcome};
use crate::plan::march::{MarchPlan, Rest};
use crate::plan::shadow::ShadowPlan;
use crate::plan::trig;
use crate::plan::view::View;
use crate::precision::Precision;
use crate::scene::numerics::{effective_epsilons, normal_noise};
use crate::scene::{
    Aabb, Analysis, AoSettings, Background, CheckerAxes, Feature, Light, Material, NormalMethod,
    Scene, ShadowSettings,
};

/// The line that makes the kernel's arithmetic `precise` (no fma contraction, no reassociation).
pub const PRECISE_ON: &str = "#define PRECISE precise\n";
/// The line that replaces [`PRECISE_ON`] in [`Kernel::with_contraction`].
pub const PRECISE_OFF: &str = "#define PRECISE\n";
/// The line [`Kernel::with_diagnostics`] adds after [`PRECISE_ON`] (or [`PRECISE_OFF`]).
pub const DIAGNOSTICS_ON: &str = "#define SDF_DIAGNOSTICS\n";
/// The line [`Kernel::with_colour_record`] adds after [`PRECISE_ON`] (or [`PRECISE_OFF`]).
pub const COLOUR_RECORD_ON: &str = "#define SDF_COLOUR_RECORD\n";
/// The line [`Kernel::without_trig_reduction`] adds after the `PRECISE` line.
pub const NO_TRIG_REDUCTION: &str = "#define SDF_NO_TRIG_REDUCTION\n";
/// The f32 trig defines of a kernel, and what [`Kernel::with_spec_minimum_trig`] puts instead.
pub const F32_TRIG: (&str, &str) = (
    "#define rsin sin\n#define rsincos fsincos\n",
    "#define rsin fsin_spec_min\n#define rsincos fsincos_spec_min\n",
);

/// The f32 trig defines of [`Kernel::with_software_builtins`] (`fsoft.glsl`).
pub const F32_TRIG_SOFT: &str = "#define rsin fsin_soft\n#define rsincos fsincos_soft\n";
/// The f32 pow define of a kernel, and what [`Kernel::with_software_builtins`] puts instead.
pub const F32_POW: (&str, &str) = ("#define rpow pow\n", "#define rpow fpow_soft\n");
/// The line [`Kernel::with_software_builtins`] adds after the `PRECISE` line.
pub const SOFT_INCLUDE: &str = "#include \"fsoft.glsl\"\n";

/// The shading features a kernel compiles in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Enabled {
    ao: bool,
    shadows: bool,
    specular: bool,
    checker: bool,
    materials: bool,
    /// Compiled in but switched by `pc.flags` (the all-features variant).
    runtime: bool,
}

/// Where the primitives' files (`sdf_NAME.glsl`, in [`crate::scene::PrimKind`] order) go in
/// [`INCLUDE_ORDER`].
const PRIMITIVES: &str = "sdf_*.glsl";

/// The library files in the order they are included (a file comes after what it calls).
const INCLUDE_ORDER: &[&str] = &[
    "cull.glsl",
    "ray_bounds.glsl",
    "ray_cylinder.glsl",
    "analytic_plane.glsl",
    "analytic_sphere.glsl",
    "analytic_box.glsl",
    PRIMITIVES,
    "op_smooth_min.glsl",
    "op_smooth_max.glsl",
    "op_displace.glsl",
    "warp_far.glsl",
    "warp_twist.glsl",
    "warp_bend.glsl",
    "warp_repeat_near.glsl",
];

/// The features compiled into a kernel of a variant.
pub fn kernel_features(analysis: &Analysis, variant: Variant) -> BTreeSet<Feature> {
    let mut f = analysis.features.clone();
    if variant == Variant::AllFeatures {
        f.extend([
            Feature::AmbientOcclusion,
            Feature::SoftShadows,
            Feature::Specular,
            Feature::Checker,
            Feature::Materials,
        ]);
    }
    f
}

/// Generates the kernel (see [`super::generate`]).
pub fn generate(
    scene: &Scene,
    analysis: &Analysis,
    precision: Precision,
    variant: Variant,
) -> Kernel {
    let lit = Lit(precision);
    let all = variant == Variant::AllFeatures;
    let s = &scene.settings;
    let en = Enabled {
        ao: all || s.ao.is_some(),
        shadows: all || s.shadows.is_some(),
        specular: all || analysis.uses(Feature::Specular),
        checker: all || analysis.uses(Feature::Checker),
        materials: all || analysis.uses(Feature::Materials),
        runtime: all,
    };
    let materials = &analysis.materials.materials;
    let block = if en.runtime {
        params::params(scene, materials)
    } else {
        params::Params::default()
    };
    let plan = MarchPlan::new(scene, analysis, variant.algorithm());
    // The all-features kernel may run with other run-time flags (soft shadows on) than the
    // scene's: where it evaluates its field is not known when it is compiled, so its twists
    // keep their range reduction.
    let near = match &plan {
        Some(p) if !en.runtime => trig::near_twists(scene, p),
        _ => BTreeSet::new(),
    };
    let mut map = generate_map(
        &scene.root,
        analysis,
        lit,
        en.materials,
        s.culling,
        &block.values,
        (plan.as_ref(), &near),
    );
    // Without room for the block (the scene data full), the parameters stay constants.
    let placed = map.params_at.map(|(chunk, at)| params::Placed {
        chunk,
        at,
        materials_at: block.materials_at,
        materials: block.materials,
    });
    let ray_bounds = map
        .bounds
        .as_deref()
        .and_then(|b| crate::plan::cull::ray_bounds(scene, b));
    let walled = plan.as_ref().is_some_and(|p| p.spheres.is_some());
    if ray_bounds.is_some() || plan.as_ref().is_some_and(|p| p.rest_bounds.is_some()) || walled {
        map.includes.insert("ray_bounds.glsl");
    }
    if plan.as_ref().is_some_and(|p| p.rest_cylinder.is_some()) {
        map.includes.insert("ray_cylinder.glsl");
    }
    if walled {
        map.includes.insert("analytic_sphere.glsl");
    }
    // Only the closed forms the plan's exact shapes use.
    for a in plan.iter().flat_map(|p| &p.analytic) {
        map.includes.insert(match a.shape {
            crate::plan::march::Shape::Plane { .. } => "analytic_plane.glsl",
            crate::plan::march::Shape::Sphere { .. } => "analytic_sphere.glsl",
            crate::plan::march::Shape::Cuboid { .. } => "analytic_box.glsl",
        });
    }
    let features = kernel_features(analysis, variant);

    let mut o = String::new();
    header_code(&mut o, scene, analysis, precision, variant, &map, en);
    constants_code(&mut o, scene, analysis, lit, &map, en, placed);
    camera_code(&mut o, scene, lit);
    if placed.is_none() {
        lights_code(&mut o, scene, lit);
    }
    o.push('\n');
    library_code(&mut o, scene, lit, &map, en, ray_bounds, plan.as_ref());

    let leaves: Vec<u32> = if map.leaf_materials.is_empty() {
        vec![0]
    } else {
        map.leaf_materials.clone()
    };
    let v4 = lit.v4();
    match placed {
        Some(_) => params::materials_code(&mut o, v4),
        None => materials_code(&mut o, materials, &leaves, lit, en),
    }
    select_material_code(&mut o, &leaves, en);
    shade_code(&mut o, scene, en, placed.map(|_| v4));
    o.push_str("#include \"pixel.glsl\"\n");

    Kernel {
        source: o,
        precision,
        variant,
        features,
        data: data_bytes(std::mem::take(&mut map.data), precision),
        too_large: map.too_large.take(),
    }
}

/// `const TYPE NAME = VALUE;`
fn c(o: &mut String, ty: &str, name: &str, value: String) {
    let _ = writeln!(o, "const {ty} {name} = {value};");
}

/// The header: version, extensions, what the kernel is, the precision and trig macros, the ABI.
fn header_code(
    o: &mut String,
    scene: &Scene,
    analysis: &Analysis,
    precision: Precision,
    variant: Variant,
    map: &MapCode,
    en: Enabled,
) {
    let f64k = precision == Precision::F64;
    o.push_str(super::compile::KERNEL_VERSION);
    o.push_str("#extension GL_GOOGLE_include_directive : enable\n");
    // driver_limits.glsl finds the lanes a SIMD-on-CPU driver runs past the workgroup.
    o.push_str("#extension GL_KHR_shader_subgroup_ballot : enable\n");
    let _ = writeln!(
        o,
        "// sdfmarch kernel: {} scene, {variant:?}, {} nodes, scene hash {:016x}.",
        precision,
        analysis.nodes.len(),
        scene.content_hash()
    );
    o.push_str(
        "// Generated by src/codegen from the scene; mirrors src/cpu (the specification).\n",
    );
    o.push('\n');
    if f64k {
        o.push_str("#define real double\n#define real3 dvec3\n");
    } else {
        o.push_str("#define real float\n#define real3 vec3\n");
    }
    // No contraction into fma and no reassociation: the Rust reference rounds every operation.
    o.push_str(PRECISE_ON);
    if map.trig {
        if f64k {
            o.push_str("#define rsin dsin\n#define rsincos dsincos\n");
        } else {
            o.push_str(F32_TRIG.0);
        }
    }
    if en.specular {
        o.push_str(if f64k {
            "#define rpow dpow\n"
        } else {
            F32_POW.0
        });
    }
    o.push('\n');
    o.push_str("#include \"abi.glsl\"\n\n");
}

/// The constants: outcome codes, run-time flags, the marcher's settings, the trig reduction, the
/// AO and shadow settings (unless read at run time).
fn constants_code(
    o: &mut String,
    scene: &Scene,
    analysis: &Analysis,
    lit: Lit,
    map: &MapCode,
    en: Enabled,
    placed: Option<params::Placed>,
) {
    let s = &scene.settings;
    let precision = lit.0;
    let f64k = precision == Precision::F64;
    let relaxed = s.relaxation != 1.0;
    c(
        o,
        "uint",
        "OUTCOME_HIT",
        format!("{}u", Outcome::Hit as u32),
    );
    c(
        o,
        "uint",
        "OUTCOME_FAR",
        format!("{}u", Outcome::Far as u32),
    );
    c(
        o,
        "uint",
        "OUTCOME_MAX_STEPS",
        format!("{}u", Outcome::MaxSteps as u32),
    );
    c(
        o,
        "uint",
        "OUTCOME_LOOP_LIMIT",
        format!("{}u", Outcome::LoopLimit as u32),
    );
    c(o, "uint", "NO_MATERIAL", format!("{NO_MATERIAL}u"));
    if en.runtime {
        c(o, "uint", "FLAG_AO", format!("{}u", flags::AO));
        c(o, "uint", "FLAG_SHADOWS", format!("{}u", flags::SHADOWS));
        c(o, "uint", "FLAG_SPECULAR", format!("{}u", flags::SPECULAR));
        c(o, "uint", "FLAG_CHECKER", format!("{}u", flags::CHECKER));
        c(
            o,
            "uint",
            "FLAG_MATERIALS",
            format!("{}u", flags::MATERIALS),
        );
    }
    o.push('\n');
    o.push_str("// Marcher settings (Shader::new); hit epsilons guarded by scene::numerics.\n");
    c(o, "uint", "MAX_STEPS", format!("{}u", s.max_steps));
    let eps = effective_epsilons(scene, analysis, precision);
    c(o, "real", "EPS_REL", lit.s(eps.rel));
    c(o, "real", "EPS_FLOOR", lit.s(eps.floor));
    c(o, "real", "FAR", lit.s(s.far));
    c(o, "real", "NORMAL_EPS", lit.s(s.normal_epsilon));
    let (noise_abs, noise_rel) = normal_noise(scene, analysis, precision);
    c(o, "real", "NORMAL_NOISE_ABS", lit.s(noise_abs));
    c(o, "real", "NORMAL_NOISE_REL", lit.s(noise_rel));
    let inv_l = if s.lipschitz {
        1.0 / analysis.lipschitz()
    } else {
        1.0
    };
    c(o, "real", "INV_LIPSCHITZ", lit.s(inv_l));
    if relaxed {
        c(o, "real", "RELAXATION", lit.s(s.relaxation));
    }
    let min_pos = if f64k {
        f64::MIN_POSITIVE
    } else {
        f64::from(f32::MIN_POSITIVE)
    };
    c(o, "real", "MIN_POSITIVE", lit.s(min_pos));
    if map.trig {
        // Range reduction of warp and noise angles (src/plan/trig.rs, trig_reduce.glsl).
        c(o, "real", "TRIG_INV_TWO_PI", lit.s(trig::INV_TWO_PI));
        c(o, "real", "TRIG_TWO_PI_HI", lit.s(trig::TWO_PI_HI));
        c(o, "real", "TRIG_TWO_PI_LO", lit.s(trig::TWO_PI_LO));
    }
    if let Some(p) = placed {
        params::defines(o, p);
        if en.shadows {
            c(o, "real", "SHADOW_MIN_RES", lit.s(1e-3));
        }
    }
    if en.ao && placed.is_none() {
        let d = AoSettings::default();
        let ao = s.ao.as_ref().unwrap_or(&d);
        c(o, "uint", "AO_SAMPLES", format!("{}u", ao.samples));
        c(o, "real", "AO_SPACING", lit.s(ao.spacing));
        c(o, "real", "AO_STRENGTH", lit.s(ao.strength));
    }
    if en.shadows && placed.is_none() {
        let d = ShadowSettings::default();
        let sh = s.shadows.as_ref().unwrap_or(&d);
        c(o, "real", "SHADOW_HARDNESS", lit.s(sh.hardness));
        c(o, "uint", "SHADOW_STEPS", format!("{}u", sh.max_steps));
        c(o, "real", "SHADOW_MIN_RES", lit.s(1e-3));
    }
}

/// The camera basis.
fn camera_code(o: &mut String, scene: &Scene, lit: Lit) {
    o.push_str(
        "\n// Camera basis (crate::view::View); the image-plane scales come from pc.image_size.\n",
    );
    let view = View::new(&scene.camera, 1, 1);
    c(o, "real3", "CAM_EYE", lit.v3(view.eye));
    c(o, "real3", "CAM_FORWARD", lit.v3(view.forward));
    c(o, "real3", "CAM_RIGHT", lit.v3(view.right));
    c(o, "real3", "CAM_UP", lit.v3(view.up));
    c(o, "real", "TAN_HALF", lit.s(view.tan_half));
}

/// Ambient light, background and lights as constants (when not read at run time).
fn lights_code(o: &mut String, scene: &Scene, lit: Lit) {
    o.push_str("\n// Ambient light and background.\n");
    c(o, "real3", "AMBIENT", lit.v3(scene.ambient));
    let (top, bottom) = match &scene.background {
        Background::Color(c) => (*c, *c),
        Background::Gradient { top, bottom } => (*top, *bottom),
    };
    c(o, "real3", "BG_TOP", lit.v3(top));
    c(o, "real3", "BG_BOTTOM", lit.v3(bottom));
    o.push_str(
        "\n// Lights: position (point) or unit direction towards the light (directional).\n",
    );
    for (i, l) in scene.lights.iter().enumerate() {
        match l {
            Light::Point {
                position,
                color,
                intensity,
            } => {
                c(o, "real3", &format!("LIGHT{i}_POS"), lit.v3(*position));
                c(
                    o,
                    "real3",
                    &format!("LIGHT{i}_RADIANCE"),
                    lit.v3(*color * *intensity),
                );
            }
            Light::Directional {
                direction,
                color,
                intensity,
            } => {
                c(
                    o,
                    "real3",
                    &format!("LIGHT{i}_DIR"),
                    lit.v3(-direction.normalize()),
                );
                c(
                    o,
                    "real3",
                    &format!("LIGHT{i}_RADIANCE"),
                    lit.v3(*color * *intensity),
                );
            }
        }
    }
}

/// The library pieces and the scene's `map`, the marcher, the normal and the shading features.
fn library_code(
    o: &mut String,
    scene: &Scene,
    lit: Lit,
    map: &MapCode,
    en: Enabled,
    ray_bounds: Option<Aabb>,
    plan: Option<&MarchPlan>,
) {
    let s = &scene.settings;
    let f64k = lit.0 == Precision::F64;
    let relaxed = s.relaxation != 1.0;
    o.push_str("#include \"common.glsl\"\n");
    if map.trig {
        o.push_str(if f64k {
            "#include \"dtrig.glsl\"\n"
        } else {
            "#include \"fsincos.glsl\"\n"
        });
        o.push_str("#include \"trig_reduce.glsl\"\n");
    }
    if f64k && en.specular {
        o.push_str("#include \"dpow.glsl\"\n");
    }
    for f in INCLUDE_ORDER {
        if *f == PRIMITIVES {
            for k in &map.prims {
                let _ = writeln!(o, "#include \"sdf_{}.glsl\"", k.name);
            }
        } else if map.includes.contains(f) {
            let _ = writeln!(o, "#include \"{f}\"");
        }
    }
    o.push('\n');
    o.push_str(&map.code);
    o.push('\n');
    if relaxed {
        o.push_str("#include \"march_relaxed.glsl\"\n");
    } else {
        let field = match plan.map(|p| &p.rest) {
            Some(Rest::Unions(_)) => Some(("map_march", lit.s(1.0))),
            Some(Rest::Field { inv_lipschitz }) => Some(("map", lit.s(*inv_lipschitz))),
            _ => None,
        };
        if let Some((field, scale)) = field {
            let _ = writeln!(o, "#define MARCH_MAP {field}");
            let _ = writeln!(o, "#define MARCH_SCALE ({scale})");
        }
        o.push_str("#include \"march.glsl\"\n");
    }
    match plan {
        Some(plan) => super::primary::scene_aware_code(o, plan, lit, map.spheres_at),
        None => march_primary_code(o, ray_bounds, lit),
    }
    // Where every hit is exact, every normal is its surface's own (primary.rs): no field's.
    if !plan.is_some_and(super::primary::all_hits_exact) {
        o.push_str(match s.normals {
            NormalMethod::Central => "#include \"normal_central.glsl\"\n",
            NormalMethod::Tetrahedron => "#include \"normal_tetrahedron.glsl\"\n",
        });
    }
    if en.ao {
        // A field of one group: the samples share one walk of it (map/ao.rs), unrolled; the
        // run-time parameters' kernel has no sample count to unroll.
        match (&map.ao_group, &s.ao, map.params_at) {
            (Some(g), Some(ao), None) if ao.samples <= super::map::AO_WALK_MAX_SAMPLES => {
                o.push_str(&super::map::ao_group_code(g, ao.samples));
            }
            _ => o.push_str("#include \"ao.glsl\"\n"),
        }
    }
    if en.shadows {
        // Shadows that have left the scene end where the plan shows it (src/plan/shadow.rs).
        if let Some(exit) = plan.and_then(ShadowPlan::new) {
            super::shadow::shadow_clear_code(o, &exit, lit);
        }
        o.push_str("#include \"shadow.glsl\"\n");
    }
    if en.checker {
        o.push_str("#include \"checker.glsl\"\n");
    }
    if en.specular {
        o.push_str("#include \"specular.glsl\"\n");
    }
    o.push_str("#include \"background.glsl\"\n");
    o.push_str("#include \"camera.glsl\"\n\n");
}

/// The scene data in the kernel's precision, little-endian.
fn data_bytes(data: Vec<Vec<f64>>, precision: Precision) -> Vec<Vec<u8>> {
    // Chunk by chunk, each dropped once converted: a large scene's data is not held twice over.
    data.into_iter()
        .map(|chunk| {
            let width = if precision == Precision::F32 { 4 } else { 8 };
            let mut bytes = Vec::with_capacity(chunk.len() * width);
            match precision {
                Precision::F32 => {
                    for v in chunk {
                        bytes.extend_from_slice(&(v as f32).to_le_bytes());
                    }
                }
                Precision::F64 => {
                    for v in chunk {
                        bytes.extend_from_slice(&v.to_le_bytes());
                    }
                }
            }
            bytes
        })
        .collect()
}

/// `march_primary`, what pixel.glsl marches primary rays with: `march`, unless the ray misses
/// the scene's bounds grown by the hit reach, else until it leaves them (`Program::ray_limit`).
fn march_primary_code(o: &mut String, ray_bounds: Option<Aabb>, lit: Lit) {
    o.push_str(
        "// Program::ray_limit: primary rays that miss the scene's bounds are not marched, the others\n// only until they leave them.\n",
    );
    o.push_str("MarchResult march_primary(real3 ro, real3 rd) {\n");
    match ray_bounds {
        Some(b) => {
            let lo = lit.v3(crate::plan::cull::capped(b.min));
            let hi = lit.v3(crate::plan::cull::capped(b.max));
            o.push_str("    PRECISE real reach = hit_epsilon(FAR) / INV_LIPSCHITZ;\n");
            let _ = writeln!(
                o,
                "    PRECISE real exit = ray_box_exit(ro, rd, {lo}, {hi}, FAR * real(1.001), reach * real(1.001));"
            );
            o.push_str("    if (exit < real(0.0)) {\n");
            o.push_str("        return MarchResult(FAR, 0u, OUTCOME_FAR, 0u);\n    }\n");
            o.push_str("    return march(ro, rd, min(exit, FAR));\n}\n");
        }
        None => o.push_str("    return march(ro, rd, FAR);\n}\n"),
    }
}

/// The albedo expression of a material (checker applied when compiled in).
fn albedo_expr(m: &Material, lit: Lit, en: Enabled) -> String {
    let color = lit.v3(m.color);
    match (&m.checker, en.checker) {
        (Some(ch), true) => {
            let axes = match ch.axes {
                CheckerAxes::XZ => 0,
                CheckerAxes::XY => 1,
                CheckerAxes::YZ => 2,
                CheckerAxes::XYZ => 3,
            };
            let odd = format!("checker_odd(p, {}, {axes})", lit.s(1.0 / ch.cell));
            let cond = if en.runtime {
                format!("(pc.flags & FLAG_CHECKER) != 0u && {odd}")
            } else {
                odd
            };
            format!("({cond}) ? {} : {color}", lit.v3(ch.color))
        }
        _ => color,
    }
}

/// `material_albedo`, `material_specular` and `select_material`: a switch over the leaf
/// materials (the first in the `default:` arm) when more than one may reach a surface or the
/// variant selects at run time; straight code for a single material.
fn materials_code(o: &mut String, materials: &[Material], leaves: &[u32], lit: Lit, en: Enabled) {
    let switched = en.materials;
    let sole = leaves[0];
    let mat = |id: u32| &materials[id as usize];
    o.push_str("// Shader::albedo: the colour of a material at a world point.\n");
    o.push_str("real3 material_albedo(uint mat, real3 p) {\n");
    if switched {
        o.push_str("    switch (mat) {\n");
        for id in &leaves[1..] {
            let _ = writeln!(o, "    case {id}u:");
            let _ = writeln!(o, "        return {};", albedo_expr(mat(*id), lit, en));
        }
        let _ = writeln!(o, "    default: // material {sole}");
        let _ = writeln!(o, "        return {};", albedo_expr(mat(sole), lit, en));
        o.push_str("    }\n");
    } else {
        let _ = writeln!(
            o,
            "    // material {sole}, the only one that reaches a surface"
        );
        let _ = writeln!(o, "    return {};", albedo_expr(mat(sole), lit, en));
    }
    o.push_str("}\n\n");
    if en.specular {
        let spec = |o: &mut String, m: &Material, indent: &str| {
            let _ = writeln!(o, "{indent}power = {};", lit.s(m.specular_power));
            let _ = writeln!(o, "{indent}gloss = {};", lit.s(m.gloss));
        };
        o.push_str("// Specular power and gloss of a material.\n");
        o.push_str("void material_specular(uint mat, out real power, out real gloss) {\n");
        if switched {
            o.push_str("    switch (mat) {\n");
            for id in &leaves[1..] {
                let _ = writeln!(o, "    case {id}u:");
                spec(o, mat(*id), "        ");
                o.push_str("        return;\n");
            }
            let _ = writeln!(o, "    default: // material {sole}");
            spec(o, mat(sole), "        ");
            o.push_str("        return;\n");
            o.push_str("    }\n");
        } else {
            spec(o, mat(sole), "    ");
        }
        o.push_str("}\n\n");
    }
}

/// `select_material`: the material of a hit from the id the march tracked.
fn select_material_code(o: &mut String, leaves: &[u32], en: Enabled) {
    let sole = leaves[0];
    o.push_str("// The material of a hit from the id the march tracked.\n");
    o.push_str("uint select_material(uint tracked) {\n");
    if en.runtime {
        let _ = writeln!(
            o,
            "    return (pc.flags & FLAG_MATERIALS) != 0u ? tracked : {sole}u;"
        );
    } else {
        o.push_str("    return tracked;\n");
    }
    o.push_str("}\n\n");
}

/// One light's term of `Shader::shade`, given `ldir`, `ldist` and the light's `radiance`
/// expression: diffuse and specular, times the soft shadow, added to `col` where n·l > 0.
fn light_term(en: Enabled, radiance: &str) -> String {
    let mut o = String::new();
    o.push_str("        PRECISE real ndl = dot3(n, ldir);\n");
    o.push_str("        if (ndl > real(0.0)) {\n");
    if en.shadows {
        let call = "soft_shadow(p, ldir, shadow_start, ldist)";
        let call = if en.runtime {
            format!("(pc.flags & FLAG_SHADOWS) != 0u ? {call} : real(1.0)")
        } else {
            call.to_string()
        };
        let _ = writeln!(o, "            PRECISE real sh = {call};");
    }
    o.push_str("            PRECISE real3 lit = albedo * ndl;\n");
    if en.specular {
        let call = "lit = lit + real3(specular_term(n, ldir, ndl, rd, power, gloss));";
        if en.runtime {
            let _ = writeln!(
                o,
                "            if ((pc.flags & FLAG_SPECULAR) != 0u) {{ {call} }}"
            );
        } else {
            let _ = writeln!(o, "            {call}");
        }
    }
    if en.shadows {
        let _ = writeln!(o, "            col = col + ({radiance} * lit) * sh;");
    } else {
        let _ = writeln!(o, "            col = col + {radiance} * lit;");
    }
    o.push_str("        }\n");
    o
}

/// `shade`: Shader::shade with the lights unrolled, in the Rust order of operations; with
/// `table` (the element type), a loop over the lights of the run-time parameters instead.
fn shade_code(o: &mut String, scene: &Scene, en: Enabled, table: Option<&str>) {
    o.push_str("// Shader::shade: (ambient * albedo + sum over lights of (albedo * n.l + spec) * shadow) * ao.\n");
    o.push_str("real3 shade(real3 p, real3 n, real3 rd, uint mat, real t) {\n");
    o.push_str("    real3 albedo = material_albedo(mat, p);\n");
    if en.specular {
        o.push_str("    real power;\n    real gloss;\n    material_specular(mat, power, gloss);\n");
    }
    o.push_str("    PRECISE real3 col = AMBIENT * albedo;\n");
    if en.shadows {
        o.push_str("    PRECISE real shadow_start = real(10.0) * hit_epsilon(t);\n");
    }
    if let Some(v4) = table {
        params::lights_code(o, v4, &light_term(en, "lb.xyz"));
    }
    let unrolled = if table.is_some() {
        &[][..]
    } else {
        &scene.lights[..]
    };
    for (i, l) in unrolled.iter().enumerate() {
        let _ = writeln!(o, "    {{ // light {i}");
        match l {
            Light::Point { .. } => {
                let _ = writeln!(o, "        PRECISE real3 to = LIGHT{i}_POS - p;");
                o.push_str("        PRECISE real dist = len3(to);\n");
                o.push_str("        PRECISE real3 ldir = to * (real(1.0) / dist);\n");
                o.push_str("        PRECISE real ldist = dist;\n");
            }
            Light::Directional { .. } => {
                let _ = writeln!(o, "        PRECISE real3 ldir = LIGHT{i}_DIR;");
                o.push_str("        PRECISE real ldist = FAR;\n");
            }
        }
        o.push_str(&light_term(en, &format!("LIGHT{i}_RADIANCE")));
        o.push_str("    }\n");
    }
    if en.ao {
        if en.runtime {
            o.push_str("    if ((pc.flags & FLAG_AO) != 0u) {\n        col = col * ambient_occlusion(p, n);\n    }\n");
        } else {
            o.push_str("    col = col * ambient_occlusion(p, n);\n");
        }
    }
    o.push_str("    return col;\n}\n\n");
}

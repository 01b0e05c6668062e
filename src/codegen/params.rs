//! The shading parameters of the all-features kernel, read at run time from the scene data
//! instead of being compiled in: AO and soft-shadow settings, ambient light, background, the
//! lights and the material table. With them the all-features kernel is what its name says, a
//! kernel whose shading is not specialised to the scene: its features are switched by `pc.flags`
//! and their parameters are data, so the same code could light or colour the scene differently.
//! The values are converted to the kernel's precision as literals are, and the GLSL follows the
//! specialised code operation for operation, so both variants render the same image.
//!
//! Layout (one element is 4 values, `vec4`/`dvec4` in the kernel), from the block's start:
//!
//! | element | values |
//! |---|---|
//! | 0 | AO samples, spacing, strength, 0 |
//! | 1 | shadow hardness, shadow steps, 0, 0 |
//! | 2 | ambient r, g, b, light count |
//! | 3, 4 | background top r, g, b, 0; bottom r, g, b, 0 |
//! | 5 + 2i | light i: position (point) or unit direction towards it, 0 (point) or 1 |
//! | 6 + 2i | light i: radiance r, g, b, 0 |
//! | M + 3m | material m: colour r, g, b, 1 if checkered |
//! | M + 3m + 1 | checker colour r, g, b, 1 / cell |
//! | M + 3m + 2 | specular power, gloss, checker axes (0 XZ, 1 XY, 2 YZ, 3 XYZ), 0 |

use std::fmt::Write as _;

use crate::scene::{Background, CheckerAxes, Light, Material, Scene};

/// Elements before the first light.
const LIGHTS_AT: usize = 5;

/// The parameter block of a scene.
#[derive(Debug, Clone, Default)]
pub struct Params {
    /// The values, 4 per element.
    pub values: Vec<f64>,
    /// The element of the first material.
    pub materials_at: usize,
    /// The number of materials.
    pub materials: usize,
}

/// The parameter block of `scene` with its material table.
pub fn params(scene: &Scene, materials: &[Material]) -> Params {
    let s = &scene.settings;
    let ao = s.ao.clone().unwrap_or_default();
    let sh = s.shadows.clone().unwrap_or_default();
    let (top, bottom) = match &scene.background {
        Background::Color(c) => (*c, *c),
        Background::Gradient { top, bottom } => (*top, *bottom),
    };
    let mut v = Vec::new();
    v.extend([f64::from(ao.samples), ao.spacing, ao.strength, 0.0]);
    v.extend([sh.hardness, f64::from(sh.max_steps), 0.0, 0.0]);
    let a = scene.ambient;
    v.extend([a.x, a.y, a.z, scene.lights.len() as f64]);
    v.extend([top.x, top.y, top.z, 0.0]);
    v.extend([bottom.x, bottom.y, bottom.z, 0.0]);
    debug_assert_eq!(v.len(), 4 * LIGHTS_AT);
    for l in &scene.lights {
        let (at, kind, color, intensity) = match l {
            Light::Point {
                position,
                color,
                intensity,
            } => (*position, 0.0, color, intensity),
            Light::Directional {
                direction,
                color,
                intensity,
            } => (-direction.normalize(), 1.0, color, intensity),
        };
        let r = *color * *intensity;
        v.extend([at.x, at.y, at.z, kind]);
        v.extend([r.x, r.y, r.z, 0.0]);
    }
    let materials_at = v.len() / 4;
    for m in materials {
        let c = m.color;
        match &m.checker {
            Some(ch) => {
                let axes = match ch.axes {
                    CheckerAxes::XZ => 0.0,
                    CheckerAxes::XY => 1.0,
                    CheckerAxes::YZ => 2.0,
                    CheckerAxes::XYZ => 3.0,
                };
                v.extend([c.x, c.y, c.z, 1.0]);
                v.extend([ch.color.x, ch.color.y, ch.color.z, 1.0 / ch.cell]);
                v.extend([m.specular_power, m.gloss, axes, 0.0]);
            }
            None => {
                v.extend([c.x, c.y, c.z, 0.0]);
                v.extend([0.0; 4]);
                v.extend([m.specular_power, m.gloss, 0.0, 0.0]);
            }
        }
    }
    Params {
        values: v,
        materials_at,
        materials: materials.len(),
    }
}

/// Where a scene's parameter block lies in the kernel's scene data.
#[derive(Debug, Clone, Copy)]
pub struct Placed {
    /// Chunk (`sd{chunk}`).
    pub chunk: usize,
    /// First element.
    pub at: usize,
    /// The element of the first material, from the block's start.
    pub materials_at: usize,
    /// The number of materials.
    pub materials: usize,
}

/// The defines that read the settings from the block, in place of their constants.
pub fn defines(o: &mut String, p: Placed) {
    let _ = writeln!(
        o,
        "// Shading parameters read at run time (src/codegen/params.rs), sd{}[{}...].",
        p.chunk, p.at
    );
    let _ = writeln!(o, "#define PARAM(i) sd{}[{}u + (i)]", p.chunk, p.at);
    o.push_str("#define AO_SAMPLES uint(PARAM(0u).x)\n");
    o.push_str("#define AO_SPACING PARAM(0u).y\n");
    o.push_str("#define AO_STRENGTH PARAM(0u).z\n");
    o.push_str("#define SHADOW_HARDNESS PARAM(1u).x\n");
    o.push_str("#define SHADOW_STEPS uint(PARAM(1u).y)\n");
    o.push_str("#define AMBIENT PARAM(2u).xyz\n");
    o.push_str("#define LIGHT_COUNT uint(PARAM(2u).w)\n");
    o.push_str("#define BG_TOP PARAM(3u).xyz\n");
    o.push_str("#define BG_BOTTOM PARAM(4u).xyz\n");
    let _ = writeln!(o, "#define LIGHTS_AT {LIGHTS_AT}u");
    let _ = writeln!(o, "#define MATERIALS_AT {}u", p.materials_at);
    let _ = writeln!(o, "#define MATERIAL_LAST {}u", p.materials.max(1) - 1);
}

/// `material_albedo` and `material_specular` reading the material table (`Shader::albedo`).
pub fn materials_code(o: &mut String, v4: &str) {
    o.push_str("// Shader::albedo from the material table (the checker when switched on).\n");
    o.push_str("real3 material_albedo(uint mat, real3 p) {\n");
    o.push_str("    uint at = MATERIALS_AT + 3u * min(mat, MATERIAL_LAST);\n");
    let _ = writeln!(o, "    {v4} a = PARAM(at);");
    o.push_str("    if (a.w != real(0.0) && (pc.flags & FLAG_CHECKER) != 0u) {\n");
    let _ = writeln!(o, "        {v4} b = PARAM(at + 1u);");
    o.push_str("        if (checker_odd(p, b.w, int(PARAM(at + 2u).z))) {\n");
    o.push_str("            return b.xyz;\n        }\n    }\n");
    o.push_str("    return a.xyz;\n}\n\n");
    o.push_str("// Specular power and gloss of a material, from the table.\n");
    o.push_str("void material_specular(uint mat, out real power, out real gloss) {\n");
    let _ = writeln!(
        o,
        "    {v4} s = PARAM(MATERIALS_AT + 3u * min(mat, MATERIAL_LAST) + 2u);"
    );
    o.push_str("    power = s.x;\n    gloss = s.y;\n}\n\n");
}

/// The lights of `Shader::shade` as a loop over the table (the specialised code unrolls them);
/// `term` is the light's term ([`super::kernel`]'s `light_term`, radiance `lb.xyz`).
pub fn lights_code(o: &mut String, v4: &str, term: &str) {
    o.push_str("    for (uint li = 0u; li < LIGHT_COUNT; li++) {\n");
    let _ = writeln!(o, "        {v4} la = PARAM(LIGHTS_AT + 2u * li);");
    let _ = writeln!(o, "        {v4} lb = PARAM(LIGHTS_AT + 2u * li + 1u);");
    o.push_str("        PRECISE real3 ldir;\n        PRECISE real ldist;\n");
    o.push_str("        if (la.w == real(0.0)) {\n");
    o.push_str("            PRECISE real3 to = la.xyz - p;\n");
    o.push_str("            PRECISE real dist = len3(to);\n");
    o.push_str("            ldir = to * (real(1.0) / dist);\n");
    o.push_str("            ldist = dist;\n");
    o.push_str(
        "        } else {\n            ldir = la.xyz;\n            ldist = FAR;\n        }\n",
    );
    o.push_str(term);
    o.push_str("    }\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_block_holds_the_settings_lights_and_materials_where_the_defines_read_them() {
        let scene = Scene::seed();
        let materials = &scene.analyse().materials.materials;
        let p = params(&scene, materials);
        let v = &p.values;
        assert_eq!(v.len() % 4, 0);
        assert_eq!(p.materials_at, LIGHTS_AT + 2 * scene.lights.len());
        assert_eq!(v.len() / 4, p.materials_at + 3 * materials.len());
        assert_eq!(v[11], scene.lights.len() as f64);
        let ao = scene.settings.ao.clone().unwrap_or_default();
        assert_eq!(&v[0..3], &[f64::from(ao.samples), ao.spacing, ao.strength]);
        for (m, mat) in materials.iter().enumerate() {
            let at = 4 * (p.materials_at + 3 * m);
            assert_eq!(v[at..at + 3], mat.color.to_array());
            assert_eq!(v[at + 3] != 0.0, mat.checker.is_some());
            assert_eq!(v[at + 8], mat.specular_power);
        }
        let mut o = String::new();
        defines(
            &mut o,
            Placed {
                chunk: 0,
                at: 7,
                materials_at: p.materials_at,
                materials: p.materials,
            },
        );
        assert!(o.contains("#define PARAM(i) sd0[7u + (i)]"));
        assert!(o.contains(&format!("#define MATERIALS_AT {}u", p.materials_at)));
    }
}

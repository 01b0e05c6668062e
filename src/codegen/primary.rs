//! `march_primary` of a scene-aware plan ([`crate::plan::march`]): the exact intersections
//! unrolled, then the march of the rest within its bounds up to the nearest of them, as
//! `Shader::march_primary` of `src/cpu/shade.rs` does.

use std::fmt::Write as _;

use glam::DVec3;

use super::literal::Lit;
use super::map::DataAt;
use crate::plan::cull::capped;
use crate::plan::march::{MarchPlan, Rest, Shape};

/// Appends `march_primary` for `plan` (`spheres_at`: where its exact spheres' BVH lies in the
/// scene data, [`super::map::MapCode::spheres_at`]).
pub fn scene_aware_code(
    o: &mut String,
    plan: &MarchPlan,
    lit: Lit,
    spheres_at: Option<(DataAt, DataAt)>,
) {
    let exact_children = has_exact_children(plan);
    if exact_children {
        exact_normal_code(o, plan, lit);
    }
    // Where the exact hit is what march_primary returns, pixel.glsl shades it with its normal.
    let mark = if exact_children {
        "exact_hit = exact;\n    "
    } else {
        ""
    };
    o.push_str(
        "// Shader::march_primary with the scene-aware plan (src/plan/march.rs): the nearest exact\n// intersection, then the rest marched within its bounds up to it.\n",
    );
    o.push_str("MarchResult march_primary(real3 ro, real3 rd) {\n");
    o.push_str("    PRECISE real eps0 = hit_epsilon(real(0.0));\n");
    o.push_str("    PRECISE real te = FAR;\n    uint me = 0u;\n    bool exact = false;\n");
    for (k, a) in plan.analytic.iter().enumerate() {
        let call = match a.shape {
            Shape::Plane { normal, offset } => format!(
                "ray_plane(ro, rd, {}, {}, eps0)",
                lit.v3(normal),
                lit.s(offset)
            ),
            Shape::Sphere { centre, radius } => format!(
                "ray_sphere(ro, rd, {}, {}, eps0)",
                lit.v3(centre),
                lit.s(radius)
            ),
            Shape::Cuboid { centre, rows, half } => {
                format!(
                    "ray_box(ro, rd, {}, eps0)",
                    box_args(lit, centre, rows, half)
                )
            }
        };
        let _ = writeln!(o, "    {{\n        PRECISE real t = {call};");
        let _ = writeln!(
            o,
            "        if (t >= real(0.0) && t <= FAR && (!exact || t < te)) {{ te = t; me = {}u; exact = true; exact_surface = {k}u; }}\n    }}",
            a.material
        );
    }
    if let (Some(s), Some(at)) = (&plan.spheres, spheres_at) {
        sphere_walk_code(o, s.nodes.len(), at, lit, plan.analytic.len());
    }
    o.push_str("    MarchResult none = MarchResult(FAR, 0u, OUTCOME_FAR, 0u);\n");
    // An exact hit counts its intersection as one step (0 steps: not marched).
    o.push_str("    MarchResult found = MarchResult(te, 1u, OUTCOME_HIT, me);\n");
    if plan.rest == Rest::Empty {
        let _ = writeln!(o, "    {mark}return exact ? found : none;\n}}");
        return;
    }
    o.push_str("    PRECISE real limit = exact ? te : FAR;\n");
    match plan.rest_bounds {
        None => o.push_str("    PRECISE real t0 = real(0.0);\n    PRECISE real t1 = limit;\n"),
        Some(b) => {
            let lo = lit.v3(capped(b.min));
            let hi = lit.v3(capped(b.max));
            let _ = writeln!(
                o,
                "    PRECISE real reach = hit_epsilon(FAR) * {};",
                lit.s(plan.rest_lipschitz)
            );
            o.push_str("    PRECISE real t1;\n");
            let _ = writeln!(
                o,
                "    PRECISE real t0 = ray_box_span(ro, rd, {lo}, {hi}, limit * real(1.001), reach * real(1.001), t1);"
            );
            if let Some(c) = &plan.rest_cylinder {
                let _ = writeln!(
                    o,
                    "    ray_cylinder_clip(ro, rd, {}, {}, {}, {}, {}, {}, reach * real(1.001), t0, t1);",
                    c.plane.0,
                    c.plane.1,
                    lit.s(c.centre.0),
                    lit.s(c.centre.1),
                    lit.s(c.radius),
                    lit.s(crate::plan::cylinder::MIN_SIN2),
                );
            }
            let _ = writeln!(
                o,
                "    if (t0 > t1) {{\n        {}return exact ? found : none;\n    }}",
                mark.replace("\n    ", "\n        ")
            );
            o.push_str("    t1 = min(t1, limit);\n");
        }
    }
    o.push_str("    MarchResult m = march_from(ro, rd, t0, t1);\n");
    let _ = writeln!(
        o,
        "    if (exact && m.outcome == OUTCOME_FAR) {{\n        found.steps = m.steps + 1u;\n        {}return found;\n    }}",
        mark.replace("\n    ", "\n        ")
    );
    o.push_str("    return m;\n}\n");
}

/// A box's centre, rows and half extents as the arguments of ray_box and box_normal.
fn box_args(lit: Lit, centre: DVec3, rows: [DVec3; 3], half: DVec3) -> String {
    format!(
        "{}, {}, {}, {}, {}",
        lit.v3(centre),
        lit.v3(rows[0]),
        lit.v3(rows[1]),
        lit.v3(rows[2]),
        lit.v3(half)
    )
}

/// Whether the plan intersects any child exactly.
fn has_exact_children(plan: &MarchPlan) -> bool {
    !plan.analytic.is_empty() || plan.spheres.is_some()
}

/// Whether every hit of a primary ray is an exact one (nothing is marched): the kernel then
/// needs no normal of the field.
pub fn all_hits_exact(plan: &MarchPlan) -> bool {
    has_exact_children(plan) && plan.rest == Rest::Empty
}

/// The walk through the exact spheres' BVH of `nn` nodes (`Spheres::nearest` in
/// src/cpu/spheres.rs): a node is skipped where the ray's segment up to the best exact hit so far
/// misses its box grown by eps0; a tie between spheres goes to the smaller tree order, one with
/// an unrolled exact child to the unrolled one.
fn sphere_walk_code(
    o: &mut String,
    nn: usize,
    ((nc, n0), (bc, b0)): (DataAt, DataAt),
    lit: Lit,
    surface: usize,
) {
    let v4 = lit.v4();
    let _ = writeln!(
        o,
        "    {{ // the exact spheres: a BVH of {nn} nodes at sd{nc}[{n0}], spheres at sd{bc}[{b0}]"
    );
    o.push_str("        uint bo = 0u;\n");
    let _ = writeln!(o, "        for (uint n = 0u; n < {nn}u; ) {{");
    let _ = writeln!(o, "            {v4} lo = sd{nc}[{n0}u + 2u * n];");
    let _ = writeln!(o, "            {v4} hi = sd{nc}[{n0}u + 2u * n + 1u];");
    o.push_str("            PRECISE real lim = exact ? te : FAR;\n");
    o.push_str("            PRECISE real s1;\n");
    o.push_str("            PRECISE real s0 = ray_box_span(ro, rd, real3(lo.xyz), real3(hi.xyz), lim * real(1.001), eps0 * real(1.001), s1);\n");
    o.push_str("            if (s0 > s1) { n = uint(lo.w); continue; }\n");
    o.push_str("            uint w = uint(hi.w);\n");
    o.push_str("            for (uint j = w >> 3; j < (w >> 3) + (w & 7u); j++) {\n");
    let _ = writeln!(o, "                {v4} a = sd{bc}[{b0}u + 2u * j];");
    let _ = writeln!(o, "                {v4} b = sd{bc}[{b0}u + 2u * j + 1u];");
    o.push_str(
        "                PRECISE real t = ray_sphere(ro, rd, real3(a.xyz), real(a.w), eps0);\n",
    );
    o.push_str("                uint ord = uint(b.y);\n");
    let _ = writeln!(
        o,
        "                if (t >= real(0.0) && t <= FAR && (!exact || t < te || (t == te && ord < bo))) {{ te = t; me = uint(b.x); exact = true; bo = ord; exact_surface = {surface}u; exact_centre = real3(a.xyz); }}"
    );
    o.push_str("            }\n");
    o.push_str("            n = n + 1u;\n");
    o.push_str("        }\n    }\n");
}

/// The exact surface state `march_primary` leaves for pixel.glsl, and `exact_normal` (the
/// `Shader::exact_normal` of src/cpu/shade.rs): the normal of the surface it hit, by the unrolled
/// child's index (the plane's own normal, `sphere_normal` of analytic_sphere.glsl, `box_normal`
/// of analytic_box.glsl) or, past
/// them, the wall sphere whose centre it kept. `ALL_HITS_EXACT` where nothing is marched.
fn exact_normal_code(o: &mut String, plan: &MarchPlan, lit: Lit) {
    o.push_str("#define EXACT_NORMALS\n");
    if all_hits_exact(plan) {
        o.push_str("#define ALL_HITS_EXACT\n");
    }
    o.push_str("// The exact surface of march_primary's hit: exact_hit, which one, a wall sphere's centre.\n");
    o.push_str(
        "bool exact_hit = false;\nuint exact_surface = 0u;\nreal3 exact_centre = real3(0.0);\n",
    );
    o.push_str(
        "// Shader::exact_normal: the normal at p of the exact surface march_primary hit.\n",
    );
    o.push_str("real3 exact_normal(real3 p, real3 fallback) {\n    switch (exact_surface) {\n");
    let last = plan.analytic.len() - usize::from(plan.spheres.is_none());
    for (k, a) in plan.analytic.iter().enumerate() {
        let value = match a.shape {
            Shape::Plane { normal, .. } => lit.v3(normal),
            Shape::Sphere { centre, .. } => {
                format!("sphere_normal(p, {}, fallback)", lit.v3(centre))
            }
            Shape::Cuboid { centre, rows, half } => {
                format!("box_normal(p, {})", box_args(lit, centre, rows, half))
            }
        };
        let case = if k == last {
            "default:".to_string()
        } else {
            format!("case {k}u:")
        };
        let _ = writeln!(o, "    {case}\n        return {value};");
    }
    if plan.spheres.is_some() {
        o.push_str("    default: // a wall sphere\n        return sphere_normal(p, exact_centre, fallback);\n");
    }
    o.push_str("    }\n}\n");
}

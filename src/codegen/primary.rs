//! `march_primary` of a scene-aware plan ([`crate::plan::march`]): the exact intersections
//! unrolled, then the march of the rest within its bounds up to the nearest of them, as
//! `Shader::march_primary` of `src/cpu/shade.rs` does.

use std::fmt::Write as _;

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
    o.push_str(
        "// Shader::march_primary with the scene-aware plan (src/plan/march.rs): the nearest exact\n// intersection, then the rest marched within its bounds up to it.\n",
    );
    o.push_str("MarchResult march_primary(real3 ro, real3 rd) {\n");
    o.push_str("    PRECISE real eps0 = hit_epsilon(real(0.0));\n");
    o.push_str("    PRECISE real te = FAR;\n    uint me = 0u;\n    bool exact = false;\n");
    for a in &plan.analytic {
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
            Shape::Cuboid { centre, rows, half } => format!(
                "ray_box(ro, rd, {}, {}, {}, {}, {}, eps0)",
                lit.v3(centre),
                lit.v3(rows[0]),
                lit.v3(rows[1]),
                lit.v3(rows[2]),
                lit.v3(half)
            ),
        };
        let _ = writeln!(o, "    {{\n        PRECISE real t = {call};");
        let _ = writeln!(
            o,
            "        if (t >= real(0.0) && t <= FAR && (!exact || t < te)) {{ te = t; me = {}u; exact = true; }}\n    }}",
            a.material
        );
    }
    if let (Some(s), Some(at)) = (&plan.spheres, spheres_at) {
        sphere_walk_code(o, s.nodes.len(), at, lit);
    }
    o.push_str("    MarchResult none = MarchResult(FAR, 0u, OUTCOME_FAR, 0u);\n");
    // An exact hit counts its intersection as one step (0 steps: not marched).
    o.push_str("    MarchResult found = MarchResult(te, 1u, OUTCOME_HIT, me);\n");
    if plan.rest == Rest::Empty {
        o.push_str("    return exact ? found : none;\n}\n");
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
            o.push_str("    if (t0 > t1) {\n        return exact ? found : none;\n    }\n");
            o.push_str("    t1 = min(t1, limit);\n");
        }
    }
    o.push_str("    MarchResult m = march_from(ro, rd, t0, t1);\n");
    o.push_str("    if (exact && m.outcome == OUTCOME_FAR) {\n        found.steps = m.steps + 1u;\n        return found;\n    }\n");
    o.push_str("    return m;\n}\n");
}

/// The walk through the exact spheres' BVH of `nn` nodes (`Spheres::nearest` in
/// src/cpu/spheres.rs): a node is skipped where the ray's segment up to the best exact hit so far
/// misses its box grown by eps0; a tie between spheres goes to the smaller tree order, one with
/// an unrolled exact child to the unrolled one.
fn sphere_walk_code(o: &mut String, nn: usize, ((nc, n0), (bc, b0)): (DataAt, DataAt), lit: Lit) {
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
    o.push_str("                if (t >= real(0.0) && t <= FAR && (!exact || t < te || (t == te && ord < bo))) { te = t; me = uint(b.x); exact = true; bo = ord; }\n");
    o.push_str("            }\n");
    o.push_str("            n = n + 1u;\n");
    o.push_str("        }\n    }\n");
}

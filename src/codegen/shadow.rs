//! `shadow_clear`: the end of a soft shadow that has left the scene ([`crate::plan::shadow`]),
//! as `ShadowExit::clear` of `src/cpu/shadow.rs` computes it; `shadow.glsl` calls it after each
//! sample where `SHADOW_EXIT` is defined. It only decides whether the march stops, never what
//! it returns.

use std::fmt::Write as _;

use super::literal::Lit;
use crate::plan::cull;
use crate::plan::shadow::ShadowPlan;
use crate::precision::Precision;

/// Appends `SHADOW_EXIT` and `shadow_clear` for `plan`.
pub fn shadow_clear_code(o: &mut String, plan: &ShadowPlan, lit: Lit) {
    let rel = lit.s(cull::margin_rel(lit.0 == Precision::F64));
    o.push_str(
        "// ShadowExit::clear (src/plan/shadow.rs): no sample of the shadow ray from q on can lower\n\
         // res, by the top's planes and the box of the rest, both convex along the ray.\n",
    );
    o.push_str("#define SHADOW_EXIT\n");
    o.push_str("bool shadow_holds(real g, real s, real m, real need, real t, real slack) {\n");
    o.push_str(
        "    return SHADOW_HARDNESS * (g - m) >= need * t && SHADOW_HARDNESS * (s - slack) >= need;\n}\n",
    );
    o.push_str("bool shadow_clear(real3 q, real3 l, real t, real res) {\n");
    o.push_str("    PRECISE real3 a = abs(q);\n");
    let _ = writeln!(
        o,
        "    PRECISE real m = {rel} * (a.x + a.y + a.z + {});",
        lit.s(plan.scale)
    );
    let _ = writeln!(o, "    PRECISE real need = res * (real(1.0) + {rel});");
    let _ = writeln!(o, "    PRECISE real slack = {rel} * real(2.0);");
    if let Some(h) = plan.hull {
        let _ = writeln!(
            o,
            "    PRECISE real3 e = q - clamp(q, {}, {});",
            lit.v3(h.min),
            lit.v3(h.max)
        );
        o.push_str("    PRECISE real g = len3(e);\n");
        o.push_str(
            "    if (!(g > real(0.0)) || !shadow_holds(g, dot3(e, l) / g, m, need, t, slack)) {\n        return false;\n    }\n",
        );
    }
    for &(n, off) in &plan.planes {
        let (n, off) = (lit.v3(n), lit.s(off));
        let _ = writeln!(
            o,
            "    if (!shadow_holds(dot3({n}, q) + {off}, dot3({n}, l), m, need, t, slack)) {{\n        return false;\n    }}"
        );
    }
    o.push_str("    return true;\n}\n");
}

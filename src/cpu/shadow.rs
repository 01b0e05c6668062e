//! The end of a soft shadow that has left the scene ([`crate::plan::shadow`]) in the marcher's
//! precision: `Shader::soft_shadow` stops where [`ShadowExit::clear`] says that no later
//! sample can lower the penumbra estimate (the kernel's `shadow_clear`, emitted by
//! `src/codegen/shadow.rs`). The test only decides whether to stop; the result is the same bits.

use crate::plan::cull;
use crate::plan::shadow::ShadowPlan;
use crate::precision::Precision;
use crate::precision::real::{Real, clamp};
use crate::precision::vec3::V3;

/// The bounds of [`ShadowPlan`] in the marcher's precision.
#[derive(Debug, Clone)]
pub struct ShadowExit<T> {
    planes: Vec<(V3<T>, T)>,
    hull: Option<(V3<T>, V3<T>)>,
    scale: T,
    rel: T,
}

impl<T: Real> ShadowExit<T> {
    /// The plan in the marcher's precision.
    pub fn of(plan: &ShadowPlan) -> ShadowExit<T> {
        ShadowExit {
            planes: plan
                .planes
                .iter()
                .map(|&(n, off)| (V3::of(n), T::of(off)))
                .collect(),
            hull: plan.hull.map(|h| (V3::of(h.min), V3::of(h.max))),
            scale: T::of(plan.scale),
            rel: T::of(cull::margin_rel(T::PRECISION == Precision::F64)),
        }
    }

    /// True when no sample of the shadow ray from the sample `q = p + l·t` on can lower `res`
    /// below its value (the penumbra `hardness · d / t`): for each bound, value `g` and slope
    /// `s` along `l` at `q`, `hardness · (g − m) ≥ res · t · (1 + rel)` and `hardness · (s −
    /// 2·rel) ≥ res · (1 + rel)`.
    pub fn clear(&self, q: V3<T>, l: V3<T>, t: T, res: T, hardness: T) -> bool {
        let one = T::one();
        let a = q.abs();
        let m = self.rel * (a.x + a.y + a.z + self.scale);
        let need = res * (one + self.rel);
        let slack = self.rel * T::of(2.0);
        let holds = |g: T, s: T| hardness * (g - m) >= need * t && hardness * (s - slack) >= need;
        if let Some((lo, hi)) = self.hull {
            let e = q - V3::new(
                clamp(q.x, lo.x, hi.x),
                clamp(q.y, lo.y, hi.y),
                clamp(q.z, lo.z, hi.z),
            );
            let g = e.length();
            // Inside the box (or at it) nothing is shown.
            if !(g > T::zero() && holds(g, e.dot(l) / g)) {
                return false;
            }
        }
        self.planes
            .iter()
            .all(|&(n, off)| holds(n.dot(q) + off, n.dot(l)))
    }
}

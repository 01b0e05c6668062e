//! The project's targets (issue 16) checked on a run's cases.

use super::*;
use crate::render::KernelSource;

/// Primitive counts at which lavapipe must be at least as fast as the CPU reference.
pub const VULKAN_OVER_CPU_PRIMITIVES: [usize; 3] = [256, 4096, 16384];

/// Largest cost of the 4096-sphere scene against the 16-sphere one (specialised kernel, median
/// wall times).
pub const COST_4096_OVER_16: f64 = 10.0;

/// The project's lavapipe targets that `cases` can check (a target whose cases were not run is
/// not listed):
///
/// - every case: no runner's picture wrong by the oracle ([`Case::wrong`]): a failed case;
/// - every case with a hand-written kernel: specialised ≥ 1.0× hand-written;
/// - the seed's GPU time ≥ 5× faster than the naive algorithm's;
/// - Vulkan ≥ 2× the CPU reference on the seed, and ≥ 1.0× at 256, 4096 and 16384 primitives
///   ([`VULKAN_OVER_CPU_PRIMITIVES`]);
/// - specialised ≥ 1.2× all-features on `scaled-1`, the sphere-only scene;
/// - `scaled-4096` at most [`COST_4096_OVER_16`] × the time of `scaled-16` (medians).
///
/// A target that compares a runner whose picture is wrong is not met, whatever its value
/// ([`Target::wrong_pictures`]).
pub fn targets(cases: &[Case]) -> Vec<Target> {
    let case = |name: &str| cases.iter().find(|c| c.name == name);
    let mut out = Vec::new();
    for c in cases {
        let wrong = c.wrong();
        out.push(target(
            format!("{}: runners whose picture the oracle calls wrong", c.name),
            Some(wrong.len() as f64),
            (0.0, false),
            &[(c, &wrong[..])],
        ));
        if c.run(Runner::HandWritten).is_some() {
            out.push(ratio(c, Runner::Specialised, Runner::HandWritten, 1.0));
        }
    }
    if let Some(c) = case("seed") {
        let gpu = |r| c.run(r).and_then(|m| m.gpu_s);
        out.push(target(
            "seed: GPU time naive / specialised".into(),
            gpu(Runner::Naive)
                .zip(gpu(Runner::Specialised))
                .map(|(n, s)| n / s),
            (5.0, true),
            &[(c, &[Runner::Naive, Runner::Specialised])],
        ));
        out.push(ratio(c, Runner::Specialised, Runner::Cpu, 2.0));
    }
    for c in cases {
        let scaled = c.name.starts_with("scaled-");
        if scaled && VULKAN_OVER_CPU_PRIMITIVES.contains(&c.primitives) {
            out.push(ratio(c, Runner::Specialised, Runner::Cpu, 1.0));
        }
    }
    if let Some(c) = case("scaled-1") {
        let mut t = ratio(c, Runner::Specialised, Runner::AllFeatures, 1.2);
        t.what = "scaled-1 (sphere only): specialised / all-features".into();
        out.push(t);
    }
    if let (Some(a), Some(b)) = (case("scaled-4096"), case("scaled-16")) {
        let t = |c: &Case| c.run(Runner::Specialised).map(|m| m.median_s);
        out.push(target(
            "specialised time: scaled-4096 / scaled-16".into(),
            t(a).zip(t(b)).map(|(a, b)| a / b),
            (COST_4096_OVER_16, false),
            &[(a, &[Runner::Specialised]), (b, &[Runner::Specialised])],
        ));
    }
    out.retain(|t| t.value.is_finite());
    out
}

/// Largest cold "ready" of the seed's kernel, seconds: shaderc, pipeline and the driver's
/// deferred compile with empty caches.
pub const COLD_READY_S: f64 = 0.150;

/// Largest warm "ready" of a scene's kernel, seconds: a second new `render` process on the
/// cache folder the first filled.
pub const WARM_READY_S: f64 = 0.020;

/// The compile targets of issue 16 on the seed: cold ready ≤ [`COLD_READY_S`], warm ready ≤
/// [`WARM_READY_S`] (the warm one only when its kernel came from the disk cache: otherwise
/// it measured another thing and is missed).
/// On a scaled scene only the warm one: the cold bound is the seed's.
pub fn compile_targets(c: &CompileReport) -> Vec<Target> {
    let mut warm = target(
        format!("{}: ready with warm caches (s)", c.scene),
        Some(c.warm_s),
        (WARM_READY_S, false),
        &[],
    );
    warm.met &= c.warm_source == KernelSource::Disk;
    if c.scene != "seed" {
        return vec![warm];
    }
    let mut cold = target(
        "seed: ready with empty caches (s)".into(),
        Some(c.cold_s),
        (COLD_READY_S, false),
        &[],
    );
    // A cold figure whose kernel came from a cache measured something else.
    cold.met &= c.cold_source == KernelSource::Compiled;
    vec![cold, warm]
}

/// Rays/s of `a` over `b` in case `c`, at least `bound`.
fn ratio(c: &Case, a: Runner, b: Runner, bound: f64) -> Target {
    let short = |r: Runner| match r {
        Runner::Specialised => "specialised",
        Runner::AllFeatures => "all-features",
        Runner::Naive => "naive",
        Runner::Cpu => "cpu f32",
        Runner::HandWritten => "hand-written",
        Runner::CpuPort => "cpu port",
    };
    let what = match (a, b) {
        (Runner::Specialised, Runner::Cpu) => format!("{}: vulkan specialised / cpu f32", c.name),
        _ => format!("{}: {} / {}", c.name, short(a), short(b)),
    };
    target(what, c.ratio(a, b), (bound, true), &[(c, &[a, b])])
}

/// A target on `value` (`NaN` when it cannot be measured: then dropped), `(bound, at_least)`,
/// comparing the runners `compared` of their cases.
fn target(
    what: String,
    value: Option<f64>,
    (bound, at_least): (f64, bool),
    compared: &[(&Case, &[Runner])],
) -> Target {
    let wrong_pictures: Vec<String> = compared
        .iter()
        .flat_map(|(c, runners)| {
            let wrong = c.wrong();
            runners
                .iter()
                .filter(move |r| wrong.contains(r))
                .map(|r| format!("{}: {}", c.name, r.name()))
                .collect::<Vec<_>>()
        })
        .collect();
    let value = value.unwrap_or(f64::NAN);
    let holds = if at_least {
        value >= bound
    } else {
        value <= bound
    };
    Target {
        what,
        value,
        bound,
        at_least,
        met: holds && wrong_pictures.is_empty(),
        wrong_pictures,
    }
}

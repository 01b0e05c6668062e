//! `sdfmarch render --max-error E`: the fastest configuration of the marcher whose error
//! against the oracle is within E, from a budget study kept in the tuning cache
//! (`report::tradeoff::budget`).

use super::print::say;
use anyhow::{Context as _, Result};

use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::report::tradeoff::{self, BudgetOptions, Metric, StudySource};
use sdfmarch::scene::Scene;

/// The error-budget flags of `sdfmarch render`.
#[derive(clap::Args, Clone)]
pub struct BudgetArgs {
    /// Render with the fastest configuration of the marcher (steps, epsilon, ω, Lipschitz
    /// division, normals, AO samples, precision, kernel, workgroup) whose error against the
    /// oracle is at most E in --metric, measured by a study on a reduced image (kept in the
    /// tuning cache); refused, with the best error reachable, when none is.
    #[arg(long, value_name = "E")]
    pub max_error: Option<f64>,
    /// The error --max-error bounds: rmse, max-abs (linear RGB), wrong or holes (percent of
    /// the pixels).
    #[arg(long, default_value = "rmse", requires = "max_error")]
    pub metric: Metric,
    /// Pixels of the image the oracle computes for the budget study (a stratified sample;
    /// the whole image when it has fewer) [default: 16384; every pixel for --metric max-abs,
    /// since no sample bounds a maximum]
    #[arg(long, requires = "max_error", value_name = "N")]
    pub samples: Option<usize>,
    /// Measure the study again even when the tuning cache holds one (the new one replaces it).
    #[arg(long, requires = "max_error")]
    pub restudy: bool,
}

/// The dispatch shape the user fixed on the command line (kept, not studied).
#[derive(Debug, Clone, Copy, Default)]
pub struct UserDispatch {
    /// `--workgroup`.
    pub workgroup: Option<[u32; 2]>,
    /// `--tile`.
    pub tile: Option<[u32; 2]>,
}

/// Applies `--max-error` (when given): runs or reuses the study, prints the choice (a line of
/// `summary`) and returns
/// the scene with the chosen marcher settings, with `settings` set to the chosen precision,
/// variant, workgroup and tile (a `--workgroup` or `--tile` given by the user is kept and not
/// studied).
pub fn apply(
    args: &BudgetArgs,
    renderer: &VulkanRenderer,
    scene: &Scene,
    size: (u32, u32),
    user: UserDispatch,
    settings: &mut VulkanSettings,
    summary: &super::print::Lines,
) -> Result<Option<Scene>> {
    let Some(max_error) = args.max_error else {
        return Ok(None);
    };
    if !(max_error.is_finite() && max_error >= 0.0) {
        anyhow::bail!("--max-error {max_error}: must be finite and at least 0");
    }
    let mut options = BudgetOptions::new(size.0, size.1);
    options.precision = settings.precision;
    options.variant = settings.variant;
    options.samples = samples(args, size)?;
    if let Some(wg) = user.workgroup {
        options.sweep.workgroups = vec![wg];
    }
    if let Some(tile) = user.tile {
        options.sweep.tiles = vec![tile];
    }
    if args.restudy {
        if let Some(p) = &options.tuning_cache {
            forget_study(p, renderer, scene, &options);
        }
    }
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let (study, source) = tradeoff::study(renderer, scene, &options, &|done, total| {
        if tty && done % 8 == 0 {
            super::print::say_fmt(format_args!("\rbudget study: {done}/{total} renders"));
        }
    })
    .context("the error-budget study")?;
    if source == StudySource::Measured {
        say!(
            "{}budget study: {} configurations at {}x{}, against the oracle at {} pixels, in \
             {:.1} s{}",
            if tty { "\r" } else { "" },
            study.points.len(),
            study.size[0],
            study.size[1],
            study.samples,
            study.seconds,
            options
                .tuning_cache
                .as_ref()
                .map(|p| format!(", kept in {}", p.display()))
                .unwrap_or_default()
        );
    } else {
        say!(
            "budget study: {} configurations at {}x{} ({} pixels judged) from the tuning cache",
            study.points.len(),
            study.size[0],
            study.size[1],
            study.samples
        );
    }
    let choice = tradeoff::choose(&study, args.metric, max_error)?;
    let c = &choice.chosen.candidate;
    summary.line(&format!(
        "max-error {max_error:e} ({}): chose {} (steps {}, eps {:e}, ω {}, Lipschitz {}, {} \
         normals, AO {}, {}, {}, workgroup {}x{}, tile {}x{}); predicted {} ≤ {:.4e} (bound; {:.4e} over the \
         {} pixels judged); {:.2}x the speed of the scene's own settings (GPU {:.3} ms against \
         {:.3} ms at {}x{}; their {} bound {:.4e})",
        args.metric.name(),
        choice.chosen.label,
        c.config.max_steps,
        c.config.hit_epsilon,
        c.config.relaxation,
        if c.config.lipschitz { "on" } else { "off" },
        tradeoff::normals_name(c.config.normals),
        c.config.ao_samples,
        c.config.precision,
        c.config.variant.name(),
        c.workgroup[0],
        c.workgroup[1],
        c.tile[0],
        c.tile[1],
        args.metric.name(),
        choice.predicted,
        choice.estimate,
        study.samples,
        choice.speedup,
        choice.chosen.gpu_ms,
        choice.baseline.gpu_ms,
        study.size[0],
        study.size[1],
        args.metric.name(),
        args.metric.of(&choice.baseline.upper),
    ));
    settings.precision = c.config.precision;
    settings.variant = c.config.variant;
    settings.workgroup = c.workgroup;
    settings.tile = c.tile;
    Ok(Some(c.config.apply(scene)))
}

/// The pixels the study judges: `--samples`, by default [`tradeoff::SAMPLES`] — and every
/// pixel for max-abs, which a smaller sample is refused for (no sample bounds a maximum).
fn samples(args: &BudgetArgs, (w, h): (u32, u32)) -> Result<usize> {
    let total = w as usize * h as usize;
    let max_abs = args.metric == Metric::MaxAbs;
    match args.samples {
        Some(0) => anyhow::bail!("--samples 0: must be at least 1"),
        Some(n) if max_abs && n < total => anyhow::bail!(
            "--samples {n} with --metric max-abs: a maximum is bounded only by every pixel \
             ({w}x{h} = {total}); leave --samples out, or use --metric rmse, wrong or holes"
        ),
        Some(n) => Ok(n),
        None if max_abs => {
            if total > tradeoff::SAMPLES {
                say!(
                    "note: --metric max-abs: the budget study judges every one of the {total} \
                     pixels against the oracle (about 0.1 ms each on 2 cores), since no sample \
                     bounds a maximum"
                );
            }
            Ok(total)
        }
        None => Ok(tradeoff::SAMPLES),
    }
}

/// Removes the study of this render from the tuning cache (for `--restudy`).
fn forget_study(
    path: &std::path::Path,
    renderer: &VulkanRenderer,
    scene: &Scene,
    options: &BudgetOptions,
) {
    use sdfmarch::render::tuning::{TuningCache, TuningKey};
    let key = TuningKey::new(
        renderer.context().info(),
        scene,
        options.width,
        options.height,
        options.precision,
        options.variant,
    );
    // A cache that cannot be read or written keeps its study; the new one replaces it anyway.
    let _ = TuningCache::update(path, |cache| {
        cache.studies.retain(|e| !e.key.same_slot(&key))
    });
}

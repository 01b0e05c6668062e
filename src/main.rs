//! The `sdfmarch` command line: parses the flags and dispatches to the command (`src/cli/`, one
//! file per command, the shared flags in `cli/args.rs`).

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "sdfmarch",
    version,
    about = "Headless Vulkan compute renderer for SDF scenes"
)]
struct Cli {
    /// Print nothing but errors: no progress, notes or warnings (standard error) and no
    /// summary lines of a render (standard output); what a command is asked for —
    /// `info`'s or `probe`'s table, `-o -`, `--json -` — is still written.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// The commands. Each takes a negative number as a flag's value (`--epsilon -1` is refused by
/// the flag's own check, naming it, instead of "unexpected argument '-1'").
#[derive(Subcommand)]
enum Command {
    /// Render a scene (the built-in seed scene when none is given).
    #[command(allow_negative_numbers = true)]
    Render(cli::render::RenderArgs),
    /// Merge the partial frame files of `render --shard I/N` into one image (refusing missing,
    /// duplicate or mismatched shards).
    #[command(allow_negative_numbers = true)]
    Merge(cli::merge::MergeArgs),
    /// Describe a scene: features, bounds, Lipschitz bounds; or print its kernel.
    #[command(allow_negative_numbers = true)]
    Info(cli::info::InfoArgs),
    /// List the Vulkan devices.
    #[command(allow_negative_numbers = true)]
    Devices(cli::devices::DevicesArgs),
    /// Compare one scene on several Vulkan devices/drivers and the CPU reference (exit 0 pass,
    /// 1 a threshold fails, 2 error, 3 validation warnings or errors).
    #[command(allow_negative_numbers = true)]
    Compare(cli::compare::CompareArgs),
    /// Sweep the marcher's settings: GPU time against error from a converged CPU f64 reference,
    /// with the Pareto front (table, CSV, JSON, PNG/SVG plot).
    #[command(allow_negative_numbers = true)]
    Tradeoff(Box<cli::tradeoff::TradeoffArgs>),
    /// Sweep workgroup × tile sizes: ranked table, CSV, JSON and heat map; --save stores the
    /// best in the tuning cache that `render` uses.
    #[command(allow_negative_numbers = true)]
    Profile(cli::profile::ProfileArgs),
    /// Render the stiff and extreme scenes on the GPU (f32, f64) and the CPU (f32, f64): NaN/Inf,
    /// holes against the f64 reference, rays out of steps, overshoots, GPU/CPU agreement.
    #[command(allow_negative_numbers = true)]
    Stability(cli::stability::StabilityArgs),
    /// Measure the device's builtins (sin, cos, pow, exp, log, sqrt, inversesqrt, division,
    /// normalize) against f64 and the Vulkan specification's precision, `precise` against
    /// contraction, subnormals and the loop limiter.
    #[command(allow_negative_numbers = true)]
    Probe(cli::probe::ProbeArgs),
    /// Benchmark: rays/s of the specialised and all-features Vulkan kernels, the CPU reference
    /// and a hand-written baseline kernel, for the seed scene and scaled scenes; compile times.
    #[command(allow_negative_numbers = true)]
    Bench(cli::bench::BenchArgs),
}

fn main() {
    cli::signals::install();
    let cli = Cli::parse();
    if cli.quiet {
        if let Err(e) = cli::quiet::silence() {
            cli::print::say!("warning: --quiet: cannot silence the standard error: {e}");
        }
    }
    let result = match cli.command {
        Command::Render(a) => cli::render::run(a),
        Command::Merge(a) => cli::merge::run(a),
        Command::Info(a) => cli::info::run(a),
        Command::Devices(a) => cli::devices::run(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::Tradeoff(a) => cli::tradeoff::run(*a),
        Command::Profile(a) => cli::profile::run(a),
        Command::Stability(a) => cli::stability::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Probe(a) => cli::probe::run(a),
    };
    // 0 pass, 1 a check failed, 2 the tool failed, 3 validation problems, 141 a closed
    // standard output, said by nothing (cli/exit.rs).
    cli::quiet::loud();
    if let Err(e) = result {
        if !cli::exit::closed(&e) {
            cli::print::say!("error: {e:#}");
        }
        std::process::exit(cli::exit::code(&e));
    }
}

#[cfg(test)]
#[path = "../tests/common/doc_commands.rs"]
mod doc_commands;

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::Cli;

    /// A value each option accepts, for the parse test: its default, its first possible value,
    /// or one by its name.
    fn sample(arg: &clap::Arg) -> String {
        if let Some(v) = arg.get_default_values().first() {
            return v.to_string_lossy().into_owned();
        }
        if let Some(v) = arg.get_possible_values().first() {
            return v.get_name().to_string();
        }
        match arg.get_id().as_str() {
            "device" => "0",
            "aov" => "depth",
            "normals" => "central",
            "lipschitz" => "on",
            "precision" => "f32",
            "kernel" => "specialised",
            "axes" => "steps",
            "metric" => "rmse",
            "side" | "sides" => "cpu",
            "fence_timeout" => "5",
            "shard" => "1/2",
            "workgroup" | "workgroups" | "tile" | "tiles" | "size" | "scaled_size" => "8x8",
            "epsilon" | "relaxation" | "heat_scale" | "max_rmse" => "0.5",
            _ => "1",
        }
        .to_string()
    }

    #[test]
    fn the_scene_after_any_option_of_any_command_is_the_scene() {
        let mut cli = Cli::command();
        cli.build();
        let mut checked = 0;
        for sub in cli.get_subcommands() {
            if !sub.get_arguments().any(|a| a.get_id() == "scene") {
                continue;
            }
            let options = sub
                .get_arguments()
                .filter(|a| a.get_long().is_some_and(|l| l != "help" && l != "version"));
            for arg in options {
                let long = format!("--{}", arg.get_long().unwrap());
                let takes = arg.get_num_args().is_some_and(|n| n.takes_values());
                assert!(
                    arg.get_num_args().is_none_or(|n| n.max_values() <= 1),
                    "{} {long} takes several values: it can swallow the scene",
                    sub.get_name()
                );
                let mut argv = vec!["sdfmarch".to_string(), sub.get_name().to_string()];
                // The error budget's options require the budget (`requires = "max_error"`).
                if sub.get_name() == "render"
                    && ["metric", "samples", "restudy"].contains(&arg.get_id().as_str())
                {
                    argv.extend(["--max-error".to_string(), "0.1".to_string()]);
                }
                argv.push(long);
                if takes {
                    argv.push(sample(arg));
                }
                argv.push("scene.ron".into());
                let m = Cli::command()
                    .try_get_matches_from(&argv)
                    .unwrap_or_else(|e| panic!("{argv:?} does not parse: {e}"));
                let (_, sm) = m.subcommand().expect("a subcommand");
                let scene = sm.get_one::<std::path::PathBuf>("scene");
                assert_eq!(
                    scene.map(|p| p.to_str().unwrap()),
                    Some("scene.ron"),
                    "{argv:?}: the scene was swallowed"
                );
                checked += 1;
            }
        }
        assert!(checked > 60, "only {checked} options checked");
    }

    /// Every `sdfmarch ...` command shown in README.md and docs/*.md parses: its command and
    /// flags exist and its values are accepted (tests/doc_commands.rs runs the cheap ones).
    #[test]
    fn every_command_shown_in_the_docs_parses() {
        use clap::Parser as _;
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let commands = super::doc_commands::doc_commands(root);
        let mut bad = Vec::new();
        for c in &commands {
            let argv = std::iter::once("sdfmarch".to_string()).chain(c.args.iter().cloned());
            if let Err(e) = Cli::try_parse_from(argv) {
                let first = e.to_string().lines().next().unwrap_or_default().to_string();
                bad.push(format!(
                    "{}: sdfmarch {}: {first}",
                    c.place,
                    c.args.join(" ")
                ));
            }
        }
        assert!(
            commands.len() >= 20,
            "only {} commands found in the docs",
            commands.len()
        );
        assert!(
            bad.is_empty(),
            "commands in the docs that do not parse:\n{}",
            bad.join("\n")
        );
    }
}

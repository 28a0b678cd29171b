//! `mlt`: the command-line front end. Argument parsing and output only; the logic lives in the
//! `mcmc` and `render` libraries.

mod compare_cmd;
mod diff_cmd;
mod merge_cmd;
mod outputs;
mod partial_setup;
mod render_cmd;
mod signals;
mod tev;
mod tutorial;
mod warnings;

use clap::{Parser, Subcommand};

/// Metropolis light transport: render pbrt-v3 scenes (path, bdpt, mlt, pssmlt, mmlt), diff
/// images, compare integrators at equal time, merge sharded renders, inspect scenes, and run
/// the sampling tutorial (Markov chains, rejection sampling, Metropolis).
#[derive(Parser)]
#[command(name = "mlt", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once per run: the size of the render arguments does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Render a pbrt-v3 scene; without one, the built-in scene (a room lit only through a door
    /// left ajar) with Veach MLT for 10 s into mlt.png.
    ///
    /// Ctrl-C (SIGINT), SIGTERM or SIGHUP during the render stops it: the image of the samples
    /// taken so far is written, normalised for them, with "interrupted": true in the stats, and
    /// the exit status is 0. A second Ctrl-C aborts at once, writing nothing more (status 130).
    /// Scene errors exit with status 1.
    Render(render_cmd::RenderArgs),
    /// Compare two float images: RMSE, relMSE, means.
    Diff(diff_cmd::DiffArgs),
    /// Equal-time comparison of integrators against a reference (images, relMSE maps,
    /// convergence plot, table, and all of it on one page, report.html).
    Compare(compare_cmd::CompareArgs),
    /// Combine the partial films of `mlt render --shard` into one image.
    Merge(merge_cmd::MergeArgs),
    /// Show what a scene contains.
    Info(render_cmd::InfoArgs),
    /// Run the examples of the seed notes (Markov chains, rejection sampling, Metropolis).
    Tutorial(tutorial::TutorialArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Render(args) => render_cmd::run(args),
        Command::Diff(args) => diff_cmd::run(args),
        Command::Merge(args) => merge_cmd::run(args),
        Command::Info(args) => render_cmd::info(args),
        Command::Compare(args) => compare_cmd::run(args),
        Command::Tutorial(args) => tutorial::run(args),
    };
    if let Err(err) = result {
        // The chain of causes, skipping those whose text the message already includes (the
        // library errors repeat their source's located message).
        let mut msg = err.to_string();
        for cause in err.chain().skip(1) {
            let c = cause.to_string();
            if !msg.contains(&c) {
                msg = format!("{msg}: {c}");
            }
        }
        eprintln!("error: {msg}");
        std::process::exit(1);
    }
}

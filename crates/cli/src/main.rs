//! `mlt`: the command-line front end. Argument parsing and output only; the logic lives in the
//! `mcmc` and `render` libraries.

mod tutorial;

use clap::{Parser, Subcommand};

/// Metropolis light transport and the Markov chain Monte Carlo machinery under it.
#[derive(Parser)]
#[command(name = "mlt", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the examples of the seed notes (Markov chains, rejection sampling, Metropolis).
    Tutorial(tutorial::TutorialArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Tutorial(args) => tutorial::run(args),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}

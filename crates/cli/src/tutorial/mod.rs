//! `mlt tutorial`: placeholder, filled by the mcmc work.
use clap::Args;

/// Arguments of `mlt tutorial`.
#[derive(Args)]
pub struct TutorialArgs {
    /// Which example: sleep, grid, rejection, metropolis-1d, startup-bias, integral, all.
    pub example: String,
    /// Output folder for the plots.
    #[arg(short = 'o', long = "out", default_value = "out")]
    pub out: std::path::PathBuf,
}

/// Runs one example (or all).
pub fn run(_args: &TutorialArgs) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}

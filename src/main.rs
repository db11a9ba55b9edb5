//! The `synmove` command line.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use synmove::model::ModelSource;
use synmove::model::muscles::MuscleSections;

/// A muscle-driven 3-D human body under the hierarchical control architecture of
/// Walter et al. (2021).
#[derive(Debug, Parser)]
#[command(name = "synmove", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Draw an MTU's characteristic curves (force–length, force–velocity, SEE, activation).
    Curves(CurvesArgs),
}

#[derive(Debug, Args)]
struct CurvesArgs {
    /// The MTU to draw (default: the first MTU of the model).
    #[arg(long)]
    muscle: Option<String>,
    /// A model file to read the muscles from (default: the embedded default model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// The SVG file to write.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
}

fn cmd_curves(args: &CurvesArgs) -> anyhow::Result<()> {
    let muscles = match &args.model {
        Some(path) => MuscleSections::load(&ModelSource::read(path)?)?,
        None => MuscleSections::load_default()?,
    };
    synmove::report::curves::write_curves_svg(&muscles, args.muscle.as_deref(), &args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match &cli.command {
        Command::Curves(args) => cmd_curves(args),
    }
}

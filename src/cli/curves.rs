//! `synmove curves`: an MTU's characteristic curves as an SVG.

use anyhow::{Context, Result};
use synmove::model::ModelSource;
use synmove::model::muscles::MuscleSections;

use super::args::CurvesArgs;

/// `synmove curves`: the curves of `--muscle` (default: the model's first MTU) into `--output`.
pub fn cmd_curves(args: &CurvesArgs) -> Result<()> {
    let muscles = match &args.model.model {
        Some(path) => MuscleSections::load(&ModelSource::read(path)?)?,
        None => MuscleSections::load_default()?,
    };
    synmove::report::curves::write_curves_svg(&muscles, args.muscle.as_deref(), &args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

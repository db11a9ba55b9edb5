//! A movement concept of one's own in the closed loop: both arms raised forward while the
//! built-in TIP concept keeps the body balanced (a voluntary movement on top of quiet stance,
//! as the paper's squat is one on top of the balancing task).
//!
//! The concept is an angle concept (Sect. 2.2.3): it owns the two shoulder FE DoFs and asks
//! for θ^des(t), a minimum-jerk ramp from 0 to the amplitude; the θλ- and θ-controllers and
//! the structural layer do the rest. Everything else comes from a scenario file,
//! `examples/arm-raise.toml` by default (quiet stance with the hip's gains on the shoulders,
//! which Table 1 only makes hold still), and `--set` works as on the command line:
//!
//! ```sh
//! cargo run --release --example own_concept -- [--amplitude DEG] [--start S] [--ramp S]
//!     [--scenario NAME|FILE] [--duration S] [--out DIR] [--set key=value]...
//! ```
//!
//! It writes `trace.csv` into `--out` (default `target/run/own_concept`) and prints how well
//! the arms followed their plan and how the legs answered the forward shift of the COM.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use synmove::control::concepts::{ConceptInputs, ConceptKind, MovementConcept};
use synmove::control::{ControlError, ControlLayout};
use synmove::report::write_atomic;
use synmove::sim::Scenario;

/// A shoulder flexed by `amplitude` \[rad\] (negative: the hand moves forward in the default
/// model, `dhm.toml`'s sign convention), along s(x) = 10x³ − 15x⁴ + 6x⁵ from `start` over
/// `ramp` seconds, then held.
#[derive(Debug, Clone, Copy)]
struct Plan {
    start: f64,
    ramp: f64,
    amplitude: f64,
}

impl Plan {
    /// The planned angle at time `t` \[rad\].
    fn at(&self, t: f64) -> f64 {
        let x = ((t - self.start) / self.ramp).clamp(0.0, 1.0);
        self.amplitude * x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
    }
}

/// The concept: both shoulders follow one [`Plan`].
#[derive(Debug)]
struct ArmRaise {
    dofs: Vec<usize>,
    plan: Plan,
}

impl MovementConcept for ArmRaise {
    fn name(&self) -> &str {
        "arm-raise"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Angle
    }
    fn dofs(&self) -> &[usize] {
        &self.dofs
    }
    // Called inside the right-hand side: reads its inputs, writes `out`, allocates nothing.
    fn evaluate(&self, input: &ConceptInputs<'_>, out: &mut [f64]) {
        out.fill(self.plan.at(input.t));
    }
}

struct Args {
    amplitude_deg: f64,
    start: f64,
    ramp: f64,
    scenario: String,
    duration: Option<f64>,
    out: PathBuf,
    sets: Vec<String>,
}

fn parse() -> Result<Args> {
    let mut a = Args {
        amplitude_deg: -15.0,
        start: 2.0,
        ramp: 4.0,
        scenario: concat!(env!("CARGO_MANIFEST_DIR"), "/examples/arm-raise.toml").into(),
        duration: None,
        out: PathBuf::from("target/run/own_concept"),
        sets: Vec::new(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().with_context(|| format!("{flag} needs a value"));
        let number = |s: String| -> Result<f64> {
            let x: f64 = s
                .parse()
                .with_context(|| format!("{flag}: not a number: {s}"))?;
            if !x.is_finite() {
                bail!("{flag} must be finite (got {x})");
            }
            Ok(x)
        };
        match flag.as_str() {
            "--amplitude" => a.amplitude_deg = number(value()?)?,
            "--start" => a.start = number(value()?)?,
            "--ramp" => a.ramp = number(value()?)?,
            "--duration" => a.duration = Some(number(value()?)?),
            "--scenario" => a.scenario = value()?,
            "--out" => a.out = PathBuf::from(value()?),
            "--set" => a.sets.push(value()?),
            other => bail!("unknown argument `{other}`"),
        }
    }
    if a.ramp <= 0.0 {
        bail!("--ramp must be > 0 (got {})", a.ramp);
    }
    Ok(a)
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    let args = parse()?;
    let mut sc = Scenario::load(&args.scenario, &args.sets, None)
        .with_context(|| format!("cannot load scenario {}", args.scenario))?;
    if let Some(d) = args.duration {
        if d < 0.0 {
            bail!("--duration must be ≥ 0 (got {d})");
        }
        sc.run.duration = d;
    }
    let plan = Plan {
        start: args.start,
        ramp: args.ramp,
        amplitude: args.amplitude_deg.to_radians(),
    };
    let concept = |layout: &ControlLayout| -> Result<Vec<Box<dyn MovementConcept>>, ControlError> {
        let dof = |name: &str| {
            layout
                .dof_index(name)
                .ok_or_else(|| ControlError::UnknownDof {
                    at: "arm-raise DoF",
                    name: name.to_string(),
                })
        };
        Ok(vec![Box::new(ArmRaise {
            dofs: vec![dof("Sh_FE_l")?, dof("Sh_FE_r")?],
            plan,
        })])
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let result = sc
        .simulate_with_concepts(concept, &mut |_| {})
        .context("cannot run the scenario")?;
    let path = args.out.join("trace.csv");
    write_atomic(&path, result.trace.to_csv().as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;

    let tr = &result.trace;
    let col = |n: &str| {
        tr.column(n)
            .with_context(|| format!("the trace has no `{n}`"))
    };
    let (sh, an, com) = (col("q.Sh_FE_l")?, col("q.An_FE_l")?, col("com.x")?);
    let err_max = tr
        .time
        .iter()
        .zip(&sh)
        .map(|(&t, &q)| (q - plan.at(t)).abs())
        .fold(0.0, f64::max);
    let last = tr.time.len() - 1;
    println!(
        "{}: {:.2} s simulated in {:.2} s wall ({:.0}× real time){}",
        sc.name,
        result.t_end,
        result.wall_s,
        result.real_time_factor(),
        result.fall.as_ref().map_or(String::new(), |f| format!(
            "; fell at {:.2} s: {}",
            f.t, f.what
        ))
    );
    println!(
        "left shoulder FE: planned {:.1}°, reached {:.1}°, largest deviation from the plan {:.1}°",
        plan.at(result.t_end).to_degrees(),
        sh[last].to_degrees(),
        err_max.to_degrees()
    );
    println!(
        "COM x {:+.1} cm from its start; left ankle FE {:+.2}° → {:+.2}°",
        100.0 * (com[last] - com[0]),
        an[0].to_degrees(),
        an[last].to_degrees()
    );
    println!("wrote {}", path.display());
    if let Some(e) = result.ending_error() {
        bail!("{}: {e}", sc.name);
    }
    Ok(())
}

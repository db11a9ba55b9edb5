//! The `synmove` command line's arguments: the subcommands and their options, as clap parses
//! them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "synmove",
    version,
    about = "Muscle-driven 3-D human body under the hierarchical control architecture of Walter et al. (2021)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Inspect, print or export the body model.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Draw the body as a stick figure (front and side view) in SVG.
    Draw(DrawArgs),
    /// Draw an MTU's characteristic curves (force–length, force–velocity, SEE, activation).
    Curves(CurvesArgs),
    /// Simulate a scenario (built-in name or TOML file): trace.csv, metrics.json (with the run's settings), model.toml (the model as simulated), overview.svg.
    Run(RunArgs),
    /// Write the motion viewer of a run directory (trace.csv, model.toml, metrics.json): one
    /// self-contained HTML file that plays the run in a browser, offline.
    View(ViewArgs),
    /// Write a run's motion (trace.csv) as an OpenSim motion file (.mot): the joint angles in
    /// degrees and the pelvis translation; optionally the MTU forces and activations as .sto.
    ExportMot(ExportMotArgs),
    /// Linear stability of a scenario's closed loop at its initial state (or at `--at T` along
    /// its run): the fastest-growing eigenvalues of ∂f/∂y and the states that carry them, the
    /// clipped stimulations, and each torque concept DoF's τ^des against the muscles' reach.
    Stability(StabilityArgs),
    /// Time one run of a scenario: real-time factor, µs per right-hand-side evaluation,
    /// f-evaluations per simulated second, steps, rejected steps, events, and how it ended.
    #[command(long_about = BENCH_ABOUT)]
    Bench(BenchArgs),
    /// Run a parameter grid (a Cartesian product of `--set` values) in parallel: one CSV row per
    /// run with its parameters and its metrics.
    #[command(long_about = SWEEP_ABOUT)]
    Sweep(SweepArgs),
    /// Identify model parameters by CMA-ES within declared bounds on training scenarios, then
    /// validate on held-out ones (docs/identify.md): convergence.svg, identified.toml,
    /// identify-report.md and one checkpoint per generation.
    Identify(IdentifyArgs),
    /// Time one right-hand side over the generated chain bodies (plant only, closed loop, with
    /// co-contraction): a CSV, a log–log SVG and the fitted growth.
    BenchScaling(BenchScalingArgs),
}

const BENCH_ABOUT: &str = "\
Time one run of a scenario.

The scenario runs once exactly as `synmove run` runs it (the same loading, closed loop and \
integration loop, with the scenario's solver options: for the built-in scenarios the paper's \
Adams method with rtol = atol = 1e-6 and h_max = 1 ms), on one thread, without a progress bar \
and without writing files. Reported:

  real-time factor     simulated seconds / wall-clock seconds
  µs per f-evaluation  (run) the run's wall time divided by the integrator's f-evaluations: \
it includes the integrator's own work, event location and the recorder
                       (direct) N back-to-back evaluations of the closed-loop right-hand side \
at the initial state, timed alone (--rhs-evals N)
  f-evaluations per simulated second, steps, rejected steps
  events               contact (transition functions crossing zero), joint-limit and noise \
(redraw) events, and the contact transitions among them

With --repeat N the run and the direct timing are repeated N times; every repeat must compute \
the first one's trace bit for bit (else an error), and the times are reported as median and \
fastest.

With --phases one more run measures where its wall time goes: the right-hand side's three \
stages (the plant's forces: kinematics, paths, MTU laws, contacts; the controller; the plant's \
rates: activation and ABA), the event functions, the recorder (its evaluation at each output \
time and the reading of the channels) and the integrator's own work (the rest), per step and \
as a share of the run; and the real-time factor the run would have if the controller, the \
event functions and the recorder cost nothing. Its clock reads (two to four per call) make it \
slightly slower than the others; it must compute the same trace.

A fall or a failed integration is not an error: the numbers are for the time simulated, the \
exit code is 0, and `completed` is false with the reason.";

const SWEEP_ABOUT: &str = "\
Run a parameter grid in parallel.

The grid file (TOML):

  [sweep]
  scenario = \"stance\"        # built-in name or scenario file (relative to the grid file)
  duration = 2.0             # optional, seconds
  # model = \"body.toml\"      # optional model file (relative to the grid file)
  [set]                      # optional overrides for every run
  \"controller.dof[Hp_FE_l].zeta_theta\" = 0.1
  [[param]]                  # one table per parameter; keys as for --set
  key = \"controller.tip.g_hp\"
  values = [-300.0, -400.0]
  [[param]]
  key = \"muscle_model.varpi_opt\"
  values = [4.45, 7.22]

Every point of the Cartesian product is one run, numbered 1 … N like nested loops in the \
file's order (the first parameter varies slowest). The CSV has one row per run in that order \
whatever the thread scheduling: `run`, the parameter values, then completed, end \
(completed | fell | failed | not-started), stood_s, simulated_s, the trace metrics, the \
integrator's counters and events, reason, and last the wall-clock columns wall_s and \
realtime_factor. A run that falls, fails or cannot be set up is a row with completed = false \
and its reason.

A figure sweep names a figure in place of the scenario (`figure = \"fig7\"`, fig5 … fig8; no \
model file): every point runs the figure's scenarios as reproduce-figN does and its row holds \
claims_held, claims_total, one column per claim of the paper on the figure (true | false), the \
runs' endings, an error (a point that could not be set up), and wall_s.

--shard i/n (1 ≤ i ≤ n) runs the i-th of n contiguous slices of the runs. Every shard's CSV \
has the header; join the shards in order 1 … n keeping the header once:

  { cat part-1.csv; for i in 2 3 4; do tail -n +2 part-$i.csv; done; } > all.csv

which equals the unsharded CSV row for row, except the wall-clock columns.

The CSV is rewritten (atomically) after every finished row. SIGINT or SIGTERM stops the sweep: \
runs not started are skipped, runs in flight end at their next output sample and are not \
written; the CSV then holds the finished rows in run order and the exit code is 130 (SIGINT) or \
143 (SIGTERM). `--resume` keeps the rows the CSV holds (byte for byte) and runs the rest.";

#[derive(Args)]
pub struct BenchArgs {
    /// A built-in scenario or a scenario file.
    #[arg(long, default_value = "stance", value_name = "NAME|FILE")]
    pub scenario: String,
    /// A model file replacing the scenario's.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Override a scenario or model value (as for `run`); repeat for more.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Simulated duration [s] (default: the scenario's, 30 s for stance).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Right-hand-side evaluations of the direct timing at the initial state.
    #[arg(long, default_value_t = 20_000, value_name = "N")]
    pub rhs_evals: u64,
    /// Run (and time the right-hand side) N times: report the median and the fastest, after
    /// checking that every run computed the same trace bit for bit. On a shared machine the
    /// fastest of several is the repeatable number.
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// After the runs, one more run timed by part: the plant's forces, the controller, the
    /// plant's rates, the event functions, the recorder and the integrator's own work, per step.
    #[arg(long)]
    pub phases: bool,
}

#[derive(Args)]
pub struct SweepArgs {
    /// The grid file (TOML; see the long help: `synmove sweep --help`).
    pub grid: PathBuf,
    /// Run only shard i of n (1 ≤ i ≤ n): the i-th of n contiguous slices of the runs.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<synmove::study::sweep::Shard>,
    /// The CSV to write (default `target/sweep/<grid>.csv`, `<grid>-<i>of<n>.csv` for a shard).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: the available cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Keep the rows the CSV (`--out`, or the default) already holds — those a sweep stopped by
    /// SIGINT or SIGTERM finished — and run only the others.
    #[arg(long)]
    pub resume: bool,
}

#[derive(Args)]
pub struct IdentifyArgs {
    /// The config file (TOML; docs/identify.md).
    pub config: PathBuf,
    /// Continue from the newest checkpoint in the output directory, bit for bit.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads for the candidates (default: the available cores); the result does not
    /// depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// The output directory (default `target/identify/<config name>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

#[derive(Args)]
pub struct BenchScalingArgs {
    /// The SVG to write.
    #[arg(long, default_value = "benches/scaling.svg")]
    pub out: PathBuf,
    /// The CSV to write (default: the SVG's path with `.csv`).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Chain lengths (segments per chain), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,6,8,12,16,20")]
    pub chains: Vec<usize>,
    /// Timing batches per measurement (the fastest is reported).
    #[arg(long, default_value_t = 20)]
    pub batches: usize,
    /// Length of one timing batch [ms].
    #[arg(long, default_value_t = 5.0)]
    pub batch_ms: f64,
    /// Leave out the series with the co-contraction null space on every DoF.
    #[arg(long)]
    pub no_cocontraction: bool,
}

#[derive(Args)]
pub struct ShapeArgs {
    /// Segments per chain (trunk, each leg, each arm).
    #[arg(long)]
    pub chain: usize,
    /// Pairs of legs.
    #[arg(long, default_value_t = 1)]
    pub leg_pairs: usize,
    /// Pairs of arms.
    #[arg(long, default_value_t = 1)]
    pub arm_pairs: usize,
    /// No trunk chain (the arms hang from the pelvis).
    #[arg(long)]
    pub no_trunk: bool,
    /// One DoF (FE) per joint instead of two (AA, FE).
    #[arg(long)]
    pub one_dof: bool,
    /// Mono-articular MTUs only.
    #[arg(long)]
    pub mono_only: bool,
}

#[derive(Args)]
pub struct RunArgs {
    /// A built-in scenario (stance, noise, cocontraction-m005, cocontraction-0,
    /// cocontraction-p02, squat-slow, squat-fast) or a scenario file.
    pub scenario: String,
    /// A model file replacing the scenario's model.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Override a scenario or model value, e.g. `controller.tip.g_hp=-300`,
    /// `controller.dof[Hp_FE_l].zeta_theta=0.2`, `noise.seed=7`; repeat for more.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Simulated duration [s] (default: the scenario's).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Output directory (default `target/run/<scenario name>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Do not write motion.html (nor record the viewer's extra channels: activations, contact
    /// phases and forces).
    #[arg(long)]
    pub no_view: bool,
}

#[derive(Args)]
pub struct ViewArgs {
    /// A directory `synmove run` wrote (trace.csv, model.toml, metrics.json).
    pub run_dir: PathBuf,
    /// The HTML file to write (default `<run dir>/motion.html`).
    #[arg(short, long, value_name = "FILE.html")]
    pub output: Option<PathBuf>,
    /// A channel of the time plot (a pattern such as `q.*_FE_l` or `a.Kn_*`); repeat for more.
    /// Default: the leg FE angles.
    #[arg(long = "plot", value_name = "CHANNEL")]
    pub plot: Vec<String>,
}

#[derive(Args)]
pub struct ExportMotArgs {
    /// A directory `synmove run` wrote (trace.csv, model.toml).
    pub run_dir: PathBuf,
    /// The .mot file to write.
    #[arg(short, long, value_name = "FILE.mot")]
    pub output: PathBuf,
    /// Also write the MTU forces and activations (the trace's `f_mtu.*` and `a.*`) as an
    /// OpenSim storage file.
    #[arg(long, value_name = "FILE.sto")]
    pub sto: Option<PathBuf>,
}

#[derive(Args)]
pub struct StabilityArgs {
    /// A built-in scenario or a scenario file.
    pub scenario: String,
    /// A model file replacing the scenario's model.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Override a scenario or model value (as for `run`); repeat for more.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// How many modes to list.
    #[arg(long, default_value_t = 8)]
    pub modes: usize,
    /// Linearise at this time [s] of the run instead of at t = 0 (the loop is integrated there
    /// first, with the run's integrator options).
    #[arg(long, value_name = "T")]
    pub at: Option<f64>,
    /// Rank a mode's states by their raw eigenvector components instead of each over a
    /// typical magnitude of its kind (0.1 rad, 1 rad/s, 1 mm of CE, 0.1 of γ, 1 N m, 0.01 rad).
    #[arg(long)]
    pub raw: bool,
    /// The force–velocity branch each MTU is held on while the loop is differentiated
    /// (l̇_CE is not differentiable where it changes sign): the one it is on at the state, or
    /// every MTU concentric or eccentric. The fastest growth under all three is printed too.
    #[arg(long, value_enum, default_value_t = BranchArg::AtState)]
    pub branch: BranchArg,
}

/// `synmove stability --branch`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum BranchArg {
    /// Each MTU on the branch of its l̇_CE at the state.
    AtState,
    /// Every MTU on the concentric branch.
    Concentric,
    /// Every MTU on the eccentric branch.
    Eccentric,
}

#[derive(Args)]
pub struct CurvesArgs {
    /// The MTU to draw (default: the first MTU of the model).
    #[arg(long)]
    pub muscle: Option<String>,
    #[command(flatten)]
    pub model: ModelArg,
    /// The SVG file to write.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Bodies, DoFs, total mass, COM height and the critical stiffnesses of hip, knee, ankle.
    Show {
        #[command(flatten)]
        model: ModelArg,
        /// Print one JSON object instead of tables.
        #[arg(long)]
        json: bool,
        /// Show each MTU's moment arm at neutral and its range over ±30° of its DoF instead.
        #[arg(long)]
        moment_arms: bool,
    },
    /// Print the default model file (a starting point for your own).
    Dump,
    /// Fit the tendon slack lengths l_SEE0 to the paths: at the initial posture, with `u_ref`
    /// in steady state, each CE sits at l_CEopt in static equilibrium (docs/model.md's rule; at
    /// fit_l_ce_rel · l_CEopt where the model file sets that).
    FitTendons {
        #[command(flatten)]
        model: ModelArg,
        /// The steady-state stimulation of the rule.
        #[arg(long, default_value_t = 0.1)]
        u_ref: f64,
        /// Write the model file with the fitted values to this path (comments kept).
        #[arg(long, value_name = "FILE")]
        write: Option<PathBuf>,
    },
    /// Identify the leg flexion–extension MTUs (F_max, l_CEopt, l_SEE0, L_PEE0, F_PEE) from
    /// human strength data (Anderson et al. 2007, Table 3; the model's `[strength]` section).
    FitMuscles {
        #[command(flatten)]
        model: ModelArg,
        /// A Table 3 CSV to fit to instead of the embedded means.
        #[arg(long, value_name = "FILE")]
        data: Option<PathBuf>,
        /// Write the model file with the identified values to this path (comments kept).
        #[arg(long, value_name = "FILE")]
        write: Option<PathBuf>,
    },
    /// The model's maximal isometric and passive torque–angle curves of each leg joint beside
    /// Anderson et al. (2007)'s mean ± 1 SD, with the identification's targets.
    Strength {
        #[command(flatten)]
        model: ModelArg,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Draw one panel per joint into this SVG file.
        #[arg(short = 'o', long = "output", value_name = "FILE")]
        output: Option<PathBuf>,
    },
    /// Write a body of the generated chain family (trunk, legs, arms as chains of N segments,
    /// mono- and bi-articular MTUs, foot contacts, a controller holding neutral).
    Generate {
        #[command(flatten)]
        shape: ShapeArgs,
        /// ζ^θ of every DoF (co-contraction; 0: none).
        #[arg(long, default_value_t = 0.0)]
        zeta_theta: f64,
        /// Output file.
        #[arg(short, long)]
        out: PathBuf,
    },
    /// Write the model as an OpenSim model (.osim): bodies, joints with the coordinates and
    /// their ranges, the MTU paths as Millard muscles (a stand-in: the Haeufle MTU dynamics
    /// are synmove's own).
    ExportOsim {
        #[command(flatten)]
        model: ModelArg,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Write the skeleton as URDF (root link `pelvis`; the free base is left to the reader).
    ExportUrdf {
        #[command(flatten)]
        model: ModelArg,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Args)]
pub struct ModelArg {
    /// A model file (TOML); default: the embedded digital human model.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
}

#[derive(Args)]
pub struct DrawArgs {
    #[command(flatten)]
    pub model: ModelArg,
    /// A DoF value, e.g. `An_FE_l=-5` [deg; metres for prismatic DoFs]; repeat for more.
    #[arg(long = "angle", value_name = "NAME=DEG")]
    pub angles: Vec<String>,
    /// Place the floating base so this body keeps its neutral pose (default `foot_l` when the
    /// model has it); `none` leaves the base coordinates as given.
    #[arg(long, value_name = "BODY")]
    pub stand_on: Option<String>,
    /// Leave out the muscle paths.
    #[arg(long)]
    pub no_muscles: bool,
    /// Output SVG file.
    #[arg(short, long)]
    pub output: PathBuf,
}

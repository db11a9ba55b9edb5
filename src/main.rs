//! The `synmove` command line.
//!
//! - `synmove model show [--model FILE] [--json]`: bodies, DoFs, mass, COM, critical stiffnesses;
//! - `synmove model show --moment-arms [--json]`: each MTU's moment arm and its range;
//! - `synmove model fit-tendons [--model FILE] [--u-ref U] [--write FILE]`: l_SEE0 from the paths;
//! - `synmove model dump`: the default model file;
//! - `synmove model export-urdf [--model FILE] -o FILE`: the skeleton as URDF;
//! - `synmove draw [--model FILE] [--angle NAME=DEG]... [--stand-on BODY] -o FILE.svg`;
//! - `synmove curves [--muscle NAME] [--model FILE] -o FILE.svg`: an MTU's characteristic curves;
//! - `synmove run SCENARIO [--set k=v]... [--duration S] [--out DIR]`: trace, metrics, overview;
//! - `synmove stability SCENARIO [--at T]`: the closed loop linearised at t = 0 or at T;
//! - `synmove bench [--scenario NAME|FILE] [--duration S] [--set k=v]... [--repeat N] [--json]`:
//!   timed runs;
//! - `synmove sweep GRID.toml [--shard i/n] [--out FILE.csv] [--threads N]`: a parameter grid.
//! - `synmove model generate --chain N --out FILE`: a body of the generated chain family;
//! - `synmove bench-scaling [--out benches/scaling.svg]`: µs per right-hand side over that
//!   family (CSV, SVG, fitted growth);
//! - `synmove identify CONFIG.toml [--resume] [--threads N] [--out DIR]`: CMA-ES over declared
//!   parameters on training scenarios, validated on held-out ones (docs/identify.md).
//!
//! Every failure ends in a message naming what went wrong (file, line, field, DoF), never in
//! a panic; output files are written atomically.

mod cli;

use cli::args::{BranchArg, Cli, Command, ModelCommand};
use cli::curves::cmd_curves;
use cli::draw::draw_cmd;
use cli::interrupt::{Stopped, install_interrupt};
use cli::model::{export_osim, export_urdf, model_show};
use cli::run::cmd_run;

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use synmove::model::file::DEFAULT_DHM;

/// Restores the default action of SIGPIPE, so that `synmove model show | head` ends quietly
/// when the reader closes the pipe instead of failing on a write (Rust ignores SIGPIPE).
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called once at the start of `main`, before any other thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Stopped>().is_some() => {
            let code = e
                .downcast_ref::<Stopped>()
                .map_or(1, |s| synmove::sim::interrupt::exit_code(s.signal));
            eprintln!("stopped by {e}");
            ExitCode::from(code)
        }
        Err(e) => {
            // The whole chain, outermost first; no backtrace (these are user errors).
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {}", cause.to_string().replace('\n', "\n    "));
            }
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::Model(ModelCommand::Show {
            model,
            json,
            moment_arms: true,
        }) => cli::muscles::moment_arms(model.model.as_deref(), json),
        Command::Model(ModelCommand::Show { model, json, .. }) => {
            model_show(model.model.as_deref(), json)
        }
        Command::Model(ModelCommand::FitTendons {
            model,
            u_ref,
            write,
        }) => cli::muscles::fit_tendons(model.model.as_deref(), u_ref, write.as_deref()),
        Command::Model(ModelCommand::FitMuscles { model, data, write }) => {
            cli::strength::fit_muscles(model.model.as_deref(), data.as_deref(), write.as_deref())
        }
        Command::Model(ModelCommand::Strength {
            model,
            json,
            output,
        }) => cli::strength::strength(model.model.as_deref(), json, output.as_deref()),
        Command::Model(ModelCommand::Dump) => {
            print!("{DEFAULT_DHM}");
            Ok(())
        }
        Command::Model(ModelCommand::ExportUrdf { model, output }) => {
            export_urdf(model.model.as_deref(), &output)
        }
        Command::Model(ModelCommand::ExportOsim { model, output }) => {
            export_osim(model.model.as_deref(), &output)
        }
        Command::Model(ModelCommand::Generate {
            shape,
            zeta_theta,
            out,
        }) => cli::scaling::generate_cmd(
            &cli::scaling::Shape {
                chain: shape.chain,
                leg_pairs: shape.leg_pairs,
                arm_pairs: shape.arm_pairs,
                no_trunk: shape.no_trunk,
                one_dof: shape.one_dof,
                mono_only: shape.mono_only,
            },
            zeta_theta,
            &out,
        ),
        Command::BenchScaling(a) => cli::scaling::bench_scaling(&cli::scaling::BenchScaling {
            out: &a.out,
            csv: a.csv.as_deref(),
            chains: a.chains.clone(),
            batches: a.batches,
            batch_ms: a.batch_ms,
            no_cocontraction: a.no_cocontraction,
        }),
        Command::Draw(args) => draw_cmd(&args),
        Command::Curves(args) => cmd_curves(&args),
        Command::Run(args) => cmd_run(&args),
        Command::View(args) => cli::view::view(&args.run_dir, args.output.as_deref(), &args.plot),
        Command::ExportMot(args) => {
            cli::view::export_mot(&args.run_dir, &args.output, args.sto.as_deref())
        }
        Command::Stability(args) => cli::stability::stability(
            &args.scenario,
            &args.sets,
            args.model.as_deref(),
            args.modes,
            args.at,
            args.raw,
            match args.branch {
                BranchArg::AtState => synmove::sim::stability::BranchHold::AtState,
                BranchArg::Concentric => synmove::sim::stability::BranchHold::Concentric,
                BranchArg::Eccentric => synmove::sim::stability::BranchHold::Eccentric,
            },
        ),
        Command::Bench(args) => cli::bench::bench(&cli::bench::BenchRequest {
            scenario: &args.scenario,
            sets: &args.sets,
            model: args.model.as_deref(),
            duration: args.duration,
            rhs_evals: args.rhs_evals,
            repeat: args.repeat,
            json: args.json,
            phases: args.phases,
        }),
        Command::Sweep(args) => {
            install_interrupt()?;
            cli::sweep::sweep(&cli::sweep::SweepRequest {
                grid: &args.grid,
                shard: args.shard,
                out: args.out.as_deref(),
                threads: args.threads,
                resume: args.resume,
            })
        }
        Command::Identify(args) => {
            install_interrupt()?;
            cli::identify::identify(&cli::identify::IdentifyRequest {
                config: &args.config,
                resume: args.resume,
                threads: args.threads,
                out: args.out.as_deref(),
            })
        }
    }
}

//! Reliability of the command line under interruption and parallelism: SIGINT and SIGTERM at
//! random instants leave only whole files, a stopped sweep resumes without redoing a finished
//! row, and a sweep's rows are the same on any number of threads and shards, as are two
//! processes' traces of the same run.

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use synmove::model::{ModelFile, ModelSource};
use synmove::sim::Trace;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_synmove"))
}

fn synmove(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("synmove-reliability-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Sends `sig` to process `pid`.
fn kill(pid: u32, sig: i32) {
    let pid = libc::pid_t::try_from(pid).expect("pid");
    // SAFETY: `kill` has no memory-safety preconditions; the child is ours and not reaped yet.
    unsafe {
        libc::kill(pid, sig);
    }
}

/// How one interrupted `synmove run` ended, from its exit status and its files.
#[derive(Debug, PartialEq, Eq)]
enum Trial {
    /// Killed before the handler was installed: no file may exist.
    KilledBeforeStart,
    /// Stopped at an output sample: every file whole, `end = "interrupted"`.
    Interrupted,
    /// The signal came after the run's end (while or after writing): every file whole.
    AfterTheRun,
}

/// Checks every file the run left in `dir` and says how the trial ended.
fn check_run_outputs(dir: &Path, status: std::process::ExitStatus, sig: i32) -> Trial {
    let mut names: Vec<String> = match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    };
    names.sort();
    if status.signal() == Some(sig) {
        // The default action ran: the process had not installed its handler yet, so it had
        // written nothing (the handler is the first thing `run` sets up).
        assert!(names.is_empty(), "killed before the start, yet {names:?}");
        return Trial::KilledBeforeStart;
    }
    assert_eq!(
        names,
        [
            "metrics.json",
            "model.toml",
            "motion.html",
            "overview.svg",
            "trace.csv"
        ],
        "exactly the five outputs and no temporary file ({status})"
    );
    let read = |n: &str| std::fs::read_to_string(dir.join(n)).expect("readable UTF-8");
    let html = read("motion.html");
    assert!(
        html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"),
        "motion.html is whole"
    );
    let trace = Trace::from_csv(&read("trace.csv")).expect("trace.csv parses");
    assert!(!trace.is_empty(), "at least the sample at t = 0");
    let t_last = *trace.time.last().expect("a sample");
    let metrics: serde_json::Value =
        serde_json::from_str(&read("metrics.json")).expect("metrics.json parses");
    let model = read("model.toml");
    ModelFile::load(&ModelSource::new("model.toml", model)).expect("model.toml loads");
    let svg = read("overview.svg");
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "overview.svg is whole"
    );
    let simulated = metrics["simulated_s"].as_f64().expect("simulated_s");
    assert_eq!(
        simulated, t_last,
        "metrics.json's time is the trace's last sample"
    );
    let code = status.code().expect("an exit code");
    match metrics["end"].as_str().expect("end") {
        "interrupted" => {
            assert_eq!(
                metrics["interrupted"]["t_s"].as_f64(),
                Some(t_last),
                "the interruption's time is the last sample's"
            );
            let name = if sig == libc::SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            assert_eq!(metrics["interrupted"]["signal"], name);
            assert_eq!(code, 128 + sig, "exit code 128 + signal");
            Trial::Interrupted
        }
        "completed" => {
            // The signal came once the run had ended: the files are the whole run's, and the
            // process still reports the signal (or had exited before it came).
            assert!(code == 0 || code == 128 + sig, "exit code {code}");
            Trial::AfterTheRun
        }
        other => panic!("end = {other}"),
    }
}

/// 60 runs of stance, each sent SIGINT or SIGTERM at a random instant (seeded, so the instants
/// are the same on every execution): every file left behind parses, none is half-written or
/// left as a temporary, and an interrupted run's `metrics.json` says `interrupted` at the time
/// of the trace's last sample. The instants are drawn over 0–500 ms, the 30 s of stance with the
/// default recording taking about 1.5 s here, so most trials stop a run part-way and a few hit
/// the process's start-up (before the handler exists: then nothing may have been written);
/// every third trial runs 0.5 s only, so that its signal lands while the files are written or
/// after the run.
#[test]
fn sixty_interrupts_at_random_instants_leave_only_whole_files() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2021);
    let mut counts = [0usize; 3];
    for trial in 0..60 {
        let dir = tmp(&format!("interrupt-{trial}"));
        let _ = std::fs::remove_dir_all(&dir);
        let sig = if trial % 2 == 0 {
            libc::SIGINT
        } else {
            libc::SIGTERM
        };
        let delay = Duration::from_micros(rng.random_range(0..500_000));
        // Every third trial a short run, so that the signal also lands while the files are
        // written or after the process has ended.
        let duration = if trial % 3 == 2 { "0.5" } else { "30" };
        let child = bin()
            .args([
                "run",
                "stance",
                "--duration",
                duration,
                "--out",
                path_str(&dir),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        std::thread::sleep(delay);
        kill(child.id(), sig);
        let out = child.wait_with_output().expect("wait");
        let e = stderr(&out);
        assert!(!e.contains("panicked"), "trial {trial}: {e}");
        let how = check_run_outputs(&dir, out.status, sig);
        counts[match how {
            Trial::KilledBeforeStart => 0,
            Trial::Interrupted => 1,
            Trial::AfterTheRun => 2,
        }] += 1;
        let _ = std::fs::remove_dir_all(&dir);
    }
    eprintln!(
        "60 trials: {} killed before the start, {} interrupted part-way, {} after the run",
        counts[0], counts[1], counts[2]
    );
    assert!(
        counts[1] >= 30,
        "most trials must stop a run part-way: {counts:?}"
    );
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).expect("write");
}

/// A grid of six short noisy stance runs: three seeds × two hip gains. With noise on, a
/// difference in the order or the state of the random streams would show in every row.
const GRID: &str = "[sweep]\nscenario = \"stance\"\nduration = 0.3\n\n[set]\n\
    \"noise.enabled\" = true\n\n[[param]]\nkey = \"controller.tip.g_hp\"\n\
    values = [-300.0, -400.0]\n\n[[param]]\nkey = \"noise.seed\"\nvalues = [1, 2, 3]\n";

/// The CSV's lines with the wall-clock fields (`wall_s`, `realtime_factor`, the last two)
/// removed, as raw text: the rows compared byte for byte. The summary's fields hold no comma
/// on a completed run, so cutting at the last two commas is exact.
fn rows_without_wall_clock(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).expect("the CSV");
    text.lines().map(without_wall_clock).collect()
}

/// One CSV line without its last two fields.
fn without_wall_clock(line: &str) -> String {
    let mut parts = line.rsplitn(3, ',');
    let _rtf = parts.next();
    let _wall = parts.next();
    parts.next().expect("at least three fields").to_string()
}

/// `synmove sweep` on one and two threads, and as shards 1/3, 2/3, 3/3 joined (the header kept
/// once), writes the same rows, byte for byte but for the two wall-clock fields.
#[test]
fn sweep_rows_are_identical_across_threads_and_shards() {
    let grid = tmp("identity.toml");
    write(&grid, GRID);
    let mut reference = None;
    for threads in ["1", "2"] {
        let out = tmp(&format!("identity-t{threads}.csv"));
        let o = synmove(&[
            "sweep",
            path_str(&grid),
            "--threads",
            threads,
            "--out",
            path_str(&out),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let rows = rows_without_wall_clock(&out);
        assert_eq!(rows.len(), 7, "header and six rows");
        assert!(rows[1..].iter().all(|r| r.contains(",true,completed,")));
        match &reference {
            None => reference = Some(rows),
            Some(r) => assert_eq!(&rows, r, "threads {threads}"),
        }
    }
    let reference = reference.expect("the one-thread CSV");
    let mut joined: Vec<String> = Vec::new();
    for i in 1..=3 {
        let out = tmp(&format!("identity-s{i}.csv"));
        let shard = format!("{i}/3");
        let o = synmove(&[
            "sweep",
            path_str(&grid),
            "--shard",
            &shard,
            "--threads",
            "2",
            "--out",
            path_str(&out),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let rows = rows_without_wall_clock(&out);
        assert_eq!(rows[0], reference[0], "shard {shard}'s header");
        if joined.is_empty() {
            joined.push(rows[0].clone());
        }
        joined.extend(rows[1..].iter().cloned());
    }
    assert_eq!(joined, reference);
}

/// Two processes running the same noisy scenario at the same time write byte-identical
/// traces (and the same metrics but for the wall-clock keys).
#[test]
fn two_processes_write_byte_identical_traces() {
    let dirs = [tmp("twin-a"), tmp("twin-b")];
    let children: Vec<_> = dirs
        .iter()
        .map(|d| {
            bin()
                .args(["run", "noise", "--duration", "0.5", "--out", path_str(d)])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn")
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().expect("wait");
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let read = |d: &Path, n: &str| std::fs::read(d.join(n)).expect("output");
    assert_eq!(
        read(&dirs[0], "trace.csv"),
        read(&dirs[1], "trace.csv"),
        "traces differ"
    );
    assert_eq!(read(&dirs[0], "model.toml"), read(&dirs[1], "model.toml"));
    let metrics = |d: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&read(d, "metrics.json")).expect("metrics.json");
        let m = v.as_object_mut().expect("object");
        for k in ["wall_s", "realtime_factor"] {
            m.remove(k);
        }
        v
    };
    assert_eq!(metrics(&dirs[0]), metrics(&dirs[1]));
}

/// A sweep stopped by SIGINT at five instants: its CSV holds only whole rows of finished runs,
/// in run order; `--resume` runs the rest, keeps every finished row byte for byte (its
/// wall-clock fields too, so it was not run again) and ends with the rows of an uninterrupted
/// sweep.
#[test]
fn a_stopped_sweep_resumes_without_redoing_finished_rows() {
    let grid = tmp("resume.toml");
    write(&grid, GRID);
    let whole = tmp("resume-whole.csv");
    let o = synmove(&[
        "sweep",
        path_str(&grid),
        "--threads",
        "1",
        "--out",
        path_str(&whole),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let reference = rows_without_wall_clock(&whole);
    let mut stopped_part_way = 0;
    for (k, ms) in [40u64, 90, 150, 220, 300].into_iter().enumerate() {
        let out = tmp(&format!("resume-{k}.csv"));
        let _ = std::fs::remove_file(&out);
        let start = Instant::now();
        let child = bin()
            .args([
                "sweep",
                path_str(&grid),
                "--threads",
                "1",
                "--out",
                path_str(&out),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        std::thread::sleep(Duration::from_millis(ms).saturating_sub(start.elapsed()));
        kill(child.id(), libc::SIGINT);
        let o = child.wait_with_output().expect("wait");
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
        let before = if out.exists() {
            std::fs::read_to_string(&out).expect("CSV")
        } else {
            String::new()
        };
        let lines: Vec<&str> = before.lines().collect();
        if o.status.signal() == Some(libc::SIGINT) {
            assert!(lines.is_empty(), "killed before the handler, yet a CSV");
            continue;
        }
        if !lines.is_empty() {
            assert_eq!(without_wall_clock(lines[0]), reference[0], "the header");
        }
        // Whole rows of finished runs, in run order, each the uninterrupted sweep's row.
        let runs: Vec<usize> = lines
            .iter()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .next()
                    .and_then(|r| r.parse().ok())
                    .expect("run")
            })
            .collect();
        assert!(runs.windows(2).all(|w| w[0] < w[1]), "{runs:?}");
        let partial = rows_without_wall_clock(&out);
        for (row, &run) in partial.iter().skip(1).zip(&runs) {
            assert_eq!(row, &reference[run], "run {run}");
        }
        match o.status.code() {
            Some(130) => stopped_part_way += usize::from(runs.len() < 6),
            Some(0) => assert_eq!(runs.len(), 6),
            other => panic!("exit {other:?}: {}", stderr(&o)),
        }
        let o = synmove(&[
            "sweep",
            path_str(&grid),
            "--threads",
            "2",
            "--resume",
            "--out",
            path_str(&out),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("{} run(s) of stance", 6 - runs.len())),
            "only the unfinished runs run again: {e}"
        );
        let after = std::fs::read_to_string(&out).expect("CSV");
        for line in lines.iter().skip(1) {
            assert!(
                after.lines().any(|l| l == *line),
                "a finished row changed: {line}"
            );
        }
        assert_eq!(rows_without_wall_clock(&out), reference);
    }
    assert!(
        stopped_part_way >= 2,
        "{stopped_part_way} sweeps stopped part-way"
    );
}

/// `--resume` on a CSV that another grid wrote is refused, naming the file and the line.
#[test]
fn resume_refuses_another_grids_csv() {
    let grid = tmp("other.toml");
    write(&grid, GRID);
    let out = tmp("other.csv");
    write(&out, "run,something,else\n1,2,3\n");
    let o = synmove(&[
        "sweep",
        path_str(&grid),
        "--resume",
        "--out",
        path_str(&out),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("other.csv:1: the header is not this grid's") && !e.contains("panicked"),
        "{e}"
    );
}

/// A trace the scenario allows (`max_trace_mib` raised to 1e308) but the machine cannot hold
/// is refused with a message before the run, not by the allocator aborting the process (the
/// one panic path found reachable from the command line; it aborted with "memory allocation
/// failed").
#[test]
fn a_trace_beyond_the_machines_memory_is_refused_not_aborted() {
    let out = tmp("huge");
    let o = synmove(&[
        "run",
        "stance",
        "--duration",
        "1e12",
        "--set",
        "output.max_trace_mib=1e308",
        "--out",
        path_str(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("cannot be allocated") && !e.contains("panicked"),
        "{e}"
    );
}

/// Failures are typed: a model without a controller is `SetupError::NoController` (no string to
/// parse), and a failure inside the right-hand side names its time and stage, with the cause
/// as its `source`, which `chain_message` joins into the one line a run's files keep.
#[test]
fn setup_and_runtime_failures_are_typed_with_their_causes() {
    use std::error::Error as _;
    use synmove::plant::SkeletonError;
    use synmove::sim::{ClosedLoop, SetupError, SimError, Stage, chain_message};
    let mut m = ModelFile::default_dhm().expect("default model");
    m.controller = None;
    let Err(e) = ClosedLoop::new(&m, None) else {
        panic!("no controller, no closed loop");
    };
    assert!(
        matches!(e, SimError::Setup(SetupError::NoController)),
        "{e}"
    );
    assert!(
        e.to_string().starts_with("setting up the simulation: "),
        "{e}"
    );
    let e = SimError::Runtime {
        t: 1.5,
        stage: Stage::Rates,
        source: SkeletonError::DuplicateName {
            what: "body",
            name: "x".into(),
        },
    };
    assert_eq!(e.to_string(), "t = 1.5000 s: rates (forward dynamics)");
    assert!(e.source().is_some());
    assert_eq!(
        chain_message(&e),
        "t = 1.5000 s: rates (forward dynamics): duplicate body name `x`"
    );
}

//! `synmove identify` (`synmove::study::identify`): the config's honesty rules, the objective's
//! scenario list, determinism across thread counts and across a resume, and a CI-sized run of
//! the committed smoke config. The CMA-ES itself is tested on sphere, Rosenbrock and Rastrigin
//! in `src/study/identify/cmaes.rs`.
//!
//! Tolerances: none. Every comparison here is bit for bit (file bytes, f64 equality): the runs
//! are deterministic and the thread count only schedules independent evaluations.

use std::path::{Path, PathBuf};
use std::time::Instant;

use synmove::model::{ModelFile, ModelSource};
use synmove::study::identify::config::{FIG5_METRICS, FIG8_SLOW_METRICS};
use synmove::study::identify::{Config, Evaluator, Options, run};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synmove-identify-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn config(text: &str) -> Result<Config, String> {
    Config::from_source(&ModelSource::new("test.toml", text), "test").map_err(|e| e.to_string())
}

/// A tiny config: 0.5 s of stance, population 4, 2 generations, no validation.
const TINY: &str = r#"
[identify]
seed = 3
population = 4
max_generations = 2
duration = 0.5

[[param]]
key = "controller.tip.g_hp"
lower = -440.0
upper = -360.0
mean = -400.0
sd = 20.0
why = "a test's bounds around the printed value"

[training]
scenarios = ["stance"]
held_out = ["noise"]

[objective]
[[objective.term]]
metric = "fig5.com_err_max_m"
scale = 0.01

[validation]
run = false
"#;

/// The parameter of [`anderson`]: the knee extension's peak strength c1.
const DATA_PARAM: &str = r#"[[param]]
kind = "anderson"
direction = "knee.extension"
coefficient = "c1"
why = "a test of the data parameters"

"#;

/// [`TINY`] with its parameter replaced by [`DATA_PARAM`].
fn anderson() -> String {
    let (start, end) = (
        TINY.find("[[param]]").expect("TINY has a parameter"),
        TINY.find("[training]").expect("TINY has a split"),
    );
    format!("{}{DATA_PARAM}{}", &TINY[..start], &TINY[end..])
}

/// A data parameter's bounds and prior are the data's (mean ± 1 SD; mean, SD), and a
/// candidate's refit moves exactly the joint it belongs to: its MTUs on both sides, and
/// nothing else; at the mean, the refit reproduces the built-in model's F_max (the fit to the
/// means) within the refit's flat-valley creep of 1 %.
#[test]
fn a_data_parameter_is_bounded_by_the_data_and_refits_its_joint_on_both_sides() {
    use synmove::model::strength::AndersonTable;
    let cfg = config(&anderson()).unwrap();
    let p = &cfg.params[0];
    let row = |t: AndersonTable| t.row("knee", "extension", "male", "18-25").unwrap().c1;
    let (mean, sd) = (
        row(AndersonTable::mean().unwrap()),
        row(AndersonTable::sd().unwrap()),
    );
    assert_eq!((p.mean, p.sd), (mean, sd));
    assert_eq!((p.lower, p.upper), (mean - sd, mean + sd));
    assert_eq!(p.name(), "anderson.knee.extension.c1");
    assert!(p.keys.is_empty());
    let ev = Evaluator::new(&cfg);
    let model = ModelFile::default_dhm().unwrap();
    let f_max = |name: &str| model.mtu.iter().find(|m| m.name == name).unwrap().f_max;
    let at_mean = ev.sets(&[mean]).unwrap();
    let at_high = ev.sets(&[mean + sd]).unwrap();
    let value = |sets: &[String], key: &str| -> f64 {
        sets.iter()
            .find_map(|s| s.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("no {key} in {sets:?}"))
            .parse()
            .unwrap()
    };
    let touched: Vec<&str> = at_mean
        .iter()
        .filter_map(|s| s.split_once(']').map(|(k, _)| k))
        .collect();
    for side in ["l", "r"] {
        for m in ["Kn_Ex", "Kn_Fx"] {
            let name = format!("{m}_{side}");
            let key = format!("mtu[{name}].f_max");
            let v = value(&at_mean, &key);
            assert!((v / f_max(&name) - 1.0).abs() < 1e-2, "{key}: {v}");
            assert!(touched.contains(&format!("mtu[{name}").as_str()));
        }
        let key = format!("mtu[Kn_Ex_{side}].f_max");
        let ratio = value(&at_high, &key) / value(&at_mean, &key);
        assert!(
            (ratio / ((mean + sd) / mean) - 1.0).abs() < 0.05,
            "{key}: F_max ratio {ratio} against the c1 ratio {}",
            (mean + sd) / mean
        );
    }
    assert!(
        touched.iter().all(|k| k.starts_with("mtu[Kn_")),
        "only the knee's MTUs move: {touched:?}"
    );
}

fn opts(threads: usize, resume: bool, now: Option<u64>) -> Options {
    Options {
        threads,
        resume,
        generations_now: now,
    }
}

fn json(cp: &synmove::study::identify::Checkpoint) -> String {
    serde_json::to_string(cp).unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_training_scenario_that_is_held_out_is_refused() {
    let bad = TINY.replace(
        r#"scenarios = ["stance"]"#,
        r#"scenarios = ["stance", "noise"]"#,
    );
    let e = config(&bad).unwrap_err();
    assert!(e.contains("held out") && e.contains("test.toml:"), "{e}");
    assert!(e.contains("training.scenarios[1]"), "{e}");
}

#[test]
fn the_objective_runs_the_training_scenarios_and_nothing_else() {
    let mut cfg = config(TINY).unwrap();
    // Even a Config value edited past the file's checks does not run a held-out scenario.
    cfg.training.push("noise".into());
    let e = Evaluator::new(&cfg).evaluate(&[-400.0]);
    assert_eq!(e.ran, vec!["stance".to_string()]);
    assert!(e.objective.is_finite());
    for k in FIG5_METRICS {
        assert!(
            e.metrics.iter().any(|(m, _)| *m == format!("fig5.{k}")),
            "fig5.{k} missing from {:?}",
            e.metrics
        );
    }
}

#[test]
fn the_slow_squat_gives_every_metric_the_config_may_name() {
    let text = TINY.replace(r#"scenarios = ["stance"]"#, r#"scenarios = ["squat-slow"]"#);
    let text = text.replace("fig5.com_err_max_m", "fig8.hip_x_drift_max_m_slow");
    let text = text.replace("scale = 0.01", "target = 0.0\nscale = 0.03");
    let cfg = config(&text).unwrap();
    let e = Evaluator::new(&cfg).evaluate(&[-400.0]);
    assert_eq!(e.ran, vec!["squat-slow".to_string()]);
    for k in FIG8_SLOW_METRICS {
        assert!(
            e.metrics.iter().any(|(m, _)| *m == format!("fig8.{k}")),
            "fig8.{k} missing from {:?}",
            e.metrics
        );
    }
    assert!(e.metrics.iter().all(|(m, _)| !m.ends_with("_fast")));
}

#[test]
fn configs_that_break_the_rules_are_refused_with_their_line() {
    let cases = [
        // A metric of a scenario that is not trained on.
        (
            TINY.replace("fig5.com_err_max_m", "fig8.angle_rms_err_kn_deg_slow"),
            "not a training scenario",
        ),
        // A held-out figure's metric is no metric of a training run.
        (
            TINY.replace("fig5.com_err_max_m", "fig6.tau_err_rms_hp_nm"),
            "not a metric of a training run",
        ),
        (
            TINY.replace("lower = -440.0", "lower = -300.0"),
            "must exceed",
        ),
        (TINY.replace("mean = -400.0", "mean = -500.0"), "outside"),
        (TINY.replace("sd = 20.0", "sd = 0.0"), "sd"),
        (
            TINY.replace(r#"why = "a test's bounds around the printed value""#, ""),
            "justify",
        ),
        (
            TINY.replace("controller.tip.g_hp", "noise.amplitude"),
            "scenario key",
        ),
        (
            TINY.replace(r#"held_out = ["noise"]"#, r#"held_out = ["nosie"]"#),
            "not a built-in scenario",
        ),
        // A data parameter names a leg direction, a coefficient fit-muscles reads, and takes
        // its bounds and prior from the data, never from the config.
        (
            anderson().replace("knee.extension", "Kn_FE"),
            "not a leg direction",
        ),
        (
            anderson().replace(r#"coefficient = "c1""#, r#"coefficient = "c5""#),
            "velocity dependence",
        ),
        (
            anderson().replace(
                r#"direction = "knee.extension"
coefficient = "c1""#,
                r#"direction = "knee.flexion"
coefficient = "k1""#,
            ),
            "extension row only",
        ),
        (
            anderson().replace(r#"coefficient = "c1""#, "coefficient = \"c1\"\nlower = 0.1"),
            "from the data tables",
        ),
        (
            anderson().replace(r#"coefficient = "c1""#, "coefficient = \"c1\"\nkey = \"x\""),
            "sets no key",
        ),
        (
            anderson().replace(
                "[training]",
                "[[param]]\nkind = \"anderson\"\ndirection = \"knee.extension\"\ncoefficient = \"c1\"\nwhy = \"twice, which is refused\"\n\n[training]",
            ),
            "declared twice",
        ),
        (
            TINY.replace("population = 4", "population = 1"),
            "at least 2",
        ),
    ];
    for (text, want) in cases {
        let e = config(&text).unwrap_err();
        assert!(e.contains(want), "want `{want}` in: {e}");
        assert!(e.contains("test.toml:"), "no line in: {e}");
    }
}

#[test]
fn the_result_is_the_same_on_any_number_of_threads_and_across_a_resume() {
    let cfg = config(TINY).unwrap();
    let (a, b, c) = (tmp("t1"), tmp("t2"), tmp("resumed"));
    let ra = run(&cfg, &a, opts(1, false, None), &mut |_, _| {}, &mut |_| {}).unwrap();
    let rb = run(&cfg, &b, opts(2, false, None), &mut |_, _| {}, &mut |_| {}).unwrap();
    assert_eq!(json(&ra.checkpoint), json(&rb.checkpoint));
    assert_eq!(
        files(&a),
        files(&b),
        "1 and 2 threads wrote different files"
    );

    let first = run(
        &cfg,
        &c,
        opts(2, false, Some(1)),
        &mut |_, _| {},
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(first.checkpoint.es.generation, 1);
    assert!(first.written.is_empty());
    // Without --resume the checkpoints are not overwritten.
    assert!(run(&cfg, &c, opts(2, false, None), &mut |_, _| {}, &mut |_| {}).is_err());
    // Another config does not resume them.
    let other = config(&TINY.replace("seed = 3", "seed = 4")).unwrap();
    assert!(run(&other, &c, opts(2, true, None), &mut |_, _| {}, &mut |_| {}).is_err());
    let rc = run(&cfg, &c, opts(1, true, None), &mut |_, _| {}, &mut |_| {}).unwrap();
    assert_eq!(json(&ra.checkpoint), json(&rc.checkpoint));
    assert_eq!(
        files(&a),
        files(&c),
        "the resumed run wrote different files"
    );
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The committed smoke config, as CI runs it: 2 generations of 4 candidates on 1 s of stance
/// and the held-out noise run cut to 0.5 s, well under a minute in release.
#[test]
fn the_smoke_config_runs_two_generations_and_writes_its_files() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/identify/smoke.toml");
    let cfg = Config::load(&path).unwrap();
    let out = tmp("smoke");
    let start = Instant::now();
    let mut gens = Vec::new();
    let r = run(
        &cfg,
        &out,
        opts(2, false, None),
        &mut |rec, _| gens.push(rec.generation),
        &mut |_| {},
    )
    .unwrap();
    let wall = start.elapsed().as_secs_f64();
    assert_eq!(gens, vec![1, 2]);
    assert!(wall < 60.0, "the smoke run took {wall:.1} s");
    for f in [
        "checkpoint-0001.json",
        "checkpoint-0002.json",
        "convergence.svg",
        "identified.toml",
        "identify-report.md",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let model = std::fs::read_to_string(out.join("identified.toml")).unwrap();
    assert!(model.starts_with("# IDENTIFIED model"), "{}", &model[..200]);
    for s in [
        "# config: ",
        "# seed: 7",
        "# generations: 2",
        "# objective: ",
    ] {
        assert!(model.contains(s), "`{s}` missing from the provenance");
    }
    let parsed = ModelFile::load(&ModelSource::new("identified.toml", model)).unwrap();
    let best = r.checkpoint.best.as_ref().unwrap();
    let g_hp = parsed
        .controller
        .as_ref()
        .unwrap()
        .tip
        .as_ref()
        .unwrap()
        .g_hp;
    assert_eq!(
        g_hp, best.params[0],
        "the best candidate's value is in the model"
    );
    let report = std::fs::read_to_string(out.join("identify-report.md")).unwrap();
    assert!(report.contains("## Held-out validation"));
    assert!(report.contains("### fig6 — held out"), "{report}");
    assert!(report.contains("`fig6.noise."), "{report}");
    let svg = std::fs::read_to_string(out.join("convergence.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("training: stance"));
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn the_paper_config_parses_with_the_issue_split() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/identify/paper.toml");
    let cfg = Config::load(&path).unwrap();
    assert_eq!(cfg.training, ["stance", "squat-slow"]);
    assert_eq!(
        cfg.held_out,
        [
            "noise",
            "cocontraction-m005",
            "cocontraction-p02",
            "squat-fast"
        ]
    );
    assert!(
        cfg.params
            .iter()
            .any(|p| p.keys == ["controller.squat.k_factor"])
    );
    // No parameter touches Table 1's printed gains.
    for p in &cfg.params {
        for k in &p.keys {
            assert!(
                !k.starts_with("controller.dof") && !k.starts_with("controller.tip"),
                "{k} is one of Table 1's gains"
            );
        }
    }
}

#[test]
fn the_command_line_refuses_a_bad_config_with_its_line_and_no_panic() {
    let dir = tmp("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        TINY.replace(r#"scenarios = ["stance"]"#, r#"scenarios = ["noise"]"#),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_synmove"))
        .args(["identify", bad.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bad.toml:") && err.contains("held out"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_key_the_model_does_not_have_stops_the_run_before_its_first_generation() {
    refused_before_the_first_generation(
        &TINY.replace("controller.tip.g_hp", "controller.tip.g_hpp"),
        "badkey",
        "g_hpp",
    );
}

/// Runs `text`'s config into a fresh directory `dir` and checks that it stops before its
/// first generation with an error that names `want`.
fn refused_before_the_first_generation(text: &str, dir: &str, want: &str) {
    let cfg = config(text).unwrap();
    let out = tmp(dir);
    let e = run(
        &cfg,
        &out,
        opts(1, false, None),
        &mut |_, _| {},
        &mut |_| {},
    )
    .unwrap_err();
    let chain = synmove::sim::chain_message(&e);
    assert!(chain.contains(want), "{chain}");
    assert!(!out.join("checkpoint-0001.json").exists());
    let _ = std::fs::remove_dir_all(out);
}

/// SIGINT ends `synmove identify` between generations with exit code 130: the generation in
/// flight is dropped, no report is written, and a resume from the kept checkpoints gives what
/// an uninterrupted run gives, bit for bit.
#[test]
fn an_interrupted_identify_keeps_whole_generations_and_resumes_bit_for_bit() {
    let dir = tmp("sigint");
    std::fs::create_dir_all(&dir).unwrap();
    let text = TINY
        .replace("max_generations = 2", "max_generations = 40")
        .replace("duration = 0.5", "duration = 0.3");
    let path = dir.join("long.toml");
    std::fs::write(&path, &text).unwrap();
    let out = dir.join("out");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_synmove"))
        .args([
            "identify",
            path.to_str().unwrap(),
            "--threads",
            "2",
            "--out",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !out.join("checkpoint-0002.json").exists() && start.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) on the child's pid, which is alive or a zombie until waited for.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("stopped by SIGINT") && err.contains("--resume"),
        "{err}"
    );
    assert!(!out.join("identify-report.md").exists());

    let cfg = Config::from_source(&ModelSource::read(&path).unwrap(), "long").unwrap();
    let kept = synmove::study::identify::latest_checkpoint(&out)
        .unwrap()
        .unwrap();
    let g = kept.es.generation;
    assert!((2..40).contains(&g), "{g} generations kept");
    let resumed = run(
        &cfg,
        &out,
        opts(1, true, Some(1)),
        &mut |_, _| {},
        &mut |_| {},
    )
    .unwrap();
    let fresh_dir = dir.join("fresh");
    let fresh = run(
        &cfg,
        &fresh_dir,
        opts(2, false, Some(g + 1)),
        &mut |_, _| {},
        &mut |_| {},
    )
    .unwrap();
    // As JSON: a NaN metric (a 0.3 s run has no main frequency) is not equal to itself.
    assert_eq!(json(&resumed.checkpoint), json(&fresh.checkpoint));
    let _ = std::fs::remove_dir_all(dir);
}

/// `models/dhm-identified.toml` is the committed config's result: the committed checkpoint of
/// the search's last generation was written under `scenarios/identify/paper.toml`'s text and
/// seed, the model written from it is the file byte for byte, and its best candidate
/// re-evaluates to the same objective bit for bit (a change of the simulation that moves it
/// means the model must be identified again: `synmove identify scenarios/identify/paper.toml`,
/// about 20 min, then copy its files into `models/`, docs/identify.md).
#[test]
fn the_shipped_identified_model_is_the_committed_configs_result() {
    use synmove::study::identify::{Checkpoint, identified_model};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let read =
        |p: &str| std::fs::read_to_string(root.join(p)).unwrap_or_else(|e| panic!("{p}: {e}"));
    let text = read("scenarios/identify/paper.toml");
    let cfg = Config::from_source(
        &ModelSource::new("scenarios/identify/paper.toml", &text),
        "paper",
    )
    .unwrap();
    let cp: Checkpoint = serde_json::from_str(&read("models/dhm-identified.checkpoint.json"))
        .expect("the checkpoint parses");
    assert!(
        cp.config_text == text,
        "models/dhm-identified.checkpoint.json was written under another config text"
    );
    assert_eq!(cp.es.generation, cfg.max_generations);
    assert!(cp.stopped.is_some());
    let written = identified_model(&cfg, &cp).unwrap();
    assert!(
        written == read("models/dhm-identified.toml"),
        "models/dhm-identified.toml is not what its checkpoint writes"
    );
    let model = ModelFile::load(&ModelSource::new("models/dhm-identified.toml", &written))
        .expect("the identified model loads");
    let id = model.identification.expect("it says it is identified");
    assert_eq!(id.training, ["stance", "squat-slow"]);
    assert_eq!(id.seed, cfg.seed);
    let best = cp.best.expect("a best candidate");
    let again = Evaluator::new(&cfg).evaluate(&best.params);
    assert_eq!(
        again.objective.to_bits(),
        best.evaluation.objective.to_bits(),
        "the best candidate's objective moved: {} then, {} now",
        best.evaluation.objective,
        again.objective
    );
}

/// A figure made with an identified model says so in its SVG, its comparison, its metrics file
/// and its provenance, naming the training scenarios; one made with the default model does not.
#[test]
fn a_figure_of_an_identified_model_says_so_in_every_file() {
    use synmove::study::paper::{reproduce_recording, write_figure};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join("models/dhm-identified.toml");
    for (with, dir) in [
        (Some(model.as_path()), tmp("fig-identified")),
        (None, tmp("fig-default")),
    ] {
        let fig = reproduce_recording(
            "fig5",
            &[],
            Some(0.2),
            &[],
            with,
            &mut |_, _| {},
            &mut |_| {},
        )
        .unwrap();
        std::fs::create_dir_all(&dir).unwrap();
        write_figure(&dir, &fig, None).unwrap();
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
        let (svg, md, metrics, prov) = (
            read("fig5.svg"),
            read("fig5-compare.md"),
            read("fig5-metrics.json"),
            read("fig5-provenance.json"),
        );
        let all = [&svg, &md, &metrics, &prov];
        if with.is_some() {
            for (name, text) in ["svg", "compare.md", "metrics.json", "provenance.json"]
                .iter()
                .zip(all)
            {
                assert!(text.contains("IDENTIFIED model"), "{name} does not say so");
            }
            assert!(svg.contains("trained on stance: here a fit, not a prediction"));
            assert!(md.contains("trained on stance, squat-slow"));
            // The metrics file still reads as metrics, its note skipped.
            let m = synmove::sim::metrics::Metrics::from_json(&metrics).unwrap();
            assert!(m.get("stood_s").is_some_and(f64::is_finite));
            assert!(m.get("identification").is_none());
        } else {
            for text in all {
                assert!(!text.contains("IDENTIFIED"));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A parameter that a scenario's own file sets would be overridden there when the scenario
/// runs the written model: refused before the first generation, naming the scenario.
#[test]
fn a_key_a_scenario_file_sets_itself_is_refused() {
    let text = TINY
        .replace("controller.tip.g_hp", "controller.squat.t_start")
        .replace("lower = -440.0", "lower = 9.0")
        .replace("upper = -360.0", "upper = 11.0")
        .replace("mean = -400.0", "mean = 10.0")
        .replace("sd = 20.0", "sd = 0.5")
        .replace(r#"held_out = ["noise"]"#, r#"held_out = ["squat-fast"]"#);
    refused_before_the_first_generation(&text, "scenario-key", "squat-fast");
}

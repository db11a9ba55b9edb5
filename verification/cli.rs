//! The `synmove` command line, run as a user would: outputs, keys, determinism, and clear
//! failures (non-zero exit, a message naming the file, line, field or DoF, no panic).

use std::path::PathBuf;
use std::process::{Command, Output};

use synmove::model::file::DEFAULT_DHM;

fn synmove(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_synmove"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("synmove-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_clean_failure(o: &Output, words: &[&str]) {
    assert!(!o.status.success(), "must fail");
    let e = stderr(o);
    assert!(!e.contains("panicked"), "{e}");
    for w in words {
        assert!(e.contains(w), "`{w}` not in: {e}");
    }
}

#[test]
fn model_show_json_has_the_documented_keys() {
    let o = synmove(&["model", "show", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for key in [
        "bodies",
        "dofs",
        "actuated_dofs",
        "passive_dofs",
        "mass_kg",
        "com_height_m",
        "critical_stiffness_nm_per_rad",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["bodies"].as_array().map(Vec::len), Some(15));
    assert_eq!(v["dofs"].as_array().map(Vec::len), Some(26));
    assert_eq!(v["actuated_dofs"].as_array().map(Vec::len), Some(18));
    assert_eq!(v["passive_dofs"], serde_json::json!(["Wr_FE_l", "Wr_FE_r"]));
    let mass = v["mass_kg"].as_f64().expect("number");
    assert!((mass - 86.0).abs() < 0.01);
    let k = &v["critical_stiffness_nm_per_rad"];
    for (joint, paper) in [("hip", 172.0), ("knee", 467.0), ("ankle", 784.0)] {
        let x = k[joint].as_f64().expect("number");
        assert!((x / paper - 1.0).abs() < 0.1, "{joint}: {x}");
    }
    assert_eq!(v["dofs"][20]["name"], "Kn_FE_l");
    assert_eq!(v["dofs"][20]["limit_upper"], 130.0);
    assert_eq!(v["dofs"][20]["role"], "actuated");
}

#[test]
fn model_show_prints_the_stiffness_table() {
    let o = synmove(&["model", "show"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    for w in [
        "15 bodies, 26 DoFs",
        "Hp_FE_l",
        "passive",
        "total mass 86.003 kg",
        "ankle",
        "784",
    ] {
        assert!(out.contains(w), "`{w}` not in:\n{out}");
    }
}

#[test]
fn model_dump_prints_the_default_model_which_loads_again() {
    let o = synmove(&["model", "dump"]);
    assert!(o.status.success());
    assert_eq!(String::from_utf8_lossy(&o.stdout), DEFAULT_DHM);
    let path = tmp("dumped.toml");
    std::fs::write(&path, &o.stdout).expect("write");
    let o = synmove(&["model", "show", "--model", path.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn export_urdf_writes_a_tree_rooted_at_the_pelvis() {
    let path = tmp("dhm.urdf");
    let o = synmove(&["model", "export-urdf", "-o", path.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&path).expect("written");
    let attr = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        Some(line[start..].split('"').next()?.to_string())
    };
    let links: Vec<String> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("<link "))
        .filter_map(|l| attr(l, "name"))
        .collect();
    let children: Vec<String> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("<child "))
        .filter_map(|l| attr(l, "link"))
        .collect();
    let parents: Vec<String> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("<parent "))
        .filter_map(|l| attr(l, "link"))
        .collect();
    // 15 bodies + 6 massless frames (Lu, Ce, Sh ×2, Hp ×2); 20 joints (the base is free).
    assert_eq!(links.len(), 21);
    assert_eq!(children.len(), 20);
    assert_eq!(text.matches("<inertial>").count(), 15);
    for l in &links {
        let n = children.iter().filter(|c| *c == l).count();
        assert_eq!(
            n,
            usize::from(l != "pelvis"),
            "link {l} is a child {n} times"
        );
    }
    for p in &parents {
        assert!(links.contains(p), "unknown parent link {p}");
    }
    assert_eq!(
        text.matches("<joint ").count(),
        text.matches("</joint>").count()
    );
    assert!(text.contains("<joint name=\"Kn_FE_l\" type=\"revolute\">"));
}

#[test]
fn draw_shows_the_initial_posture_with_the_com_ahead_of_the_ankles() {
    let path = tmp("initial.svg");
    let p = path.to_str().expect("utf-8");
    let args = [
        "draw",
        "--angle",
        "An_FE_l=-5",
        "--angle",
        "Kn_FE_l=5",
        "--angle",
        "An_FE_r=-5",
        "--angle",
        "Kn_FE_r=5",
        "-o",
        p,
    ];
    let o = synmove(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = std::fs::read_to_string(&path).expect("written");
    assert!(first.starts_with("<svg"));
    assert!(first.trim_end().ends_with("</svg>"));
    assert!(
        first.contains("ahead of the ankles"),
        "COM ahead of the ankles"
    );
    assert!(first.contains("front view") && first.contains("side view"));
    // Deterministic: the same posture gives the same bytes.
    assert!(synmove(&args).status.success());
    assert_eq!(std::fs::read_to_string(&path).expect("written"), first);
}

#[test]
fn bad_model_file_fails_naming_file_line_and_field() {
    let path = tmp("bad.toml");
    std::fs::write(
        &path,
        DEFAULT_DHM.replacen("mass = 27.769", "mass = -1.0", 1),
    )
    .expect("write");
    let p = path.to_str().expect("utf-8");
    let line = DEFAULT_DHM[..DEFAULT_DHM.find("mass = 27.769").expect("torso")]
        .matches('\n')
        .count()
        + 1;
    let o = synmove(&["model", "show", "--model", p]);
    assert_clean_failure(&o, &[&format!("bad.toml:{line}:"), "field `body[1].mass`"]);
    let o = synmove(&[
        "draw",
        "--model",
        p,
        "-o",
        tmp("x.svg").to_str().expect("utf-8"),
    ]);
    assert_clean_failure(&o, &["field `body[1].mass`"]);
    let o = synmove(&["model", "show", "--model", "/nonexistent.toml"]);
    assert_clean_failure(&o, &["/nonexistent.toml", "cannot read"]);
}

#[test]
fn bad_arguments_fail_cleanly() {
    let out = tmp("y.svg");
    let out = out.to_str().expect("utf-8");
    assert_clean_failure(
        &synmove(&["draw", "--angle", "Kn_FE=5", "-o", out]),
        &["unknown DoF `Kn_FE`", "Kn_FE_l"],
    );
    assert_clean_failure(
        &synmove(&["draw", "--angle", "Kn_FE_l", "-o", out]),
        &["NAME=DEG"],
    );
    assert_clean_failure(
        &synmove(&["draw", "--angle", "Kn_FE_l=abc", "-o", out]),
        &["not a number"],
    );
    assert_clean_failure(
        &synmove(&["draw", "--stand-on", "foot_x", "-o", out]),
        &["foot_x"],
    );
    assert_clean_failure(
        &synmove(&["model", "export-urdf", "-o", "/proc/synmove/x.urdf"]),
        &["cannot write"],
    );
    assert_clean_failure(&synmove(&["model", "frobnicate"]), &["frobnicate"]);
}

#[test]
fn a_trace_too_large_for_memory_is_refused_before_the_run() {
    // 30 s at 10 MHz of the default channels is about 0.7 TB: refused at once, naming the
    // size, the rate and the key that raises the limit; nothing is written.
    let dir = tmp("huge-trace");
    let o = synmove(&[
        "run",
        "stance",
        "--set",
        "output.rate_hz=1e7",
        "--out",
        dir.to_str().expect("utf-8"),
    ]);
    assert_clean_failure(&o, &["MiB", "10000000 Hz", "max_trace_mib"]);
    assert!(!dir.join("trace.csv").exists());
}

#[test]
fn an_output_that_cannot_be_written_is_reported_before_the_run() {
    // A directory below a regular file cannot exist: each command says so before it simulates.
    let file = tmp("not-a-dir");
    std::fs::write(&file, "x").expect("temp file");
    let below = file.join("out");
    let below = below.to_str().expect("utf-8");
    let o = synmove(&["run", "stance", "--out", below]);
    assert_clean_failure(&o, &["cannot write the outputs", "not-a-dir"]);
    let o = Command::new(env!("CARGO_BIN_EXE_reproduce-fig5"))
        .args(["--out", below])
        .output()
        .expect("the binary runs");
    assert_clean_failure(&o, &["cannot write into", "not-a-dir"]);
    assert!(!stderr(&o).contains("running"), "{}", stderr(&o));
    let grid = write_grid("unwritable.toml", 0.05, "[0.1]");
    let csv = format!("{below}/rows.csv");
    let o = synmove(&["sweep", grid.to_str().expect("utf-8"), "--out", &csv]);
    assert_clean_failure(&o, &["cannot write", "rows.csv"]);
    assert!(!stderr(&o).contains("[1/"), "{}", stderr(&o));
}

#[test]
fn moment_arms_json_has_every_mtu_with_its_range() {
    let o = synmove(&["model", "show", "--moment-arms", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let arms = v["moment_arms"]
        .as_object()
        .expect("an object keyed by MTU name");
    assert_eq!(arms.len(), 36);
    let an_ex = &arms["An_Ex_l"];
    let neutral = an_ex["neutral_m"].as_f64().expect("number");
    assert!((neutral - 0.060).abs() < 0.003, "An_Ex_l: {neutral}");
    let file = synmove::model::ModelFile::default_dhm().expect("default model");
    for (name, a) in arms {
        // The identified leg MTUs' paths keep their sign over the data's ranges
        // (verification/strength.rs), not necessarily over ±30° of every DoF (the hip
        // extensors turn over at 30° of hyperextension, 10° beyond the joint's limit).
        if file
            .mtu
            .iter()
            .any(|m| &m.name == name && m.identified.is_some())
        {
            continue;
        }
        let (n, lo, hi) = (
            a["neutral_m"].as_f64().expect("neutral_m"),
            a["min_m"].as_f64().expect("min_m"),
            a["max_m"].as_f64().expect("max_m"),
        );
        assert!(lo <= n && n <= hi && lo > 0.0, "{name}: {lo} {n} {hi}");
    }
}

#[test]
fn fit_tendons_reproduces_the_default_model_and_writes_a_loadable_file() {
    let out = tmp("fitted.toml");
    let o = synmove(&[
        "model",
        "fit-tendons",
        "--write",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The default model already carries the fitted values: the written file is identical.
    let written = std::fs::read_to_string(&out).expect("written");
    assert_eq!(written, DEFAULT_DHM);
    let o = synmove(&["model", "fit-tendons", "--u-ref", "1.5"]);
    assert_clean_failure(&o, &["--u-ref"]);
}

#[test]
fn stability_lists_the_fastest_growing_modes_with_their_states() {
    let o = synmove(&["stability", "stance", "--modes", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("unstable mode(s) at t = 0"), "{out}");
    // The line of clipped stimulations: with the identified leg muscles, the plantarflexors
    // and hip flexors start clipped at u = 0 (docs/results.md, "What stands and what does not").
    assert!(
        out.lines()
            .nth(1)
            .is_some_and(|l| l.starts_with("stimulation clipped") && l.contains("An_Ex_l")),
        "{out}"
    );
    // The six torque-controlled leg DoFs with their demand inside the muscles' reach (at
    // rest τ^des = 0 and the reach spans both signs), then three mode lines after their header,
    // each naming states. Between them, the force–velocity branches the linearisation held and
    // the fastest growth under each of the three holds.
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2 + 2 + 6 + 1 + 1 + 3, "{out}");
    assert!(lines[2].contains("isometric reach"), "{out}");
    for l in &lines[4..10] {
        assert!(l.contains("_FE_") && l.contains('['), "{l}");
        assert!(!l.contains("out of reach"), "{l}");
    }
    assert!(
        lines[10].starts_with("force–velocity branches held (at-state)")
            && ["at-state", "concentric", "eccentric"]
                .iter()
                .all(|h| lines[10].contains(&format!("{h} "))),
        "{out}"
    );
    let o2 = synmove(&[
        "stability",
        "stance",
        "--modes",
        "1",
        "--branch",
        "eccentric",
    ]);
    assert!(o2.status.success(), "{}", stderr(&o2));
    let out2 = String::from_utf8_lossy(&o2.stdout);
    assert!(
        out2.contains("branches held (eccentric): 0 concentric, 36 eccentric"),
        "{out2}"
    );
    let o3 = synmove(&["stability", "stance", "--branch", "sideways"]);
    assert_clean_failure(&o3, &["--branch"]);
    assert!(
        lines[12..]
            .iter()
            .all(|l| l.contains("ctrl.") || l.contains("q")),
        "{out}"
    );
    let o = synmove(&["stability", "no-such-scenario"]);
    assert_clean_failure(&o, &["no-such-scenario"]);
}

/// `synmove bench <args> --json`: the object it prints and a reader of its numeric keys.
fn bench_json(args: &[&str]) -> (serde_json::Value, impl Fn(&str) -> f64) {
    let mut all = vec!["bench"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = synmove(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let w = v.clone();
    let num = move |k: &str| -> f64 {
        w.get(k)
            .and_then(serde_json::Value::as_f64)
            .unwrap_or_else(|| panic!("`{k}` is not a number in {w}"))
    };
    (v, num)
}

#[test]
fn bench_json_has_the_documented_keys_with_sensible_numbers() {
    let (v, num) = bench_json(&[
        "--scenario",
        "stance",
        "--duration",
        "0.05",
        "--rhs-evals",
        "50",
    ]);
    // Strictly positive and finite: what a run of 50 ms cannot do without.
    for k in [
        "realtime_factor",
        "rhs_us",
        "rhs_direct_us",
        "f_evals",
        "f_evals_per_s",
        "steps",
        "simulated_s",
        "wall_s",
    ] {
        let x = num(k);
        assert!(x.is_finite() && x > 0.0, "{k} = {x}");
    }
    // Counters: present, whole and not negative.
    for k in ["rejected_steps", "events"] {
        assert!(v[k].as_u64().is_some(), "{k} = {}", v[k]);
    }
    // Steps by order: one count per Adams order 1..=12, summing to the accepted steps.
    let by_order: Vec<u64> = v["steps_by_order"]
        .as_array()
        .expect("steps_by_order is an array")
        .iter()
        .map(|c| c.as_u64().expect("whole counts"))
        .collect();
    assert_eq!(by_order.len(), 12);
    assert_eq!(by_order.iter().sum::<u64>() as f64, num("steps"));
    assert!((num("simulated_s") - 0.05).abs() < 1e-9);
    assert_eq!(v["scenario"], "stance");
    assert_eq!(v["completed"], true);
    assert_eq!(v["end"], "completed");
    assert_eq!(v["rhs_direct_evals"], 50);
    // f-evaluations per simulated second is the count over the time simulated.
    assert!((num("f_evals_per_s") * num("simulated_s") - num("f_evals")).abs() < 1e-6);
    let o = synmove(&["bench", "--duration=-1"]);
    assert_clean_failure(&o, &["--duration"]);
}

#[test]
fn bench_repeat_reports_the_median_and_the_fastest_of_identical_runs() {
    let (v, num) = bench_json(&["--duration", "0.03", "--rhs-evals", "20", "--repeat", "3"]);
    assert_eq!(v["repeat"], 3);
    assert_eq!(v["identical_runs"], true);
    let mut walls: Vec<f64> = v["wall_s_runs"]
        .as_array()
        .expect("wall_s_runs is an array")
        .iter()
        .map(|w| w.as_f64().expect("a time"))
        .collect();
    assert_eq!(walls.len(), 3);
    walls.sort_by(f64::total_cmp);
    // The median of three is the middle one, the minimum the first; the factors follow them.
    assert_eq!(num("wall_s"), walls[1]);
    assert_eq!(num("wall_s_min"), walls[0]);
    assert!(
        (num("realtime_factor") - num("simulated_s") / walls[1]).abs()
            < 1e-9 * num("realtime_factor")
    );
    assert!(num("realtime_factor_best") >= num("realtime_factor"));
    assert!(num("rhs_us_best") <= num("rhs_us"));
    assert!(num("rhs_direct_us_best") <= num("rhs_direct_us"));
    let o = synmove(&["bench", "--repeat", "0"]);
    assert_clean_failure(&o, &["--repeat"]);
}

#[test]
fn bench_phases_split_the_timed_run_into_parts_that_sum_to_its_wall_time() {
    let (v, _) = bench_json(&["--duration", "0.05", "--rhs-evals", "20", "--phases"]);
    let p = &v["phases"];
    let num = |x: &serde_json::Value, k: &str| -> f64 {
        x[k].as_f64()
            .unwrap_or_else(|| panic!("phases `{k}` is not a number in {p}"))
    };
    let wall = num(p, "wall_s");
    assert!(wall > 0.0 && wall.is_finite(), "wall_s = {wall}");
    // The parts partition the wall time: the right-hand side's eight stages, the event
    // functions, the recorder and the integrator, whose time is the rest by definition, so
    // the others must each be positive (every run has the stages and the recorder) and
    // together less than the whole.
    let stages = [
        "kinematics",
        "paths",
        "muscles",
        "generalised_forces",
        "passive_and_contact",
        "sensors",
        "controller",
        "rates",
    ];
    let parts: Vec<&str> = stages
        .iter()
        .copied()
        .chain(["event_functions", "recorder", "integrator"])
        .collect();
    let secs = &p["seconds"];
    let sum: f64 = parts.iter().map(|k| num(secs, &format!("{k}_s"))).sum();
    assert!(
        (sum - wall).abs() <= 1e-9 * wall.max(1.0),
        "{sum} against {wall}"
    );
    for k in stages.iter().chain(&["recorder"]) {
        assert!(num(secs, &format!("{k}_s")) > 0.0, "{k}: {secs}");
    }
    assert!(
        num(secs, "integrator_s") > 0.0,
        "the integrator's rest: {secs}"
    );
    // Per step: the same parts divided by the accepted steps.
    let steps = v["steps"].as_f64().expect("steps");
    for k in parts {
        let per = num(&p["per_step_us"], k);
        let whole = num(secs, &format!("{k}_s"));
        assert!(
            (per - whole * 1e6 / steps).abs() <= 1e-9 * per.abs().max(1.0),
            "{k}"
        );
    }
    // Every right-hand side the integrator asked for was timed, and the recorder once per
    // output sample after the first (100 Hz over 50 ms: five).
    assert_eq!(p["rhs_calls"], v["f_evals"]);
    assert_eq!(p["recorder_calls"], 5);
    // Leaving out the controller, events and recorder can only speed the run up.
    assert!(num(p, "realtime_factor_plant_and_integrator") > num(p, "realtime_factor"));
    // Without --phases there is no breakdown.
    let (v, _) = bench_json(&["--duration", "0.01", "--rhs-evals", "10"]);
    assert!(v["phases"].is_null(), "{}", v["phases"]);
}

/// A grid of `values.len()` runs of the stance scenario over the hip gain, `duration` long.
fn write_grid(name: &str, duration: f64, values: &str) -> PathBuf {
    let path = tmp(name);
    std::fs::write(
        &path,
        format!(
            "[sweep]\nscenario = \"stance\"\nduration = {duration}\n\n[[param]]\n\
             key = \"controller.tip.g_hp\"\nvalues = {values}\n"
        ),
    )
    .expect("write grid");
    path
}

/// The CSV's header and rows without the wall-clock columns (the only ones that may differ
/// between two executions of the same run).
fn deterministic_rows(path: &PathBuf) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).expect("a CSV");
    let header: Vec<String> = r
        .headers()
        .expect("header")
        .iter()
        .map(str::to_string)
        .collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| header[i] != "wall_s" && header[i] != "realtime_factor")
        .collect();
    let rows = r
        .records()
        .map(|rec| {
            let rec = rec.expect("a record");
            keep.iter().map(|&i| rec[i].to_string()).collect()
        })
        .collect();
    (keep.iter().map(|&i| header[i].clone()).collect(), rows)
}

#[test]
fn sweep_writes_one_row_per_run_and_shards_join_to_the_whole() {
    let grid = write_grid("tiny-grid.toml", 0.02, "[-300.0, -400.0]");
    let g = grid.to_str().expect("utf-8");
    let all = tmp("tiny-all.csv");
    let o = synmove(&[
        "sweep",
        g,
        "--out",
        all.to_str().expect("utf-8"),
        "--threads",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = deterministic_rows(&all);
    assert_eq!(rows.len(), 2);
    assert_eq!(&header[..3], ["run", "controller.tip.g_hp", "completed"]);
    assert_eq!(rows[0][..3], ["1", "-300.0", "true"]);
    assert_eq!(rows[1][..3], ["2", "-400.0", "true"]);
    let stood = header.iter().position(|h| h == "stood_s").expect("stood_s");
    assert_eq!(rows[0][stood], "0.02");

    // Every shard writes the header; joined in order with the header kept once, the shards
    // equal the unsharded CSV row for row.
    let mut joined = Vec::new();
    for shard in ["1/2", "2/2"] {
        let part = tmp(&format!("tiny-part-{}.csv", &shard[..1]));
        let o = synmove(&[
            "sweep",
            g,
            "--shard",
            shard,
            "--out",
            part.to_str().expect("utf-8"),
            "--threads",
            "1",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let (h, r) = deterministic_rows(&part);
        assert_eq!(h, header, "shard {shard} has the same header");
        assert_eq!(r.len(), 1, "shard {shard}");
        joined.extend(r);
    }
    assert_eq!(joined, rows);
}

/// Writes the grid `text` as `<name>.toml`, runs `synmove sweep` on it into `<name>.csv` and
/// checks that it succeeded: its output and the CSV's path.
fn sweep_grid(name: &str, text: &str) -> (std::process::Output, PathBuf) {
    let path = tmp(&format!("{name}.toml"));
    std::fs::write(&path, text).expect("write grid");
    let out = tmp(&format!("{name}.csv"));
    let o = synmove(&[
        "sweep",
        path.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    (o, out)
}

/// A figure sweep reproduces the figure at every point and writes the paper's claims on it:
/// Fig. 5 over 1 s and 30 s of stance. The 30 s point holds five of the seven claims, as
/// `reproduce-fig5` prints; the 1 s point holds none (a run that ends early holds no claim but
/// how long it stood), and says how long its run lasted.
#[test]
fn a_figure_sweep_writes_the_papers_claims_per_point() {
    let (o, out) = sweep_grid(
        "figure-grid",
        "[sweep]\nfigure = \"fig5\"\n\n[[param]]\nkey = \"scenario.duration\"\nvalues = [1.0, 30.0]\n",
    );
    assert!(
        stderr(&o).contains("most claims: run 2, 5 of 7 hold"),
        "{}",
        stderr(&o)
    );
    let (header, rows) = deterministic_rows(&out);
    assert_eq!(
        &header[..5],
        [
            "run",
            "scenario.duration",
            "claims_held",
            "claims_total",
            "fig5.stance.stands"
        ]
    );
    assert_eq!(header.len(), 2 + 2 + 7 + 2, "{header:?}");
    assert_eq!(&header[11..], ["runs", "error"]);
    assert_eq!(rows[0][2..5], ["0", "7", "false"]);
    assert!(rows[0][11].contains("stood 1.0 s"), "{:?}", rows[0]);
    // The 30 s run holds five: all but the pelvis bound and the sway frequency
    // (docs/results.md, "What stands and what does not"), the columns in paper.toml's order.
    assert_eq!(rows[1][2..4], ["5", "7"]);
    let held: Vec<&str> = rows[1][4..11].iter().map(String::as_str).collect();
    assert_eq!(
        held,
        ["true", "false", "true", "false", "true", "true", "true"],
        "{:?}",
        rows[1]
    );
    assert_eq!(rows[1][12], "");
}

#[test]
fn sweep_reports_a_failing_run_as_a_row() {
    // A negative ϖ_opt does not validate: that run cannot start, the sweep still succeeds.
    let (_, out) = sweep_grid(
        "failing-grid",
        "[sweep]\nscenario = \"stance\"\nduration = 0.01\n\n[[param]]\n\
         key = \"muscle_model.varpi_opt\"\nvalues = [-1.0]\n",
    );
    let (header, rows) = deterministic_rows(&out);
    let col = |n: &str| header.iter().position(|h| h == n).expect(n);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][col("completed")], "false");
    assert_eq!(rows[0][col("end")], "not-started");
    assert!(
        rows[0][col("reason")].contains("varpi_opt"),
        "{:?}",
        rows[0]
    );
}

#[test]
fn sweep_rejects_bad_grids_and_shards_cleanly() {
    // A parameter whose values are not a list: file, line and field.
    let path = tmp("bad-grid.toml");
    std::fs::write(
        &path,
        "[sweep]\nscenario = \"stance\"\n\n[[param]]\nkey = \"controller.tip.g_hp\"\n\
         values = -300.0\n",
    )
    .expect("write grid");
    let p = path.to_str().expect("utf-8");
    assert_clean_failure(
        &synmove(&["sweep", p]),
        &["bad-grid.toml:6:", "param[0].values"],
    );
    // A parameter without values, found by validation.
    std::fs::write(
        &path,
        "[sweep]\nscenario = \"stance\"\n\n[[param]]\nkey = \"controller.tip.g_hp\"\n\
         values = []\n",
    )
    .expect("write grid");
    assert_clean_failure(
        &synmove(&["sweep", p]),
        &[
            "bad-grid.toml:6:",
            "field `param[0].values`",
            "at least one value",
        ],
    );
    // An unknown key in the grid file itself.
    std::fs::write(&path, "[sweep]\nscenario = \"stance\"\nduraton = 1.0\n").expect("write");
    assert_clean_failure(&synmove(&["sweep", p]), &["bad-grid.toml:3:", "duraton"]);
    assert_clean_failure(
        &synmove(&["sweep", "/nonexistent/grid.toml"]),
        &["/nonexistent/grid.toml", "cannot read"],
    );

    let grid = write_grid("shard-grid.toml", 0.01, "[-400.0]");
    let g = grid.to_str().expect("utf-8");
    assert_clean_failure(&synmove(&["sweep", g, "--shard", "3/2"]), &["3/2", "1 … 2"]);
    assert_clean_failure(
        &synmove(&["sweep", g, "--shard", "0/0"]),
        &["0/0", "at least 1"],
    );
    assert_clean_failure(&synmove(&["sweep", g, "--shard", "1"]), &["i/n"]);
    assert_clean_failure(&synmove(&["sweep", g, "--threads", "0"]), &["--threads"]);
}

#[test]
fn run_writes_its_outputs_and_a_model_that_repeats_the_run() {
    // `synmove run` writes trace.csv (time and named columns, units in the header),
    // metrics.json (with the settings that made the run), model.toml (the model as it was
    // simulated, overrides applied) and overview.svg, each atomically; the command line that
    // metrics.json gives (the same scenario on that model.toml, the scenario-key overrides,
    // the duration) repeats the trace byte for byte, without the model override.
    let (a, b) = (tmp("run-a"), tmp("run-b"));
    let (a_s, b_s) = (a.to_str().expect("utf-8"), b.to_str().expect("utf-8"));
    let o = synmove(&[
        "run",
        "stance",
        "--duration",
        "1",
        "--set",
        "mtu[Kn_Ex_l].f_max=3500",
        "--set",
        "solver.rtol=1e-6",
        "--out",
        a_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let trace = std::fs::read_to_string(a.join("trace.csv")).expect("trace.csv");
    let header: Vec<&str> = trace.lines().next().expect("header").split(',').collect();
    assert_eq!(header[0], "t [s]");
    assert!(header.contains(&"q.Kn_FE_l [rad]") && header.contains(&"f_mtu.Kn_Ex_l [N]"));
    assert_eq!(trace.lines().count(), 1 + 101, "1 s at 100 Hz, both ends");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("metrics.json")).expect("json"))
            .expect("metrics.json parses");
    assert_eq!(m["stood_s"], 1.0);
    assert_eq!(m["model_file"], "model.toml");
    let p = &m["provenance"];
    assert_eq!(p["scenario"], "stance");
    assert_eq!(p["solver"]["rtol"], 1e-6);
    assert_eq!(p["solver"]["h_max"], 1e-3);
    assert_eq!(p["noise"], serde_json::Value::Null);
    assert_eq!(p["overrides"][0], "mtu[Kn_Ex_l].f_max=3500");
    assert_eq!(
        p["scenario_overrides"],
        serde_json::json!(["solver.rtol=1e-6"])
    );
    assert_eq!(
        p["repeat"],
        "synmove run stance --model model.toml --set 'solver.rtol=1e-6' --duration 1"
    );
    let model = std::fs::read_to_string(a.join("model.toml")).expect("model.toml");
    assert!(
        model.contains("f_max = 3500.0"),
        "the override is in the model"
    );
    let svg = std::fs::read_to_string(a.join("overview.svg")).expect("overview.svg");
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
    let names: Vec<String> = std::fs::read_dir(&a)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names.len(),
        5,
        "only the five outputs (with motion.html), no temporary files: {names:?}"
    );

    let model_path = a.join("model.toml");
    let o = synmove(&[
        "run",
        "stance",
        "--duration",
        "1",
        "--model",
        model_path.to_str().expect("utf-8"),
        "--set",
        "solver.rtol=1e-6",
        "--out",
        b_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again = std::fs::read_to_string(b.join("trace.csv")).expect("trace.csv");
    assert!(again == trace, "the written model repeats the run");
}

#[test]
fn a_figure_binary_writes_its_runs_settings_beside_the_figure() {
    let dir = tmp("fig5-quick");
    let o = Command::new(env!("CARGO_BIN_EXE_reproduce-fig5"))
        .args(["--duration", "1", "--set", "noise.seed=4", "--out"])
        .arg(&dir)
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "fig5.svg",
        "fig5.csv",
        "fig5-metrics.json",
        "fig5-compare.md",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let p: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("fig5-provenance.json")).expect("provenance"),
    )
    .expect("provenance parses");
    assert_eq!(p.as_array().map(Vec::len), Some(1), "one run: stance");
    assert_eq!(p[0]["scenario"], "stance");
    assert_eq!(p[0]["duration_s"], 1.0);
    assert_eq!(
        p[0]["scenario_overrides"],
        serde_json::json!(["noise.seed=4"])
    );
    assert_eq!(p[0]["synmove_version"], env!("CARGO_PKG_VERSION"));
}

/// A run's viewer: what `synmove run` writes beside the trace and what `synmove view` writes
/// from the directory are the same page, self-contained, and `--no-view` leaves it out.
#[test]
fn run_and_view_write_a_self_contained_motion_page() {
    let dir = tmp("view-run");
    let d = dir.to_str().expect("utf-8");
    let o = synmove(&["run", "squat-slow", "--duration", "0.5", "--out", d]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(dir.join("motion.html")).expect("motion.html");
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(html.contains("window.synmoveViewer") && html.contains("squat-slow"));
    // Offline: no address but the SVG namespace, nothing loaded from elsewhere.
    assert!(!html.contains("https://"), "no https address");
    assert_eq!(
        html.matches("http://").count(),
        html.matches("http://www.w3.org/2000/svg").count(),
        "the only http address is the SVG namespace"
    );
    assert!(
        !html.contains("<link") && !html.contains(" src="),
        "nothing fetched"
    );
    let trace = std::fs::read_to_string(dir.join("trace.csv")).expect("trace");
    let header = trace.lines().next().expect("header");
    for c in [
        "a.Kn_Ex_l [-]",
        "contact.heel_lat_l.state",
        "contact.toe_med_r.fz [N]",
    ] {
        assert!(header.contains(c), "the viewer's channel {c} is recorded");
    }
    // 0.5 s at 100 Hz is 51 samples, thinned to every second one and the last: 26 frames.
    assert!(html.contains("\"t\":[0.0,0.02,0.04,"), "frame times");

    let again = tmp("view-again.html");
    let o = synmove(&["view", d, "-o", again.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let viewed = std::fs::read_to_string(&again).expect("view output");
    assert!(viewed.contains("window.synmoveViewer"));
    let frames = |h: &str| {
        h.split("\"rows\":[")
            .nth(1)
            .and_then(|r| r.split(']').next())
            .map(str::to_string)
    };
    assert_eq!(frames(&viewed), frames(&html), "the same frames");
    assert!(frames(&html).is_some_and(|r| r.split(',').count() == 26));

    let o = synmove(&[
        "view",
        d,
        "--plot",
        "no_such.*",
        "-o",
        again.to_str().expect("utf-8"),
    ]);
    assert_clean_failure(&o, &["no_such.*"]);
    let missing = tmp("no-such-run");
    let o = synmove(&["view", missing.to_str().expect("utf-8")]);
    assert_clean_failure(&o, &["no-such-run"]);

    let plain = tmp("view-none");
    let o = synmove(&[
        "run",
        "stance",
        "--duration",
        "0.1",
        "--no-view",
        "--out",
        plain.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!plain.join("motion.html").exists());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(plain.join("metrics.json")).expect("json"))
            .expect("metrics.json parses");
    assert!(
        m["provenance"]["repeat"]
            .as_str()
            .is_some_and(|r| r.ends_with(" --no-view")),
        "the repeat command keeps --no-view: {}",
        m["provenance"]["repeat"]
    );
    // Without the viewer's channels the page is still made, from the coordinates alone.
    let o = synmove(&["view", plain.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(plain.join("motion.html").is_file());
}

/// The OpenSim exports: a model with synmove's bodies, coordinates and muscles, a motion in
/// OpenSim's header format, the commands listed in --help. (OpenSim itself loads them in
/// `.ci/run`: verification/peers/opensim_check.py.)
#[test]
fn opensim_exports_write_the_model_and_the_motion() {
    let help = String::from_utf8_lossy(&synmove(&["--help"]).stdout).into_owned();
    assert!(
        help.contains("export-mot") && help.contains("view"),
        "{help}"
    );
    let help = String::from_utf8_lossy(&synmove(&["model", "--help"]).stdout).into_owned();
    assert!(help.contains("export-osim"), "{help}");

    let osim = tmp("dhm.osim");
    let o = synmove(&["model", "export-osim", "-o", osim.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let x = std::fs::read_to_string(&osim).expect("osim");
    assert!(x.contains("<OpenSimDocument") && x.trim_end().ends_with("</OpenSimDocument>"));
    assert_eq!(x.matches("<Body name=").count(), 15);
    assert_eq!(x.matches("<CustomJoint name=").count(), 15);
    assert_eq!(x.matches("<Coordinate name=").count(), 26);
    assert_eq!(x.matches("<Millard2012EquilibriumMuscle name=").count(), 36);
    assert!(x.contains("<Coordinate name=\"Kn_FE_l\">") && x.contains("stand-in"));

    let dir = tmp("mot-run");
    let d = dir.to_str().expect("utf-8");
    let o = synmove(&["run", "stance", "--duration", "0.2", "--out", d]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (mot, sto) = (dir.join("m.mot"), dir.join("m.sto"));
    let o = synmove(&[
        "export-mot",
        d,
        "-o",
        mot.to_str().expect("utf-8"),
        "--sto",
        sto.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&mot).expect("mot");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        &lines[..6],
        &[
            "m.mot",
            "version=1",
            "nRows=21",
            "nColumns=27",
            "inDegrees=yes",
            "endheader"
        ]
    );
    let cols: Vec<&str> = lines[6].split('\t').collect();
    assert_eq!(cols[0], "time");
    assert_eq!(cols[1], "base_x");
    assert_eq!(cols[21], "Kn_FE_l");
    let first: Vec<f64> = lines[7]
        .split('\t')
        .map(|v| v.parse().expect("number"))
        .collect();
    assert!(
        (first[21] - 5.0).abs() < 1e-9,
        "the knee starts at 5 degrees"
    );
    assert_eq!(lines.len(), 7 + 21);
    let sto_text = std::fs::read_to_string(&sto).expect("sto");
    assert!(
        sto_text.contains("inDegrees=no") && sto_text.contains("/forceset/Kn_Ex_l/tendon_force")
    );

    // A trace without the coordinates is refused, naming the file and the channel.
    let bare = tmp("mot-bare");
    let o = synmove(&[
        "run",
        "stance",
        "--duration",
        "0.05",
        "--no-view",
        "--set",
        "output.record=[\"com.*\"]",
        "--out",
        bare.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = synmove(&[
        "export-mot",
        bare.to_str().expect("utf-8"),
        "-o",
        mot.to_str().expect("utf-8"),
    ]);
    assert_clean_failure(&o, &["trace.csv", "q.base_x"]);
}

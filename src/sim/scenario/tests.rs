use super::*;

fn noise_of(section: &str) -> Result<Option<NoiseSpec>, String> {
    let text = format!("[scenario]\nname = \"t\"\nduration = 0.1\n\n[noise]\n{section}\n");
    Scenario::from_text("t.toml", &text, None, &[], None)
        .map(|s| s.noise)
        .map_err(|e| e.to_string())
}

fn redraw_of(section: &str) -> NoiseRedraw {
    noise_of(section)
        .expect("valid")
        .expect("noise enabled")
        .redraw
}

#[test]
fn the_noise_redraw_follows_its_keys() {
    // Nothing said: the paper's rule, restarting.
    let paper = NoiseRedraw::Steps {
        every: 10,
        restart: true,
    };
    assert_eq!(redraw_of(""), paper);
    // Only a period: time events.
    assert_eq!(redraw_of("period = 0.005"), NoiseRedraw::Period(0.005));
    assert_eq!(
        redraw_of("every_steps = 5\nrestart_at_redraw = false"),
        NoiseRedraw::Steps {
            every: 5,
            restart: false
        }
    );
    // Both numbers: `redraw` says which counts.
    let both = "period = 0.005\nevery_steps = 5";
    assert_eq!(
        redraw_of(&format!("{both}\nredraw = \"period\"")),
        NoiseRedraw::Period(0.005)
    );
    assert_eq!(
        redraw_of(&format!("{both}\nredraw = \"steps\"")),
        NoiseRedraw::Steps {
            every: 5,
            restart: true
        }
    );
    assert_eq!(redraw_of("redraw = \"period\""), NoiseRedraw::Period(0.01));
    assert_eq!(noise_of("enabled = false"), Ok(None));
}

#[test]
fn bad_noise_redraws_are_named() {
    let err = |s: &str| noise_of(s).expect_err(s);
    // Checks after parsing name the line of the field they reject.
    let e = err("period = 0.005\nevery_steps = 5");
    assert!(
        e.starts_with("t.toml:7:") && e.contains("both `period` and `every_steps`"),
        "{e}"
    );
    let e = err("every_steps = 0");
    assert!(
        e.starts_with("t.toml:6:1: field `noise.every_steps`: must be ≥ 1"),
        "{e}"
    );
    let e = err("redraw = \"period\"\nperiod = -1.0");
    assert!(
        e.starts_with("t.toml:7:1: field `noise.period`: must be finite and > 0"),
        "{e}"
    );
    // A value from the command line is named by its key.
    let e = Scenario::from_text(
        "t.toml",
        "[scenario]\nname = \"t\"\nduration = 0.1\n[noise]\nredraw = \"period\"\nperiod = 0.01\n",
        None,
        &["noise.period=-1.0".to_string()],
        None,
    )
    .map(|_| ())
    .expect_err("negative period")
    .to_string();
    assert!(
        e.starts_with("--set noise.period: must be finite and > 0"),
        "{e}"
    );
    // Problems the deserialiser finds carry the line (the [noise] section starts on 5).
    let e = err("redraw = \"stepz\"");
    assert!(e.starts_with("t.toml:6:") && e.contains("stepz"), "{e}");
    let e = err("amplitude = 0.5\nevery_steps = 2.5");
    assert!(
        e.starts_with("t.toml:7:") && e.contains("every_steps"),
        "{e}"
    );
}

fn with_sets(sets: &[&str]) -> Result<Scenario, String> {
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
    Scenario::from_text(
        "t.toml",
        "[scenario]\nname = \"t\"\nduration = 0.1\n",
        None,
        &sets,
        None,
    )
    .map_err(|e| e.to_string())
}

#[test]
fn overrides_add_scenario_keys_the_file_does_not_write() {
    // A whole section the file lacks, and an optional field.
    let s = with_sets(&[
        "solver.h_max=0.0005",
        "solver.rtol=1e-8",
        "output.max_trace_mib=64",
    ])
    .expect("valid overrides");
    assert_eq!(s.run.ode.h_max, 0.0005);
    assert!(matches!(s.run.ode.rtol, crate::ode::Tolerance::Scalar(x) if x == 1e-8));
    assert_eq!(s.run.max_trace_mib, 64.0);
    // A [noise] section made for an override stays off unless switched on.
    assert!(with_sets(&["noise.seed=7"]).expect("valid").noise.is_none());
    let on = with_sets(&["noise.seed=7", "noise.enabled=true"]).expect("valid");
    assert_eq!(on.noise.map(|n| n.seed), Some(7));
    // A misspelt key is named by the override that brought it, with the fields there are.
    let e = with_sets(&["solver.rtoll=1e-8"]).expect_err("misspelt");
    assert!(
        e.starts_with("--set solver.rtoll=1e-8: unknown field `rtoll`") && e.contains("`rtol`"),
        "{e}"
    );
    let e = with_sets(&["solver.rtol[0]=1"]).expect_err("array index");
    assert!(e.contains("not arrays"), "{e}");
    // Values the solver cannot use are refused at load, by their key.
    for (set, want) in [
        ("solver.h_max=-1", "--set solver.h_max: must be > 0"),
        (
            "solver.rtol=nan",
            "--set solver.rtol: must be finite and ≥ 0",
        ),
        ("solver.max_steps=0", "--set solver.max_steps: must be ≥ 1"),
        (
            "output.max_trace_mib=0",
            "--set output.max_trace_mib: must be > 0",
        ),
    ] {
        let e = with_sets(&[set]).expect_err(set);
        assert!(e.starts_with(want), "{set}: {e}");
    }
}

/// The error of loading `text` as `t.toml` with the overrides `sets`.
fn load_err(text: &str, sets: &[&str]) -> SimError {
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
    Scenario::from_text("t.toml", text, None, &sets, None)
        .map(|_| ())
        .expect_err("a bad scenario")
}

/// The scenario error inside `e`.
fn scenario_error(e: SimError) -> ScenarioError {
    match e {
        SimError::Scenario(s) => *s,
        other => panic!("not a scenario error: {other}"),
    }
}

const HEAD: &str = "[scenario]\nname = \"t\"\nduration = 0.1\n";

#[test]
fn a_file_that_does_not_parse_is_a_model_error_with_its_line_and_field() {
    // A syntax error: the file and the line.
    let SimError::Model(e) = load_err("[scenario]\nname = \"t\"\nduration = \n", &[]) else {
        panic!("a syntax error is the file's ModelError");
    };
    assert_eq!((e.file.as_str(), e.problems[0].line), ("t.toml", Some(3)));
    // An unknown key: its line and its field.
    let SimError::Model(e) = load_err(&format!("{HEAD}speed = 2.0\n"), &[]) else {
        panic!("an unknown key is the file's ModelError");
    };
    assert_eq!(e.problems[0].line, Some(4), "{e}");
    assert!(
        e.problems[0].message.contains("unknown field `speed`"),
        "{e}"
    );
}

#[test]
fn bad_overrides_are_typed_with_the_override_and_the_cause() {
    let scenario = scenario_error;
    // No `=`.
    assert_eq!(
        scenario(load_err(HEAD, &["noise.period"])),
        ScenarioError::SetWithoutValue {
            set: "noise.period".into()
        }
    );
    // An unknown scenario key: the override, with the deserialiser's error as the source,
    // whose words the message keeps.
    let e = load_err(HEAD, &["solver.rtoll=1e-8"]);
    let msg = e.to_string();
    let ScenarioError::SetValue { set, source } = scenario(e) else {
        panic!("an unknown key through --set is SetValue");
    };
    assert_eq!(set, "solver.rtoll=1e-8");
    assert!(
        source.to_string().contains("unknown field `rtoll`"),
        "{source}"
    );
    assert!(
        msg.starts_with("--set solver.rtoll=1e-8: unknown field `rtoll`") && !msg.contains('\n'),
        "{msg}"
    );
    // A selector in a scenario key; a model key whose path does not exist.
    assert_eq!(
        scenario(load_err(HEAD, &["solver.rtol[0]=1"])),
        ScenarioError::SetPath {
            set: "solver.rtol[0]=1".into(),
            problem: KeyError::ScenarioArray {
                path: "solver.rtol[0]".into()
            }
        }
    );
    let e = scenario(load_err(HEAD, &["mtu[999].f_max=1"]));
    assert!(
        matches!(&e, ScenarioError::ModelOverride { key, problem: KeyError::IndexOutOfRange { path, .. } }
            if key == "mtu[999].f_max" && path == "mtu[999]"),
        "{e:?}"
    );
    assert_eq!(
        check_key("mtu[An_Ex_l.f_max"),
        Err(KeyError::Unclosed {
            key: "mtu[An_Ex_l.f_max".into()
        })
    );
}

#[test]
fn values_out_of_range_are_typed_with_their_field_and_place() {
    let value = |e: SimError| match scenario_error(e) {
        ScenarioError::Value { at, problem } => (at, problem),
        other => panic!("not a value error: {other}"),
    };
    // Non-finite, from the command line: named by the key.
    let (at, problem) = value(load_err(HEAD, &["solver.rtol=nan"]));
    assert_eq!(
        at,
        FieldAt {
            field: "solver.rtol".into(),
            given: Given::Set
        }
    );
    assert!(matches!(problem, ValueProblem::NotFiniteAndNonNegative(x) if x.is_nan()));
    // Non-finite, in the file: its line and column.
    let text = format!("{HEAD}\n[noise]\nredraw = \"period\"\nperiod = inf\n");
    let (at, problem) = value(load_err(&text, &[]));
    assert_eq!(
        at.given,
        Given::File {
            file: "t.toml".into(),
            line: Some(7),
            column: Some(1)
        }
    );
    assert_eq!(
        (at.field.as_str(), problem),
        (
            "noise.period",
            ValueProblem::NotFiniteAndPositive(f64::INFINITY)
        )
    );
    assert_eq!(
        value(load_err(&format!("{HEAD}[solver]\nmax_steps = 0\n"), &[])).1,
        ValueProblem::Zero
    );
}

#[test]
fn unknown_scenarios_and_run_options_are_typed() {
    let e = Scenario::load("no-such-scenario", &[], None)
        .map(|_| ())
        .expect_err("unknown");
    assert!(e.to_string().contains("stance, noise"), "{e}");
    assert_eq!(
        scenario_error(e),
        ScenarioError::Unknown {
            name: "no-such-scenario".into()
        }
    );
    let sc = Scenario::from_text("t.toml", HEAD, None, &[], None).expect("loads");
    let mut bad = sc.clone();
    bad.run.rate_hz = f64::INFINITY;
    let e = bad.simulate(&mut |_| {}).map(|_| ()).expect_err("rate");
    assert_eq!(
        scenario_error(e),
        ScenarioError::RunOption {
            what: "output rate",
            problem: ValueProblem::NotFiniteAndPositive(f64::INFINITY)
        }
    );
    let mut bad = sc;
    bad.run.record = vec!["q.*".into(), "zz*".into()];
    let e = bad.simulate(&mut |_| {}).map(|_| ()).expect_err("pattern");
    assert_eq!(
        scenario_error(e),
        ScenarioError::NoChannel {
            pattern: "zz*".into()
        }
    );
}

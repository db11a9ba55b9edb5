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

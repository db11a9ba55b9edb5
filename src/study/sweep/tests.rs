//! The sweep's own tests: grids, points, shards and the refusals.

use super::*;

fn grid(text: &str) -> Result<Grid, ModelError> {
    Grid::from_source(&ModelSource::new("grid.toml", text), None)
}

#[test]
fn points_follow_nested_loops_first_parameter_slowest() {
    let g = grid(
        "[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a\"\nvalues = [1, 2]\n\
         [[param]]\nkey = \"b\"\nvalues = [10, 20, 30]\n",
    )
    .expect("valid");
    assert_eq!(g.len(), 6);
    let p: Vec<Vec<Value>> = (1..=6).map(|r| g.point(r)).collect();
    let ints = |v: &[Value]| -> Vec<i64> { v.iter().filter_map(Value::as_integer).collect() };
    assert_eq!(ints(&p[0]), [1, 10]);
    assert_eq!(ints(&p[2]), [1, 30]);
    assert_eq!(ints(&p[3]), [2, 10]);
    assert_eq!(ints(&p[5]), [2, 30]);
    assert_eq!(g.sets_of(5), ["a=2", "b=20"]);
}

#[test]
fn the_example_grid_loads_with_four_runs() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps/stance-gains.toml");
    let g = Grid::load(&path).expect("the example grid is valid");
    assert_eq!((g.len(), g.scenario.as_str()), (4, "stance"));
    assert_eq!(
        g.sets_of(2),
        ["controller.tip.g_hp=-300.0", "muscle_model.varpi_opt=7.22"]
    );
}

/// Every grid shipped in `scenarios/sweeps/` loads, and its first run's scenario (with the
/// grid's and the point's overrides) loads too: a key a grid names must exist.
#[test]
fn every_shipped_grid_and_its_first_run_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("scenarios/sweeps") {
        let path = e.expect("entry").path();
        if path.extension().and_then(|x| x.to_str()) != Some("toml") {
            continue;
        }
        let g = Grid::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!g.is_empty(), "{}", path.display());
        let scenarios = match &g.figure {
            Some(f) => figure_scenarios(f).expect("a figure").to_vec(),
            None => vec![g.scenario.as_str()],
        };
        for sc in scenarios {
            Scenario::load(sc, &g.sets_of(1), None)
                .unwrap_or_else(|e| panic!("{}, run 1, {sc}: {e}", path.display()));
        }
        n += 1;
    }
    assert!(n >= 4, "{n} grids");
}

#[test]
fn shards_partition_the_runs_in_order() {
    for n in 0..12 {
        for c in 1..6 {
            let mut next = 1;
            for i in 1..=c {
                let r = Shard { index: i, count: c }.runs(n);
                assert_eq!(r.start, next, "n {n}, shard {i}/{c}");
                next = r.end;
            }
            assert_eq!(next, n + 1);
        }
    }
}

#[test]
fn shard_strings_are_checked() {
    assert_eq!("2/3".parse(), Ok(Shard { index: 2, count: 3 }));
    for bad in ["3/2", "0/0", "0/2", "1", "a/b", "-1/2", "1/2/3"] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
}

#[test]
fn bad_grids_name_the_line_and_field() {
    let e = grid("[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a\"\nvalues = []\n")
        .expect_err("no values");
    assert!(
        e.to_string().starts_with("grid.toml:5:") && e.to_string().contains("param[0].values"),
        "{e}"
    );
    let e = grid("[sweep]\nscenario = \"stance\"\nduration = -1.0\n").expect_err("duration");
    assert!(e.to_string().contains("grid.toml:3:"), "{e}");
    let e = grid("[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a[\"\nvalues = [1]\n")
        .expect_err("key");
    assert!(e.to_string().contains("param[0].key"), "{e}");
    let e = grid("[sweep]\nscenario = \"no-such-scenario\"\n").expect_err("scenario");
    assert!(
        e.to_string().starts_with("grid.toml:2:") && e.to_string().contains("sweep.scenario"),
        "{e}"
    );
}

#[test]
fn a_figure_grid_names_a_figure_and_no_model() {
    let g = grid("[sweep]\nfigure = \"fig7\"\n[[param]]\nkey = \"a\"\nvalues = [1, 2]\n")
        .expect("figure grid");
    assert_eq!(g.figure.as_deref(), Some("fig7"));
    assert_eq!((g.len(), g.scenario.as_str()), (2, "fig7"));
    assert_eq!(g.claim_keys().len(), 15);
    assert!(g.claim_keys().iter().all(|k| k.starts_with("fig7.")));
    for (text, field) in [
        ("[sweep]\nfigure = \"fig9\"\n", "sweep.figure"),
        (
            "[sweep]\nfigure = \"fig5\"\nscenario = \"stance\"\n",
            "sweep.figure",
        ),
        ("[sweep]\nduration = 1.0\n", "sweep.scenario"),
        (
            "[sweep]\nfigure = \"fig5\"\nmodel = \"body.toml\"\n",
            "sweep.model",
        ),
    ] {
        let e = grid(text).expect_err(text).to_string();
        assert!(e.contains(field), "{text}: {e}");
    }
}

#[test]
fn linked_keys_take_each_value_together() {
    let g = grid(
        "[sweep]\nscenario = \"stance\"\n[[param]]\nkeys = [\"a\", \"b\"]\nvalues = [1, 2]\n\
         [[param]]\nkey = \"c\"\nvalues = [10, 20]\n",
    )
    .expect("valid");
    assert_eq!(g.len(), 4);
    assert_eq!(g.params[0].name(), "a & b");
    assert_eq!(g.sets_of(3), ["a=2", "b=2", "c=10"]);
    let csv = g.to_csv(&[]).expect("csv");
    assert!(csv.starts_with("run,a & b,c,"), "{csv}");
    for (text, want) in [
        ("key = \"a\"\nkeys = [\"b\"]", "not both"),
        ("keys = []", "list at least one key"),
        ("values = [3]", "missing field `key`"),
        ("keys = [\"a\", \"a\"]", "swept already by param[0]"),
    ] {
        let text = format!("[sweep]\nscenario = \"stance\"\n[[param]]\n{text}\nvalues = [1]\n");
        let text = text.replace("\nvalues = [3]\nvalues = [1]", "\nvalues = [3]");
        let e = grid(&text).expect_err(want).to_string();
        assert!(e.contains(want) && e.contains("param[0]"), "{want}: {e}");
    }
    let e = grid(
        "[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a\"\nvalues = [1]\n\
         [[param]]\nkeys = [\"b\", \"a\"]\nvalues = [1]\n",
    )
    .expect_err("repeated across parameters")
    .to_string();
    assert!(e.contains("`a` is swept already by param[0]"), "{e}");
}

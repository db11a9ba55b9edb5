use super::*;

fn metrics(pairs: &[(&str, f64)]) -> Metrics {
    let mut m = Metrics::default();
    for (k, v) in pairs {
        m.put(*k, *v);
    }
    m
}

#[test]
fn expected_failures_are_checked_both_ways() {
    let claim = |key: &str, holds: bool| Claim {
        key: key.to_string(),
        text: String::new(),
        measured: String::new(),
        holds,
    };
    let expected = expected_failures_from_toml(
        "t.toml",
        "[expected_failures]\n\"fig5.stance.pelvis\" = \"settles 5.07 cm forward\"\n",
    )
    .expect("parses");
    assert_eq!(expected.len(), 1);
    let ok = [
        claim("fig5.stance.pelvis", false),
        claim("fig5.stance.stands", true),
    ];
    assert!(against_expectation(&ok, &expected).is_empty());
    // A listed claim that starts to hold, an unlisted one that fails, a key that is none.
    let both = [
        claim("fig5.stance.pelvis", true),
        claim("fig5.stance.stands", false),
    ];
    let d = against_expectation(&both, &expected);
    assert_eq!(d.len(), 2, "{d:?}");
    assert!(d[0].contains("holds but is listed") && d[1].contains("fails but is not listed"));
    let none = against_expectation(&[claim("fig6.noise.stands", true)], &expected);
    assert!(
        none.len() == 1 && none[0].contains("no such claim"),
        "{none:?}"
    );
    assert!(
        expected_failures_from_toml("t.toml", "[claims]\n")
            .expect("no table")
            .is_empty()
    );
    let bad = expected_failures_from_toml("t.toml", "[expected_failures]\n\"a.b\" = 1\n");
    assert!(
        bad.as_ref().is_err_and(|e| e.to_string()
            == "t.toml:2: [expected_failures]: `a.b` needs its reason as a string"),
        "{bad:?}"
    );
    assert!(expected_failures().is_ok());
}

#[test]
fn the_compiled_in_paper_toml_has_every_bound() {
    let l = Limits::paper().expect("paper.toml [claims]");
    assert_eq!(l.stand_s, 30.0);
    assert_eq!(l.pelvis_drift_max_m, 0.05);
    assert_eq!(l.freq_main_hz, (0.2, 0.6));
    assert_eq!(l.noise_tau_err_rms_ratio, (2.0, 10.0));
    assert_eq!(l.squat_hip_x_drift_max_m, 0.03);
}

#[test]
fn a_missing_or_malformed_bound_is_named() {
    // A missing key is placed at its table, a malformed one at its own line.
    let e = Limits::from_toml("t.toml", "\n[claims]\nstand_s = 30.0\n").expect_err("incomplete");
    assert_eq!(
        e.to_string(),
        "t.toml:2: [claims]: `pelvis_drift_max_m` is missing or not a number"
    );
    let text = PAPER_TOML.replace("freq_main_hz = [0.2, 0.6]", "freq_main_hz = 0.4");
    let line = text
        .lines()
        .position(|l| l.starts_with("freq_main_hz = 0.4"))
        .map(|i| i + 1);
    let e = Limits::from_toml(PAPER_ORIGIN, &text).expect_err("not a pair");
    assert_eq!(
        e,
        ClaimsError::Bound {
            file: PAPER_ORIGIN.into(),
            line,
            key: "freq_main_hz".into(),
            pair: true
        }
    );
    assert!(e.to_string().contains("golden/paper.toml:"), "{e}");
    assert!(matches!(
        Limits::from_toml("t.toml", "x = 1"),
        Err(ClaimsError::NoTable {
            table: "claims",
            ..
        })
    ));
    let e = Limits::from_toml("t.toml", "[claims").expect_err("not TOML");
    assert!(
        crate::sim::chain_message(&e).starts_with("t.toml: not TOML: "),
        "{e}"
    );
}

/// Stance metrics that meet every claim; each claim then fails when its metric alone is
/// moved past its bound, and only that claim.
#[test]
fn each_stance_claim_turns_on_its_own_metric() {
    let lim = Limits::paper().expect("bounds");
    let good = [
        ("stood_s", 30.0),
        ("pelvis_drift_max_m", 0.04),
        ("contact_slide_max_m", 0.001),
        ("freq_main_hz", 0.37),
        ("sway_hp_fe_deg", 1.0),
        ("sway_kn_fe_deg", 0.4),
        ("sway_an_fe_deg", 0.4),
        ("corr_kn_an", 0.9),
        ("corr_hp_an", -0.9),
    ];
    let all = claims_of("fig5", &metrics(&good), &lim);
    assert_eq!(all.len(), 7);
    assert!(all.iter().all(|c| c.holds), "{all:?}");
    for (k, bad, claim) in [
        ("pelvis_drift_max_m", 0.06, "fig5.stance.pelvis"),
        ("contact_slide_max_m", 0.02, "fig5.stance.contacts"),
        ("freq_main_hz", 0.7, "fig5.stance.frequency"),
        ("sway_kn_fe_deg", 1.5, "fig5.stance.hp_sway_largest"),
        ("corr_kn_an", -0.1, "fig5.stance.kn_an_in_phase"),
        ("corr_hp_an", 0.1, "fig5.stance.hp_anti_phase"),
        ("freq_main_hz", f64::NAN, "fig5.stance.frequency"),
    ] {
        let moved: Vec<(&str, f64)> = good
            .iter()
            .map(|&(n, v)| (n, if n == k { bad } else { v }))
            .collect();
        let failing: Vec<String> = claims_of("fig5", &metrics(&moved), &lim)
            .into_iter()
            .filter(|c| !c.holds)
            .map(|c| c.key)
            .collect();
        assert_eq!(failing, [claim], "{k} = {bad}");
    }
    // A run that ended early holds none of its claims, and says when it ended.
    let ended: Vec<(&str, f64)> = good
        .iter()
        .map(|&(n, v)| (n, if n == "stood_s" { 12.5 } else { v }))
        .collect();
    let all = claims_of("fig5", &metrics(&ended), &lim);
    assert!(all.iter().all(|c| !c.holds), "{all:?}");
    assert!(
        all[1..]
            .iter()
            .all(|c| c.measured.ends_with("(its run ended at 12.50 s)")),
        "{all:?}"
    );
}

#[test]
fn the_noise_ratio_and_the_cocontraction_directions_are_two_sided() {
    let lim = Limits::paper().expect("bounds");
    let noise = |ratio: f64| {
        metrics(&[
            ("stood_s", 30.0),
            ("pelvis_drift_max_m", 0.01),
            ("contact_slide_max_m", 0.0),
            ("hp_angle_rms_diff_deg", 1.0),
            ("tau_err_rms_hp_nm", 0.1 * ratio),
            ("tau_err_rms_hp_nm_unperturbed", 0.1),
        ])
    };
    let ratio_holds = |r: f64| {
        claims_of("fig6", &noise(r), &lim)
            .iter()
            .find(|c| c.key == "fig6.noise.tau_err_ratio")
            .expect("ratio claim")
            .holds
    };
    assert!(ratio_holds(5.0) && ratio_holds(2.0) && ratio_holds(10.0));
    assert!(!ratio_holds(1.5) && !ratio_holds(25.0));

    // ζ^θ = 0.2 must raise, −0.05 lower; swapping them fails all four direction claims.
    let coc = |p02: f64, m005: f64| {
        let mut v = Vec::new();
        for (suf, s) in [("_m005", m005), ("_0", 0.1), ("_p02", p02)] {
            v.push((format!("stood_s{suf}"), 30.0));
            v.push((format!("pelvis_drift_max_m{suf}"), 0.01));
            v.push((format!("contact_slide_max_m{suf}"), 0.0));
            v.push((format!("stim_hp_fx_mean{suf}"), s));
            v.push((format!("stim_hp_ex_mean{suf}"), s));
            v.push((format!("an_fe_mean_deg{suf}"), -6.5));
        }
        let mut m = Metrics::default();
        for (k, x) in v {
            m.put(k, x);
        }
        claims_of("fig7", &m, &lim)
    };
    assert!(coc(0.2, 0.05).iter().all(|c| c.holds));
    let swapped: Vec<String> = coc(0.05, 0.2)
        .into_iter()
        .filter(|c| !c.holds)
        .map(|c| c.key)
        .collect();
    assert_eq!(
        swapped,
        [
            "fig7.zeta_p02.stim_hp_fx",
            "fig7.zeta_p02.stim_hp_ex",
            "fig7.zeta_m005.stim_hp_fx",
            "fig7.zeta_m005.stim_hp_ex"
        ]
    );
}

#[test]
fn the_markdown_counts_the_claims_that_hold() {
    let c = |holds| Claim {
        key: "k".into(),
        text: "t".into(),
        measured: "m".into(),
        holds,
    };
    let md = markdown(&[c(true), c(false), c(true)]);
    assert!(md.contains("2 of 3 hold"), "{md}");
    assert!(md.contains("| t | m | **no** |"), "{md}");
}

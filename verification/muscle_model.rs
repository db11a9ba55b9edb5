//! Verification of the muscle sections of the model file (`synmove::model::muscles`) and of
//! the default model's 36 MTUs (`src/model/dhm_muscles.toml`).

use synmove::model::muscles::MuscleSections;

/// A muscles-only model file (the default model's muscle sections without paths, with
/// l_see0 computed from stated path lengths), for the loader and validation tests.
const DHM_MUSCLES_TOML: &str = include_str!("fixtures/muscles_standalone.toml");
use synmove::model::{ModelError, ModelSource};
use synmove::plant::muscle::{MuscleParameterSet, SdeHill, l_see0_for_length};

fn load(text: &str) -> Result<synmove::plant::muscle::MuscleSet, ModelError> {
    MuscleSections::load(&ModelSource::new("t.toml", text))
}

#[test]
fn default_fragment_has_the_36_mtus_of_model_md() {
    let set = MuscleSections::load_default().expect("embedded fragment is valid");
    assert_eq!(set.len(), 36);
    // The standard set with Haeufle et al. (2014)'s force–length widths and PEE rest length
    // (the default model's `[muscle_model]` overrides; docs/results.md, "Deviations").
    let expected = MuscleParameterSet {
        delta_w_asc: 0.35,
        delta_w_des: 0.35,
        l_pee0_rel: 0.9,
        ..MuscleParameterSet::STANDARD
    };
    assert_eq!(set.set, expected);
    assert_eq!(set.activation.varpi_opt, 4.45);
    assert_eq!(set.activation.nu, 3.0);
    let expect: &[(&str, f64, f64)] = &[
        // docs/model.md's 0.05 m lengthened as its §2 prescribes when passive extensor force
        // dominates the squat (dhm.toml, "Leg extensors").
        ("An_Ex_l", 3000.0, 0.08),
        ("An_Ex_r", 3000.0, 0.08),
        ("An_Fx_r", 3000.0, 0.07),
        ("Kn_Ex_r", 3000.0, 0.09),
        ("Kn_Fx_l", 3000.0, 0.10),
        ("Hp_Fx_l", 3000.0, 0.12),
        ("Hp_AA_Fx_l", 2500.0, 0.10),
        ("Lu_Ex", 2500.0, 0.10),
        ("Lu_AA_Ex", 2500.0, 0.10),
        ("Ce_Fx", 600.0, 0.06),
        ("Ce_AA_Fx", 600.0, 0.06),
        ("Sh_Ex_l", 1000.0, 0.10),
        ("Sh_AA_Ex_r", 1000.0, 0.10),
        ("Eb_Fx_r", 800.0, 0.10),
    ];
    let file = synmove::model::ModelFile::default_dhm().expect("default model");
    for &(name, f_max, l_opt) in expect {
        let m = set.get(name).unwrap_or_else(|| panic!("{name} missing"));
        let spec = file.mtu.iter().find(|s| s.name == name).expect("spec");
        if spec.identified.is_some() {
            // A leg FE MTU identified from strength data: its values are the fit's
            // (verification/strength.rs checks them bit for bit), not the placeholder table's.
            assert!(
                spec.identified.as_ref().is_some_and(|i| !i.rows.is_empty()),
                "{name}"
            );
            continue;
        }
        assert_eq!(m.params.f_max(), f_max, "{name}");
        assert_eq!(m.params.l_ce_opt(), l_opt, "{name}");
    }
    // One flexor and one extensor per muscle-actuated DoF, both sides where bilateral.
    for dof in ["An", "Kn", "Hp", "Hp_AA", "Sh", "Sh_AA", "Eb"] {
        for fx in ["Fx", "Ex"] {
            for side in ["l", "r"] {
                let name = format!("{dof}_{fx}_{side}");
                assert!(set.index_of(&name).is_some(), "{name} missing");
            }
        }
    }
    for dof in ["Lu", "Lu_AA", "Ce", "Ce_AA"] {
        for fx in ["Fx", "Ex"] {
            assert!(set.index_of(&format!("{dof}_{fx}")).is_some());
        }
    }
}

/// The fixture's l_see0 values are the rule applied to the path length written in each
/// value's comment (6 decimals), and with them the static equilibrium at u_ref = 0.1 puts every
/// CE at l_CEopt within docs/model.md's ±1 %.
#[test]
fn fixture_l_see0_values_follow_the_rule_from_the_stated_path_lengths() {
    let set = MuscleSections::load(&ModelSource::new("fixture", DHM_MUSCLES_TOML)).expect("valid");
    let mut seen = 0;
    let mut name = String::new();
    for line in DHM_MUSCLES_TOML.lines() {
        if let Some(rest) = line.strip_prefix("name = ") {
            name = rest.trim_matches('"').to_string();
        }
        let Some(rest) = line.strip_prefix("l_see0 = ") else {
            continue;
        };
        let (value, comment) = rest.split_once('#').expect("every l_see0 states its l_MTU");
        assert!(
            comment.contains("provisional"),
            "{name}: not marked provisional"
        );
        let l_see0: f64 = value.trim().parse().expect("number");
        let l_mtu: f64 = comment
            .split_once("l_MTU = ")
            .and_then(|(_, r)| r.split_whitespace().next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("{name}: no l_MTU in the comment"));
        let mtu = set.get(&name).expect("listed");
        let computed = l_see0_for_length(
            &set.set,
            &set.activation,
            mtu.params.f_max(),
            mtu.params.l_ce_opt(),
            l_mtu,
            0.1,
            1.0,
        )
        .expect("rule applies");
        assert!(
            (computed - l_see0).abs() <= 5e-7,
            "{name}: file {l_see0}, rule {computed}"
        );
        let l_ce = mtu
            .params
            .static_equilibrium(&set.activation, l_mtu, 0.1)
            .expect("equilibrium");
        let rel = l_ce / mtu.params.l_ce_opt();
        assert!((rel - 1.0).abs() <= 0.01, "{name}: l_CE = {rel} l_CEopt");
        seen += 1;
    }
    assert_eq!(seen, 36);
}

/// docs/model.md §2's worked example: an ankle extensor (l_CEopt = 0.05 m) whose l_SEE0 puts it at
/// l_CEopt on a 0.40 m path at the initial 5° of dorsiflexion sits at ≈ 1.18 l_CEopt and pulls
/// ≈ 1.2 kN (0.9 kN passive) at 20° of dorsiflexion (0.06 m moment arm, u = 0.1).
#[test]
fn model_md_ankle_extensor_example_is_reproduced() {
    // The fixture's An_Ex_l has its l_SEE0 fitted to exactly that 0.40 m path.
    let set = MuscleSections::load(&ModelSource::new("fixture", DHM_MUSCLES_TOML)).expect("valid");
    let m = &set.get("An_Ex_l").expect("listed").params;
    let l_mtu = 0.40 + 0.06 * 15f64.to_radians();
    let l_ce = m
        .static_equilibrium(&set.activation, l_mtu, 0.1)
        .expect("equilibrium");
    let a = set.activation.activity(0.1, l_ce, m.l_ce_opt()).a;
    let e = m.elements(l_ce, l_mtu, a).expect("valid");
    println!(
        "An Ex at 20° dorsiflexion: l_CE = {:.3} l_CEopt, F_SEE = {:.0} N, F_PEE = {:.0} N",
        l_ce / m.l_ce_opt(),
        e.f_see,
        e.f_pee
    );
    assert!((l_ce / m.l_ce_opt() - 1.18).abs() < 0.01);
    assert!((e.f_see - 1200.0).abs() < 50.0);
    assert!((e.f_pee - 900.0).abs() < 50.0);
}

#[test]
fn the_2014_set_is_selected_by_name_and_overrides_apply() {
    let text =
        std::fs::read_to_string("verification/fixtures/muscles_haeufle2014.toml").expect("fixture");
    let set = load(&text).expect("valid");
    assert_eq!(set.set, MuscleParameterSet::HAEUFLE2014);
    assert_eq!(set.activation.varpi_opt, 7.22);
    let m = &set.mtus[0].params;
    assert_eq!(m.delta_f_see0(), 568.0);
    let text = text.replace(
        "parameter_set = \"haeufle2014\"",
        "parameter_set = \"haeufle2014\"\ndelta_w_des = 0.5\nsde_hill_parameters = \"current\"",
    );
    let set = load(&text).expect("valid");
    assert_eq!(set.set.delta_w_des, 0.5);
    assert_eq!(set.set.delta_w_asc, 0.35);
    assert_eq!(set.set.sde_hill, SdeHill::Current);
}

fn first_problem(text: &str) -> String {
    load(text).expect_err("invalid").to_string()
}

#[test]
fn non_physical_values_are_reported_with_line_and_field() {
    let base = DHM_MUSCLES_TOML;
    // F_max <= 0 in the fourth MTU.
    let k = base.match_indices("f_max = 3000.0").nth(3).expect("4th").0;
    let text = format!("{}f_max = -1.0{}", &base[..k], &base[k + 14..]);
    let msg = first_problem(&text);
    let line = text[..k].matches('\n').count() + 1;
    assert!(
        msg.starts_with(&format!("t.toml:{line}:1: field `mtu[3].f_max`")),
        "{msg}"
    );
    // Widths, exponents and activation parameters.
    for (add, field) in [
        ("delta_w_des = 0.0", "muscle_model.delta_w_des"),
        ("nu_asc = -3.0", "muscle_model.nu_asc"),
        ("f_ecc = 1.0", "muscle_model.f_ecc"),
        ("r_sde = 1.5", "muscle_model.r_sde"),
        ("l_pee0 = 1.6", "muscle_model.l_pee0"),
        ("delta_u_see_l = 0.1", "muscle_model.delta_u_see_l"),
        ("delta_w_des = 0.4\nl_pee0 = 1.45", "muscle_model.l_pee0"),
    ] {
        let text = base.replace(
            "parameter_set = \"standard\"",
            &format!("parameter_set = \"standard\"\n{add}"),
        );
        let msg = first_problem(&text);
        assert!(msg.contains(&format!("field `{field}`")), "{add}: {msg}");
        assert!(msg.starts_with("t.toml:"), "{msg}");
    }
    for (from, to, field) in [
        ("nu = 3.0", "nu = 0.0", "muscle_model.nu"),
        (
            "varpi_opt = 4.45",
            "varpi_opt = -1.0",
            "muscle_model.varpi_opt",
        ),
        ("a0 = 0.005", "a0 = 1.0", "muscle_model.a0"),
        ("m_h = 11.3", "m_h = 0.0", "muscle_model.m_h"),
        ("l_ce_opt = 0.05", "l_ce_opt = 0.0", "mtu[1].l_ce_opt"),
        ("l_see0 = 0.341931", "l_see0 = -0.3", "mtu[1].l_see0"),
        ("name = \"An_Ex_l\"", "name = \"An_Fx_l\"", "mtu[1].name"),
    ] {
        let text = base.replacen(from, to, 1);
        assert_ne!(text, base, "{from}");
        let msg = first_problem(&text);
        assert!(msg.contains(&format!("field `{field}`")), "{to}: {msg}");
    }
}

#[test]
fn unknown_keys_and_set_names_are_rejected_with_their_line() {
    let text = DHM_MUSCLES_TOML.replacen("f_max = 3000.0", "f_max = 3000.0\nfmax = 1.0", 1);
    let msg = first_problem(&text);
    assert!(msg.contains("fmax") && msg.starts_with("t.toml:"), "{msg}");
    let text = DHM_MUSCLES_TOML.replace("parameter_set = \"standard\"", "parameter_set = \"hill\"");
    let err = load(&text).expect_err("unknown set");
    assert!(err.to_string().contains("hill"), "{err}");
    assert!(err.problems[0].line.is_some(), "{err}");
    let text = DHM_MUSCLES_TOML.replacen("l_see0 = 0.341931", "", 1);
    let msg = first_problem(&text);
    assert!(msg.contains("l_see0"), "{msg}");
}

#[test]
fn curves_figure_has_labelled_panels_for_the_chosen_muscle() {
    use synmove::report::curves::{CurvesError, render_curves_svg, write_curves_svg};
    let set = MuscleSections::load_default().expect("valid");
    let svg = render_curves_svg(&set, Some("Kn_Ex_r")).expect("renders");
    for label in [
        "Kn_Ex_r: F_max = 5731 N",
        "CE length l_CE / l_CEopt [–]",
        "force [N]",
        "[1/s]",
        "SEE elongation l_SEE − l_SEE0 [mm]",
        "stimulation u [–]",
        "activity a_ss [–]",
        "a = 0.5",
        "l_CE = 1.2 l_CEopt",
    ] {
        assert!(svg.contains(label), "missing label {label:?}");
    }
    // Deterministic output.
    assert_eq!(
        svg,
        render_curves_svg(&set, Some("Kn_Ex_r")).expect("renders")
    );
    let err = render_curves_svg(&set, Some("Kn_Ex")).expect_err("unknown");
    assert!(matches!(err, CurvesError::UnknownMuscle { .. }));
    assert!(err.to_string().contains("Kn_Ex_l"), "{err}");
    let dir = std::env::temp_dir().join(format!("synmove-curves-{}", std::process::id()));
    let path = dir.join("curves.svg");
    write_curves_svg(&set, None, &path).expect("written");
    let text = std::fs::read_to_string(&path).expect("read back");
    assert!(text.starts_with("<svg") && text.contains(&set.mtus[0].name));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn curves_command_writes_the_figure_and_reports_bad_input() {
    let exe = env!("CARGO_BIN_EXE_synmove");
    let dir = std::env::temp_dir().join(format!("synmove-curves-cli-{}", std::process::id()));
    let out = dir.join("c.svg");
    let run = std::process::Command::new(exe)
        .args([
            "curves",
            "--model",
            "verification/fixtures/muscles_haeufle2014.toml",
            "-o",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        std::fs::read_to_string(&out)
            .expect("svg")
            .contains("example: F_max = 1420 N")
    );
    let run = std::process::Command::new(exe)
        .args(["curves", "--muscle", "nope", "-o"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("no MTU named `nope`"));
    let _ = std::fs::remove_dir_all(&dir);
}

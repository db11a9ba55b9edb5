//! Tests of the MTU parameters: derived constants, D_max and parameter validation.

use super::*;

fn mtu() -> MtuParams {
    MtuParams::new(MuscleParameterSet::STANDARD, 3000.0, 0.05, 0.34).expect("valid")
}

#[test]
fn derived_constants_match_the_definitions() {
    let m = mtu();
    assert!((m.nu_see() - 2.5).abs() < 1e-15);
    assert!((m.l_see_nll() - 1.0425 * 0.34).abs() < 1e-15);
    assert!((m.k_see_l() - 0.4 * 3000.0 / (0.017 * 0.34)).abs() < 1e-6);
    // F_PEE at (1 + ΔW_des) l_CEopt is F_PEE,rel F_max by construction.
    let (f, _) = m.pee(1.45 * 0.05);
    assert!((f - 2.0 * 3000.0).abs() < 1e-9);
    assert!((m.d_max_base() - 0.3 * 3000.0 * 0.2 / (0.05 * 2.0)).abs() < 1e-9);
}

#[test]
fn d_max_uses_the_chosen_hill_parameters() {
    let base = mtu();
    let e = base.elements(0.055, 0.4, 0.2).expect("valid");
    assert_eq!(e.d_max, base.d_max_base());
    let current = MtuParams::new(
        MuscleParameterSet {
            sde_hill: SdeHill::Current,
            ..MuscleParameterSet::STANDARD
        },
        3000.0,
        0.05,
        0.34,
    )
    .expect("valid");
    let e = current.elements(0.055, 0.4, 0.2).expect("valid");
    let (a_rel, b_rel) = current.hill(0.055, current.isometric(0.055).0, 0.2);
    assert!((e.d_max - 0.3 * 3000.0 * a_rel / (0.05 * b_rel)).abs() < 1e-9);
    assert!(e.d_max < base.d_max_base());
}

#[test]
fn invalid_parameters_are_named() {
    let err = MtuParams::new(MuscleParameterSet::STANDARD, -1.0, 0.05, 0.3).unwrap_err();
    assert_eq!(err.name, "f_max");
    let set = MuscleParameterSet {
        delta_w_des: 0.0,
        ..MuscleParameterSet::STANDARD
    };
    let err = MtuParams::new(set, 1.0, 0.05, 0.3).unwrap_err();
    assert_eq!(err.name, "delta_w_des");
}

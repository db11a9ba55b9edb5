//! The closed loop end to end: the initial state, allocation-freedom of the right-hand side, and
//! the reproduction of Figs. 5–8 against the golden traces and the paper's claims.
//!
//! Every scenario runs once per test binary (`runs()` shares them between the tests), so the
//! figures that are compared are exactly the ones the binaries draw.
//!
//! Golden tolerances: on the machine that blessed them the traces are bit-identical (the
//! simulation is deterministic: fixed step control, seeded noise, no threads). Another CPU may
//! pick other SIMD kernels in faer or libm and differ in the last bits; the integrator's own
//! error (rtol = atol = 1e-6) bounds how far such differences grow over a smooth run. So each
//! column is compared by its RMS difference ≤ 1e-5 × its scale and its maximum difference
//! ≤ 1e-3 × its scale (scale = max |golden value|, at least 1e-3 in the column's unit). The
//! metrics are compared with a relative tolerance of 1e-3. A run that loses stability is
//! chaotic after that point: small differences there grow fast, which these tolerances report.
//! To re-pin on purpose: `SYNMOVE_BLESS=1 cargo test --release --test sim` or
//! `cargo run --release --bin reproduce-figN -- --bless`.

#[path = "alloc_counter.rs"]
mod alloc_counter;
mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use synmove::control::concepts::{ConceptInputs, ConceptKind, MovementConcept};
use synmove::control::{ControlError, ControlLayout};
use synmove::model::ModelFile;
use synmove::ode::{Adams, Integrator, OdeOptions};
use synmove::plant::contact::ContactPhase;
use synmove::sim::metrics::Metrics;
use synmove::sim::trace::Trace;
use synmove::sim::{ClosedLoop, Scenario};
use synmove::study::claims::{Limits, against_expectation, claims, expected_failures};
use synmove::study::paper::{
    FIGURE_SCENARIOS, Figure, ScenarioRun, bless, build_figure, compare_traces, controller_names,
    fig8, run_scenario,
};

#[global_allocator]
static ALLOC: alloc_counter::Counting = alloc_counter::Counting;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden")
}

/// Every scenario the figures run, once each, by name.
fn runs() -> &'static Vec<ScenarioRun> {
    static RUNS: OnceLock<Vec<ScenarioRun>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let mut names: Vec<&str> = FIGURE_SCENARIOS
            .iter()
            .flat_map(|(_, s)| s.iter().copied())
            .collect();
        names.sort_unstable();
        names.dedup();
        names
            .into_iter()
            .map(|n| run_scenario(n, &[], None, &mut |_| {}).expect(n))
            .collect()
    })
}

/// The shared run of scenario `name`.
fn run_of(name: &str) -> &'static ScenarioRun {
    runs()
        .iter()
        .find(|r| r.scenario.name == name)
        .unwrap_or_else(|| panic!("no run of {name}"))
}

/// The four figures, built by the same calls as the `reproduce-figN` binaries
/// (`FIGURE_SCENARIOS`, `build_figure`) from the shared runs (without overrides
/// `figure_sets` passes every run unchanged).
fn figures() -> Vec<Figure> {
    FIGURE_SCENARIOS
        .iter()
        .map(|(fig, names)| {
            let runs: Vec<ScenarioRun> = names.iter().map(|n| run_of(n).clone()).collect();
            build_figure(fig, &runs).expect(fig)
        })
        .collect()
}

#[test]
fn initial_state_rests_on_the_contacts_in_static_equilibrium() {
    let sc = Scenario::load("stance", &[], None).expect("scenario");
    let (mut sys, x0) = ClosedLoop::new(&sc.model, None).expect("loop");
    assert!(
        sys.contacts()
            .iter()
            .all(|c| c.phase == ContactPhase::Stick)
    );
    let mut integ = Adams::new(x0.len(), OdeOptions::paper()).expect("integrator");
    integ.init(&mut sys, 0.0, &x0).expect("init");
    sys.observe(0.0, &x0, integ.history()).expect("observe");
    // The normal springs carry the weight exactly (velocities are zero, feet flat).
    let n: f64 = sys.contact_outputs().iter().map(|o| o.normal).sum();
    let weight = sys.plant.skeleton.total_mass() * 9.81;
    assert!((n - weight).abs() < 1e-9 * weight, "{n} vs {weight}");
    // Every MTU at its static equilibrium: l̇_CE = 0 at rest (to the root finder's precision).
    let l = sys.layout().clone();
    for (k, v) in sys.mtu_values().l_ce_dot.iter().enumerate() {
        assert!(
            v.abs() < 1e-9,
            "{}: l̇_CE = {v}",
            l.name(l.l_ce.start + k).unwrap_or_else(|| "?".into())
        );
    }
    for g in &x0[l.gamma.clone()] {
        assert!((g - 0.1).abs() < 1e-15);
    }
    // The fitted tendons put l_CE at l_CEopt (docs/model.md §2, ±1 %); the MTUs identified
    // from strength data start wherever their static equilibrium puts them.
    let file = synmove::model::ModelFile::default_dhm().expect("default model");
    for (k, m) in sys.plant.muscles.mtus.iter().enumerate() {
        if file.mtu[k].identified.is_some() {
            continue;
        }
        let r = x0[l.l_ce.start + k] / m.params.l_ce_opt();
        assert!((r - 1.0).abs() < 0.01, "{}: l_CE/l_CEopt = {r}", m.name);
    }
}

#[test]
fn the_state_layout_nests_the_controllers_as_ctrl() {
    let sc = Scenario::load("stance", &[], None).expect("scenario");
    let (sys, x0) = ClosedLoop::new(&sc.model, None).expect("loop");
    let (l, c) = (sys.layout(), sys.controller.state_layout());
    assert_eq!(l.len(), x0.len());
    let blocks = [
        ("q", l.q.clone()),
        ("qd", l.qd.clone()),
        ("l_ce", l.l_ce.clone()),
        ("gamma", l.gamma.clone()),
        ("ctrl", l.ctrl.clone()),
    ];
    assert_eq!(l.blocks().collect::<Vec<_>>(), blocks);
    assert_eq!(l.nested("ctrl"), Some(&**c));
    let names = l.names();
    for (i, name) in c.names().iter().enumerate() {
        assert_eq!(names[l.ctrl.start + i], format!("ctrl.{name}"));
    }
    for (i, name) in names.iter().enumerate() {
        assert_eq!(l.index(name), Some(i), "{name}");
        let ode_name = synmove::ode::OdeSystem::state_name(&sys, i);
        assert_eq!(ode_name.as_deref(), Some(name.as_str()));
    }
    assert_eq!(
        names[l.qd.start + 1],
        format!("qd.{}", sys.plant.skeleton.joints()[1].name)
    );
}

#[test]
fn closed_loop_right_hand_side_allocates_nothing() {
    // Stance, noise redrawn after every tenth step (the default) and every 10 ms.
    for (name, sets) in [
        ("stance", vec![]),
        ("noise", vec![]),
        ("noise", vec!["noise.redraw=period".to_string()]),
    ] {
        let sc = Scenario::load(name, &sets, None).expect("sc");
        let model: &ModelFile = &sc.model;
        let (mut sys, x0) = ClosedLoop::new(model, sc.noise).expect("loop");
        let mut integ = Adams::new(x0.len(), OdeOptions::paper()).expect("integrator");
        integ.init(&mut sys, 0.0, &x0).expect("init");
        let mut d = vec![0.0; x0.len()];
        sys.derivative(0.0, &x0, &mut d, integ.history())
            .expect("warm-up");
        let ((), n) = alloc_counter::count_allocations(|| {
            for _ in 0..10 {
                sys.derivative(0.0, &x0, &mut d, integ.history())
                    .expect("rhs");
            }
        });
        assert_eq!(n, 0, "allocations in the closed-loop right-hand side");
        let mut y = x0.clone();
        let (r, n) = alloc_counter::count_allocations(|| {
            integ.advance(
                &mut sys,
                0.05,
                synmove::ode::OutputMode::Interpolate,
                &mut y,
            )
        });
        let _ = r.expect("advance");
        assert_eq!(n, 0, "allocations while integrating the closed loop");
    }
}

#[test]
fn plant_derivative_is_the_right_hand_side_with_the_stimulation_held() {
    let sc = Scenario::load("noise", &[], None).expect("scenario");
    let (mut sys, x0) = ClosedLoop::new(&sc.model, sc.noise).expect("loop");
    let mut integ = Adams::new(x0.len(), OdeOptions::paper()).expect("integrator");
    integ.init(&mut sys, 0.0, &x0).expect("init");
    // At the initial state and at one moved off it (a knee flexing at 0.1 rad/s).
    let mut x1 = x0.clone();
    let kn = sys.layout().index("qd.Kn_FE_l").expect("a knee");
    x1[kn] = 0.1;
    for x in [&x0, &x1] {
        let mut full = vec![0.0; x.len()];
        sys.derivative(0.0, x, &mut full, integ.history())
            .expect("rhs");
        let mut plant = vec![f64::NAN; x.len()];
        sys.plant_derivative(0.0, x, &mut plant, integ.history())
            .expect("plant stage");
        // The same stages in the same order: bit for bit.
        assert_eq!(plant, full);
        let ((), n) = alloc_counter::count_allocations(|| {
            sys.plant_derivative(0.0, x, &mut plant, integ.history())
                .expect("plant stage");
        });
        assert_eq!(n, 0, "allocations in the plant stage");
    }
}

#[test]
fn ideal_torques_put_the_concepts_torque_on_its_dofs_and_nothing_else() {
    // Two closed loops at the same state, one with the muscles' τ_MTU on the leg FE DoFs and
    // one with (43)'s τ^des there: M(q) (q̈_ideal − q̈_muscles), with M from the CRBA (an
    // independent computation of the ABA's inertia), is τ^des − τ_MTU on the concept's DoFs
    // and zero on every other DoF (round-off of two O(n) solves against a product with M).
    let muscles = Scenario::load("stance", &[], None).expect("scenario");
    let ideal = Scenario::load(
        "stance",
        &["controller.actuation=ideal-torques".into()],
        None,
    )
    .expect("scenario");
    let (mut a, x0) = ClosedLoop::new(&muscles.model, None).expect("loop");
    let (mut b, _) = ClosedLoop::new(&ideal.model, None).expect("loop");
    let mut integ = Adams::new(x0.len(), OdeOptions::paper()).expect("integrator");
    integ.init(&mut a, 0.0, &x0).expect("init");
    // Off the initial state: a knee flexing, an ankle leaning.
    let mut x = x0.clone();
    let l = a.layout().clone();
    x[l.index("qd.Kn_FE_l").expect("knee")] = 0.1;
    x[l.index("q.An_FE_r").expect("ankle")] -= 0.02;
    let (mut fa, mut fb) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    a.derivative(0.0, &x, &mut fa, integ.history())
        .expect("rhs");
    b.derivative(0.0, &x, &mut fb, integ.history())
        .expect("rhs");
    let (q, qd) = (&x[l.q.clone()], &l.qd);
    let dqdd: Vec<f64> = fb[qd.clone()]
        .iter()
        .zip(&fa[qd.clone()])
        .map(|(p, m)| p - m)
        .collect();
    let mut data = a.plant.data();
    let m = synmove::plant::dynamics::crba(&a.plant.skeleton, &mut data.skel, q).expect("crba");
    let dt = m * nalgebra::DVector::from_column_slice(&dqdd);
    let mut want = vec![0.0; dqdd.len()];
    let owned = b.controller.torque_dofs().to_vec();
    assert_eq!(owned.len(), 6, "the six leg FE DoFs");
    for &d in &owned {
        want[b.actuated()[d]] = b.controller.signals().tau_des[d] - a.tau_mtu()[d];
    }
    // Off the initial state the muscles lag (43): the test has something to see.
    assert!(want.iter().any(|w| w.abs() > 0.1), "{want:?}");
    let scale = want.iter().fold(1.0f64, |s, w| s.max(w.abs()));
    for (i, (got, w)) in dt.iter().zip(&want).enumerate() {
        assert!(
            (got - w).abs() <= 1e-9 * scale,
            "DoF {i}: {got} against {w}"
        );
    }
    // The muscles themselves run as before.
    assert_eq!(fa[l.l_ce.clone()], fb[l.l_ce.clone()]);
    assert_eq!(fa[l.gamma.clone()], fb[l.gamma.clone()]);
}

#[test]
fn the_squats_com_set_point_is_the_com_of_its_nominal_posture() {
    // Two computations of x_COM,0(t): the concept's table (sampled when the concept is built,
    // interpolated linearly in the ramp) against the forward kinematics of the body put
    // directly into the plan's nominal posture at t. Between samples (Δs = 0.01) the linear
    // interpolation is off by at most Δs²/8 · |∂²x/∂s²|; x moves 1.8 cm over the ramp and
    // bends little (|∂²x/∂s²| < 1 mm here), so 1e-6 m bounds it with a margin, and at the
    // samples (stance, the hold) the two agree to round-off.
    let sc = Scenario::load("squat-slow", &[], None).expect("scenario");
    let plan = synmove::study::paper::squat_plan(&sc).expect("plan");
    let (sys, y0) = ClosedLoop::new(&sc.model, None).expect("closed loop");
    let skel = &sys.plant.skeleton;
    let q0 = y0[sys.layout().q.clone()].to_vec();
    let dof = |n: &str| skel.dof_index(n).expect(n);
    let legs = [
        [dof("Hp_FE_l"), dof("Kn_FE_l"), dof("An_FE_l")],
        [dof("Hp_FE_r"), dof("Kn_FE_r"), dof("An_FE_r")],
    ];
    let ankle0 = (-5f64).to_radians();
    let mut data = synmove::plant::skeleton::Data::new(skel);
    let direct = |t: f64, data: &mut synmove::plant::skeleton::Data| {
        let mut q = q0.clone();
        for leg in legs {
            let nom = plan.nominal(t, ankle0);
            for a in 0..3 {
                q[leg[a]] = nom[a];
            }
        }
        synmove::plant::kinematics::forward_kinematics(skel, data, &q).expect("dims");
        let (m, mx) = data
            .o_inertia
            .iter()
            .fold((0.0, 0.0), |(m, mx), i| (m + i.mass, mx + i.mass * i.com.x));
        let ankle = 0.5 * (data.o_m_i[legs[0][2]].pos.x + data.o_m_i[legs[1][2]].pos.x);
        mx / m - ankle
    };
    let stance = direct(0.0, &mut data);
    assert!((sys.x_com_offset(0.0) - stance).abs() < 1e-12);
    assert_eq!(
        sys.x_com_offset(5.0),
        sys.x_com0(),
        "the stance value before t*"
    );
    let mut bottom = 0.0;
    for t in [
        10.37, 11.0, 12.345, 14.99, 15.0, 17.5, 20.0, 21.7, 24.2, 26.0,
    ] {
        let (table, fk) = (sys.x_com_offset(t), direct(t, &mut data));
        assert!((table - fk).abs() < 1e-6, "t = {t}: {table} against {fk}");
        bottom = f64::max(bottom, fk - stance);
    }
    // It moves ahead with the squat (1.8 cm at the slow squat's bottom).
    assert!(bottom > 0.015 && bottom < 0.025, "{bottom}");
    // With `com_setpoint = "fixed"` it stays.
    let fixed = Scenario::load(
        "squat-slow",
        &["controller.squat.com_setpoint=fixed".to_string()],
        None,
    )
    .expect("fixed");
    let (sys, _) = ClosedLoop::new(&fixed.model, None).expect("closed loop");
    assert_eq!(sys.x_com_offset(17.5), sys.x_com0());
}

#[test]
fn the_ankles_torque_demand_in_the_squats_descent_is_beyond_its_muscles() {
    // At rest in stance (l̇_CE = 0, every MTU in steady state) the actual τ_MTU of every
    // torque-controlled DoF lies within the muscles' isometric reach, as it must: each MTU's
    // force a F_max F_isom + F_PEE is then between its u = 0 and u = 1 values. Late in the slow
    // squat's descent (t = 16.2 s, shortly before it fails at 16.27 s; docs/results.md, "What
    // stands and what does not") the law asks the ankle for a dorsiflexing torque beyond what the
    // dorsiflexor, identified from human strength data (F_max 760 N), can give at u = 1; the
    // hip and knee demands stay within reach.
    let reach_at = |name: &str, t: f64| {
        let sc = Scenario::load(name, &[], None).expect("scenario");
        let (mut sys, y0) = ClosedLoop::new(&sc.model, None).expect("closed loop");
        let mut ode = Adams::new(y0.len(), sc.run.ode.clone()).expect("integrator");
        ode.init(&mut sys, 0.0, &y0).expect("init");
        let mut y = y0.clone();
        if t > 0.0 {
            let n = (t * sc.run.rate_hz).round() as usize;
            for i in 1..=n {
                let ti = i as f64 / sc.run.rate_hz;
                let reached = ode
                    .advance(&mut sys, ti, synmove::ode::OutputMode::Interpolate, &mut y)
                    .expect("advances");
                assert!(matches!(reached, synmove::ode::Outcome::Reached { .. }));
            }
        }
        sys.observe(t, &y, ode.history()).expect("observe");
        let mut reach = vec![(0.0, 0.0); sys.actuated().len()];
        sys.torque_reach(&y, &mut reach).expect("reach");
        assert!(sys.torque_reach(&y[1..], &mut reach).is_err());
        let names = sys.controller.layout().dof_names.clone();
        let rows: Vec<(String, f64, f64, (f64, f64))> = sys
            .controller
            .torque_dofs()
            .iter()
            .map(|&d| {
                (
                    names[d].clone(),
                    sys.controller.signals().tau_des[d],
                    sys.tau_mtu()[d],
                    reach[d],
                )
            })
            .collect();
        rows
    };
    for (dof, _, tau, (lo, hi)) in reach_at("stance", 0.0) {
        assert!(
            lo < tau && tau < hi,
            "stance {dof}: τ_MTU {tau} outside [{lo}, {hi}]"
        );
        assert!(hi - lo > 100.0, "stance {dof}: reach [{lo}, {hi}]");
    }
    for (dof, want, _, (lo, hi)) in reach_at("squat-slow", 16.2) {
        if dof.starts_with("An") {
            assert!(want < lo, "{dof}: τ^des {want} within [{lo}, {hi}]");
        } else {
            assert!(
                lo < want && want < hi,
                "{dof}: τ^des {want} outside [{lo}, {hi}]"
            );
        }
    }
}

#[test]
fn recorded_torques_stay_within_the_recorded_reach_while_the_body_stands() {
    // The reach channels against τ_MTU over 10 s of the noise run (stimulations perturbed by
    // ±50 %): every MTU's force lies between its u = 0 and u = 1 isometric values while the
    // CEs move slowly, so τ_MTU stays inside the reach at every sample of every leg FE DoF;
    // the margin is wide (the reach spans > 100 N m, τ_MTU is within ±25 N m).
    let sets = vec![r#"output.record=["tau_mtu.*", "tau_reach_*"]"#.to_string()];
    let mut sc = Scenario::load("noise", &sets, None).expect("scenario");
    assert!(sc.noise.is_some());
    sc.run.duration = 10.0;
    let r = sc.simulate(&mut |_| {}).expect("runs");
    assert!(r.completed(), "{:?}", r.fall);
    let mut checked = 0;
    for dof in [
        "Hp_FE_l", "Kn_FE_l", "An_FE_l", "Hp_FE_r", "Kn_FE_r", "An_FE_r",
    ] {
        let col = |c: &str| r.trace.column(&format!("{c}.{dof}")).expect(c);
        let (tau, lo, hi) = (col("tau_mtu"), col("tau_reach_min"), col("tau_reach_max"));
        assert_eq!(tau.len(), 1001);
        for i in 0..tau.len() {
            assert!(
                lo[i] < tau[i] && tau[i] < hi[i] && hi[i] - lo[i] > 100.0,
                "{dof} at row {i}: τ_MTU {} outside [{}, {}]",
                tau[i],
                lo[i],
                hi[i]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 6 * 1001);
}

#[test]
fn with_ideal_torques_both_squats_stand_and_track_their_ramps() {
    // The squat concept on the skeleton with ideal actuators on the leg FE DoFs: whether the
    // plan itself (45–47 with k doubled) is sound, apart from the muscle layer (docs/cli.md, "Is it
    // the concept or the muscles?"). Stands 30 s, tracks within the paper's RMS claims and
    // keeps the hip within paper.toml's 3 cm of its initial x (measured 2.9 / 2.1 cm; with the
    // COM set-point fixed at its stance value, 4.0 / 3.2 cm). With the identified leg muscles,
    // ideal torques on the knees alone no longer carry the slow squat (it stands 24.1 s;
    // docs/results.md, "What stands and what does not").
    let lim = Limits::paper().expect("paper.toml [claims]");
    {
        let (dofs, tracks) = (None::<&str>, true);
        let mut sets = vec!["controller.actuation=ideal-torques".to_string()];
        sets.extend(dofs.map(|d| format!("controller.ideal_torque_dofs={d}")));
        let go = |n: &str| run_scenario(n, &sets, None, &mut |_| {}).expect(n);
        let (slow, fast) = (go("squat-slow"), go("squat-fast"));
        let (names, mtus) = controller_names(&slow).expect("names");
        let fig = fig8(&slow, &fast, &names, &mtus);
        let all = claims(&fig, &lim);
        assert_eq!(all.len(), 10);
        // Every claim of Fig. 8 with ideal torques on all leg FE DoFs; with them on the knees
        // alone, that both squats stand.
        let failed: Vec<String> = all
            .iter()
            .filter(|c| (tracks || c.key.ends_with(".stands")) && !c.holds)
            .map(|c| format!("{}: {} — {}", c.key, c.text, c.measured))
            .collect();
        assert!(failed.is_empty(), "{dofs:?}:\n{}", failed.join("\n"));
    }
}

#[test]
fn ideal_torque_dofs_must_be_owned_by_a_torque_concept() {
    let load = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
        let sc = Scenario::load("stance", &sets, None).expect("scenario");
        ClosedLoop::new(&sc.model, None)
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    let e = load(&[r#"controller.ideal_torque_dofs=["Kn_FE_l"]"#]).expect_err("no actuation");
    assert!(e.contains("needs controller.actuation"), "{e}");
    let e = load(&[
        "controller.actuation=ideal-torques",
        r#"controller.ideal_torque_dofs=["Sh_FE_l"]"#,
    ])
    .expect_err("not a torque DoF");
    assert!(e.contains("`Sh_FE_l`") && e.contains("Kn_FE_l"), "{e}");
    load(&[
        "controller.actuation=ideal-torques",
        r#"controller.ideal_torque_dofs=["Kn_FE_l", "Kn_FE_r"]"#,
    ])
    .expect("the knees");
}

#[test]
fn event_counts_add_up_to_the_integrators() {
    let short = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
        let mut sc = Scenario::load("noise", &sets, None).expect("scenario");
        sc.run.duration = 0.2;
        sc.run.record = vec!["com_err".into()];
        let r = sc.simulate(&mut |_| {}).expect("runs");
        assert!(r.completed(), "{:?}", r.ending_error());
        let e = r.events;
        assert_eq!(e.contact + e.joint_limit, r.stats.events);
        assert!(e.contact_transitions <= e.contact);
        r
    };
    // The paper's rule: a redraw after every tenth accepted step, each followed by a restart.
    // Ten accepted steps lie between two redraws.
    let r = short(&[]);
    let e = r.events;
    assert_eq!(e.noise, r.stats.step_events);
    assert_eq!(r.stats.time_events, 0);
    assert!(e.noise > 0);
    // A run whose last step is a tenth one ends before that redraw.
    let redraws = |steps: u64| (steps.saturating_sub(1) / 10)..=(steps / 10);
    assert!(
        redraws(r.stats.steps).contains(&e.noise),
        "{} steps, {} redraws",
        r.stats.steps,
        e.noise
    );
    assert_eq!(r.stats.restarts, 1 + e.noise + r.stats.events);
    assert_eq!(e.total(), r.stats.events + r.stats.step_events);
    // Carrying the integrator on through the redraws: only the first start restarts.
    let r = short(&["noise.restart_at_redraw=false"]);
    let e = r.events;
    assert_eq!(e.noise, r.stats.step_events);
    assert!(
        redraws(r.stats.steps).contains(&e.noise),
        "{} steps, {} redraws",
        r.stats.steps,
        e.noise
    );
    assert_eq!(r.stats.restarts, 1 + r.stats.events);
    // docs/model.md's reading: a redraw every 10 ms after the first sample at t = 0.
    let r = short(&["noise.redraw=period"]);
    let e = r.events;
    assert_eq!(e.noise, r.stats.time_events);
    assert_eq!(r.stats.step_events, 0);
    assert_eq!(e.noise, 20);
    assert_eq!(e.total(), r.stats.events + r.stats.time_events);
}

#[test]
fn figures_match_the_golden_traces_and_metrics() {
    let bless_now = std::env::var_os("SYNMOVE_BLESS").is_some();
    let mut problems = Vec::new();
    for fig in figures() {
        if bless_now {
            bless(&golden_dir(), &fig).expect("bless");
            continue;
        }
        let csv = std::fs::read_to_string(golden_dir().join(format!("{}.csv", fig.name)))
            .unwrap_or_else(|e| {
                panic!("golden/{}.csv: {e} (bless with SYNMOVE_BLESS=1)", fig.name)
            });
        let golden = Trace::from_csv(&csv).expect("golden csv");
        for p in compare_traces(&fig.data, &golden, 1e-5, 1e-3, 1e-3) {
            problems.push(format!("{}: {p}", fig.name));
        }
        let gm = Metrics::from_json(
            &std::fs::read_to_string(golden_dir().join(format!("{}-metrics.json", fig.name)))
                .expect("golden metrics"),
        )
        .expect("parse");
        for (k, v) in &fig.metrics.0 {
            let g = gm.get(k).unwrap_or(f64::NAN);
            let ok = (v.is_nan() && g.is_nan()) || (v - g).abs() <= 1e-3 * g.abs().max(1e-6);
            if !ok {
                problems.push(format!("{}: metric {k} = {v}, golden {g}", fig.name));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The paper's claims (`golden/paper.toml`, `[claims]`) on every figure's runs, evaluated by
/// the library as the figure binaries print them ([`synmove::study::claims`]), against the list
/// of those expected to fail (`[expected_failures]`, each with its reason): the test fails on a
/// listed claim that starts to hold as on an unlisted one that fails, and on a listed key that
/// names no claim (docs/results.md, "What stands and what does not", has the mechanisms).
#[test]
fn every_claim_holds_or_is_listed_as_expected_to_fail() {
    let lim = Limits::paper().expect("paper.toml [claims]");
    let expected = expected_failures().expect("paper.toml [expected_failures]");
    let all: Vec<_> = figures().iter().flat_map(|f| claims(f, &lim)).collect();
    assert_eq!(all.len(), 37, "the paper's 37 claims");
    let off = against_expectation(&all, &expected);
    assert!(
        off.is_empty(),
        "claims against their expectation (golden/paper.toml, [expected_failures]):\n{}",
        off.join("\n")
    );
}

/// A run the integrator cannot finish says where the body was at the last accepted step. The
/// failure is provoked: stance with a step budget per output interval (`max_steps`) too small
/// for the solver's start-up (it begins with short steps and doubles them), so it ends in a
/// step-count failure inside the first intervals, before any fall. The message must carry the
/// pelvis drop and the COM error, and they must agree with the trace's last sample.
#[test]
fn an_integration_failure_reports_the_bodys_state() {
    let mut sc = Scenario::load("stance", &[], None).expect("scenario");
    sc.run.duration = 0.2;
    sc.run.ode.max_steps = 12;
    sc.run.record = synmove::study::paper::FIGURE_RECORD
        .iter()
        .map(|s| (*s).to_string())
        .collect();
    let r = sc.simulate(&mut |_| {}).expect("the run starts");
    let Some(synmove::sim::SimError::OdeDuringRun { t, state, .. }) = r.error.clone() else {
        panic!("the run ended otherwise: {:?}", r.ending_error());
    };
    assert!(r.fall.is_none(), "no fall before the failure");
    assert!(
        t >= r.t_end && t < r.t_end + 0.01 + 1e-9,
        "t = {t}, last output {}",
        r.t_end
    );
    let text = state.to_string();
    assert!(
        text.contains("pelvis was") && text.contains("ahead of its set-point"),
        "{text}"
    );
    // The number the sentence prints is the field's, at the sentence's precision.
    let printed: f64 = text
        .split("pelvis was ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .expect("a number after `pelvis was`");
    assert!((printed - state.pelvis_drop).abs() <= 5e-4, "{text}");
    let drop = state.pelvis_drop;
    let z = r.trace.column("pelvis.z").expect("pelvis.z recorded");
    let last_drop = z[0] - z[z.len() - 1];
    // Within 10 ms of quiet stance the pelvis moves well under a millimetre.
    assert!(
        (drop - last_drop).abs() < 1e-3,
        "{drop} vs {last_drop} at the last output"
    );
}

/// Two independent computations of the stance sway: the main frequency of the simulated Hp
/// angle (a DFT of the trace, 10–30 s) and the least-damped sagittal oscillation of the closed
/// loop linearised at t = 15 s (central differences of the right-hand side, each MTU held on its
/// force–velocity branch, eigenvalues by faer). Every linearised oscillation between 0.05 and
/// 1 Hz must decay, as the trace does. With the placeholder leg muscles the least-damped one
/// lay within 5 % of the trace's main frequency (0.36 / 0.37 Hz). With the identified ones the
/// trace's main frequency is a slow 0.12 Hz lean that no linearised oscillation carries (the
/// nearest is the 0.36 Hz sway): expected to disagree, and the test fails when they agree again
/// (docs/results.md, "What stands and what does not").
#[test]
fn the_linearised_stance_sways_at_the_simulated_frequency() {
    use synmove::sim::stability::{BranchHold, linearise_closed_loop, modes};
    let f_sim = figures()[0]
        .metrics
        .get("freq_main_hz")
        .expect("freq_main_hz");
    let (mut sys, ode, y) = common::stance_loop_at(1500);
    let (j, _) =
        linearise_closed_loop(&mut sys, 15.0, &y, ode.history(), 1e-7, BranchHold::AtState)
            .expect("Jacobian");
    let sways: Vec<_> = modes(&j, 60)
        .expect("modes")
        .into_iter()
        .filter(|m| {
            let f = m.angular_frequency / std::f64::consts::TAU;
            (0.05..=1.0).contains(&f)
        })
        .collect();
    let freqs: Vec<f64> = sways
        .iter()
        .map(|m| m.angular_frequency / std::f64::consts::TAU)
        .collect();
    assert!(
        !freqs.iter().any(|f| (f - f_sim).abs() <= 0.05 * f_sim),
        "linearised {freqs:?} Hz now agree with the simulated {f_sim} Hz: update the expectation"
    );
    assert!(
        freqs.iter().any(|f| (f - 0.36).abs() <= 0.05 * 0.36),
        "the 0.36 Hz sway mode: {freqs:?}"
    );
    for m in &sways {
        assert!(m.growth_rate < 0.0, "σ = {} 1/s", m.growth_rate);
    }
}

/// A movement concept of one's own (as `examples/own_concept.rs` writes one): the left
/// shoulder FE angle ramped linearly from `a0` at `t0` to `a1` at `t1` \[rad\], held outside;
/// written here without the library's trajectory code.
#[derive(Debug)]
struct ShoulderRamp {
    dofs: [usize; 1],
    t0: f64,
    t1: f64,
    a0: f64,
    a1: f64,
}

impl MovementConcept for ShoulderRamp {
    fn name(&self) -> &str {
        "shoulder-ramp"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Angle
    }
    fn dofs(&self) -> &[usize] {
        &self.dofs
    }
    fn evaluate(&self, input: &ConceptInputs<'_>, out: &mut [f64]) {
        let t = input.t;
        out[0] = if t <= self.t0 {
            self.a0
        } else if t >= self.t1 {
            self.a1
        } else {
            self.a0 + (t - self.t0) / (self.t1 - self.t0) * (self.a1 - self.a0)
        };
    }
}

fn arm_raise_scenario(sets: &[&str]) -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/arm-raise.toml");
    let mut sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
    sets.push("scenario.duration=3.0".into());
    Scenario::load(path, &sets, None).expect("examples/arm-raise.toml")
}

fn shoulder_ramp(layout: &ControlLayout, dof: &str) -> Result<ShoulderRamp, ControlError> {
    let d = layout
        .dof_index(dof)
        .ok_or_else(|| ControlError::UnknownDof {
            at: "shoulder ramp",
            name: dof.to_string(),
        })?;
    Ok(ShoulderRamp {
        dofs: [d],
        t0: 0.5,
        t1: 2.0,
        a0: 0.0,
        a1: (-10.0f64).to_radians(),
    })
}

#[test]
fn a_concept_of_ones_own_runs_as_the_built_in_concept_it_reimplements() {
    // The same plan twice: the built-in `trajectory` concept named in the scenario, and the
    // test's own ShoulderRamp passed through `simulate_with_concepts`. The two take different
    // roads into the controller (model file → ControllerSpec::concepts, and the closure), so
    // identical traces, bit for bit, show that an own concept is treated exactly as a
    // file's one. The shoulder moving by most of its plan shows the concept acts at all.
    let built_in = arm_raise_scenario(&[
        r#"controller.concepts=["tip", "trajectory"]"#,
        r#"controller.trajectory={ dofs = ["Sh_FE_l"], times = [0.5, 2.0], angles_deg = [[0.0], [-10.0]] }"#,
    ])
    .simulate(&mut |_| {})
    .expect("built-in trajectory");
    let own = arm_raise_scenario(&[r#"controller.concepts=["tip"]"#])
        .simulate_with_concepts(
            |layout| Ok(vec![Box::new(shoulder_ramp(layout, "Sh_FE_l")?)]),
            &mut |_| {},
        )
        .expect("own concept");
    for r in [&built_in, &own] {
        assert!(
            r.fall.is_none() && r.error.is_none(),
            "{:?} {:?}",
            r.fall,
            r.error
        );
        assert!((r.t_end - 3.0).abs() < 1e-12, "t_end {}", r.t_end);
    }
    assert_eq!(built_in.trace.columns, own.trace.columns);
    assert_eq!(built_in.trace.time, own.trace.time);
    let bits = |t: &Trace| t.values.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(bits(&built_in.trace) == bits(&own.trace), "traces differ");
    let sh = own.trace.column("q.Sh_FE_l").expect("q.Sh_FE_l");
    let end = sh.last().copied().unwrap_or(f64::NAN).to_degrees();
    assert!(
        (-11.0..-7.0).contains(&end),
        "shoulder at {end}° for a plan of −10°"
    );
}

#[test]
fn a_concept_of_ones_own_cannot_take_a_dof_the_file_already_gives() {
    let sc = arm_raise_scenario(&[]);
    let e = ClosedLoop::with_concepts(&sc.model, None, |layout| {
        Ok(vec![Box::new(shoulder_ramp(layout, "Kn_FE_l")?)])
    })
    .map(|_| ())
    .expect_err("Kn_FE_l belongs to tip");
    let e = e.to_string();
    assert!(
        e.contains("Kn_FE_l") && e.contains("`tip`") && e.contains("`shoulder-ramp`"),
        "{e}"
    );
    let e = ClosedLoop::with_concepts(&sc.model, None, |layout| {
        Ok(vec![Box::new(shoulder_ramp(layout, "Sh_FE_x")?)])
    })
    .map(|_| ())
    .expect_err("no such DoF")
    .to_string();
    assert!(e.contains("own concepts") && e.contains("`Sh_FE_x`"), "{e}");
}

/// A torque concept that asks for nothing: τ^des = 0 on its DoF.
#[derive(Debug)]
struct ZeroTorque([usize; 1]);

impl MovementConcept for ZeroTorque {
    fn name(&self) -> &str {
        "zero-torque"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Torque
    }
    fn dofs(&self) -> &[usize] {
        &self.0
    }
    fn evaluate(&self, _input: &ConceptInputs<'_>, out: &mut [f64]) {
        out[0] = 0.0;
    }
}

#[test]
fn a_torque_concept_needs_tau_gains_on_its_dofs() {
    // Table 1 gives τ-PID gains to the leg FE DoFs only: a torque concept on a shoulder would
    // feed a τ-controller with p = I = d = 0 and act on nothing, so it is refused by name;
    // with gains in the scenario it is accepted.
    let build = |sets: &[&str]| {
        let sc = arm_raise_scenario(sets);
        ClosedLoop::with_concepts(&sc.model, None, |layout| {
            let d = layout.dof_index("Sh_FE_l").expect("Sh_FE_l");
            Ok(vec![Box::new(ZeroTorque([d]))])
        })
        .map(|_| ())
        .map_err(|e| e.to_string())
    };
    let e = build(&[]).expect_err("no tau gains");
    assert!(
        e.contains("`zero-torque`") && e.contains("controller.dof[Sh_FE_l].tau"),
        "{e}"
    );
    build(&["controller.dof[Sh_FE_l].tau={ p = 1.0, i = 0.0, d = 0.0 }"]).expect("with gains");
}

//! The controller on synthetic data: null-space identities, signs, a bi-articular MTU, the
//! wiring of (14), anti-windup, the τ derivative filter, and allocation-freedom.
//!
//! The synthetic layout has the DHM's shape: 18 muscle-actuated DoFs in 11 joints (two-DoF
//! joints Lu, Ce, Sh, Hp), a flexor/extensor pair per DoF (36 MTUs), and, as the routing gives
//! them, every MTU of a two-DoF joint spans both DoFs: its own arm is 3–7 cm, its arm at the
//! joint's other DoF up to ±8 mm (the off-neutral coupling). Stiffnesses and lengths are drawn
//! from physiological ranges with a seeded generator.

#![allow(clippy::needless_range_loop)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use synmove::control::concepts::{TipConcept, TipConvention, TipLeg, TrajectoryConcept};
use synmove::control::{
    ControlError, ControlInputs, ControlLayout, Controller, ControllerConfig, MovementConcept,
    PidGains, SIGNALS,
};

// ---- allocation counter (per thread, so parallel tests do not disturb each other) ----

struct Counting;
thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(Cell::get)
}

// ---- a synthetic DHM-shaped plant ----

const JOINTS: [(&str, &[&str]); 11] = [
    ("Lu", &["Lu_AA", "Lu_FE"]),
    ("Ce", &["Ce_AA", "Ce_FE"]),
    ("Sh_l", &["Sh_AA_l", "Sh_FE_l"]),
    ("Eb_l", &["Eb_FE_l"]),
    ("Hp_l", &["Hp_AA_l", "Hp_FE_l"]),
    ("Kn_l", &["Kn_FE_l"]),
    ("An_l", &["An_FE_l"]),
    ("Sh_r", &["Sh_AA_r", "Sh_FE_r"]),
    ("Eb_r", &["Eb_FE_r"]),
    ("Hp_r", &["Hp_AA_r", "Hp_FE_r"]),
    ("Kn_r", &["Kn_FE_r"]),
];

/// A synthetic plant state: layout and every input the controller needs.
struct Synthetic {
    layout: ControlLayout,
    r: Vec<f64>,
    df: Vec<f64>,
    ksee: Vec<f64>,
    l_ce: Vec<f64>,
    l_opt: Vec<f64>,
    f: Vec<f64>,
}

/// `biarticular`: add an MTU spanning Hp_FE_l and Kn_FE_l (a hamstring-like MTU: hip
/// extensor, knee flexor), assigned to Hp_FE_l.
fn synthetic(seed: u64, coupling: f64, biarticular: bool) -> Synthetic {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut joints: Vec<(&str, Vec<&str>)> = JOINTS.iter().map(|(j, d)| (*j, d.to_vec())).collect();
    joints.push(("An_r", vec!["An_FE_r"]));
    let dof_names: Vec<String> = joints
        .iter()
        .flat_map(|(_, d)| d.iter().map(|s| (*s).to_string()))
        .collect();
    let idx = |n: &str| dof_names.iter().position(|d| d == n).expect("dof");
    let mut mtu_names = Vec::new();
    let mut mtu_dof = Vec::new();
    let mut spans = Vec::new();
    let mut r = Vec::new();
    for (_, dofs) in &joints {
        let ids: Vec<usize> = dofs.iter().map(|d| idx(d)).collect();
        for (a, d) in dofs.iter().enumerate() {
            for (fx, sign) in [("Fx", -1.0), ("Ex", 1.0)] {
                mtu_names.push(format!("{}_{fx}", d));
                mtu_dof.push(ids[a]);
                spans.push(ids.clone());
                for b in 0..ids.len() {
                    if a == b {
                        r.push(sign * rng.random_range(0.03..0.07));
                    } else {
                        r.push(coupling * rng.random_range(-0.008..0.008));
                    }
                }
            }
        }
    }
    if biarticular {
        mtu_names.push("Hm_l".into());
        mtu_dof.push(idx("Hp_FE_l"));
        spans.push(vec![idx("Hp_FE_l"), idx("Kn_FE_l")]);
        // Hip extensor: lengthens with hip flexion (θ_Hp decreasing) -> R < 0 at Hp;
        // knee flexor: lengthens with knee extension (θ_Kn decreasing) -> R < 0 at Kn.
        r.push(-0.06);
        r.push(-0.03);
    }
    let m = mtu_names.len();
    let mut u = |a: f64, b: f64| -> Vec<f64> { (0..m).map(|_| rng.random_range(a..b)).collect() };
    let df = u(1.5e4, 8e4);
    let ksee = u(5e4, 3e5);
    let l_opt = u(0.05, 0.12);
    let l_ce: Vec<f64> = l_opt.iter().map(|l| l * 1.02).collect();
    let f = u(150.0, 600.0);
    Synthetic {
        layout: ControlLayout {
            dof_names,
            mtu_names,
            mtu_dof,
            mtu_spans: spans,
        },
        r,
        df,
        ksee,
        l_ce,
        l_opt,
        f,
    }
}

struct Sensed {
    states: Vec<f64>,
    theta: Vec<f64>,
    theta_dot: Vec<f64>,
    l_ce_dot: Vec<f64>,
    tau: Vec<f64>,
}

fn sensed(c: &Controller, s: &Synthetic) -> Sensed {
    let n = s.layout.n_dof();
    let m = s.layout.n_mtu();
    // τ_MTU = −Rᵀ f.
    let mut tau = vec![0.0; n];
    for k in 0..m {
        for e in c.pattern().range(k) {
            tau[c.pattern().dof(e)] -= s.r[e] * s.f[k];
        }
    }
    Sensed {
        states: vec![0.0; c.state_layout().len()],
        theta: vec![0.0; n],
        theta_dot: vec![0.0; n],
        l_ce_dot: vec![0.0; m],
        tau,
    }
}

fn inputs<'a>(s: &'a Synthetic, x: &'a Sensed) -> ControlInputs<'a> {
    ControlInputs {
        t: 0.0,
        states: &x.states,
        theta: &x.theta,
        theta_dot: &x.theta_dot,
        theta_tau: &x.theta,
        l_ce: &s.l_ce,
        l_ce_dot: &x.l_ce_dot,
        l_ce_theta: &s.l_ce,
        tau_mtu: &x.tau,
        moment_arms: &s.r,
        moment_arm_derivatives: None,
        f_mtu: &s.f,
        df_mtu_dl_ce: &s.df,
        df_see_dl_see: &s.ksee,
        x_com: 0.04,
        x_ankle_l: 0.0,
        x_ankle_r: 0.0,
    }
}

fn table1_like(s: &Synthetic) -> ControllerConfig {
    let n = s.layout.n_dof();
    let mut cfg = ControllerConfig::new(n, &s.l_opt);
    cfg.theta_lambda = PidGains::uniform(n, 0.5, 1.0, 0.0035);
    cfg.theta = PidGains::uniform(n, 0.5, 1.0, 0.0035);
    cfg.tau = PidGains::uniform(n, 2.0, 30.0, 0.0);
    cfg
}

fn evaluate(c: &mut Controller, s: &Synthetic, x: &Sensed) -> Result<Vec<f64>, ControlError> {
    let mut u = vec![0.0; s.layout.n_mtu()];
    let mut xd = vec![0.0; c.state_layout().len()];
    c.evaluate(&inputs(s, x), &mut u, &mut xd)?;
    Ok(u)
}

fn faer_pinv(j: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let a = faer::Mat::<f64>::from_fn(j.nrows(), j.ncols(), |r, c| j[(r, c)]);
    let p = a.svd().expect("svd").pseudoinverse();
    nalgebra::DMatrix::from_fn(p.nrows(), p.ncols(), |r, c| p[(r, c)])
}

// ---- null space ----

fn check_null_space(s: &Synthetic, label: &str) -> (f64, f64) {
    let mut cfg = table1_like(s);
    cfg.zeta_theta = vec![0.1; s.layout.n_dof()];
    let mut c = Controller::new(&cfg, &s.layout, vec![]).expect("controller");
    let x = sensed(&c, s);
    evaluate(&mut c, s, &x).expect("evaluate");
    let j = c.j_u_theta_dense();
    let cocon = c.compute_co_contraction_basis().expect("basis");
    let e = cocon.basis_dense();
    let p = cocon.pseudo_inverse_dense();
    let (n, m) = (s.layout.n_dof(), s.layout.n_mtu());
    // (35): J† equals the SVD pseudo-inverse and J† J = I.
    let pf = faer_pinv(&j);
    let scale = pf.amax();
    let pinv_err = (&p - &pf).amax() / scale;
    assert!(
        pinv_err < 1e-10,
        "{label}: J† vs SVD, relative {pinv_err:e}"
    );
    let id = &p * &j;
    let id_err = (id - nalgebra::DMatrix::<f64>::identity(n, n)).amax();
    assert!(id_err < 1e-10, "{label}: J† J − I = {id_err:e}");
    // (34): J† e_j = 0, orthonormal basis.
    let pe = (&p * &e).amax();
    assert!(pe <= 1e-12, "{label}: max |J† e_j| = {pe:e}");
    let jt_e = (j.transpose() * &e).amax();
    assert!(jt_e <= 1e-12, "{label}: max |Jᵀ e_j| = {jt_e:e}");
    let gram = e.transpose() * &e;
    let orth = (gram - nalgebra::DMatrix::<f64>::identity(n, n)).amax();
    assert!(orth < 1e-12, "{label}: EᵀE − I = {orth:e}");
    // Support and sign: on DoF j's own MTUs e_j has entries of one sign (positive); any
    // entry elsewhere is small against them (it compensates the coupling arms).
    let mut worst_off = 0.0_f64;
    for dof in 0..n {
        let own: Vec<usize> = (0..m).filter(|&k| s.layout.mtu_dof[k] == dof).collect();
        let min_own = own
            .iter()
            .map(|&k| e[(k, dof)])
            .fold(f64::INFINITY, f64::min);
        assert!(
            min_own > 0.0,
            "{label}: e_{dof} has a non-positive own entry"
        );
        let off = (0..m)
            .filter(|k| !own.contains(k))
            .map(|k| e[(k, dof)].abs())
            .fold(0.0, f64::max);
        worst_off = worst_off.max(off / min_own);
    }
    println!(
        "{label}: |J†e| ≤ {pe:.1e}, |EᵀE − I| = {orth:.1e}, J† vs SVD {pinv_err:.1e}, \
         off-support/own ≤ {worst_off:.3}"
    );
    (pe, worst_off)
}

#[test]
fn null_space_of_uncoupled_joints_lives_on_each_dofs_pair() {
    // Without coupling arms each e_j is exactly supported on DoF j's two MTUs.
    let s = synthetic(1, 0.0, false);
    let (_, off) = check_null_space(&s, "uncoupled");
    assert_eq!(off, 0.0);
}

#[test]
fn null_space_with_coupling_arms_stays_orthonormal_and_one_signed() {
    for seed in 2..8 {
        let s = synthetic(seed, 1.0, false);
        let (_, off) = check_null_space(&s, &format!("coupled seed {seed}"));
        // Coupling arms ≤ 8 mm against own arms ≥ 30 mm: the compensation stays small.
        assert!(off < 0.3, "seed {seed}: {off}");
    }
}

#[test]
fn null_space_with_a_biarticular_mtu() {
    let s = synthetic(9, 1.0, true);
    check_null_space(&s, "bi-articular");
}

#[test]
fn zeta_theta_is_a_null_space_stimulation_and_raises_co_contraction() {
    let s = synthetic(3, 1.0, true);
    let mut cfg = table1_like(&s);
    let hp = s.layout.dof_index("Hp_FE_l").expect("dof");
    cfg.zeta_theta[hp] = 0.2;
    let mut c = Controller::new(&cfg, &s.layout, vec![]).expect("controller");
    let x = sensed(&c, &s);
    evaluate(&mut c, &s, &x).expect("evaluate");
    let coc = c.signals().u_theta_coc.clone();
    let j = c.j_u_theta_dense();
    let dtheta = faer_pinv(&j) * nalgebra::DVector::from_vec(coc.clone());
    assert!(dtheta.amax() < 1e-12, "J† u_coc = {}", dtheta.amax());
    for k in 0..s.layout.n_mtu() {
        if s.layout.mtu_dof[k] == hp {
            assert!(coc[k] > 0.0, "{} not raised", s.layout.mtu_names[k]);
        }
    }
    let norm: f64 = coc.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(
        (norm - 0.2).abs() < 1e-12,
        "‖u_coc‖ = ζ for a unit basis vector: {norm}"
    );
}

#[test]
fn rank_deficiency_is_an_error_naming_the_dof() {
    let s = synthetic(4, 0.0, false);
    let mut cfg = table1_like(&s);
    // Both MTUs of Kn_FE_l with ζ^u = 0: their J^uλ rows vanish, J^uθ loses a column.
    let kn = s.layout.dof_index("Kn_FE_l").expect("dof");
    for k in 0..s.layout.n_mtu() {
        if s.layout.mtu_dof[k] == kn {
            cfg.zeta_u[k] = 0.0;
        }
    }
    cfg.zeta_theta[kn] = 0.1;
    let mut c = Controller::new(&cfg, &s.layout, vec![]).expect("controller");
    let x = sensed(&c, &s);
    let err = evaluate(&mut c, &s, &x).expect_err("rank deficient");
    assert!(
        matches!(&err, ControlError::RankDeficient { dof, .. } if dof == "Kn_FE_l"),
        "{err}"
    );
}

// ---- signs ----

/// For every DoF j and both transformational controllers: θ_j > θ^des_j raises the MTUs
/// with R_jk > 0 (their force gives τ_j = −R_jk f < 0, i.e. drives θ_j down) and lowers those
/// with R_jk < 0.
fn check_signs(s: &Synthetic) {
    let n = s.layout.n_dof();
    for which in ["theta_lambda", "theta"] {
        let mut cfg = ControllerConfig::new(n, &s.l_opt);
        let g = PidGains::uniform(n, 1.0, 0.0, 0.0);
        if which == "theta" {
            cfg.theta = g;
        } else {
            cfg.theta_lambda = g;
        }
        let mut c = Controller::new(&cfg, &s.layout, vec![]).expect("controller");
        let mut x = sensed(&c, s);
        let base = evaluate(&mut c, s, &x).expect("evaluate");
        for j in 0..n {
            x.theta.iter_mut().for_each(|v| *v = 0.0);
            x.theta[j] = 0.02; // θ^des = 0 for every DoF (no concept)
            evaluate(&mut c, s, &x).expect("evaluate");
            let sig = c.signals();
            let contrib = if which == "theta" {
                &sig.u_theta
            } else {
                &sig.u_theta_lambda
            };
            for k in 0..s.layout.n_mtu() {
                let Some(e) = c.pattern().range(k).find(|&e| c.pattern().dof(e) == j) else {
                    assert_eq!(contrib[k], 0.0);
                    continue;
                };
                let rjk = s.r[e];
                let du = sig.u[k] - base[k];
                if rjk != 0.0 {
                    assert_eq!(
                        du.signum(),
                        rjk.signum(),
                        "{which}: DoF {} MTU {}: R = {rjk}, Δu = {du}",
                        s.layout.dof_names[j],
                        s.layout.mtu_names[k]
                    );
                }
            }
        }
    }
}

#[test]
fn a_posture_error_stimulates_the_mtus_that_drive_it_back() {
    check_signs(&synthetic(5, 1.0, false));
    check_signs(&synthetic(6, 1.0, true));
}

// ---- wiring of (14), concepts, states ----

fn tip_for(s: &Synthetic) -> TipConcept {
    let d = |n: &str| s.layout.dof_index(n).expect("dof");
    let leg = |side: &str| TipLeg {
        dofs: [
            d(&format!("Hp_FE_{side}")),
            d(&format!("Kn_FE_{side}")),
            d(&format!("An_FE_{side}")),
        ],
        k: [172.0, 467.0, 784.0],
        nominal: [0.0, 5f64.to_radians(), (-5f64).to_radians()],
    };
    TipConcept::new(
        vec![leg("l"), leg("r")],
        -400.0,
        0.0286,
        TipConvention::Literal,
    )
}

#[test]
fn the_wiring_sums_to_14_and_integrates_the_errors() {
    let s = synthetic(7, 1.0, false);
    let mut cfg = table1_like(&s);
    cfg.tau.d = vec![0.05; s.layout.n_dof()];
    let tip = tip_for(&s);
    let c_dofs = tip.dofs().to_vec();
    let mut c = Controller::new(&cfg, &s.layout, vec![Box::new(tip)]).expect("controller");
    assert_eq!(c.torque_dofs().len(), 6);
    let st = c.state_layout().clone();
    assert_eq!(st.len(), 18 + 18 + 6 + 6);
    assert!(st.index("int_tau.An_FE_r").is_some() && st.index("filter_tau.Hp_FE_l").is_some());
    let blocks = [
        ("int_theta_lambda", st.theta_lambda.clone()),
        ("int_theta", st.theta.clone()),
        ("int_tau", st.tau.clone()),
        ("filter_tau", st.tau_filter.clone()),
    ];
    assert_eq!(st.blocks().collect::<Vec<_>>(), blocks);
    for (i, name) in st.names().iter().enumerate() {
        assert_eq!(st.index(name), Some(i), "{name}");
    }
    let mut x = sensed(&c, &s);
    x.theta[c_dofs[1]] = 0.1;
    for (i, v) in x.states.iter_mut().enumerate() {
        *v = 1e-3 * (i as f64 % 7.0 - 3.0);
    }
    let mut u = vec![0.0; s.layout.n_mtu()];
    let mut xd = vec![0.0; st.len()];
    c.evaluate(&inputs(&s, &x), &mut u, &mut xd)
        .expect("evaluate");
    let sig = c.signals().clone();
    for k in 0..s.layout.n_mtu() {
        let sum = sig.u_theta_lambda[k] + sig.u_theta[k] + sig.u_ref_coc[k] + sig.u_theta_coc[k];
        assert!((sig.u_unclipped[k] - sum).abs() < 1e-15);
        assert_eq!(u[k], sum.clamp(0.0, 1.0));
    }
    for d in 0..s.layout.n_dof() {
        assert!(
            (xd[st.theta_lambda.start + d] - cfg.theta_lambda.i[d] * sig.theta_err[d]).abs()
                < 1e-15
        );
        assert!((xd[st.theta.start + d] - cfg.theta.i[d] * sig.theta_err[d]).abs() < 1e-15);
        if !c_dofs.contains(&d) {
            assert_eq!(sig.theta_des[d], 0.0, "unowned DoFs get θ^des = 0");
            assert_eq!(sig.tau_des[d], 0.0);
        }
    }
    // τ^des of (43) at the left knee and the hip's COM term.
    let kn = c_dofs[1];
    assert!((sig.tau_des[kn] - 467.0 * (0.1 - 5f64.to_radians())).abs() < 1e-12);
    let hp = c_dofs[0];
    assert!((sig.tau_des[hp] - (172.0 * 0.0 - 400.0 * (0.04 - 0.0286))).abs() < 1e-12);
    // J^θτ K_θ = I on the owned block, and (42) with the default servo sign:
    // θ^des_τ = θ + J^θτ τ^PID (`TorqueToAngle::Servo`).
    let nc = c.torque_dofs().len();
    for i in 0..nc {
        for j in 0..nc {
            let p: f64 = (0..nc)
                .map(|k| sig.j_theta_tau[i * nc + k] * sig.k_theta[k * nc + j])
                .sum();
            assert!((p - f64::from(u8::from(i == j))).abs() < 1e-10);
        }
    }
    for (i, &d) in c.torque_dofs().iter().enumerate() {
        let shift: f64 = c
            .torque_dofs()
            .iter()
            .enumerate()
            .map(|(j, &dj)| sig.j_theta_tau[i * nc + j] * sig.tau_pid[dj])
            .sum();
        assert!(
            (sig.theta_des[d] - (x.theta[d] + shift)).abs() < 1e-12,
            "θ^des at DoF {d}"
        );
    }
    // Every named signal exists with its domain's length.
    for (name, dom) in SIGNALS {
        let v = sig.get(name).expect(name);
        let len = match dom {
            synmove::control::SignalDomain::Dof => s.layout.n_dof(),
            synmove::control::SignalDomain::Mtu => s.layout.n_mtu(),
        };
        assert_eq!(v.len(), len, "{name}");
        // The name reaches its own field (by address: several signals share a length).
        let field: &[f64] = match name {
            "tau_des" => &sig.tau_des,
            "tau_err" => &sig.tau_err,
            "tau_pid" => &sig.tau_pid,
            "theta_des" => &sig.theta_des,
            "theta_err" => &sig.theta_err,
            "theta_pid_theta_lambda" => &sig.theta_pid_theta_lambda,
            "theta_pid_theta" => &sig.theta_pid_theta,
            "lambda_theta" => &sig.lambda_theta,
            "u_theta_lambda" => &sig.u_theta_lambda,
            "u_theta" => &sig.u_theta,
            "u_ref_coc" => &sig.u_ref_coc,
            "u_theta_coc" => &sig.u_theta_coc,
            "u_unclipped" => &sig.u_unclipped,
            "u" => &sig.u,
            other => panic!("SIGNALS names `{other}`, which this test does not know"),
        };
        assert!(std::ptr::eq(v, field), "{name} reads another signal");
    }
    assert!(sig.get("no_such_signal").is_none());
    assert!(sig.get_at(SIGNALS.len()).is_none());
}

#[test]
fn j_theta_tau_is_the_inverse_of_the_negative_definite_owned_block() {
    let s = synthetic(8, 1.0, false);
    let cfg = table1_like(&s);
    let mut c = Controller::new(&cfg, &s.layout, vec![Box::new(tip_for(&s))]).expect("c");
    let x = sensed(&c, &s);
    evaluate(&mut c, &s, &x).expect("evaluate");
    let sig = c.signals();
    // K_θ = −Rᵀ ∂f/∂l_CE J^λθ with positive stiffnesses is symmetric negative definite.
    let nc = c.torque_dofs().len();
    let k = nalgebra::DMatrix::from_row_slice(nc, nc, &sig.k_theta);
    assert!((&k - k.transpose()).amax() < 1e-9 * k.amax());
    let eig = k.symmetric_eigen();
    assert!(
        eig.eigenvalues.iter().all(|&l| l < 0.0),
        "{}",
        eig.eigenvalues
    );
}

#[test]
fn the_derivative_filter_starts_at_rest_and_anti_windup_stops_the_integral() {
    let s = synthetic(10, 1.0, false);
    let mut cfg = table1_like(&s);
    let n = s.layout.n_dof();
    cfg.tau.d = vec![0.1; n];
    cfg.theta.integral_limit = vec![0.01; n];
    let mut c = Controller::new(&cfg, &s.layout, vec![Box::new(tip_for(&s))]).expect("c");
    let mut x = sensed(&c, &s);
    let mut x0 = vec![0.0; c.state_layout().len()];
    c.initial_states(&inputs(&s, &x), &mut x0).expect("init");
    x.states = x0;
    let mut u = vec![0.0; s.layout.n_mtu()];
    let mut xd = vec![0.0; x.states.len()];
    c.evaluate(&inputs(&s, &x), &mut u, &mut xd)
        .expect("evaluate");
    let st = c.state_layout().clone();
    for i in st.tau_filter.clone() {
        assert!(xd[i].abs() < 1e-12, "filter at rest: {}", xd[i]);
    }
    // θ-integral at +limit with a positive error: frozen; with a negative error: free.
    let d = 3;
    x.theta[d] = 0.05;
    x.states[st.theta.start + d] = 0.01;
    c.evaluate(&inputs(&s, &x), &mut u, &mut xd)
        .expect("evaluate");
    assert_eq!(xd[st.theta.start + d], 0.0);
    assert!(xd[st.theta_lambda.start + d] > 0.0, "θλ has no limit here");
    x.states[st.theta.start + d] = 0.5; // beyond the limit: its contribution is clamped
    c.evaluate(&inputs(&s, &x), &mut u, &mut xd)
        .expect("evaluate");
    let want = cfg.theta.p[d] * 0.05 + 0.01;
    assert!((c.signals().theta_pid_theta[d] - want).abs() < 1e-15);
    x.theta[d] = -0.05;
    c.evaluate(&inputs(&s, &x), &mut u, &mut xd)
        .expect("evaluate");
    assert!(xd[st.theta.start + d] < 0.0);
}

#[test]
fn a_trajectory_concept_sets_theta_des_and_concepts_may_not_overlap() {
    let s = synthetic(11, 1.0, false);
    let cfg = table1_like(&s);
    let eb = s.layout.dof_index("Eb_FE_l").expect("dof");
    let traj =
        TrajectoryConcept::new(vec![eb], vec![0.0, 1.0], &[vec![0.0], vec![0.5]]).expect("t");
    let mut c = Controller::new(
        &cfg,
        &s.layout,
        vec![Box::new(tip_for(&s)), Box::new(traj.clone())],
    )
    .expect("c");
    let x = sensed(&c, &s);
    let mut inp = inputs(&s, &x);
    inp.t = 0.5;
    let mut u = vec![0.0; s.layout.n_mtu()];
    let mut xd = vec![0.0; x.states.len()];
    c.evaluate(&inp, &mut u, &mut xd).expect("evaluate");
    assert!((c.signals().theta_des[eb] - 0.25).abs() < 1e-15);
    let both: Vec<Box<dyn MovementConcept>> = vec![Box::new(traj.clone()), Box::new(traj)];
    assert!(matches!(
        Controller::new(&cfg, &s.layout, both),
        Err(ControlError::SharedDof { .. })
    ));
}

#[test]
fn configuration_and_layout_errors_name_the_field_entry_and_rule() {
    let s = synthetic(11, 1.0, false);
    let build = |cfg: &ControllerConfig, layout: &ControlLayout| {
        Controller::new(cfg, layout, vec![])
            .map(|_| ())
            .expect_err("refused")
    };
    let mut cfg = table1_like(&s);
    cfg.p_lambda[3] = f64::NAN;
    let e = build(&cfg, &s.layout);
    assert!(
        matches!(
            e,
            ControlError::Value {
                field: "p_lambda",
                index: Some(3),
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("`p_lambda[3]` = NaN: must be finite"),
        "{e}"
    );
    let mut cfg = table1_like(&s);
    cfg.delays.tau.pop();
    let e = build(&cfg, &s.layout).to_string();
    assert!(
        e.contains("`delays.tau` has") && e.contains("(one per DoF)"),
        "{e}"
    );
    let mut layout = s.layout.clone();
    layout.mtu_names[1] = layout.mtu_names[0].clone();
    let e = build(&table1_like(&s), &layout);
    assert!(matches!(&e, ControlError::Duplicate { name, .. } if *name == layout.mtu_names[0]));
    let e = TrajectoryConcept::new(vec![0], vec![0.0, 1.0, 1.0], &vec![vec![0.0]; 3])
        .expect_err("times");
    assert!(e.to_string().contains("time #2 = 1 s"), "{e}");
}

#[test]
fn wrong_input_lengths_are_errors() {
    let s = synthetic(12, 1.0, false);
    let mut c = Controller::new(&table1_like(&s), &s.layout, vec![]).expect("c");
    let x = sensed(&c, &s);
    let mut inp = inputs(&s, &x);
    let short = vec![0.0; 3];
    inp.l_ce_dot = &short;
    let mut u = vec![0.0; s.layout.n_mtu()];
    let mut xd = vec![0.0; x.states.len()];
    let err = c.evaluate(&inp, &mut u, &mut xd).expect_err("short");
    assert!(
        matches!(
            err,
            ControlError::InputLength {
                name: "l_ce_dot",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn evaluation_does_not_allocate() {
    let s = synthetic(13, 1.0, true);
    let mut cfg = table1_like(&s);
    cfg.zeta_theta = vec![0.1; s.layout.n_dof()];
    cfg.tau.d = vec![0.01; s.layout.n_dof()];
    let mut c = Controller::new(&cfg, &s.layout, vec![Box::new(tip_for(&s))]).expect("c");
    let x = sensed(&c, &s);
    let inp = inputs(&s, &x);
    let mut u = vec![0.0; s.layout.n_mtu()];
    let mut xd = vec![0.0; x.states.len()];
    c.evaluate(&inp, &mut u, &mut xd).expect("warm-up");
    let before = allocations();
    for _ in 0..10 {
        c.evaluate(&inp, &mut u, &mut xd).expect("evaluate");
    }
    assert_eq!(allocations() - before, 0, "the evaluation allocated");
}

// ---- the [controller] model-file section ----

use synmove::model::ModelSource;
use synmove::model::controller::ControllerSection;

/// The default model file (whose `[controller]` section these tests edit).
const DHM_CONTROLLER_TOML: &str = synmove::model::DEFAULT_DHM;

#[test]
fn the_default_controller_section_resolves_to_table_1() {
    let spec = ControllerSection::load_default().expect("embedded fragment");
    let s = synthetic(14, 1.0, false);
    let d_sde = vec![0.3; s.layout.n_mtu()];
    let cfg = spec.resolve(&s.layout, &s.l_opt, &d_sde).expect("resolve");
    let d = |n: &str| s.layout.dof_index(n).expect("dof");
    let (hp, kn, an, lu, hpaa) = (
        d("Hp_FE_r"),
        d("Kn_FE_l"),
        d("An_FE_l"),
        d("Lu_FE"),
        d("Hp_AA_l"),
    );
    assert_eq!(
        (
            cfg.theta_lambda.p[hp],
            cfg.theta_lambda.i[hp],
            cfg.theta_lambda.d[hp]
        ),
        (1.5, 1.0, 0.1)
    );
    assert_eq!(
        (cfg.tau.p[an], cfg.tau.i[an], cfg.tau.d[an]),
        (3.0, 50.0, 0.0)
    );
    assert_eq!((cfg.theta.p[kn], cfg.theta.d[kn]), (0.25, 0.0035));
    assert_eq!(
        (cfg.theta.p[lu], cfg.theta.i[lu], cfg.theta.d[lu]),
        (0.1, 0.1, 0.01)
    );
    assert_eq!(
        (cfg.theta_lambda.i[hpaa], cfg.theta_lambda.d[hpaa]),
        (0.0, 0.002)
    );
    for k in 0..s.layout.n_mtu() {
        assert!((cfg.p_lambda[k] * s.l_opt[k] - 1.0).abs() < 1e-15);
        assert_eq!(cfg.zeta_u[k], 0.1);
    }
    assert!(cfg.delays.all_zero() && cfg.zeta_theta.iter().all(|&z| z == 0.0));
    assert!(
        cfg.theta.integral_limit.iter().all(|l| l.is_infinite()),
        "anti-windup off"
    );
    // x_COM,0 comes from the model when the file leaves it out.
    assert!(spec.concepts(&s.layout, None, None).is_err());
    let concepts = spec
        .concepts(&s.layout, Some(0.038), None)
        .expect("concepts");
    assert_eq!(concepts.len(), 1);
    assert_eq!(concepts[0].dofs().len(), 6);
    let mut c = Controller::new(&cfg, &s.layout, concepts).expect("controller");
    let x = sensed(&c, &s);
    evaluate(&mut c, &s, &x).expect("evaluate");
    // The squat variant builds from the same file.
    let squat = DHM_CONTROLLER_TOML.replace("concepts = [\"tip\"]", "concepts = [\"squat\"]");
    let spec =
        ControllerSection::load(&ModelSource::new("squat.toml", squat.clone())).expect("squat");
    // Its COM set-point follows the nominal posture by default, which needs the body's COM.
    let err = spec
        .concepts(&s.layout, Some(0.038), None)
        .expect_err("no COM");
    assert!(err.to_string().contains("com_setpoint"), "{err}");
    // A body whose COM moves 1 mm ahead per degree of ankle dorsiflexion (θ_An < 0).
    let an = s.layout.dof_index("An_FE_l").expect("An_FE_l");
    let mut com = |moved: &[(usize, f64)]| {
        let a = moved
            .iter()
            .find(|(d, _)| *d == an)
            .map_or(0.0, |&(_, x)| x);
        0.038 - 0.001 * a.to_degrees()
    };
    let concepts = spec
        .concepts(&s.layout, Some(0.038), Some(&mut com))
        .expect("concepts");
    assert_eq!(concepts[0].name(), "squat");
    // Stance before t* = 10 s; the bottom (15° more dorsiflexion) from 15 to 20 s.
    assert_eq!(concepts[0].x_com_offset(5.0), Some(0.038));
    let bottom = concepts[0].x_com_offset(17.5).expect("offset");
    assert!((bottom - 0.053).abs() < 1e-12, "{bottom}");
    let fixed = squat.replace("com_setpoint = \"nominal\"", "com_setpoint = \"fixed\"");
    assert_ne!(fixed, squat);
    let spec = ControllerSection::load(&ModelSource::new("fixed.toml", fixed)).expect("fixed");
    let concepts = spec.concepts(&s.layout, Some(0.038), None).expect("fixed");
    assert_eq!(concepts[0].x_com_offset(17.5), Some(0.038));
}

#[test]
fn controller_section_errors_name_the_line_and_field() {
    let bad = DHM_CONTROLLER_TOML.replacen("zeta_u = 0.1", "zeta_u = 0.1\nzeta_uu = 0.2", 1);
    let err = ControllerSection::load(&ModelSource::new("c.toml", bad)).expect_err("unknown key");
    assert!(err.to_string().contains("zeta_uu"), "{err}");
    let bad = DHM_CONTROLLER_TOML.replacen("phase_duration = 5.0", "phase_duration = -5.0", 1);
    let err = ControllerSection::load(&ModelSource::new("c.toml", bad)).expect_err("negative");
    let msg = err.to_string();
    assert!(
        msg.contains("controller.squat.phase_duration") && msg.starts_with("c.toml:"),
        "{msg}"
    );
    let both =
        DHM_CONTROLLER_TOML.replace("concepts = [\"tip\"]", "concepts = [\"tip\", \"squat\"]");
    assert!(ControllerSection::load(&ModelSource::new("c.toml", both)).is_err());
    // A DoF of the layout without gains is an error at resolution.
    let spec = ControllerSection::load_default().expect("default");
    let mut s = synthetic(15, 1.0, false);
    s.layout.dof_names[0] = "Xx_FE".into();
    let err = spec
        .resolve(&s.layout, &s.l_opt, &vec![0.3; s.layout.n_mtu()])
        .expect_err("missing");
    assert!(
        err.to_string().contains("Lu_AA") || err.to_string().contains("Xx_FE"),
        "{err}"
    );
}

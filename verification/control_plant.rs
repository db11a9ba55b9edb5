//! The controller's Jacobians against the plant they stand for: a two-leg test plant built in
//! this file from the routing (`plant::routing`) and the Haeufle MTU (`plant::muscle`).
//!
//! The tree: a fixed pelvis, per leg a hip with AA (about +x) then FE (about +y) through a
//! massless intermediate frame, a knee FE and an ankle FE, the right leg the mirror image
//! (y → −y) of the left. One flexor and one extensor per DoF routed over via points, the hip
//! MTUs spanning both hip DoFs as the routing makes them; optionally a gastrocnemius-like
//! bi-articular MTU per leg (knee flexor and plantarflexor). Tendon slack lengths follow
//! docs/model.md §2: l_CE = l_CEopt in the static equilibrium at the neutral posture with γ = 0.1.
//!
//! What is checked (at a non-neutral posture, where the hip MTUs have cross-arms):
//! J^λθ (18, 74) against a central difference of the re-solved static equilibrium l_CE(θ) at
//! fixed γ; J^uλ (27) against a difference of u(l_CE) at constant steady-state activity; K_θ
//! (85) against a difference of τ_MTU(θ) with quasi-static l_CE at fixed γ, and (86) against the
//! same with the difference equal to the neglected ∂R/∂θ term; left/right symmetry of all
//! Jacobians and of the co-contraction basis; the quasi-static torque change of u_θ^coc.

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, Matrix3, Rotation3, Unit, Vector3};

use synmove::control::{
    ConceptInputs, ConceptKind, ControlInputs, ControlLayout, Controller, ControllerConfig,
    JointStiffness, MovementConcept, PidGains,
};
use synmove::plant::activation::ActivationParams;
use synmove::plant::muscle::{MtuParams, MuscleParameterSet, l_see0_for_length};
use synmove::plant::routing::{PathPoint, Routing, RoutingData, RoutingTopology, TreeFrames};

const U_REF: f64 = 0.1;

/// A torque concept that owns every DoF and asks for zero torque: makes the controller's K_θ
/// block the whole n_θ × n_θ K_θ.
#[derive(Debug)]
struct OwnAll(Vec<usize>);
impl MovementConcept for OwnAll {
    fn name(&self) -> &str {
        "own-all"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Torque
    }
    fn dofs(&self) -> &[usize] {
        &self.0
    }
    fn evaluate(&self, _: &ConceptInputs<'_>, out: &mut [f64]) {
        out.fill(0.0);
    }
}

struct Plant {
    parent: Vec<Option<usize>>,
    axis: Vec<Vector3<f64>>,
    offset: Vec<Vector3<f64>>,
    routing: Routing,
    mtus: Vec<MtuParams>,
    act: ActivationParams,
    layout: ControlLayout,
    /// Mirror of each DoF and MTU, and the DoF's sign under mirroring (−1 for AA).
    dof_mirror: Vec<usize>,
    dof_sign: Vec<f64>,
    mtu_mirror: Vec<usize>,
}

/// Everything the controller reads at one posture, with γ = U_REF in every MTU.
struct State {
    r: Vec<f64>,
    dr: Vec<f64>,
    l_ce: Vec<f64>,
    f: Vec<f64>,
    df: Vec<f64>,
    ksee: Vec<f64>,
    tau: Vec<f64>,
}

fn pt(body: usize, x: f64, y: f64, z: f64) -> PathPoint {
    PathPoint::fixed(body, Vector3::new(x, y, z))
}

impl Plant {
    /// Bodies: 0 pelvis; left 1 hip-AA frame, 2 thigh, 3 shank, 4 foot; right 5–8. q index =
    /// body index; θ index = q − 1.
    fn new(biarticular: bool) -> Self {
        let ex = Vector3::x();
        let ey = Vector3::y();
        let mut parent = vec![None];
        let mut axis = vec![Vector3::zeros()];
        let mut offset = vec![Vector3::zeros()];
        for side in [1.0, -1.0] {
            let p0 = parent.len();
            parent.extend([Some(0), Some(p0), Some(p0 + 1), Some(p0 + 2)]);
            axis.extend([ex, ey, ey, ey]);
            offset.extend([
                Vector3::new(0.0, side * 0.085, -0.057),
                Vector3::zeros(),
                Vector3::new(0.0, 0.0, -0.4244),
                Vector3::new(0.0, 0.0, -0.4426),
            ]);
        }
        let mut dof_names = Vec::new();
        for s in ["l", "r"] {
            for d in ["Hp_AA", "Hp_FE", "Kn_FE", "An_FE"] {
                dof_names.push(format!("{d}_{s}"));
            }
        }
        // Left paths (body indices 0..4), mirrored for the right. (name, DoF, points, F_max,
        // l_CEopt as a fraction of the neutral path length).
        type Spec = (&'static str, usize, Vec<PathPoint>, f64, f64);
        let left = |b: usize, s: f64| -> Vec<Spec> {
            let (h, t, sh, f) = (b, b + 1, b + 2, b + 3);
            let _ = h;
            let mut v: Vec<Spec> = vec![
                // Hip AA: Fx abducts the left leg (positive torque about +x).
                (
                    "Hp_AA_Fx",
                    0,
                    vec![pt(0, 0.0, s * 0.145, 0.02), pt(t, 0.0, s * 0.05, -0.08)],
                    2500.0,
                    0.35,
                ),
                (
                    "Hp_AA_Ex",
                    0,
                    vec![pt(0, 0.0, s * 0.025, -0.10), pt(t, 0.0, s * -0.02, -0.20)],
                    2500.0,
                    0.35,
                ),
                // Hip FE: positive FE is extension; the flexor lengthens with it.
                (
                    "Hp_FE_Fx",
                    1,
                    vec![pt(0, 0.06, s * 0.085, -0.01), pt(t, 0.05, s * 0.012, -0.12)],
                    3000.0,
                    0.35,
                ),
                (
                    "Hp_FE_Ex",
                    1,
                    vec![
                        pt(0, -0.07, s * 0.085, -0.05),
                        pt(t, -0.06, s * -0.01, -0.12),
                    ],
                    3000.0,
                    0.35,
                ),
                // Knee: positive FE is flexion; the extensor runs in front.
                (
                    "Kn_Fx",
                    2,
                    vec![
                        pt(t, -0.05, 0.0, -0.2),
                        pt(t, -0.04, 0.0, -0.40),
                        pt(sh, -0.035, 0.0, -0.06),
                    ],
                    3000.0,
                    0.3,
                ),
                (
                    "Kn_Ex",
                    2,
                    vec![
                        pt(t, 0.05, 0.0, -0.2),
                        pt(t, 0.06, 0.0, -0.40),
                        pt(sh, 0.05, 0.0, -0.06),
                    ],
                    3000.0,
                    0.3,
                ),
                // Ankle: positive FE is plantarflexion; Fx is the dorsiflexor in front.
                (
                    "An_Fx",
                    3,
                    vec![
                        pt(sh, 0.03, 0.0, -0.15),
                        pt(sh, 0.06, 0.0, -0.40),
                        pt(f, 0.07, 0.0, -0.02),
                    ],
                    3000.0,
                    0.2,
                ),
                (
                    "An_Ex",
                    3,
                    vec![
                        pt(sh, -0.04, 0.0, -0.15),
                        pt(sh, -0.06, 0.0, -0.40),
                        pt(f, -0.06, 0.0, -0.02),
                    ],
                    3000.0,
                    0.15,
                ),
            ];
            if biarticular {
                v.push((
                    "Ga",
                    3,
                    vec![
                        pt(t, -0.03, 0.0, -0.40),
                        pt(sh, -0.05, 0.0, -0.05),
                        pt(sh, -0.06, 0.0, -0.40),
                        pt(f, -0.06, 0.0, -0.03),
                    ],
                    2000.0,
                    0.12,
                ));
            }
            v
        };
        let mut specs = left(1, 1.0);
        let nl = specs.len();
        specs.extend(left(5, -1.0));
        // Mirrored AA MTUs swap their names (Fx produces +x torque on both sides).
        let mut mtu_names = Vec::new();
        let mut mtu_dof = Vec::new();
        let mut paths = Vec::new();
        for (i, (name, dof, path, _, _)) in specs.iter().enumerate() {
            let right = i >= nl;
            let n = if right && name.starts_with("Hp_AA") {
                if name.ends_with("Fx") {
                    "Hp_AA_Ex"
                } else {
                    "Hp_AA_Fx"
                }
            } else {
                name
            };
            mtu_names.push(format!("{n}_{}", if right { "r" } else { "l" }));
            mtu_dof.push(dof + if right { 4 } else { 0 });
            paths.push(path.clone());
        }
        let topo = topology(&parent);
        let routing = Routing::new(&paths, &topo).expect("paths");
        let mtu_spans = (0..routing.n_mtu())
            .map(|m| routing.spanned_dofs(m).iter().map(|q| q - 1).collect())
            .collect();
        let act = ActivationParams::default();
        let set = MuscleParameterSet::STANDARD;
        let mut plant = Self {
            parent,
            axis,
            offset,
            routing,
            mtus: Vec::new(),
            act,
            layout: ControlLayout {
                dof_names,
                mtu_names,
                mtu_dof,
                mtu_spans,
            },
            dof_mirror: (0..8).map(|d| (d + 4) % 8).collect(),
            dof_sign: (0..8)
                .map(|d| if d % 4 == 0 { -1.0 } else { 1.0 })
                .collect(),
            mtu_mirror: (0..2 * nl).map(|k| (k + nl) % (2 * nl)).collect(),
        };
        let d0 = plant.routing_at(&[0.0; 8]);
        for (k, (_, _, _, f_max, frac)) in specs.iter().enumerate() {
            let l_mtu = d0.l_mtu[k];
            let l_opt = frac * l_mtu;
            let l_see0 = l_see0_for_length(&set, &act, *f_max, l_opt, l_mtu, U_REF, 1.0)
                .expect("slack length");
            plant
                .mtus
                .push(MtuParams::new(set, *f_max, l_opt, l_see0).expect("mtu"));
        }
        plant
    }

    fn routing_at(&self, theta: &[f64]) -> RoutingData {
        let n = self.parent.len();
        let mut q = vec![0.0; n];
        q[1..].copy_from_slice(theta);
        let mut rot = vec![Matrix3::identity(); n];
        let mut org = vec![Vector3::zeros(); n];
        let mut ax = vec![Vector3::zeros(); n];
        for b in 1..n {
            let p = self.parent[b].expect("non-root");
            ax[b] = rot[p] * self.axis[b];
            org[b] = org[p] + rot[p] * self.offset[b];
            let r = Rotation3::from_axis_angle(&Unit::new_normalize(self.axis[b]), q[b]);
            rot[b] = rot[p] * r.matrix();
        }
        let frames = TreeFrames {
            body_rotation: &rot,
            body_origin: &org,
            joint_axis: &ax,
            joint_origin: &org,
        };
        let mut data = self.routing.data();
        self.routing.evaluate(&frames, &mut data);
        self.routing.moment_arm_derivatives(&frames, &mut data);
        data
    }

    /// The static equilibrium l_CE at the posture with γ = `gamma` per MTU.
    fn l_ce(&self, theta: &[f64], gamma: &[f64]) -> (RoutingData, Vec<f64>) {
        let d = self.routing_at(theta);
        let l = (0..self.mtus.len())
            .map(|k| {
                self.mtus[k]
                    .static_equilibrium(&self.act, d.l_mtu[k], gamma[k])
                    .expect("equilibrium")
            })
            .collect();
        (d, l)
    }

    fn state(&self, theta: &[f64], gamma: &[f64]) -> State {
        let (d, l_ce) = self.l_ce(theta, gamma);
        let m = self.mtus.len();
        let (mut f, mut df, mut ksee) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        for k in 0..m {
            let ev = self.mtus[k]
                .evaluate(&self.act, l_ce[k], d.l_mtu[k], 0.0, gamma[k])
                .expect("mtu");
            f[k] = ev.contraction.f_mtu;
            df[k] = ev.quasi_static.df_mtu_dl_ce;
            ksee[k] = ev.quasi_static.df_see_dl_see;
        }
        let tau = self.tau(&d, &f);
        State {
            r: d.r_vals.clone(),
            dr: d.dr_vals.clone(),
            l_ce,
            f,
            df,
            ksee,
            tau,
        }
    }

    /// τ_MTU = −Rᵀ f (9) on the 8 DoFs.
    fn tau(&self, d: &RoutingData, f: &[f64]) -> Vec<f64> {
        let mut t = vec![0.0; 9];
        self.routing.add_generalised_forces(d, f, &mut t);
        t[1..].to_vec()
    }

    /// τ_MTU(θ) with the quasi-static l_CE at fixed γ.
    fn tau_at(&self, theta: &[f64], gamma: &[f64]) -> Vec<f64> {
        let (d, l_ce) = self.l_ce(theta, gamma);
        let f: Vec<f64> = (0..self.mtus.len())
            .map(|k| {
                self.mtus[k]
                    .evaluate(&self.act, l_ce[k], d.l_mtu[k], 0.0, gamma[k])
                    .expect("mtu")
                    .contraction
                    .f_mtu
            })
            .collect();
        self.tau(&d, &f)
    }

    fn l_opt(&self) -> Vec<f64> {
        self.mtus.iter().map(MtuParams::l_ce_opt).collect()
    }
}

fn topology(parent: &[Option<usize>]) -> RoutingTopology {
    let n = parent.len();
    let mut ancestors = vec![Vec::new(); n];
    for b in 1..n {
        let mut list = Vec::new();
        let mut x = b;
        while let Some(p) = parent[x] {
            list.push(x);
            x = p;
        }
        list.reverse();
        ancestors[b] = list;
    }
    RoutingTopology { ancestors, n_q: n }
}

/// A left posture (hip AA 0.06, hip FE 0.12, knee 0.25, ankle −0.1 rad) and its mirror.
fn posture() -> Vec<f64> {
    let l = [0.06, 0.12, 0.25, -0.1];
    vec![l[0], l[1], l[2], l[3], -l[0], l[1], l[2], l[3]]
}

fn controller(p: &Plant, cfg: &ControllerConfig) -> Controller {
    Controller::new(cfg, &p.layout, vec![Box::new(OwnAll((0..8).collect()))]).expect("controller")
}

fn evaluate(c: &mut Controller, p: &Plant, s: &State, theta: &[f64]) {
    let m = p.mtus.len();
    let zeros_m = vec![0.0; m];
    let zeros_n = vec![0.0; 8];
    let states = vec![0.0; c.state_layout().len()];
    let inp = ControlInputs {
        t: 0.0,
        states: &states,
        theta,
        theta_dot: &zeros_n,
        theta_tau: theta,
        l_ce: &s.l_ce,
        l_ce_dot: &zeros_m,
        l_ce_theta: &s.l_ce,
        tau_mtu: &s.tau,
        moment_arms: &s.r,
        moment_arm_derivatives: Some(&s.dr),
        f_mtu: &s.f,
        df_mtu_dl_ce: &s.df,
        df_see_dl_see: &s.ksee,
        x_com: 0.0,
        x_ankle_l: 0.0,
        x_ankle_r: 0.0,
    };
    let mut u = vec![0.0; m];
    let mut xd = vec![0.0; states.len()];
    c.evaluate(&inp, &mut u, &mut xd).expect("evaluate");
}

fn base_config(p: &Plant) -> ControllerConfig {
    let mut cfg = ControllerConfig::new(8, &p.l_opt());
    cfg.theta_lambda = PidGains::uniform(8, 0.5, 1.0, 0.0);
    cfg.theta = PidGains::uniform(8, 0.5, 1.0, 0.0);
    cfg.tau = PidGains::uniform(8, 1.0, 10.0, 0.0);
    cfg.zeta_u = vec![U_REF; p.mtus.len()];
    cfg
}

fn check_j_lambda_theta(biarticular: bool) {
    let p = Plant::new(biarticular);
    let th = posture();
    let gamma = vec![U_REF; p.mtus.len()];
    let s = p.state(&th, &gamma);
    let mut c = controller(&p, &base_config(&p));
    evaluate(&mut c, &p, &s, &th);
    let j = c.j_lambda_theta_dense();
    // Central differences, h = 1e-5 rad: truncation ~h² |l'''| ≲ 1e-11 m/rad; the equilibrium
    // is solved to machine precision (≈ 1e-17 m), rounding ≈ 1e-17/1e-5 = 1e-12 m/rad. The
    // tolerance 1e-8 m/rad (≈ 1e-6 of the largest entry) leaves margin and would catch a
    // missing stiffness term (those change entries by > 10 %).
    let h = 1e-5;
    let mut worst = 0.0_f64;
    for jd in 0..8 {
        let (mut tp, mut tm) = (th.clone(), th.clone());
        tp[jd] += h;
        tm[jd] -= h;
        let (_, lp) = p.l_ce(&tp, &gamma);
        let (_, lm) = p.l_ce(&tm, &gamma);
        for k in 0..p.mtus.len() {
            let fd = (lp[k] - lm[k]) / (2.0 * h);
            let err = (fd - j[(k, jd)]).abs();
            worst = worst.max(err);
            assert!(
                err < 1e-8,
                "J^λθ[{}, {}] = {} vs fd {fd}",
                p.layout.mtu_names[k],
                p.layout.dof_names[jd],
                j[(k, jd)]
            );
        }
    }
    println!(
        "J^λθ vs equilibrium FD (bi-articular {biarticular}): worst {worst:.2e} m/rad, max |J| {:.3e}",
        j.amax()
    );
}

#[test]
fn j_lambda_theta_matches_the_finite_difference_of_the_static_equilibrium() {
    check_j_lambda_theta(false);
    check_j_lambda_theta(true);
}

#[test]
fn sde_corrected_ratio_scales_the_stiffness_ratio() {
    let p = Plant::new(false);
    let th = posture();
    let s = p.state(&th, &vec![U_REF; p.mtus.len()]);
    let mut cfg = base_config(&p);
    let mut c74 = controller(&p, &cfg);
    evaluate(&mut c74, &p, &s, &th);
    cfg.see_ce_ratio = synmove::control::SeeCeRatio::SdeCorrected;
    let mut c76 = controller(&p, &cfg);
    evaluate(&mut c76, &p, &s, &th);
    let (a, b) = (c74.signals(), c76.signals());
    for k in 0..p.mtus.len() {
        let r74 = s.df[k] / s.ksee[k];
        for e in c74.pattern().range(k) {
            let g74 = a.j_lambda_theta[e] / s.r[e];
            let g76 = b.j_lambda_theta[e] / s.r[e];
            assert!((g74 - 1.0 / (1.0 + r74)).abs() < 1e-12);
            assert!((g76 - 1.0 / (1.0 + 0.7 * r74)).abs() < 1e-12);
        }
    }
}

#[test]
fn j_u_lambda_matches_the_finite_difference_at_constant_activity() {
    let act = ActivationParams::default();
    let mut worst = 0.0_f64;
    for &(u, l, l_opt) in &[
        (0.1, 0.1, 0.1),
        (0.1, 0.118, 0.1),
        (0.3, 0.045, 0.05),
        (0.05, 0.2, 0.12),
    ] {
        let a = act.steady_state(u, l, l_opt).a;
        let h = 1e-7;
        let up = act.stimulation_for_activity(a, l + h, l_opt).expect("u");
        let um = act.stimulation_for_activity(a, l - h, l_opt).expect("u");
        let fd = (up - um) / (2.0 * h);
        let an = synmove::plant::activation::j_u_lambda(u, l);
        let rel = (fd - an).abs() / an.abs();
        worst = worst.max(rel);
        // Central difference of u ∝ 1/l: relative truncation (h/l)² ≈ 1e-12, rounding
        // eps·u/(h·|du/dl|) ≈ 1e-9·l/h·… ≈ 1e-8; 1e-6 is safe.
        assert!(rel < 1e-6, "u = {u}, l = {l}: {an} vs fd {fd}");
    }
    // The controller's J^uλ is the same expression at u_ref^coc.
    let p = Plant::new(false);
    let th = posture();
    let s = p.state(&th, &vec![U_REF; p.mtus.len()]);
    let mut c = controller(&p, &base_config(&p));
    evaluate(&mut c, &p, &s, &th);
    for k in 0..p.mtus.len() {
        assert_eq!(c.signals().j_u_lambda[k], -U_REF / s.l_ce[k]);
    }
    println!("J^uλ vs FD at constant a_ss: worst relative {worst:.2e}");
}

fn check_k_theta(biarticular: bool) {
    let p = Plant::new(biarticular);
    let th = posture();
    let gamma = vec![U_REF; p.mtus.len()];
    let s = p.state(&th, &gamma);
    let mut cfg = base_config(&p);
    cfg.joint_stiffness = JointStiffness::Full;
    let mut c85 = controller(&p, &cfg);
    evaluate(&mut c85, &p, &s, &th);
    cfg.joint_stiffness = JointStiffness::ConstantMomentArms;
    let mut c86 = controller(&p, &cfg);
    evaluate(&mut c86, &p, &s, &th);
    let k85 = DMatrix::from_row_slice(8, 8, &c85.signals().k_theta);
    let k86 = DMatrix::from_row_slice(8, 8, &c86.signals().k_theta);
    // The neglected term −∂Rᵀ/∂θ •₂ f, assembled independently from the routing's Hessians.
    let mut drf = DMatrix::<f64>::zeros(8, 8);
    for m in 0..p.mtus.len() {
        let spans = c85.pattern().spans(m).to_vec();
        let n = spans.len();
        let blk = &s.dr[c85.pattern().dr_range(m)];
        for a in 0..n {
            for b in 0..n {
                drf[(spans[a], spans[b])] -= s.f[m] * blk[a * n + b];
            }
        }
    }
    let h = 1e-6;
    let mut fd = DMatrix::<f64>::zeros(8, 8);
    for j in 0..8 {
        let (mut tp, mut tm) = (th.clone(), th.clone());
        tp[j] += h;
        tm[j] -= h;
        let (a, b) = (p.tau_at(&tp, &gamma), p.tau_at(&tm, &gamma));
        for i in 0..8 {
            fd[(i, j)] = (a[i] - b[i]) / (2.0 * h);
        }
    }
    let scale = fd.amax();
    let e85 = (&k85 - &fd).amax();
    let e86 = (&k86 + &drf - &fd).amax();
    let neglected = drf.amax();
    // Torques ~ 10–100 N m; central difference with h = 1e-6: truncation ~h²·|τ'''| ≈ 1e-9,
    // rounding ≈ 1e-13·100/1e-6 ≈ 1e-5 N m/rad; 1e-4 N m/rad against entries of 1e3.
    assert!(e85 < 1e-4, "(85) vs fd: {e85:e} (scale {scale:e})");
    assert!(e86 < 1e-4, "(86) + ∂R/∂θ term vs fd: {e86:e}");
    assert!(
        neglected > 1e3 * e85,
        "the ∂R/∂θ term is visible: {neglected:e}"
    );
    println!(
        "K_θ (bi-articular {biarticular}): |(85) − fd| = {e85:.2e}, |(86) − fd| = {:.2e} = the \
         ∂R/∂θ term (max {neglected:.2e}), |fd| max {scale:.2e} N m/rad",
        (&k86 - &fd).amax()
    );
}

#[test]
fn joint_stiffness_matches_the_finite_difference_of_the_quasi_static_torques() {
    check_k_theta(false);
    check_k_theta(true);
}

fn check_symmetry(biarticular: bool) {
    let p = Plant::new(biarticular);
    let th = posture();
    let s = p.state(&th, &vec![U_REF; p.mtus.len()]);
    let mut cfg = base_config(&p);
    cfg.joint_stiffness = JointStiffness::Full;
    let mut c = controller(&p, &cfg);
    evaluate(&mut c, &p, &s, &th);
    let jl = c.j_lambda_theta_dense();
    let ju = c.j_u_theta_dense();
    let sig = c.signals().clone();
    let k = DMatrix::from_row_slice(8, 8, &sig.k_theta);
    let jt = DMatrix::from_row_slice(8, 8, &sig.j_theta_tau);
    let basis = c
        .compute_co_contraction_basis()
        .expect("basis")
        .basis_dense();
    let (dm, ds, mm) = (&p.dof_mirror, &p.dof_sign, &p.mtu_mirror);
    let mut worst = 0.0_f64;
    for (name, a) in [("J^λθ", &jl), ("J^uθ", &ju)] {
        for kk in 0..p.mtus.len() {
            for j in 0..8 {
                let d = (a[(mm[kk], dm[j])] - ds[j] * a[(kk, j)]).abs();
                worst = worst.max(d / a.amax());
                assert!(d < 1e-12 * a.amax(), "{name}[{kk},{j}]");
            }
        }
    }
    for (name, a) in [("K_θ", &k), ("J^θτ", &jt)] {
        for i in 0..8 {
            for j in 0..8 {
                let d = (a[(dm[i], dm[j])] - ds[i] * ds[j] * a[(i, j)]).abs();
                worst = worst.max(d / a.amax());
                assert!(d < 1e-10 * a.amax(), "{name}[{i},{j}]");
            }
        }
    }
    for kk in 0..p.mtus.len() {
        for j in 0..8 {
            let d = (basis[(mm[kk], dm[j])] - basis[(kk, j)]).abs();
            worst = worst.max(d);
            assert!(d < 1e-12, "e_{j}[{kk}]");
        }
    }
    println!(
        "left/right symmetry (bi-articular {biarticular}): worst relative asymmetry {worst:.1e}"
    );
}

#[test]
fn jacobians_are_left_right_symmetric_at_a_symmetric_posture() {
    check_symmetry(false);
    check_symmetry(true);
}

/// The quasi-static torque change of u_θ^coc at fixed θ, against the same stimulation norm
/// added to one MTU of the DoF's pair alone. Both re-solve the static equilibrium with γ = u.
fn co_contraction_ratio(biarticular: bool, zeta: f64) -> f64 {
    let p = Plant::new(biarticular);
    let th = posture();
    let m = p.mtus.len();
    let gamma = vec![U_REF; m];
    let s = p.state(&th, &gamma);
    let tau0 = p.tau_at(&th, &gamma);
    let mut worst = 0.0_f64;
    for dof in 0..8 {
        let mut cfg = base_config(&p);
        cfg.zeta_theta[dof] = zeta;
        let mut c = controller(&p, &cfg);
        evaluate(&mut c, &p, &s, &th);
        let coc = c.signals().u_theta_coc.clone();
        let norm: f64 = coc.iter().map(|x| x * x).sum::<f64>().sqrt();
        let dtau = |g: &[f64]| -> f64 {
            let t = p.tau_at(&th, g);
            t.iter()
                .zip(&tau0)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        };
        let g_coc: Vec<f64> = (0..m).map(|k| gamma[k] + coc[k]).collect();
        let d_coc = dtau(&g_coc);
        let d_single = (0..m)
            .filter(|&k| p.layout.mtu_dof[k] == dof)
            .map(|k| {
                let mut g = gamma.clone();
                g[k] += norm;
                dtau(&g)
            })
            .fold(f64::INFINITY, f64::min);
        let ratio = d_coc / d_single;
        println!(
            "  ζ^θ = {zeta} at {}: |Δτ(u_coc)| = {d_coc:.3} N m, |Δτ(single)| = {d_single:.3} N m, ratio {ratio:.3}",
            p.layout.dof_names[dof]
        );
        worst = worst.max(ratio);
    }
    worst
}

#[test]
fn co_contraction_disturbs_the_joint_torques_less_than_one_sided_stimulation() {
    for bi in [false, true] {
        for zeta in [0.05, 0.2] {
            let r = co_contraction_ratio(bi, zeta);
            println!("co-contraction torque ratio (bi-articular {bi}, ζ^θ = {zeta}): worst {r:.3}");
            assert!(r < 1.0, "ratio {r}");
        }
    }
}

#[test]
fn signs_hold_on_the_plant() {
    let p = Plant::new(true);
    let th = posture();
    let s = p.state(&th, &vec![U_REF; p.mtus.len()]);
    for which in 0..2 {
        let mut cfg = ControllerConfig::new(8, &p.l_opt());
        let g = PidGains::uniform(8, 1.0, 0.0, 0.0);
        if which == 0 {
            cfg.theta_lambda = g;
        } else {
            cfg.theta = g;
        }
        let mut c = Controller::new(&cfg, &p.layout, vec![]).expect("controller");
        for j in 0..8 {
            // θ^des = 0, θ = θ_posture: perturb DoF j's error by ±0.01 and compare.
            let mut hi = th.clone();
            hi[j] += 0.01;
            evaluate(&mut c, &p, &s, &hi);
            let u_hi = c.signals().u_unclipped.clone();
            evaluate(&mut c, &p, &s, &th);
            let u_lo = c.signals().u_unclipped.clone();
            for k in 0..p.mtus.len() {
                if let Some(e) = c.pattern().range(k).find(|&e| c.pattern().dof(e) == j) {
                    let du = u_hi[k] - u_lo[k];
                    assert_eq!(
                        du.signum(),
                        s.r[e].signum(),
                        "{} {}",
                        p.layout.dof_names[j],
                        p.layout.mtu_names[k]
                    );
                }
            }
        }
    }
}

//! Foot–ground contacts in motion: a rigid block on four contacts and a passive drop of the
//! human model, integrated with the project's Adams integrator, with the contact events located
//! and handled as in the closed loop.
//!
//! The system here is the passive mechanics only (skeleton, joint limits and bushings,
//! contacts, an optional external force): `y = [q, q̇]`.

use nalgebra::Vector3;
use synmove::model::{ModelFile, ModelSource};
use synmove::ode::{
    Adams, Direction, Event, EventAction, History, Integrator, OdeOptions, OdeSystem, OutputMode,
};
use synmove::plant::assembly::{Plant, PlantData};
use synmove::plant::contact::{ContactOutput, ContactPhase, ContactState, EVENTS_PER_CONTACT};
use synmove::plant::dynamics::{aba, kinetic_energy, potential_energy};
use synmove::plant::kinematics::{
    JacobianFrame, body_jacobian_at, body_jacobian_buffer, forward_kinematics_velocity,
    point_jacobian_at, point_jacobian_buffer,
};
use synmove::plant::passive;

/// Passive mechanics with contacts, as an ODE system.
struct Mechanics {
    plant: Plant,
    data: PlantData,
    states: Vec<ContactState>,
    out: Vec<ContactOutput>,
    tau: Vec<f64>,
    /// External force on body `push.0` at its frame origin, world frame [N], while t < push.2.
    push: Option<(usize, Vector3<f64>, f64)>,
    transitions: usize,
}

impl Mechanics {
    fn new(plant: Plant) -> Self {
        let data = plant.data();
        let n = plant.contacts.len();
        let nv = plant.skeleton.nv();
        Self {
            plant,
            data,
            states: vec![ContactState::free(); n],
            out: vec![ContactOutput::default(); n],
            tau: vec![0.0; nv],
            push: None,
            transitions: 0,
        }
    }

    fn kinematics(&mut self, y: &[f64]) {
        let nv = self.plant.skeleton.nv();
        forward_kinematics_velocity(
            &self.plant.skeleton,
            &mut self.data.skel,
            &y[..nv],
            &y[nv..],
        )
        .expect("dimensions");
    }

    /// Total mechanical energy: kinetic, gravitational, contact springs, passive springs [J].
    fn energy(&mut self, y: &[f64]) -> f64 {
        let nv = self.plant.skeleton.nv();
        let (q, qd) = (&y[..nv], &y[nv..]);
        let t = kinetic_energy(&self.plant.skeleton, &mut self.data.skel, q, qd).expect("dims");
        let v = potential_energy(&self.plant.skeleton, &mut self.data.skel, q).expect("dims");
        self.kinematics(y);
        let params = self.plant.contact_params.expect("contact law");
        let e_contact: f64 = (0..self.states.len())
            .map(|i| {
                let kin = self.plant.contact_kinematics(&self.data, i);
                self.states[i].elastic_energy(&params, &kin)
            })
            .sum();
        t + v + e_contact + passive::elastic_energy(&self.plant.passive, q)
    }
}

impl OdeSystem for Mechanics {
    fn dim(&self) -> usize {
        2 * self.plant.skeleton.nv()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64], _history: &History) {
        let nv = self.plant.skeleton.nv();
        self.kinematics(y);
        self.tau.fill(0.0);
        self.plant
            .passive
            .add_torques(&y[..nv], &y[nv..], &mut self.tau);
        self.plant
            .add_contact_forces(&self.data, &self.states, &mut self.out, &mut self.tau);
        if let Some((body, f, until)) = self.push
            && t < until
        {
            {
                let origin = Vector3::zeros();
                synmove::plant::kinematics::add_point_force_at(
                    &self.plant.skeleton,
                    &self.data.skel,
                    body,
                    &origin,
                    &f,
                    &mut self.tau,
                )
                .expect("dims");
            }
        }
        let qdd = aba(
            &self.plant.skeleton,
            &mut self.data.skel,
            &y[..nv],
            &y[nv..],
            &self.tau,
            None,
        )
        .expect("dims");
        dydt[..nv].copy_from_slice(&y[nv..]);
        dydt[nv..].copy_from_slice(qdd.as_slice());
    }

    fn n_events(&self) -> usize {
        EVENTS_PER_CONTACT * self.states.len()
    }

    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        self.kinematics(y);
        self.plant.contact_event_values(&self.data, &self.states, g);
    }

    fn event_direction(&self, _index: usize) -> Direction {
        Direction::Falling
    }

    fn on_event(&mut self, _t: f64, y: &mut [f64], event: Event) -> EventAction {
        if let Event::State(i) = event {
            self.kinematics(y);
            let (c, slot) = (i / EVENTS_PER_CONTACT, i % EVENTS_PER_CONTACT);
            let params = self.plant.contact_params.expect("contact law");
            let kin = self.plant.contact_kinematics(&self.data, c);
            if self.states[c].transition(&params, &kin, slot) {
                self.transitions += 1;
            }
        }
        EventAction::Continue
    }

    fn next_time_event(&self, t: f64) -> Option<f64> {
        self.push.map(|p| p.2).filter(|&until| until > t)
    }
}

/// A 0.3 × 0.2 × 0.1 m block of 12 kg on a free base, four contacts at its bottom corners.
const BLOCK: &str = r#"
[model]
name = "block"

[world]
gravity = 9.81

[[body]]
name = "block"
parent = "world"
joint_centre = [0.0, 0.0, 0.05]
mass = 12.0
com = [0.0, 0.0, 0.05]
inertia = [0.05, 0.1, 0.13]

[[body.dof]]
name = "base_x"
type = "prismatic"
axis = [1.0, 0.0, 0.0]

[[body.dof]]
name = "base_y"
type = "prismatic"
axis = [0.0, 1.0, 0.0]

[[body.dof]]
name = "base_z"
type = "prismatic"
axis = [0.0, 0.0, 1.0]

[[body.dof]]
name = "base_rz"
type = "revolute"
axis = [0.0, 0.0, 1.0]

[[body.dof]]
name = "base_ry"
type = "revolute"
axis = [0.0, 1.0, 0.0]

[[body.dof]]
name = "base_rx"
type = "revolute"
axis = [1.0, 0.0, 0.0]

[[contact]]
name = "a"
body = "block"
point = [0.15, 0.1, -0.05]

[[contact]]
name = "b"
body = "block"
point = [0.15, -0.1, -0.05]

[[contact]]
name = "c"
body = "block"
point = [-0.15, 0.1, -0.05]

[[contact]]
name = "d"
body = "block"
point = [-0.15, -0.1, -0.05]

[contact_model]
kappa_n = 1.0e5
rho_n01 = 100.0
rho_n11 = 1.0e5
sigma = 0.0
mu = 0.7
mu_phi = 0.0
v_c = 0.001
omega_c = 99.0
kappa_t = 5.0e4
rho_t = 50.0
mu_c = 0.8
kappa_phi = 200.0
rho_phi = 20.0
mu_c_phi = 99.0
stick_margin = 0.5
touchdown_depth = 1.0e-9
"#;

fn block() -> Mechanics {
    let file = ModelFile::load(&ModelSource::new("block.toml", BLOCK)).expect("valid block");
    Mechanics::new(Plant::from_model(&file).expect("assembles"))
}

fn run(
    sys: &mut Mechanics,
    y0: &[f64],
    t_end: f64,
    dt: f64,
    mut each: impl FnMut(f64, &[f64], &mut Mechanics),
) -> Vec<f64> {
    let mut ode = Adams::new(y0.len(), OdeOptions::paper()).expect("options");
    ode.init(sys, 0.0, y0).expect("init");
    let mut y = y0.to_vec();
    let mut t = 0.0;
    while t < t_end - 1e-12 {
        t = (t + dt).min(t_end);
        let _ = ode
            .advance(sys, t, OutputMode::Interpolate, &mut y)
            .expect("integrates");
        each(t, &y, sys);
    }
    y
}

/// Dropped from 5 mm, the block comes to rest with each contact carrying a quarter of its
/// weight: penetration m·g/(4·κ⊥) = 0.2943 mm, within 1 % (the nonlinear damping term vanishes
/// at rest, so the static solution is exact; 1 % covers the residual decay after 2 s).
#[test]
fn block_settles_at_weight_over_four_kappa() {
    let mut sys = block();
    let nv = sys.plant.skeleton.nv();
    let mut y0 = vec![0.0; 2 * nv];
    y0[2] = 0.005;
    let y = run(&mut sys, &y0, 2.0, 0.01, |_, _, _| {});
    let expected = 12.0 * 9.81 / (4.0 * 1.0e5);
    sys.kinematics(&y);
    for i in 0..4 {
        let kin = sys.plant.contact_kinematics(&sys.data, i);
        let pen = -kin.p.z;
        assert!(
            (pen - expected).abs() < 0.01 * expected,
            "contact {i}: penetration {pen:e} m, expected {expected:e} m"
        );
        assert_eq!(
            sys.states[i].phase,
            ContactPhase::Stick,
            "contact {i} at rest"
        );
    }
}

/// Pushed sideways with 1.5× the static friction limit for 0.3 s the block slips (friction
/// μ·f⊥ opposing the velocity); after the push it slides to rest and sticks again once its
/// speed falls below v_c. While it sticks, the stick force stays within μ_c·f⊥ and the anchor
/// does not move.
#[test]
fn block_slips_under_a_large_push_and_sticks_again() {
    let mut sys = block();
    let nv = sys.plant.skeleton.nv();
    // Start at rest in the settled state, sticking.
    let mut y0 = vec![0.0; 2 * nv];
    y0[2] = -12.0 * 9.81 / (4.0 * 1.0e5);
    sys.kinematics(&y0);
    sys.states = sys.plant.initial_contact_states(&sys.data);
    let weight = 12.0 * 9.81;
    let push = 1.5 * 0.8 * weight;
    sys.push = Some((0, Vector3::new(push, 0.0, 0.0), 0.3));
    let params = sys.plant.contact_params.expect("law");
    let mut slipped = false;
    let mut restuck_at = None;
    let mut anchors: Option<Vec<_>> = None;
    let y = run(&mut sys, &y0, 1.5, 0.002, |t, y, sys| {
        sys.kinematics(y);
        let phases: Vec<_> = sys.states.iter().map(|s| s.phase).collect();
        if phases.iter().all(|p| *p == ContactPhase::Slip) {
            slipped = true;
            for i in 0..4 {
                let kin = sys.plant.contact_kinematics(&sys.data, i);
                let o = sys.states[i].output(&params, &kin);
                let ft = o.force.xy();
                let v = kin.v.xy();
                if v.norm() > 1e-6 {
                    assert!((ft.norm() - params.mu * o.normal).abs() <= 1e-9 * o.normal.max(1.0));
                    assert!(ft.dot(&v) < 0.0, "friction opposes the sliding velocity");
                }
            }
        }
        if t > 0.3 && slipped && phases.iter().all(|p| *p == ContactPhase::Stick) {
            let now: Vec<_> = sys.states.iter().map(|s| s.anchor).collect();
            match &anchors {
                None => {
                    restuck_at = Some(t);
                    anchors = Some(now);
                }
                Some(a) => assert_eq!(a, &now, "the anchor moved while sticking"),
            }
            for i in 0..4 {
                let kin = sys.plant.contact_kinematics(&sys.data, i);
                let o = sys.states[i].output(&params, &kin);
                assert!(o.force.xy().norm() <= params.mu_c * o.normal * (1.0 + 1e-9));
            }
        }
    });
    assert!(slipped, "a push of 1.5 μ_c m g must make the block slip");
    let t_stick = restuck_at.expect("the block sticks again after the push");
    assert!(t_stick < 1.5, "restuck at {t_stick} s");
    assert!(y[0] > 0.01, "the block moved forward: {} m", y[0]);
    // At rest: the speed is below the stick threshold.
    assert!(y[nv].abs() < params.v_c, "final speed {} m/s", y[nv]);
}

/// A push well below the static limit is held: no slip, and the anchors stay put. The push
/// (0.3 μ_c m g) steps on at t = 0, and the lightly damped stick springs (ζ ≈ 0.07) overshoot
/// to nearly twice the static tangential force, while the push's moment unloads the rear
/// contacts by about 13 %: 0.3 keeps the peak below μ_c·f⊥ with margin, 0.5 would not.
#[test]
fn block_holds_under_a_small_push() {
    let mut sys = block();
    let nv = sys.plant.skeleton.nv();
    let mut y0 = vec![0.0; 2 * nv];
    y0[2] = -12.0 * 9.81 / (4.0 * 1.0e5);
    sys.kinematics(&y0);
    sys.states = sys.plant.initial_contact_states(&sys.data);
    let anchors: Vec<_> = sys.states.iter().map(|s| s.anchor).collect();
    sys.push = Some((0, Vector3::new(0.3 * 0.8 * 12.0 * 9.81, 0.0, 0.0), 1.0));
    run(&mut sys, &y0, 0.8, 0.01, |_, _, sys| {
        for s in &sys.states {
            assert_eq!(s.phase, ContactPhase::Stick);
        }
    });
    let now: Vec<_> = sys.states.iter().map(|s| s.anchor).collect();
    assert_eq!(anchors, now);
}

/// A passive drop of the human model (no muscles; joint limits, bushings and the eight foot
/// contacts) from 3 cm: the total mechanical energy — kinetic, gravitational, contact and
/// passive springs — never increases. Every force element is conservative or dissipative, so
/// any rise is an error; the allowance 1e-6 of the initial energy scale covers the integrator's
/// tolerance (1e-6) on a quantity of order 10³ J.
#[test]
fn passive_drop_never_gains_energy() {
    let file = ModelFile::default_dhm().expect("default model");
    let mut sys = Mechanics::new(Plant::from_model(&file).expect("assembles"));
    let nv = sys.plant.skeleton.nv();
    let mut y0 = vec![0.0; 2 * nv];
    let base_z = sys.plant.skeleton.dof("base_z").expect("base");
    y0[base_z] = 0.03;
    let e0 = sys.energy(&y0);
    let scale = e0.abs().max(1.0);
    let mut e_prev = e0;
    let mut touched = false;
    run(&mut sys, &y0, 0.4, 0.002, |t, y, sys| {
        let e = sys.energy(y);
        assert!(
            e <= e_prev + 1e-6 * scale,
            "energy rose at t = {t}: {e_prev} → {e} J"
        );
        e_prev = e;
        touched |= sys.states.iter().any(ContactState::in_contact);
    });
    assert!(touched, "the feet reached the ground");
    assert!(sys.transitions >= 8, "every contact touched down");
    assert!(e_prev < e0, "the impact dissipated energy");
}

/// The generalised contact force of the plant equals Σ Jᵀ f over the contacts, with J each
/// point's Jacobian and the torsional torque mapped by the body's angular Jacobian: two
/// independent computations (one walks the support with spatial forces, the other forms the
/// Jacobians).
#[test]
fn generalised_contact_force_is_the_sum_of_jacobian_transposes() {
    let file = ModelFile::default_dhm().expect("default model");
    let plant = Plant::from_model(&file).expect("assembles");
    let mut data = plant.data();
    let nv = plant.skeleton.nv();
    let mut q = plant.q_initial.clone();
    let bz = plant.skeleton.dof("base_z").expect("base");
    q[bz] = -0.002;
    let qd: Vec<f64> = (0..nv).map(|i| 0.05 * ((i as f64) * 0.7).sin()).collect();
    forward_kinematics_velocity(&plant.skeleton, &mut data.skel, &q, &qd).expect("dims");
    // Contacts sticking at anchors 2 mm away, so that tangential and torsional parts are nonzero.
    let mut states = plant.initial_contact_states(&data);
    for s in &mut states {
        if s.in_contact() {
            s.anchor.x -= 0.002;
            s.xi_anchor += 0.01;
        }
    }
    assert!(states.iter().any(ContactState::in_contact));
    let mut out = vec![ContactOutput::default(); states.len()];
    let mut tau = vec![0.0; nv];
    plant.add_contact_forces(&data, &states, &mut out, &mut tau);
    let mut expected = vec![0.0; nv];
    let mut jp = point_jacobian_buffer(&plant.skeleton);
    let mut jb = body_jacobian_buffer(&plant.skeleton);
    for (i, c) in plant.contacts.iter().enumerate() {
        if !states[i].in_contact() {
            continue;
        }
        point_jacobian_at(&plant.skeleton, &data.skel, c.body, &c.point, &mut jp).expect("dims");
        body_jacobian_at(
            &plant.skeleton,
            &data.skel,
            c.body,
            JacobianFrame::LocalWorldAligned,
            &mut jb,
        )
        .expect("dims");
        for k in 0..nv {
            let jw = Vector3::new(jb[(0, k)], jb[(1, k)], jb[(2, k)]);
            expected[k] += jp.column(k).dot(&out[i].force) + jw.dot(&out[i].torque);
        }
    }
    let scale = expected.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    for k in 0..nv {
        // Both sides sum the same few products in another order: round-off only.
        assert!(
            (tau[k] - expected[k]).abs() <= 1e-11 * scale,
            "DoF {k}: {} vs {}",
            tau[k],
            expected[k]
        );
    }
}

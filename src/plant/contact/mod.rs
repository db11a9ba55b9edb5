//! Point-to-plane foot–ground contacts with reversible stick–slip transitions (Appendix A.4,
//! Eqs. 63–67, Fig. 10, Table 2).
//!
//! A contact is a point fixed on a body (the paper's origin of 𝒦₁, on the 'to'-body) checked
//! against the ground plane z = 0 (the x–y plane of 𝒦₀, fixed to the world, the 'from'-body).
//! This module owns the force law and the discrete contact state machine; it knows nothing about
//! the multibody tree. Its inputs are the point's world position and velocity and the body's
//! orientation and angular velocity ([`ContactKinematics`]); its outputs are the force and torque
//! **on the body** at the point ([`ContactOutput`]). The ground receives the opposite
//! (*actio = reactio*); the caller maps the force to generalised forces as Jᵀf.
//!
//! # Sign convention
//! The paper writes (64) for the force on the 'from'-body (the ground), with r⊥ = z < 0 in
//! contact. Here everything is stated for the body: with penetration d = −z and its rate ḋ = −ż,
//! the normal force on the body is
//!
//! N = κ⊥·d + ρ⊥⁰¹·ḋ + ρ⊥¹¹·d·ḋ, clamped to N ≥ 0 (64),
//!
//! the same law with both signs turned. The ground never pulls: when fast separation would make
//! N negative it is 0.
//!
//! # Discrete state and events
//! [`ContactState`] holds the phase (free, stick or slip), the stick anchor r̄∥ (the point's
//! projection onto the plane at the stick event) and the torsion angle ξ̄ at the stick event. It
//! lives outside the continuous state and changes only in [`ContactState::transition`], which
//! the integrator calls at a located event. [`ContactState::event_values`] gives, per contact,
//! [`EVENTS_PER_CONTACT`] signed functions whose crossing from positive to negative is a
//! transition (so the integrator's direction filter is *falling* for all of them):
//!
//! | phase | slot 0 | slot 1 | slot 2 |
//! |---|---|---|---|
//! | free | z + ε (touch-down) | 1 | 1 |
//! | stick | −z (lift-off) | μ_c·N − ‖f∥‖ (slip, 63) | μ_cφ·N − ‖τ⊥‖ (torsional slip, 63) |
//! | slip | −z (lift-off) | max(‖v∥‖ − v_c, ‖ω⊥‖ − ω_c, ρ∥‖v∥‖ − (1 − η)μ_c·N, ρ_φ‖ω⊥‖ − (1 − η)μ_cφ·N) (stick) | 1 |
//!
//! Stick → slip is an *or* of its two criteria, slip → stick an *and* (Fig. 10), here one
//! function for the whole conjunction: slow in both senses, and a fresh anchor holds. Touch-down
//! enters slip, which is then immediately checked against the stick criteria (a slow touch-down
//! sticks at the touch-down point). Lift-off resets the phase to free ("if there is no contact
//! anymore, the stick–slip state is initialised to slip", i.e. it re-enters through slip at the
//! next touch-down).
//!
//! **Re-seating.** When stick → slip happens while the point moves slower than v_c (and ω⊥ below
//! ω_c), the slip → stick criteria already hold, and the decision scheme of Fig. 10 applied once
//! more sticks again — with a new anchor at the current point, so that the stick spring restarts
//! relaxed. This is the creeping limit of stick–slip: a tangential load that persistently exceeds
//! μ_c·N moves the anchor by about μ_c·N/κ∥ per event. It also keeps slip away from
//! ‖v∥‖ → 0, where the direction of the Coulomb force (65) is undefined. The number of
//! transitions applied at one event is bounded (at most three), so no loop can run away.
//!
//! **Two bands the paper does not have** (`[contact_model]`, ARCHITECTURE.md "Foot–ground contacts").
//! A fresh anchor holds only while its stick force — the damping terms ρ∥·v∥ and ρ_φ·ω⊥, the
//! springs being relaxed — stays within (1 − η) of the static limits (`stick_margin` η). With
//! η = 0 a contact unloading towards lift-off re-seats with its fresh stick force at the limit,
//! and the next crossing follows within nanoseconds, without end (a Zeno sequence; the
//! ζ^θ = −0.05 run stalled on one); with η > 0 the re-seats of one contact are at least
//! η ρ∥ / ((1 − η) κ∥) apart, and below N ≈ ρ∥ v / ((1 − η) μ_c) the contact slips. A free point
//! touches down ε below the plane (`touchdown_depth`): right after a lift-off it sits at z = 0,
//! where the multistep interpolant, which meets a step's start only to within the local error,
//! would make it touch down again at once.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Event functions per contact (see the module table).
pub const EVENTS_PER_CONTACT: usize = 3;

/// Parameters of the point-to-plane stick–slip contact law (Appendix A.4, Table 2), in SI units,
/// shared by all contacts of a model (a model file's `[contact_model]` section reads into it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// Normal stiffness κ⊥ [N/m].
    pub kappa_n: f64,
    /// Linear normal damping ρ⊥⁰¹ [N s/m].
    pub rho_n01: f64,
    /// Nonlinear normal damping ρ⊥¹¹ [N s/m²].
    pub rho_n11: f64,
    /// Viscous slip friction σ [N s/m].
    pub sigma: f64,
    /// Dynamic friction coefficient μ [-].
    pub mu: f64,
    /// Dynamic torsional friction coefficient μ_φ \[m\].
    pub mu_phi: f64,
    /// Slip → stick velocity threshold v_c [m/s].
    pub v_c: f64,
    /// Slip → stick angular velocity threshold ω_c [rad/s].
    pub omega_c: f64,
    /// Tangential stick stiffness κ∥ [N/m].
    pub kappa_t: f64,
    /// Tangential stick damping ρ∥ [N s/m].
    pub rho_t: f64,
    /// Static friction coefficient μ_c [-].
    pub mu_c: f64,
    /// Torsional stick stiffness κ_φ [N m/rad].
    pub kappa_phi: f64,
    /// Torsional stick damping ρ_φ [N m s/rad].
    pub rho_phi: f64,
    /// Static torsional friction coefficient μ_cφ \[m\].
    pub mu_c_phi: f64,
    /// Stick margin η [-], 0 ≤ η < 1: a contact sticks with a fresh anchor (at touch-down, on
    /// re-seating after a slow stick → slip, or slip → stick) only while the fresh stick force,
    /// its damping terms ρ∥·‖v∥‖ and ρ_φ·|ω⊥|, stays within (1 − η) of the static limits μ_c·N
    /// and μ_cφ·N. Not in the paper (Fig. 10 has no margin, i.e. η = 0); η > 0 keeps a contact
    /// that is unloading towards lift-off from re-seating without end (ARCHITECTURE.md,
    /// "Foot–ground contacts").
    pub stick_margin: f64,
    /// Touch-down depth ε \[m\] ≥ 0: a free point touches down when it is ε below the plane
    /// (lift-off stays at the plane). Not in the paper (ε = 0); a band of ε keeps a point that
    /// just lifted off from touching down again on the integrator's round-off, and vice versa
    /// (ARCHITECTURE.md, "Foot–ground contacts").
    pub touchdown_depth: f64,
}

/// A contact point fixed on a body of the skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPoint {
    /// Its name.
    pub name: String,
    /// Index of the body carrying it.
    pub body: usize,
    /// The point in the body's frame \[m\].
    pub point: Vector3<f64>,
}

/// The phase of one contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactPhase {
    /// Point above the plane: no force.
    Free,
    /// In contact, tangentially held by the stick spring at the anchor.
    Stick,
    /// In contact, sliding with Coulomb friction.
    Slip,
}

/// What the multibody model knows about one contact point, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// Point position \[m\].
    pub p: Vector3<f64>,
    /// Point velocity [m/s].
    pub v: Vector3<f64>,
    /// Orientation of the body carrying the point (body → world).
    pub rotation: Matrix3<f64>,
    /// Angular velocity of that body [rad/s].
    pub omega: Vector3<f64>,
}

/// The discrete state of one contact: phase, stick anchor r̄∥ and torsion angle ξ̄ at the stick
/// event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactState {
    /// Current phase.
    pub phase: ContactPhase,
    /// Stick anchor r̄∥ in the plane \[m\]; meaningful in [`ContactPhase::Stick`].
    pub anchor: Vector2<f64>,
    /// Torsion angle ξ̄ = φ̄ + ψ̄ at the stick event \[rad\]; meaningful in stick.
    pub xi_anchor: f64,
}

/// Force and torque that the ground exerts on the body at the contact point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactOutput {
    /// Force on the body, applied at the point \[N\] (the ground receives −force).
    pub force: Vector3<f64>,
    /// Torque on the body about the plane normal through the point [N m] (only z nonzero).
    pub torque: Vector3<f64>,
    /// Normal force N ≥ 0 \[N\].
    pub normal: f64,
}

/// Which transition a located event stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// Free → contact (slot 0 in free).
    TouchDown,
    /// Contact → free (slot 0 in contact).
    LiftOff,
    /// Stick → slip (slot 1 or 2 in stick).
    StickToSlip,
    /// Slip → stick candidate (slot 1 or 2 in slip).
    SlipToStick,
}

/// Torsion angle ξ = φ + ψ of a rotation in the z–x–z Euler decomposition R = Rz(φ)·Rx(θ)·Rz(ψ)
/// (Fig. 11): with R₁₁ + R₂₂ = (1 + cos θ)·cos ξ and R₂₁ − R₁₂ = (1 + cos θ)·sin ξ,
/// ξ = atan2(R₂₁ − R₁₂, R₁₁ + R₂₂), defined for every tilt short of upside down.
#[must_use]
pub fn torsion_angle(r: &Matrix3<f64>) -> f64 {
    (r[(1, 0)] - r[(0, 1)]).atan2(r[(0, 0)] + r[(1, 1)])
}

/// Wraps an angle difference to (−π, π].
fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    // fmod returns |a| < 2π unchanged (exactly); the call is skipped then.
    let mut x = if a.abs() < two_pi { a } else { a % two_pi };
    if x > std::f64::consts::PI {
        x -= two_pi;
    } else if x <= -std::f64::consts::PI {
        x += two_pi;
    }
    x
}

/// Normal force N ≥ 0 on the body (64), from the point's height z and vertical velocity ż.
#[must_use]
pub fn normal_force(p: &ContactParams, z: f64, zdot: f64) -> f64 {
    if z >= 0.0 {
        return 0.0;
    }
    let d = -z;
    let ddot = -zdot;
    (p.kappa_n * d + p.rho_n01 * ddot + p.rho_n11 * d * ddot).max(0.0)
}

impl ContactState {
    /// A contact that is not touching the ground.
    #[must_use]
    pub fn free() -> Self {
        Self {
            phase: ContactPhase::Free,
            anchor: Vector2::zeros(),
            xi_anchor: 0.0,
        }
    }

    /// A contact sticking at the current point (anchor = the point's projection, ξ̄ = ξ). Used for
    /// the initial state of a standing body.
    #[must_use]
    pub fn stick_at(kin: &ContactKinematics) -> Self {
        Self {
            phase: ContactPhase::Stick,
            anchor: kin.p.xy(),
            xi_anchor: torsion_angle(&kin.rotation),
        }
    }

    /// Whether the point is in contact (stick or slip).
    #[must_use]
    pub fn in_contact(&self) -> bool {
        self.phase != ContactPhase::Free
    }

    /// The tangential stick force (66) and torsional stick torque (67) on the body, before any
    /// friction limit: f∥ = −(κ∥·(r∥ − r̄∥) + ρ∥·v∥), τ⊥ = −(κ_φ·Δξ + ρ_φ·ω⊥).
    fn stick_force(&self, p: &ContactParams, kin: &ContactKinematics) -> (Vector2<f64>, f64) {
        let dr = kin.p.xy() - self.anchor;
        let f = -(dr * p.kappa_t + kin.v.xy() * p.rho_t);
        let dxi = wrap(torsion_angle(&kin.rotation) - self.xi_anchor);
        let tau = -(p.kappa_phi * dxi + p.rho_phi * kin.omega.z);
        (f, tau)
    }

    /// Force and torque on the body (64–67).
    ///
    /// `(params, self, kin) => (force at the point, torque about the normal, N)`.
    #[must_use]
    pub fn output(&self, p: &ContactParams, kin: &ContactKinematics) -> ContactOutput {
        match self.phase {
            ContactPhase::Free => ContactOutput::default(),
            ContactPhase::Stick => {
                let n = normal_force(p, kin.p.z, kin.v.z);
                let (ft, tau) = self.stick_force(p, kin);
                ContactOutput {
                    force: Vector3::new(ft.x, ft.y, n),
                    torque: Vector3::new(0.0, 0.0, tau),
                    normal: n,
                }
            }
            ContactPhase::Slip => {
                let n = normal_force(p, kin.p.z, kin.v.z);
                let vt = kin.v.xy();
                let speed = vt.norm();
                // (65): viscous part plus Coulomb part opposing the sliding velocity. At exactly
                // zero speed the direction is undefined and the Coulomb part is zero; the
                // re-seating rule keeps slip away from that point (module docs).
                let dir = if speed > 0.0 {
                    vt / speed
                } else {
                    Vector2::zeros()
                };
                let ft = -(vt * p.sigma + dir * (p.mu * n));
                let w = kin.omega.z;
                let tau = if w != 0.0 {
                    -p.mu_phi * n * w.signum()
                } else {
                    0.0
                };
                ContactOutput {
                    force: Vector3::new(ft.x, ft.y, n),
                    torque: Vector3::new(0.0, 0.0, tau),
                    normal: n,
                }
            }
        }
    }

    /// The [`EVENTS_PER_CONTACT`] event functions of this contact (module table); each
    /// transition is a crossing from positive to negative.
    pub fn event_values(&self, p: &ContactParams, kin: &ContactKinematics, out: &mut [f64]) {
        match self.phase {
            ContactPhase::Free => {
                out[0] = kin.p.z + p.touchdown_depth;
                out[1] = 1.0;
                out[2] = 1.0;
            }
            ContactPhase::Stick => {
                let n = normal_force(p, kin.p.z, kin.v.z);
                let (ft, tau) = self.stick_force(p, kin);
                out[0] = -kin.p.z;
                out[1] = p.mu_c * n - ft.norm();
                out[2] = p.mu_c_phi * n - tau.abs();
            }
            ContactPhase::Slip => {
                out[0] = -kin.p.z;
                out[1] = Self::stick_value(p, kin);
                out[2] = 1.0;
            }
        }
    }

    /// The slip-phase function that is ≤ 0 exactly when the contact may stick with a fresh
    /// anchor at `kin`: the largest of ‖v∥‖ − v_c, |ω⊥| − ω_c (the velocity criteria of Fig. 10,
    /// an *and*), ρ∥·‖v∥‖ − (1 − η)·μ_c·N and ρ_φ·|ω⊥| − (1 − η)·μ_cφ·N (the fresh stick force,
    /// its damping terms only since the springs start relaxed, inside the static limits with
    /// the margin η). For a loaded contact the last two are far below zero and the function is
    /// the paper's criterion. One function for the whole conjunction: two separate ones would
    /// let the one already satisfied sit at zero (a torsional term ρ_φ·|ω⊥| at N = 0, ω⊥ ≈ 0)
    /// and fire on the integrator's round-off while the other keeps the contact slipping.
    fn stick_value(p: &ContactParams, kin: &ContactKinematics) -> f64 {
        let n = normal_force(p, kin.p.z, kin.v.z);
        let keep = 1.0 - p.stick_margin;
        let speed = kin.v.xy().norm();
        let spin = kin.omega.z.abs();
        (speed - p.v_c)
            .max(spin - p.omega_c)
            .max(p.rho_t * speed - keep * p.mu_c * n)
            .max(p.rho_phi * spin - keep * p.mu_c_phi * n)
    }

    /// The transition that a crossing of event `slot` stands for in the current phase, or `None`
    /// for a slot that is inactive in this phase.
    #[must_use]
    pub fn transition_of(&self, slot: usize) -> Option<Transition> {
        match (self.phase, slot) {
            (ContactPhase::Free, 0) => Some(Transition::TouchDown),
            (ContactPhase::Free, _) => None,
            (_, 0) => Some(Transition::LiftOff),
            (ContactPhase::Stick, 1 | 2) => Some(Transition::StickToSlip),
            (ContactPhase::Slip, 1) => Some(Transition::SlipToStick),
            _ => None,
        }
    }

    /// Whether a fresh anchor at `kin` sticks: [`Self::stick_value`] ≤ 0 (at a located slip →
    /// stick event it is, since the event is reported after the crossing).
    fn fresh_stick_holds(p: &ContactParams, kin: &ContactKinematics) -> bool {
        Self::stick_value(p, kin) <= 0.0
    }

    fn stick_here(&mut self, kin: &ContactKinematics) {
        self.phase = ContactPhase::Stick;
        self.anchor = kin.p.xy();
        self.xi_anchor = torsion_angle(&kin.rotation);
    }

    /// Applies the decision scheme of Fig. 10 at a located event of `slot`, at the state `kin`
    /// of that instant; returns whether the discrete state changed.
    ///
    /// After the transition that the slot stands for, the scheme is applied once more to the
    /// new phase (a slow touch-down sticks, a slow stick → slip re-seats the anchor); at most
    /// three transitions happen per call.
    pub fn transition(&mut self, p: &ContactParams, kin: &ContactKinematics, slot: usize) -> bool {
        let before = *self;
        match self.transition_of(slot) {
            None => return false,
            Some(Transition::TouchDown) => {
                self.phase = ContactPhase::Slip;
                if Self::fresh_stick_holds(p, kin) {
                    self.stick_here(kin);
                }
            }
            Some(Transition::LiftOff) => *self = Self::free(),
            Some(Transition::StickToSlip) => {
                self.phase = ContactPhase::Slip;
                if Self::fresh_stick_holds(p, kin) {
                    // Re-seat: stick again with a relaxed spring at the current point.
                    self.stick_here(kin);
                }
            }
            Some(Transition::SlipToStick) => {
                // Slow enough, and a fresh anchor's damping force (the springs start relaxed)
                // within the margin of the static limits; otherwise the contact slips on.
                if Self::fresh_stick_holds(p, kin) {
                    self.stick_here(kin);
                }
            }
        }
        *self != before
    }

    /// Elastic energy stored in the contact \[J\]: normal spring κ⊥·d²/2 and, in stick, the
    /// tangential and torsional stick springs. Used by energy-balance checks.
    #[must_use]
    pub fn elastic_energy(&self, p: &ContactParams, kin: &ContactKinematics) -> f64 {
        if self.phase == ContactPhase::Free || kin.p.z >= 0.0 {
            return 0.0;
        }
        let d = -kin.p.z;
        let mut e = 0.5 * p.kappa_n * d * d;
        if self.phase == ContactPhase::Stick {
            let dr = kin.p.xy() - self.anchor;
            let dxi = wrap(torsion_angle(&kin.rotation) - self.xi_anchor);
            e += 0.5 * p.kappa_t * dr.norm_squared() + 0.5 * p.kappa_phi * dxi * dxi;
        }
        e
    }
}

#[cfg(test)]
mod tests;

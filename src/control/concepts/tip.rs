//! The Günther–Wagner (2016) triple-inverted-pendulum stance law (43), TIP(12&23&34): joint
//! stiffnesses about nominal angles at hip, knee and ankle FE, plus a hip term on the
//! centre of mass's antero-posterior error.
//!
//! ```text
//! τ^des_Hp = k_Hp (θ_Hp − θ_Hp,0) + g_Hp (x_COM − x_COM^des)
//! τ^des_Kn = k_Kn (θ_Kn − θ_Kn,0)
//! τ^des_An = k_An (θ_An − θ_An,0)                                  (43), per leg
//! x_COM^des = (x_An,l + x_An,r)/2 + x_COM,0
//! ```
//!
//! The signs are the paper's, literally. With K_θ < 0 (muscles are restoring springs) and
//! (42), a torque error τ_MTU > τ^des moves the postural plan to larger θ; under the
//! gravitational load the muscles carry, a larger θ lowers the torque they must deliver while
//! τ^des = k(θ − θ0) rises, so the quasi-static torque loop closes with the rate
//! −(k + m g h) — the law is stabilising in this architecture as printed.

use super::{ConceptInputs, ConceptKind, MovementConcept};

/// One leg's three DoFs of (43) with their gains and nominal angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipLeg {
    /// DoF indices (hip FE, knee FE, ankle FE).
    pub dofs: [usize; 3],
    /// k \[N m/rad\] for hip, knee, ankle.
    pub k: [f64; 3],
    /// Nominal angles θ_·,0 \[rad\] for hip, knee, ankle.
    pub nominal: [f64; 3],
}

/// The stance law (43) for one or more legs.
#[derive(Debug, Clone)]
pub struct TipConcept {
    legs: Vec<TipLeg>,
    dofs: Vec<usize>,
    g_hp: f64,
    x_com0: f64,
}

impl TipConcept {
    /// The law for `legs` with hip COM gain `g_hp` \[N\] and COM set-point offset `x_com0` \[m\]
    /// anterior to the mean ankle position.
    #[must_use]
    pub fn new(legs: Vec<TipLeg>, g_hp: f64, x_com0: f64) -> Self {
        let dofs = legs.iter().flat_map(|l| l.dofs).collect();
        Self {
            legs,
            dofs,
            g_hp,
            x_com0,
        }
    }

    /// The legs.
    #[must_use]
    pub fn legs(&self) -> &[TipLeg] {
        &self.legs
    }

    /// The COM set-point x_COM^des \[m\] (43).
    #[must_use]
    pub fn x_com_des(&self, input: &ConceptInputs<'_>) -> f64 {
        0.5 * (input.x_ankle_l + input.x_ankle_r) + self.x_com0
    }

    /// (43) with the given nominal angles and stiffness factor per leg (used by the squat).
    pub(crate) fn torques_with(
        &self,
        input: &ConceptInputs<'_>,
        nominal: impl Fn(usize, &TipLeg) -> [f64; 3],
        k_factor: f64,
        out: &mut [f64],
    ) {
        let com = self.g_hp * (input.x_com - self.x_com_des(input));
        for (li, leg) in self.legs.iter().enumerate() {
            let nom = nominal(li, leg);
            for a in 0..3 {
                let th = input.theta[leg.dofs[a]];
                out[3 * li + a] = k_factor * leg.k[a] * (th - nom[a]);
            }
            out[3 * li] += com;
        }
    }
}

impl MovementConcept for TipConcept {
    fn name(&self) -> &str {
        "tip"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Torque
    }
    fn dofs(&self) -> &[usize] {
        &self.dofs
    }
    fn evaluate(&self, input: &ConceptInputs<'_>, out: &mut [f64]) {
        self.torques_with(input, |_, leg| leg.nominal, 1.0, out);
    }
}

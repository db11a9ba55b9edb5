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
//! # Which torque convention
//! Günther and Wagner (2016) write (43) for joint moments whose positive k is a restoring
//! stiffness: k = m g h is the *critical* stiffness that just balances the gravitational
//! toppling torque m g h (θ − θ0) of an inverted pendulum. τ_MTU of (9), against which (38)
//! compares τ^des, is the generalised force −Rᵀ f, positive along +θ; in it a restoring
//! stiffness is −k (θ − θ0). [`TipConvention::Restoring`] (the default) therefore uses
//! τ^des = −(43): k > 0 restores, and g_Hp = −400 N keeps its meaning of Günther and Wagner.
//! [`TipConvention::Literal`] uses (43) as printed, in which k = m g h doubles the toppling
//! torque.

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

/// The sign convention of (43) (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TipConvention {
    /// τ^des = −(43): positive k restores (the default).
    #[default]
    Restoring,
    /// τ^des = (43) as printed.
    Literal,
}

/// x_COM^des = (x_An,l + x_An,r)/2 + x_COM,0 \[m\] (43).
fn com_set_point(input: &ConceptInputs<'_>, x_com0: f64) -> f64 {
    0.5 * (input.x_ankle_l + input.x_ankle_r) + x_com0
}

/// The stance law (43) for one or more legs.
#[derive(Debug, Clone)]
pub struct TipConcept {
    legs: Vec<TipLeg>,
    dofs: Vec<usize>,
    g_hp: f64,
    x_com0: f64,
    sign: f64,
}

impl TipConcept {
    /// The law for `legs` with hip COM gain `g_hp` \[N\] and COM set-point offset `x_com0` \[m\]
    /// anterior to the mean ankle position, in the sign `convention`.
    #[must_use]
    pub fn new(legs: Vec<TipLeg>, g_hp: f64, x_com0: f64, convention: TipConvention) -> Self {
        let dofs = legs.iter().flat_map(|l| l.dofs).collect();
        let sign = match convention {
            TipConvention::Restoring => -1.0,
            TipConvention::Literal => 1.0,
        };
        Self {
            legs,
            dofs,
            g_hp,
            x_com0,
            sign,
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
        com_set_point(input, self.x_com0)
    }

    /// x_COM,0 \[m\], the set-point's offset anterior to the mean ankle position.
    #[must_use]
    pub fn x_com0(&self) -> f64 {
        self.x_com0
    }

    /// (43) with the given nominal angles, stiffness factor and set-point offset x_COM,0 \[m\]
    /// (used by the squat, whose nominal posture and set-point move).
    pub(crate) fn torques_with(
        &self,
        input: &ConceptInputs<'_>,
        nominal: impl Fn(usize, &TipLeg) -> [f64; 3],
        k_factor: f64,
        x_com0: f64,
        out: &mut [f64],
    ) {
        let com = self.g_hp * (input.x_com - com_set_point(input, x_com0));
        for (li, leg) in self.legs.iter().enumerate() {
            let nom = nominal(li, leg);
            for a in 0..3 {
                let th = input.theta[leg.dofs[a]];
                out[3 * li + a] = self.sign * k_factor * leg.k[a] * (th - nom[a]);
            }
            out[3 * li] += self.sign * com;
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
        self.torques_with(input, |_, leg| leg.nominal, 1.0, self.x_com0, out);
    }
    fn x_com_offset(&self, _t: f64) -> Option<f64> {
        Some(self.x_com0)
    }
}

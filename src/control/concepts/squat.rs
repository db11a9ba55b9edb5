//! The squat (Sect. 3.5): the stance law (43) with time-varying nominal angles and doubled
//! stiffnesses.
//!
//! The ankle's nominal angle ramps to more dorsiflexion (45): from θ_An,0(0) it falls linearly
//! by θ*_An over Δt from t*, holds for Δt, and returns linearly over Δt. Knee and hip follow so
//! that the hip joint stays at its initial antero-posterior position over the ankle and the
//! pelvis keeps its orientation. With α = −θ_An,0 (dorsiflexion, shank tilted forward),
//! α(0) = −θ_An,0(0) and r = L_shank/L_thigh, the knee sits L_S sin α ahead of the ankle and the
//! hip L_S sin α − L_T sin φ_T, φ_T the thigh's backward tilt; the knee angle is α + φ_T. Holding
//! the hip's x at its initial value (φ_T(0) = 0, i.e. θ_Kn,0(0) = α(0)) gives
//!
//! ```text
//! θ_Kn,0(t) = α + asin(r (sin α − sin α(0)))                  (46, as derived in MODEL.md §4)
//! θ_Hp,0(t) = −θ_Kn,0(t) − θ_An,0(t)                           (47)
//! ```
//!
//! The paper's printed (46), asin(−r sin θ_An,0) − θ_An,0 − θ_An,0(0), does not return the
//! initial knee angle at t = 0 (it gives 15.2° instead of 5° for the DHM); the form above is the
//! one implemented. It reproduces the stance nominal angles (Hp 0°, Kn 5°, An −5°) before t*.

use super::{ConceptInputs, ConceptKind, MovementConcept, TipConcept, TipLeg};
use crate::control::ControlError;

/// The timing and geometry of the squat plan (45–47).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquatPlan {
    /// t* \[s\], the start of the downward phase.
    pub t_start: f64,
    /// Δt \[s\], the duration of each of the three phases (down, hold, up).
    pub phase_duration: f64,
    /// θ*_An \[rad\] > 0, the additional ankle dorsiflexion at the bottom.
    pub ankle_amplitude: f64,
    /// r = L_shank / L_thigh \[–\].
    pub shank_thigh_ratio: f64,
    /// The factor on every k of (43) (2 in the paper).
    pub k_factor: f64,
}

impl SquatPlan {
    /// The ramp of (45) in [0, 1]: 0 before t*, rising over Δt, 1 for Δt, falling over Δt.
    #[must_use]
    pub fn ramp(&self, t: f64) -> f64 {
        let s = (t - self.t_start) / self.phase_duration;
        if s <= 0.0 {
            0.0
        } else if s <= 1.0 {
            s
        } else if s <= 2.0 {
            1.0
        } else if s <= 3.0 {
            3.0 - s
        } else {
            0.0
        }
    }

    /// The nominal (hip, knee, ankle) FE angles \[rad\] at time t for a leg whose initial
    /// nominal ankle angle is `ankle0` (45–47).
    #[must_use]
    pub fn nominal(&self, t: f64, ankle0: f64) -> [f64; 3] {
        let an = ankle0 - self.ankle_amplitude * self.ramp(t);
        let alpha = -an;
        let alpha0 = -ankle0;
        let kn = alpha + (self.shank_thigh_ratio * (alpha.sin() - alpha0.sin())).asin();
        [-kn - an, kn, an]
    }
}

/// The squat: [`TipConcept`] with the nominal angles of [`SquatPlan`] and k scaled.
#[derive(Debug, Clone)]
pub struct SquatConcept {
    tip: TipConcept,
    plan: SquatPlan,
}

impl SquatConcept {
    /// The squat on top of a stance law.
    ///
    /// # Errors
    /// [`ControlError::Config`] when a plan value is not finite or not positive, or when the
    /// bottom of the squat has no knee angle (|r (sin α − sin α(0))| > 1).
    pub fn new(tip: TipConcept, plan: SquatPlan) -> Result<Self, ControlError> {
        let ok = plan.t_start.is_finite()
            && plan.phase_duration > 0.0
            && plan.phase_duration.is_finite()
            && plan.ankle_amplitude.is_finite()
            && plan.shank_thigh_ratio > 0.0
            && plan.shank_thigh_ratio.is_finite()
            && plan.k_factor.is_finite();
        if !ok {
            return Err(ControlError::Config(format!(
                "squat plan: every value must be finite, Δt and r > 0 ({plan:?})"
            )));
        }
        for leg in tip.legs() {
            let a0 = -leg.nominal[2];
            let a1 = a0 + plan.ankle_amplitude;
            let arg = plan.shank_thigh_ratio * (a1.sin() - a0.sin());
            if !(arg.abs() <= 1.0) {
                return Err(ControlError::Config(format!(
                    "squat plan: no knee angle keeps the hip over the ankle at {:.1}° of \
                     dorsiflexion (r (sin α − sin α0) = {arg:.3})",
                    a1.to_degrees()
                )));
            }
        }
        Ok(Self { tip, plan })
    }

    /// The plan.
    #[must_use]
    pub fn plan(&self) -> &SquatPlan {
        &self.plan
    }

    /// The nominal (hip, knee, ankle) angles of `leg` at time t \[rad\].
    #[must_use]
    pub fn nominal(&self, t: f64, leg: &TipLeg) -> [f64; 3] {
        self.plan.nominal(t, leg.nominal[2])
    }
}

impl MovementConcept for SquatConcept {
    fn name(&self) -> &str {
        "squat"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Torque
    }
    fn dofs(&self) -> &[usize] {
        self.tip.dofs()
    }
    fn evaluate(&self, input: &ConceptInputs<'_>, out: &mut [f64]) {
        self.tip.torques_with(
            input,
            |_, leg| self.plan.nominal(input.t, leg.nominal[2]),
            self.plan.k_factor,
            out,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> SquatPlan {
        SquatPlan {
            t_start: 10.0,
            phase_duration: 5.0,
            ankle_amplitude: 15f64.to_radians(),
            shank_thigh_ratio: 0.4426 / 0.4244,
            k_factor: 2.0,
        }
    }

    #[test]
    fn stance_angles_before_and_after_and_hip_kept_over_the_ankle() {
        let p = plan();
        let a0 = (-5f64).to_radians();
        for t in [0.0, 10.0, 25.0, 40.0] {
            let n = p.nominal(t, a0);
            assert!(
                n[0].abs() < 1e-15 && (n[1] - 5f64.to_radians()).abs() < 1e-15,
                "{n:?}"
            );
        }
        let (ls, lt) = (0.4426, 0.4244);
        for t in [11.0, 15.0, 17.5, 22.0] {
            let [hp, kn, an] = p.nominal(t, a0);
            // Shank tilt α = −θ_An forward, thigh tilt backward φ = θ_Kn − α.
            let x_hip = ls * (-an).sin() - lt * (kn + an).sin();
            let x_hip0 = ls * (-a0).sin();
            assert!((x_hip - x_hip0).abs() < 1e-12, "t = {t}");
            assert!((hp + kn + an).abs() < 1e-15);
        }
        assert!((p.nominal(17.5, a0)[2] - (-20f64).to_radians()).abs() < 1e-12);
    }
}

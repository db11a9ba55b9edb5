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
//! θ_Kn,0(t) = α + asin(r (sin α − sin α(0)))                  (46, as derived in docs/model.md §4)
//! θ_Hp,0(t) = −θ_Kn,0(t) − θ_An,0(t)                           (47)
//! ```
//!
//! The paper's printed (46), asin(−r sin θ_An,0) − θ_An,0 − θ_An,0(0), does not return the
//! initial knee angle at t = 0 (it gives 15.2° instead of 5° for the DHM); the form above is the
//! one implemented. It reproduces the stance nominal angles (Hp 0°, Kn 5°, An −5°) before t*.
//!
//! # The centre-of-mass set-point
//! (43)'s x_COM,0 is the COM's offset ahead of the ankles "in accordance to" the nominal
//! posture (Sect. 3.2; docs/model.md §4: the model's offset at the nominal posture), so that the
//! nominal posture is the law's equilibrium. The squat moves the nominal posture: with the hip
//! kept over its initial x, the shanks and thighs lean forward and the COM of the nominal
//! posture moves ahead of the ankles (by 1.8 cm at the slow squat's bottom on the DHM). With a
//! [`SquatComShift`] the set-point follows it, x_COM,0(t) = x_COM,0 + Δ(s(t)), Δ the COM shift
//! of the nominal posture at ramp s (tabulated from the body when the concept is built);
//! without one x_COM,0 stays at its stance value and the COM term pulls the body back from the
//! nominal posture (`[controller.squat] com_setpoint = "fixed"`).

use super::{ConceptInputs, ConceptKind, MovementConcept, TipConcept, TipLeg};
use crate::control::{ControlError, Rule};

/// Why a squat plan or COM shift is refused ([`ControlError::Squat`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SquatProblem {
    /// Fewer than two samples of Δ(s).
    #[error("COM shift: {len} samples, need at least 2")]
    ShiftSamples {
        /// The samples given.
        len: usize,
    },
    /// A sample of Δ(s) that is not finite, or Δ(0) ≠ 0.
    #[error("COM shift: sample #{index} = {value} m must be finite (and 0 at #0)")]
    ShiftSample {
        /// The sample's index.
        index: usize,
        /// Its value \[m\].
        value: f64,
    },
    /// A plan value out of its range.
    #[error("plan: `{field}` = {value}: {rule}")]
    Plan {
        /// The [`SquatPlan`] field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        rule: Rule,
    },
    /// The bottom of the squat has no knee angle, |r (sin α − sin α0)| > 1.
    #[error(
        "plan: no knee angle keeps the hip over the ankle at {dorsiflexion_deg:.1}° of \
         dorsiflexion (r (sin α − sin α0) = {arg:.3})"
    )]
    NoKneeAngle {
        /// The ankle angle at the bottom \[°\].
        dorsiflexion_deg: f64,
        /// r (sin α − sin α0).
        arg: f64,
    },
}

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

/// Δ(s), the antero-posterior shift of the COM of the squat's nominal posture relative to the
/// mean ankle position, from s = 0 (the stance posture) to s = 1 (the bottom) \[m\], sampled at
/// equal steps of the ramp s and interpolated linearly.
#[derive(Debug, Clone, PartialEq)]
pub struct SquatComShift {
    samples: Vec<f64>,
}

impl SquatComShift {
    /// The shift from `samples` Δ(s_i), s_i = i/(n − 1), with Δ(0) = 0.
    ///
    /// # Errors
    /// [`ControlError::Squat`] with fewer than two samples, a non-finite one, or Δ(0) ≠ 0.
    pub fn new(samples: Vec<f64>) -> Result<Self, ControlError> {
        if samples.len() < 2 {
            return Err(ControlError::Squat(SquatProblem::ShiftSamples {
                len: samples.len(),
            }));
        }
        if let Some((index, &value)) = samples
            .iter()
            .enumerate()
            .find(|&(i, x)| !x.is_finite() || (i == 0 && *x != 0.0))
        {
            return Err(ControlError::Squat(SquatProblem::ShiftSample {
                index,
                value,
            }));
        }
        Ok(Self { samples })
    }

    /// Δ(s) \[m\] for s in [0, 1] (clamped), linear between the samples; exactly 0 at s = 0.
    #[must_use]
    pub fn at(&self, s: f64) -> f64 {
        let n = self.samples.len() - 1;
        let x = s.clamp(0.0, 1.0) * n as f64;
        // x ≥ 0, so the cast truncates towards zero; the last interval takes s = 1.
        let i = (x as usize).min(n - 1);
        let w = x - i as f64;
        if w == 0.0 {
            self.samples[i]
        } else {
            self.samples[i] + w * (self.samples[i + 1] - self.samples[i])
        }
    }
}

/// The squat: [`TipConcept`] with the nominal angles of [`SquatPlan`] and k scaled, and the COM
/// set-point moved with the nominal posture when a [`SquatComShift`] is given.
#[derive(Debug, Clone)]
pub struct SquatConcept {
    tip: TipConcept,
    plan: SquatPlan,
    com_shift: Option<SquatComShift>,
}

impl SquatConcept {
    /// The squat on top of a stance law; `com_shift`: the set-point's shift with the nominal
    /// posture (module docs), `None` for a fixed x_COM,0.
    ///
    /// # Errors
    /// [`ControlError::Squat`] when a plan value is not finite or not positive, or when the
    /// bottom of the squat has no knee angle (|r (sin α − sin α(0))| > 1).
    pub fn new(
        tip: TipConcept,
        plan: SquatPlan,
        com_shift: Option<SquatComShift>,
    ) -> Result<Self, ControlError> {
        for (field, value, rule) in [
            ("t_start", plan.t_start, Rule::Finite),
            ("phase_duration", plan.phase_duration, Rule::Positive),
            ("ankle_amplitude", plan.ankle_amplitude, Rule::Finite),
            ("shank_thigh_ratio", plan.shank_thigh_ratio, Rule::Positive),
            ("k_factor", plan.k_factor, Rule::Finite),
        ] {
            if !rule.holds(value) {
                return Err(ControlError::Squat(SquatProblem::Plan {
                    field,
                    value,
                    rule,
                }));
            }
        }
        for leg in tip.legs() {
            let a0 = -leg.nominal[2];
            let a1 = a0 + plan.ankle_amplitude;
            let arg = plan.shank_thigh_ratio * (a1.sin() - a0.sin());
            if !(arg.abs() <= 1.0) {
                return Err(ControlError::Squat(SquatProblem::NoKneeAngle {
                    dorsiflexion_deg: a1.to_degrees(),
                    arg,
                }));
            }
        }
        Ok(Self {
            tip,
            plan,
            com_shift,
        })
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

    /// x_COM,0 at time t \[m\]: the stance law's, shifted with the nominal posture if the
    /// concept has a [`SquatComShift`].
    #[must_use]
    pub fn x_com0_at(&self, t: f64) -> f64 {
        match &self.com_shift {
            Some(d) => self.tip.x_com0() + d.at(self.plan.ramp(t)),
            None => self.tip.x_com0(),
        }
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
            self.x_com0_at(input.t),
            out,
        );
    }
    fn x_com_offset(&self, t: f64) -> Option<f64> {
        Some(self.x_com0_at(t))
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

    #[test]
    fn com_shift_interpolates_its_samples_and_is_zero_in_stance() {
        let d = SquatComShift::new(vec![0.0, 0.004, 0.010]).expect("valid");
        assert_eq!(d.at(0.0).to_bits(), 0f64.to_bits());
        assert_eq!(d.at(-1.0), 0.0);
        assert_eq!(d.at(0.5), 0.004);
        assert_eq!(d.at(1.0), 0.010);
        assert_eq!(d.at(2.0), 0.010);
        assert!((d.at(0.25) - 0.002).abs() < 1e-18);
        assert!((d.at(0.75) - 0.007).abs() < 1e-17);
        assert!(SquatComShift::new(vec![0.0]).is_err());
        assert!(SquatComShift::new(vec![0.001, 0.002]).is_err());
        assert!(SquatComShift::new(vec![0.0, f64::NAN]).is_err());
    }
}

//! The `[controller]` section resolved for a layout: the runtime [`ControllerConfig`] and the
//! movement concepts, with the squat's COM shift sampled from the body.

use crate::control::concepts::{
    SquatComShift, SquatConcept, SquatPlan, TipConcept, TipLeg, TrajectoryConcept,
};
use crate::control::{
    ControlError, ControlLayout, ControllerConfig, MovementConcept, Per, PidGains,
};

use super::{ComSetpointSpec, ConceptName, ControllerSpec, PidSpec};

impl ControllerSpec {
    /// Resolves the section for a layout: per-DoF gains by name, per-MTU values from the
    /// defaults, the 1/l_CEopt rule and the overrides. `l_ce_opt` \[m\] and `d_sde` \[–\] are the
    /// layout's MTUs' values.
    ///
    /// # Errors
    /// [`ControlError::MissingDofEntry`] for a DoF of the layout without an entry,
    /// [`ControlError::UnknownDof`] / [`ControlError::UnknownMtu`] for a name the layout does not
    /// have, [`ControlError::Length`] / [`ControlError::Value`] for MTU values of the wrong
    /// number or a resolved value out of range.
    pub fn resolve(
        &self,
        layout: &ControlLayout,
        l_ce_opt: &[f64],
        d_sde: &[f64],
    ) -> Result<ControllerConfig, ControlError> {
        let (n, m) = (layout.n_dof(), layout.n_mtu());
        Per::Mtu.check(&[("l_CEopt", l_ce_opt.len()), ("D_SDE", d_sde.len())], m)?;
        let mut cfg = ControllerConfig::new(n, l_ce_opt);
        cfg.see_ce_ratio = self.see_ce_ratio;
        cfg.joint_stiffness = self.joint_stiffness;
        cfg.torque_to_angle = self.torque_to_angle;
        cfg.tau_derivative_time_constant = self.tau_derivative_time_constant;
        cfg.rank_tolerance = self.rank_tolerance;
        cfg.d_sde = d_sde.to_vec();
        let mut seen = vec![false; n];
        for d in &self.dof {
            let j = layout
                .dof_index(&d.name)
                .ok_or_else(|| ControlError::UnknownDof {
                    at: "controller.dof",
                    name: d.name.clone(),
                })?;
            seen[j] = true;
            let set = |g: &mut PidGains, s: &PidSpec| {
                g.p[j] = s.p;
                g.i[j] = s.i;
                g.d[j] = s.d;
                g.integral_limit[j] = s.integral_limit.unwrap_or(f64::INFINITY);
            };
            set(&mut cfg.theta_lambda, &d.theta_lambda);
            set(&mut cfg.theta, &d.theta);
            if let Some(t) = &d.tau {
                set(&mut cfg.tau, t);
            }
            cfg.zeta_theta[j] = d.zeta_theta;
            cfg.delays.theta[j] = d.delay_theta;
            cfg.delays.tau[j] = d.delay_tau;
        }
        if let Some(j) = seen.iter().position(|s| !s) {
            return Err(ControlError::MissingDofEntry {
                dof: layout.dof_names[j].clone(),
            });
        }
        cfg.zeta_u.fill(self.zeta_u);
        cfg.d_lambda.fill(self.d_lambda);
        cfg.delays.lambda.fill(self.delay_lambda);
        for (p, l) in cfg.p_lambda.iter_mut().zip(l_ce_opt) {
            *p = self.p_lambda_times_l_ce_opt / l;
        }
        for o in &self.mtu {
            let k = layout
                .mtu_index(&o.name)
                .ok_or_else(|| ControlError::UnknownMtu {
                    name: o.name.clone(),
                })?;
            if let Some(x) = o.zeta_u {
                cfg.zeta_u[k] = x;
            }
            if let Some(x) = o.p_lambda {
                cfg.p_lambda[k] = x;
            }
            if let Some(x) = o.d_lambda {
                cfg.d_lambda[k] = x;
            }
            if let Some(x) = o.delay_lambda {
                cfg.delays.lambda[k] = x;
            }
        }
        cfg.check(n, m)?;
        Ok(cfg)
    }

    /// The movement concepts of `concepts` for a layout. `x_com0_model` \[m\] is the model's COM
    /// offset ahead of the mean ankle position at the nominal posture, used when
    /// `[controller.tip]` has no `x_com0`. `com_offset` evaluates the body's COM offset ahead
    /// of the mean ankle position \[m\] with the given DoFs (controller indices) at the given
    /// angles \[rad\] and every other DoF as in the initial posture; the squat with
    /// `com_setpoint = "nominal"` needs it for its [`SquatComShift`] (sampled at
    /// [`SQUAT_COM_SAMPLES`] ramp values).
    ///
    /// # Errors
    /// [`ControlError::UnknownDof`] for an unknown DoF name, [`ControlError::MissingTable`],
    /// [`ControlError::NoComOffset`] for no x_COM,0 at all, [`ControlError::Squat`] /
    /// [`ControlError::Trajectory`] for an infeasible squat or trajectory,
    /// [`ControlError::NominalComNeedsBody`] for a nominal COM set-point without `com_offset`.
    pub fn concepts(
        &self,
        layout: &ControlLayout,
        x_com0_model: Option<f64>,
        mut com_offset: Option<&mut ComOffsetFn<'_>>,
    ) -> Result<Vec<Box<dyn MovementConcept>>, ControlError> {
        let dof = |name: &str| {
            layout
                .dof_index(name)
                .ok_or_else(|| ControlError::UnknownDof {
                    at: "concept DoF",
                    name: name.to_string(),
                })
        };
        let missing = |table| ControlError::MissingTable { table };
        let tip = || -> Result<TipConcept, ControlError> {
            let t = self.tip.as_ref().ok_or_else(|| missing("tip"))?;
            let x_com0 = t.x_com0.or(x_com0_model).ok_or(ControlError::NoComOffset)?;
            let legs = t
                .leg
                .iter()
                .map(|l| {
                    Ok(TipLeg {
                        dofs: [dof(&l.dofs[0])?, dof(&l.dofs[1])?, dof(&l.dofs[2])?],
                        k: l.k,
                        nominal: l.nominal_deg.map(f64::to_radians),
                    })
                })
                .collect::<Result<Vec<_>, ControlError>>()?;
            Ok(TipConcept::new(legs, t.g_hp, x_com0, t.convention))
        };
        let mut out: Vec<Box<dyn MovementConcept>> = Vec::new();
        for c in &self.concepts {
            match c {
                ConceptName::Tip => out.push(Box::new(tip()?)),
                ConceptName::Squat => {
                    let s = self.squat.as_ref().ok_or_else(|| missing("squat"))?;
                    let plan = SquatPlan {
                        t_start: s.t_start,
                        phase_duration: s.phase_duration,
                        ankle_amplitude: s.ankle_amplitude_deg.to_radians(),
                        shank_thigh_ratio: s.shank_length / s.thigh_length,
                        k_factor: s.k_factor,
                    };
                    let tip = tip()?;
                    let shift = match s.com_setpoint {
                        ComSetpointSpec::Fixed => None,
                        ComSetpointSpec::Nominal => {
                            let f = com_offset
                                .as_deref_mut()
                                .ok_or(ControlError::NominalComNeedsBody)?;
                            Some(squat_com_shift(&tip, &plan, f)?)
                        }
                    };
                    out.push(Box::new(SquatConcept::new(tip, plan, shift)?));
                }
                ConceptName::Trajectory => {
                    let t = self
                        .trajectory
                        .as_ref()
                        .ok_or_else(|| missing("trajectory"))?;
                    let dofs = t
                        .dofs
                        .iter()
                        .map(|n| dof(n))
                        .collect::<Result<Vec<_>, _>>()?;
                    let rows: Vec<Vec<f64>> = t
                        .angles_deg
                        .iter()
                        .map(|r| r.iter().map(|a| a.to_radians()).collect())
                        .collect();
                    out.push(Box::new(TrajectoryConcept::new(
                        dofs,
                        t.times.clone(),
                        &rows,
                    )?));
                }
            }
        }
        Ok(out)
    }
}

/// The body's COM offset ahead of the mean ankle position \[m\] with the given DoFs
/// (controller indices) at the given angles \[rad\], the others as in the initial posture
/// ([`ControllerSpec::concepts`]).
pub type ComOffsetFn<'a> = dyn FnMut(&[(usize, f64)]) -> f64 + 'a;

/// The number of ramp values at which the squat's COM shift is sampled (0, 1/100, …, 1).
pub const SQUAT_COM_SAMPLES: usize = 101;

/// Δ(s) of the squat plan on `tip`'s legs: the COM offset of the nominal posture at ramp s
/// less its value at s = 0, from the body's `com_offset`.
fn squat_com_shift(
    tip: &TipConcept,
    plan: &SquatPlan,
    com_offset: &mut ComOffsetFn<'_>,
) -> Result<SquatComShift, ControlError> {
    let n = SQUAT_COM_SAMPLES;
    // The ramp reaches s at t = t* + s Δt.
    let posture = |s: f64| -> Vec<(usize, f64)> {
        let t = plan.t_start + s * plan.phase_duration;
        tip.legs()
            .iter()
            .flat_map(|leg| {
                let nom = plan.nominal(t, leg.nominal[2]);
                (0..3).map(move |a| (leg.dofs[a], nom[a]))
            })
            .collect()
    };
    let c0 = com_offset(&posture(0.0));
    let samples = (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                com_offset(&posture(i as f64 / (n - 1) as f64)) - c0
            }
        })
        .collect();
    SquatComShift::new(samples)
}

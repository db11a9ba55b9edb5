//! One joint side's least-squares problem: the data curves, the MTUs' paths sampled on the
//! active and passive grids, the model curves, the residuals and the data-derived start.

use super::super::{
    AndersonRow, AndersonTable, FitError, PathSamples, StrengthJointSpec, StrengthSpec, Subject,
    mtu_torques, path_samples,
};
use super::{MtuValues, passive_tolerance};
use crate::plant::activation::ActivationParams;
use crate::plant::assembly::Plant;
use crate::plant::muscle::{MtuParams, MuscleParameterSet, l_see0_for_length};

/// The context of one joint side: data rows, paths sampled on both grids.
pub(super) struct JointProblem<'a> {
    pub(super) subject: Subject,
    spec: &'a StrengthSpec,
    pub(super) ext_row: AndersonRow,
    pub(super) flex_row: AndersonRow,
    act: ActivationParams,
    pub(super) set: MuscleParameterSet,
    pub(super) active_deg: Vec<f64>,
    passive_deg: Vec<f64>,
    pub(super) ext_active: PathSamples,
    pub(super) flex_active: PathSamples,
    ext_passive: PathSamples,
    flex_passive: PathSamples,
    sign_tau: f64,
    /// The data's curves (active ext, active flex, passive), computed once.
    pub(super) data: (Vec<f64>, Vec<f64>, Vec<f64>),
}

/// The paths of MTU `name` sampled over DoF `dof` at the angles `deg` (Anderson's, turned
/// into the model's by `sign`).
fn sample(
    plant: &Plant,
    name: &str,
    dof: &str,
    deg: &[f64],
    sign: f64,
) -> Result<PathSamples, FitError> {
    let rad: Vec<f64> = deg.iter().map(|d| sign * d.to_radians()).collect();
    path_samples(plant, name, dof, &rad)
}

impl<'a> JointProblem<'a> {
    /// The problem of `joint` on `side`: its data rows, the curves and the MTUs' paths
    /// sampled on its active and passive grids.
    pub(super) fn new(
        plant: &Plant,
        spec: &'a StrengthSpec,
        subject: Subject,
        table: &AndersonTable,
        joint: &StrengthJointSpec,
        side: &str,
    ) -> Result<Self, FitError> {
        let row = |dir: &str| {
            table
                .row(&joint.joint, dir, &spec.sex, &spec.age)
                .cloned()
                .map_err(FitError::from)
        };
        let dof = format!("{}_{side}", joint.dof);
        let (ex, fx) = (
            format!("{}_{side}", joint.extensor),
            format!("{}_{side}", joint.flexor),
        );
        let active_deg = spec.grid(joint.active_range_deg);
        let passive_deg = spec.grid(joint.passive_range_deg);
        let s = joint.angle_sign;
        let mut prob = Self {
            subject,
            spec,
            ext_row: row("extension")?,
            flex_row: row("flexion")?,
            act: plant.muscles.activation,
            set: plant.muscles.set,
            ext_active: sample(plant, &ex, &dof, &active_deg, s)?,
            flex_active: sample(plant, &fx, &dof, &active_deg, s)?,
            ext_passive: sample(plant, &ex, &dof, &passive_deg, s)?,
            flex_passive: sample(plant, &fx, &dof, &passive_deg, s)?,
            active_deg,
            passive_deg,
            sign_tau: joint.extension_torque_sign,
            data: (Vec::new(), Vec::new(), Vec::new()),
        };
        prob.data = prob.data_curves();
        Ok(prob)
    }

    /// Model curves (active ext, active flex on the active grid; passive on the passive grid).
    pub(super) fn model(&self, ex: &MtuParams, fx: &MtuParams) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let st = self.sign_tau;
        let t = |p: &MtuParams, s: &PathSamples, u: f64| mtu_torques(p, &self.act, s, u);
        let (e1, e0) = (t(ex, &self.ext_active, 1.0), t(ex, &self.ext_active, 0.0));
        let (f1, f0) = (t(fx, &self.flex_active, 1.0), t(fx, &self.flex_active, 0.0));
        let act_ext = e1.iter().zip(&e0).map(|(a, b)| st * (a - b)).collect();
        let act_flex = f1.iter().zip(&f0).map(|(a, b)| -st * (a - b)).collect();
        let (pe, pf) = (
            t(ex, &self.ext_passive, 0.0),
            t(fx, &self.flex_passive, 0.0),
        );
        let passive = pe.iter().zip(&pf).map(|(a, b)| st * (a + b)).collect();
        (act_ext, act_flex, passive)
    }

    /// The data's curves (active ext, active flex on the active grid; passive on the
    /// passive grid).
    fn data_curves(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let rad = |d: &f64| d.to_radians();
        (
            self.active_deg
                .iter()
                .map(|d| self.ext_row.active(&self.subject, rad(d)))
                .collect(),
            self.active_deg
                .iter()
                .map(|d| self.flex_row.active(&self.subject, rad(d)))
                .collect(),
            self.passive_deg
                .iter()
                .map(|d| self.ext_row.passive(rad(d)))
                .collect(),
        )
    }

    /// The number of residuals: both active curves, the passive curve and the priors.
    pub(super) fn n_residuals(&self) -> usize {
        2 * self.active_deg.len() + self.passive_deg.len() + 4
    }

    /// The extensor's and the flexor's values of the parameter vector `x` (logarithms but
    /// L_PEE0).
    pub(super) fn values(x: &[f64]) -> (MtuValues, MtuValues) {
        let v = |o: usize| MtuValues {
            f_max: x[o].exp(),
            l_ce_opt: x[o + 1].exp(),
            l_see0: x[o + 2].exp(),
            l_pee0: x[o + 3],
            f_pee: x[o + 4].exp(),
        };
        (v(0), v(5))
    }

    /// The weighted residuals at `x` (module docs), NaN for values out of the MTU laws'
    /// range.
    pub(super) fn residuals(&self, x: &[f64], out: &mut [f64]) {
        let (ve, vf) = Self::values(x);
        let (Ok(ex), Ok(fx)) = (ve.params(self.set), vf.params(self.set)) else {
            out.fill(f64::NAN);
            return;
        };
        let (me, mf, mp) = self.model(&ex, &fx);
        let (de, df, dp) = (&self.data.0[..], &self.data.1[..], &self.data.2[..]);
        let (pe, pf) = (
            self.ext_row.peak(&self.subject),
            self.flex_row.peak(&self.subject),
        );
        let mut k = 0;
        for (m, d) in me.iter().zip(de) {
            out[k] = (m - d) / pe;
            k += 1;
        }
        for (m, d) in mf.iter().zip(df) {
            out[k] = (m - d) / pf;
            k += 1;
        }
        for (m, d) in mp.iter().zip(dp) {
            out[k] = self.spec.passive_weight * (m - d) / passive_tolerance(*d);
            k += 1;
        }
        let (w, sd) = (self.spec.prior_weight, self.spec.prior_sd);
        for v in [ve, vf] {
            out[k] = w * (v.l_pee0 - self.set.l_pee0_rel) / sd[0];
            out[k + 1] = w * (v.f_pee.ln() - self.set.f_pee_rel.ln()) / sd[1];
            k += 2;
        }
    }

    /// The data-derived start of one MTU (module docs).
    pub(super) fn start(&self, row: &AndersonRow, paths: &PathSamples) -> [f64; 5] {
        let lo = self.active_deg[0];
        let hi = self.active_deg[self.active_deg.len() - 1];
        let pk = row.c3.to_degrees().clamp(lo, hi);
        let i = self
            .active_deg
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - pk).abs().total_cmp(&(b.1 - pk).abs()))
            .map_or(0, |(i, _)| i);
        let r = paths.r[i].abs().max(1e-3);
        let f_max = (row.peak(&self.subject) / r).clamp(50.0, 1e4);
        // The data's half-maximum half-width (c2 Δθ = π/3) against the force–length
        // relation's (|l_CE/l_CEopt − 1| ≈ 0.29 at half maximum for ΔW = 0.35).
        let half = std::f64::consts::FRAC_PI_3 / row.c2;
        let l_ce_opt = (r * half / 0.29).clamp(0.02, 0.4);
        let l_mtu = paths.l_mtu[i];
        let l_see0 = l_see0_for_length(&self.set, &self.act, f_max, l_ce_opt, l_mtu, 1.0, 1.0)
            .unwrap_or(0.5 * l_mtu)
            .max(0.01);
        [
            f_max.ln(),
            l_ce_opt.ln(),
            l_see0.ln(),
            self.set
                .l_pee0_rel
                .clamp(self.spec.l_pee0_bounds[0], self.spec.l_pee0_bounds[1]),
            self.set.f_pee_rel.max(1e-3).ln(),
        ]
    }
}

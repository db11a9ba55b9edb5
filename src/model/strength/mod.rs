//! Human joint strength (Anderson et al. 2007, Table 3) and the model's isometric torque–angle
//! curves against it: the data the leg flexion–extension MTUs are identified from
//! ([`fit`]), and the comparison `synmove model strength` shows.
//!
//! # The data
//! Anderson, D. E., Madigan, M. L., Nussbaum, M. A. (2007). Maximum voluntary joint torque as a
//! function of joint angle and angular velocity: model development and application to the lower
//! limb. *J Biomech* 40(14), 3105–3113, Table 3: per joint (hip, knee, ankle), direction
//! (extension, flexion), sex and age group, the coefficients of
//!
//! - the maximal active isometric torque T_act(θ) = c1 · m · g · h · cos(c2 (θ − c3)) \[N m\]
//!   (m body mass, h body height, g = 9.81 m/s²; peak at θ = c3, meaningful where
//!   c2 |θ − c3| < π/2);
//! - the passive torque T_pas(θ) = b1 e^(k1 θ) + b2 e^(k2 θ) \[N m\], positive in the row's
//!   direction.
//!
//! θ is in rad in Anderson's conventions: hip and knee flexion positive, ankle dorsiflexion
//! positive, 0 at anatomical neutral (knee: full extension). The file `data/README.md` of the
//! repository restates the columns; `data/anderson2007_table3_mean.csv` holds the means,
//! `…_sd.csv` one standard deviation of each coefficient over the group's 14 subjects. Both
//! are embedded ([`ANDERSON_MEAN`], [`ANDERSON_SD`]).
//!
//! # Conventions
//! A model maps its DoFs onto Anderson's angles in its `[strength]` section
//! ([`StrengthJointSpec`]): θ_Anderson = `angle_sign` · θ_model, and the torque in Anderson's
//! extension direction τ_ext = `extension_torque_sign` · τ_model. For the DHM (FE about +y,
//! child relative to parent): hip FE > 0 is extension, knee FE > 0 flexion, ankle FE > 0
//! plantarflexion, so (angle, torque) signs are hip (−1, +1), knee (+1, −1), ankle (−1, +1).
//!
//! # The model's curves
//! At one angle of the joint (every other DoF at neutral) an MTU at stimulation u in steady
//! state (γ = u) sits in static equilibrium F_SEE = F_CE + F_PEE with l̇_CE = 0; its force gives
//! the joint torque τ = −R F. The *active* torque of a direction is the torque of its MTU at
//! u = 1 minus its torque at u = 0 (Anderson separates active and passive torque the same way),
//! the *passive* torque of the joint the pair's torque at u = 0.

mod error;
pub mod fit;
pub mod lm;

pub use error::{DataError, FitError};

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::model::{FieldPath, ModelFile, Validator};
use crate::plant::assembly::Plant;
use crate::plant::muscle::MtuParams;

/// The means of Anderson et al. (2007), Table 3 (`data/anderson2007_table3_mean.csv`).
pub const ANDERSON_MEAN: &str = include_str!("../../../data/anderson2007_table3_mean.csv");
/// One SD of each coefficient (`data/anderson2007_table3_sd.csv`).
pub const ANDERSON_SD: &str = include_str!("../../../data/anderson2007_table3_sd.csv");
/// The name the embedded means are reported under.
pub const ANDERSON_MEAN_ORIGIN: &str = "data/anderson2007_table3_mean.csv";
/// The name the embedded SDs are reported under.
pub const ANDERSON_SD_ORIGIN: &str = "data/anderson2007_table3_sd.csv";
/// g in Anderson's normalisation c1 · m · g · h \[m/s²\].
pub const ANDERSON_G: f64 = 9.81;

/// One row of Table 3.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct AndersonRow {
    /// hip, knee or ankle.
    pub joint: String,
    /// extension or flexion.
    pub direction: String,
    /// male or female.
    pub sex: String,
    /// Age group (18-25, 55-65, over-65).
    pub age: String,
    /// Peak torque per body weight × height [–].
    pub c1: f64,
    /// Angular width [–].
    pub c2: f64,
    /// Peak angle \[rad\].
    pub c3: f64,
    /// Velocity at 75 % of isometric torque \[rad/s\] (not used here).
    pub c4: f64,
    /// Velocity at 50 % \[rad/s\] (not used here).
    pub c5: f64,
    /// Eccentric scale [–] (not used here).
    pub c6: f64,
    /// Passive amplitude 1 \[N m\].
    pub b1: f64,
    /// Passive exponent 1 \[1/rad\].
    pub k1: f64,
    /// Passive amplitude 2 \[N m\].
    pub b2: f64,
    /// Passive exponent 2 \[1/rad\].
    pub k2: f64,
}

impl AndersonRow {
    /// A coefficient by its column name (`c1` … `k2`).
    #[must_use]
    pub fn coefficient(&self, name: &str) -> Option<f64> {
        let mut r = self.clone();
        r.coefficient_mut(name).map(|c| *c)
    }

    /// A coefficient by its column name, to change it.
    pub fn coefficient_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "c1" => &mut self.c1,
            "c2" => &mut self.c2,
            "c3" => &mut self.c3,
            "c4" => &mut self.c4,
            "c5" => &mut self.c5,
            "c6" => &mut self.c6,
            "b1" => &mut self.b1,
            "k1" => &mut self.k1,
            "b2" => &mut self.b2,
            "k2" => &mut self.k2,
            _ => return None,
        })
    }

    /// `joint,direction,sex,age`: how the row is named in provenance.
    #[must_use]
    pub fn key(&self) -> String {
        format!(
            "{},{},{},{}",
            self.joint, self.direction, self.sex, self.age
        )
    }

    /// The peak active torque c1 m g h \[N m\].
    #[must_use]
    pub fn peak(&self, subject: &Subject) -> f64 {
        self.c1 * subject.mass_kg * ANDERSON_G * subject.height_m
    }

    /// T_act(θ) \[N m\] at Anderson angle `theta` \[rad\]; 0 where c2 |θ − c3| ≥ π/2.
    #[must_use]
    pub fn active(&self, subject: &Subject, theta: f64) -> f64 {
        let x = self.c2 * (theta - self.c3);
        if x.abs() >= std::f64::consts::FRAC_PI_2 {
            0.0
        } else {
            self.peak(subject) * x.cos()
        }
    }

    /// T_pas(θ) \[N m\], positive in the row's direction.
    #[must_use]
    pub fn passive(&self, theta: f64) -> f64 {
        self.b1 * (self.k1 * theta).exp() + self.b2 * (self.k2 * theta).exp()
    }
}

/// A parsed table (means or SDs).
#[derive(Debug, Clone, PartialEq)]
pub struct AndersonTable {
    /// Where it was read from.
    pub origin: String,
    /// The rows in file order.
    pub rows: Vec<AndersonRow>,
}

impl AndersonTable {
    /// Parses a Table 3 CSV (header `joint,direction,sex,age,c1,…,k2`).
    ///
    /// # Errors
    /// A [`DataError`] naming the file and line of the first bad record: csv's error as the
    /// source of [`DataError::Record`], or [`DataError::NotFinite`].
    pub fn parse(origin: &str, text: &str) -> Result<Self, DataError> {
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let mut rows = Vec::new();
        for rec in reader.deserialize::<AndersonRow>() {
            match rec {
                Ok(r) => {
                    let finite = [r.c1, r.c2, r.c3, r.c4, r.c5, r.c6, r.b1, r.k1, r.b2, r.k2]
                        .iter()
                        .all(|x| x.is_finite());
                    if !finite {
                        return Err(DataError::NotFinite {
                            origin: origin.into(),
                            line: rows.len() as u64 + 2,
                        });
                    }
                    rows.push(r);
                }
                Err(e) => {
                    return Err(DataError::Record {
                        origin: origin.into(),
                        line: e.position().map(csv::Position::line),
                        source: Arc::new(e),
                    });
                }
            }
        }
        Ok(Self {
            origin: origin.into(),
            rows,
        })
    }

    /// The embedded means.
    ///
    /// # Errors
    /// Only if the embedded file were broken (a test guards against it).
    pub fn mean() -> Result<Self, DataError> {
        Self::parse(ANDERSON_MEAN_ORIGIN, ANDERSON_MEAN)
    }

    /// The embedded SDs.
    ///
    /// # Errors
    /// Only if the embedded file were broken.
    pub fn sd() -> Result<Self, DataError> {
        Self::parse(ANDERSON_SD_ORIGIN, ANDERSON_SD)
    }

    /// The row of a joint, direction, sex and age group.
    ///
    /// # Errors
    /// [`DataError::NoRow`] when the table has no such row.
    pub fn row(
        &self,
        joint: &str,
        direction: &str,
        sex: &str,
        age: &str,
    ) -> Result<&AndersonRow, DataError> {
        self.rows
            .iter()
            .find(|r| r.joint == joint && r.direction == direction && r.sex == sex && r.age == age)
            .ok_or_else(|| DataError::NoRow {
                origin: self.origin.clone(),
                joint: joint.to_string(),
                direction: direction.to_string(),
                sex: sex.to_string(),
                age: age.to_string(),
            })
    }
}

/// The subject the strength data are scaled to: the model's mass and height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Subject {
    /// Sum of the body masses \[kg\].
    pub mass_kg: f64,
    /// Standing height \[m\] ([`StrengthSpec::head_com_from_vertex`]).
    pub height_m: f64,
}

/// One joint of the `[strength]` section: which DoF and MTUs it is, how its angle and torque
/// map onto Anderson's, and the angle ranges of the fits.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StrengthJointSpec {
    /// Anderson's joint name: hip, knee or ankle.
    pub joint: String,
    /// The model's DoF, without the side suffix (`Kn_FE` for `Kn_FE_l`, `Kn_FE_r`).
    pub dof: String,
    /// The extensor MTU without the side suffix (`Kn_Ex`).
    pub extensor: String,
    /// The flexor MTU without the side suffix (`Kn_Fx`).
    pub flexor: String,
    /// θ_Anderson = angle_sign · θ_model (±1).
    pub angle_sign: f64,
    /// τ_extension = extension_torque_sign · τ_model (±1).
    pub extension_torque_sign: f64,
    /// Range of the active fit, Anderson's convention \[deg\].
    pub active_range_deg: [f64; 2],
    /// Range of the passive fit, Anderson's convention \[deg\].
    pub passive_range_deg: [f64; 2],
}

/// The `[strength]` section: the data the leg MTUs are identified from and how.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StrengthSpec {
    /// Anderson's sex column for this subject.
    pub sex: String,
    /// Anderson's age column.
    pub age: String,
    /// The model's sides (suffixes of DoF and MTU names); the first is fitted, the others
    /// take its values by symmetry.
    pub sides: Vec<String>,
    /// The head body and the fraction of the head's length (vertex to its joint) from the
    /// vertex to its centre of mass (de Leva 1996: 0.5002 for males): the vertex lies at
    /// joint + (COM − joint) / (1 − fraction), the standing height is its height above the
    /// ground (z = 0) in the neutral posture.
    pub head_body: String,
    /// See `head_body`.
    pub head_com_from_vertex: f64,
    /// Angle step of the fitted curves \[deg\].
    pub step_deg: f64,
    /// Weight of the passive residuals (each scaled by its tolerance max(2 N m, 20 %))
    /// against the active ones (scaled by the peak torque).
    pub passive_weight: f64,
    /// Weight of the prior pulling each fitted MTU's L_PEE0 and ln F_PEE towards the shared
    /// set's, per unit of `prior_sd`.
    pub prior_weight: f64,
    /// The prior's scales: [L_PEE0 (in l_CEopt), ln F_PEE].
    pub prior_sd: [f64; 2],
    /// Bounds of L_PEE0 in the fit \[l_CEopt\] (below 1 + ΔW_des, where F_PEE is defined).
    pub l_pee0_bounds: [f64; 2],
    /// The joints.
    pub joint: Vec<StrengthJointSpec>,
}

impl StrengthSpec {
    /// Records the problems of the section.
    pub fn validate(&self, base: &FieldPath, v: &mut Validator) {
        v.check(!self.sides.is_empty(), base.key("sides"), || {
            "at least one side".into()
        });
        v.check(
            self.head_com_from_vertex > 0.0 && self.head_com_from_vertex < 1.0,
            base.key("head_com_from_vertex"),
            || "must be in (0, 1)".into(),
        );
        v.positive(self.step_deg, base.key("step_deg"), "step_deg");
        v.non_negative(
            self.passive_weight,
            base.key("passive_weight"),
            "passive_weight",
        );
        v.non_negative(self.prior_weight, base.key("prior_weight"), "prior_weight");
        for (i, s) in self.prior_sd.iter().enumerate() {
            v.positive(*s, base.key("prior_sd").index(i), "prior_sd");
        }
        v.check(
            self.l_pee0_bounds[0] > 0.0 && self.l_pee0_bounds[1] > self.l_pee0_bounds[0],
            base.key("l_pee0_bounds"),
            || "bounds must be 0 < low < high".into(),
        );
        for (k, j) in self.joint.iter().enumerate() {
            let p = base.key("joint").index(k);
            for (key, s) in [
                ("angle_sign", j.angle_sign),
                ("extension_torque_sign", j.extension_torque_sign),
            ] {
                v.check(s == 1.0 || s == -1.0, p.key(key), || {
                    "must be 1 or -1".into()
                });
            }
            for (key, r) in [
                ("active_range_deg", j.active_range_deg),
                ("passive_range_deg", j.passive_range_deg),
            ] {
                v.check(
                    r.iter().all(|x| x.is_finite()) && r[1] > r[0],
                    p.key(key),
                    || "a range [low, high] with low < high".into(),
                );
            }
            v.check(
                ["hip", "knee", "ankle"].contains(&j.joint.as_str()),
                p.key("joint"),
                || "hip, knee or ankle".into(),
            );
        }
    }

    /// The subject of a model: its mass and its standing height.
    ///
    /// # Errors
    /// [`FitError::NoHeadBody`] when the head body does not exist.
    pub fn subject(&self, file: &ModelFile) -> Result<Subject, FitError> {
        let mass_kg = file.body.iter().map(|b| b.mass).sum();
        let head = file
            .body
            .iter()
            .find(|b| b.name == self.head_body)
            .ok_or_else(|| FitError::NoHeadBody(self.head_body.clone()))?;
        let joint_z = head.joint_centre[2];
        let com_z = head.com[2];
        let vertex = joint_z + (com_z - joint_z) / (1.0 - self.head_com_from_vertex);
        Ok(Subject {
            mass_kg,
            height_m: vertex,
        })
    }

    /// The angles of a range \[deg\], both ends included, `step_deg` apart.
    #[must_use]
    pub fn grid(&self, range: [f64; 2]) -> Vec<f64> {
        let n = ((range[1] - range[0]) / self.step_deg).round().max(1.0) as usize;
        (0..=n)
            .map(|i| range[0] + (range[1] - range[0]) * i as f64 / n as f64)
            .collect()
    }
}

/// The paths of one MTU over a joint's angles: l_MTU and the moment arm about the joint.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSamples {
    /// l_MTU per angle \[m\].
    pub l_mtu: Vec<f64>,
    /// R = ∂l_MTU/∂θ_model per angle \[m\].
    pub r: Vec<f64>,
}

/// l_MTU and R of MTU `mtu` at the model angles `angles_rad` of DoF `dof`, every other DoF at
/// neutral.
///
/// # Errors
/// [`FitError::NoMtu`], [`FitError::Dof`] (an unknown DoF), [`FitError::NotSpanned`], or
/// [`FitError::Path`] when the path cannot be evaluated at an angle.
pub fn path_samples(
    plant: &Plant,
    mtu: &str,
    dof: &str,
    angles_rad: &[f64],
) -> Result<PathSamples, FitError> {
    let m = plant
        .muscles
        .index_of(mtu)
        .ok_or_else(|| FitError::NoMtu(mtu.to_string()))?;
    let d = plant.skeleton.dof(dof)?;
    let k = plant
        .routing
        .spanned_dofs(m)
        .iter()
        .position(|&x| x == d)
        .ok_or_else(|| FitError::NotSpanned {
            mtu: mtu.to_string(),
            dof: dof.to_string(),
        })?;
    let mut data = plant.data();
    let mut q = vec![0.0; plant.skeleton.nv()];
    let mut out = PathSamples {
        l_mtu: Vec::with_capacity(angles_rad.len()),
        r: Vec::with_capacity(angles_rad.len()),
    };
    for &a in angles_rad {
        q[d] = a;
        plant
            .update_paths(&mut data, &q, false)
            .map_err(|source| FitError::Path {
                mtu: mtu.to_string(),
                dof: dof.to_string(),
                angle_rad: a,
                source,
            })?;
        out.l_mtu.push(data.routing.l_mtu[m]);
        out.r
            .push(data.routing.r_vals[plant.routing.r_range(m).start + k]);
    }
    Ok(out)
}

/// The force of an MTU at stimulation `u` in steady state and static equilibrium at `l_mtu`
/// \[N\]; `None` where no equilibrium exists (a slack MTU gives its CE's residual force).
#[must_use]
pub fn isometric_force(
    params: &MtuParams,
    act: &crate::plant::activation::ActivationParams,
    l_mtu: f64,
    u: f64,
) -> Option<f64> {
    if l_mtu <= params.l_see0() {
        return Some(0.0);
    }
    let l_ce = params.static_equilibrium(act, l_mtu, u).ok()?;
    let a = act.steady_state(u, l_ce, params.l_ce_opt()).a;
    params.elements(l_ce, l_mtu, a).ok().map(|e| e.f_see)
}

/// The model torque of one MTU about the joint, τ = −R F \[N m\] (model sign), at each sample
/// with stimulation `u`; NaN where no equilibrium exists.
#[must_use]
pub fn mtu_torques(
    params: &MtuParams,
    act: &crate::plant::activation::ActivationParams,
    paths: &PathSamples,
    u: f64,
) -> Vec<f64> {
    paths
        .l_mtu
        .iter()
        .zip(&paths.r)
        .map(|(&l, &r)| isometric_force(params, act, l, u).map_or(f64::NAN, |f| -r * f))
        .collect()
}

/// The peak of a sampled curve: (angle, value) at the largest value.
#[must_use]
pub fn peak(angles: &[f64], values: &[f64]) -> (f64, f64) {
    angles
        .iter()
        .zip(values)
        .fold((f64::NAN, f64::NEG_INFINITY), |(a0, v0), (&a, &v)| {
            if v > v0 { (a, v) } else { (a0, v0) }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_tables_parse_and_match_row_for_row() {
        let (m, s) = (AndersonTable::mean().unwrap(), AndersonTable::sd().unwrap());
        assert_eq!(m.rows.len(), 36);
        assert_eq!(s.rows.len(), 36);
        for (a, b) in m.rows.iter().zip(&s.rows) {
            assert_eq!(a.key(), b.key());
        }
        // data/README.md's example: knee extension, young male, 86 kg, 1.80 m peaks at 248 N m at
        // 65° of flexion and gives 25 % of that at 5°.
        let r = m.row("knee", "extension", "male", "18-25").unwrap();
        let subj = Subject {
            mass_kg: 86.0,
            height_m: 1.80,
        };
        assert!((r.peak(&subj) - 247.5).abs() < 0.5);
        assert!((r.c3.to_degrees() - 64.9).abs() < 0.1);
        let at5 = r.active(&subj, 5f64.to_radians()) / r.peak(&subj);
        assert!((at5 - 0.25).abs() < 0.01, "{at5}");
        // Its passive torque: −6.25 N m at full extension, below 0.2 N m beyond 45°.
        assert!((r.passive(0.0) + 6.25).abs() < 1e-12);
        assert!(r.passive(45f64.to_radians()).abs() < 0.2);
    }

    #[test]
    fn a_bad_record_names_its_line() {
        let text = "joint,direction,sex,age,c1,c2,c3,c4,c5,c6,b1,k1,b2,k2\nhip,extension,male,18-25,0.1,x,0,0,0,0,0,0,0,0\n";
        let e = AndersonTable::parse("t.csv", text).unwrap_err();
        assert!(
            matches!(&e, DataError::Record { line: Some(2), .. }),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("t.csv:2:"));
        let cause = std::error::Error::source(&e).map(ToString::to_string);
        assert!(
            cause.is_some_and(|c| c.contains("field 5")),
            "csv's error, naming the field, is the source: {e:?}"
        );
    }
}

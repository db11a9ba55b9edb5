//! A joint-trajectory concept: θ^des(t) from a table, linearly interpolated, held constant
//! before the first and after the last sample.

use super::{ConceptInputs, ConceptKind, MovementConcept};
use crate::control::ControlError;

/// Why a trajectory table is refused ([`ControlError::Trajectory`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryProblem {
    /// No samples, or not one row of angles per time.
    #[error("{times} times and {rows} rows of angles (need the same number, ≥ 1)")]
    Rows {
        /// The times given.
        times: usize,
        /// The rows given.
        rows: usize,
    },
    /// A time that is not finite or not after the one before.
    #[error("time #{index} = {value} s: times must be finite and strictly increasing")]
    Time {
        /// The time's index.
        index: usize,
        /// Its value \[s\].
        value: f64,
    },
    /// A row without one angle per DoF.
    #[error("row {row} has {got} angles, expected {want} (one per DoF)")]
    RowLength {
        /// The row.
        row: usize,
        /// Its length.
        got: usize,
        /// The concept's DoFs.
        want: usize,
    },
    /// An angle that is not finite.
    #[error("row {row}, angle {col} = {value} rad must be finite")]
    Angle {
        /// The row.
        row: usize,
        /// The DoF's column.
        col: usize,
        /// The value \[rad\].
        value: f64,
    },
}

/// θ^des(t) for a set of DoFs from samples at strictly increasing times.
#[derive(Debug, Clone)]
pub struct TrajectoryConcept {
    dofs: Vec<usize>,
    times: Vec<f64>,
    /// Row-major: `angles[i * dofs.len() + j]` is DoF j's angle \[rad\] at `times\[i\]`.
    angles: Vec<f64>,
}

impl TrajectoryConcept {
    /// The trajectory of `dofs` with `angles\[i\]\[j\]` the angle \[rad\] of `dofs\[j\]` at `times\[i\]`.
    ///
    /// # Errors
    /// [`ControlError::Trajectory`] for no samples, times not finite or not strictly increasing,
    /// a row of the wrong length or a non-finite angle.
    pub fn new(
        dofs: Vec<usize>,
        times: Vec<f64>,
        angles: &[Vec<f64>],
    ) -> Result<Self, ControlError> {
        let bad = |p| Err(ControlError::Trajectory(p));
        if times.is_empty() || times.len() != angles.len() {
            return bad(TrajectoryProblem::Rows {
                times: times.len(),
                rows: angles.len(),
            });
        }
        if let Some((index, &value)) = times
            .iter()
            .enumerate()
            .find(|&(i, t)| !t.is_finite() || (i > 0 && !(*t > times[i - 1])))
        {
            return bad(TrajectoryProblem::Time { index, value });
        }
        let mut flat = Vec::with_capacity(times.len() * dofs.len());
        for (row, r) in angles.iter().enumerate() {
            if r.len() != dofs.len() {
                return bad(TrajectoryProblem::RowLength {
                    row,
                    got: r.len(),
                    want: dofs.len(),
                });
            }
            if let Some((col, &value)) = r.iter().enumerate().find(|(_, a)| !a.is_finite()) {
                return bad(TrajectoryProblem::Angle { row, col, value });
            }
            flat.extend_from_slice(r);
        }
        Ok(Self {
            dofs,
            times,
            angles: flat,
        })
    }
}

impl MovementConcept for TrajectoryConcept {
    fn name(&self) -> &str {
        "trajectory"
    }
    fn kind(&self) -> ConceptKind {
        ConceptKind::Angle
    }
    fn dofs(&self) -> &[usize] {
        &self.dofs
    }
    fn evaluate(&self, input: &ConceptInputs<'_>, out: &mut [f64]) {
        let n = self.dofs.len();
        let t = input.t;
        let last = self.times.len() - 1;
        let (i, w) = if t <= self.times[0] {
            (0, 0.0)
        } else if t >= self.times[last] {
            (last, 0.0)
        } else {
            // times[i] <= t < times[i + 1]
            let i = self.times.partition_point(|&x| x <= t) - 1;
            (i, (t - self.times[i]) / (self.times[i + 1] - self.times[i]))
        };
        for j in 0..n {
            let a = self.angles[i * n + j];
            out[j] = if w == 0.0 {
                a
            } else {
                a + w * (self.angles[(i + 1) * n + j] - a)
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_linearly_and_holds_the_ends() {
        let c = TrajectoryConcept::new(
            vec![0, 2],
            vec![0.0, 1.0, 3.0],
            &[vec![0.0, 1.0], vec![1.0, 1.0], vec![-1.0, 0.0]],
        )
        .expect("valid");
        let th = [0.0; 3];
        let mut out = [0.0; 2];
        for (t, want) in [
            (-1.0, [0.0, 1.0]),
            (0.5, [0.5, 1.0]),
            (2.0, [0.0, 0.5]),
            (9.0, [-1.0, 0.0]),
        ] {
            c.evaluate(
                &ConceptInputs {
                    t,
                    theta: &th,
                    theta_dot: &th,
                    x_com: 0.0,
                    x_ankle_l: 0.0,
                    x_ankle_r: 0.0,
                },
                &mut out,
            );
            assert!(
                (out[0] - want[0]).abs() < 1e-15 && (out[1] - want[1]).abs() < 1e-15,
                "{t}"
            );
        }
        assert!(TrajectoryConcept::new(vec![0], vec![1.0, 1.0], &[vec![0.0], vec![0.0]]).is_err());
    }
}

//! CMA-ES, the (μ/μ_W, λ) covariance matrix adaptation evolution strategy, after N. Hansen,
//! "The CMA Evolution Strategy: A Tutorial" (arXiv:1604.00772, 2016), Appendix A ("Algorithm
//! summary") with its default parameters (Table 1 there), positive recombination weights only
//! (no active covariance update).
//!
//! Written here rather than taken from the `cmaes` crate (0.2.2): that crate builds on
//! nalgebra 0.33, rand 0.8 and rand_chacha 0.3 (beside the tree's nalgebra 0.35, rand 0.9 and
//! rand_chacha 0.9: a second copy of each), and it drives the objective itself — it has no
//! ask/tell interface and its state cannot be saved, so a run could neither evaluate a
//! generation on our own thread pool nor be resumed from a checkpoint bit for bit.
//!
//! **Ask/tell.** [`Cmaes::ask`] returns the generation's λ candidates, [`Cmaes::tell`] takes
//! their objective values (in the same order) and updates the distribution. The whole state is
//! [`Cmaes`] itself (plain numbers, serde), so a checkpoint is this struct as JSON.
//!
//! **Determinism.** Generation g's candidates are drawn from a ChaCha8 stream seeded with the
//! run's seed and set to stream g, so `ask` depends on the state alone, never on how many
//! numbers an earlier process drew: a resumed run draws exactly what an uninterrupted one does.
//! Normal deviates come by the Box–Muller transform from that stream; the eigendecomposition
//! of C is nalgebra's symmetric QR, deterministic for a given C. Ties in the ranking are broken
//! by the candidate's index; a NaN objective ranks last.
//!
//! **Bounds** are not this module's business: the caller optimises in an unbounded genotype and
//! maps each candidate into its box (`super::Box01::phenotype`, a periodic mirror), so the
//! distribution's update sees the unmodified samples.
//!
//! The parameters (Tutorial, Table 1 and Eqs. (42)–(50)): λ = 4 + ⌊3 ln n⌋, μ = ⌊λ/2⌋,
//! w_i ∝ ln((λ+1)/2) − ln i for i ≤ μ, μ_eff = 1/Σw_i², c_σ = (μ_eff+2)/(n+μ_eff+5),
//! d_σ = 1 + 2 max(0, √((μ_eff−1)/(n+1)) − 1) + c_σ, c_c = (4+μ_eff/n)/(n+4+2μ_eff/n),
//! c_1 = 2/((n+1.3)²+μ_eff), c_μ = min(1−c_1, 2(μ_eff−2+1/μ_eff)/((n+2)²+μ_eff)),
//! E‖N(0,I)‖ ≈ √n (1 − 1/(4n) + 1/(21n²)).

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The default population size of the tutorial, λ = 4 + ⌊3 ln n⌋.
#[must_use]
pub fn default_population(n: usize) -> usize {
    4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize
}

/// The state of a CMA-ES run: the strategy's constants and its distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cmaes {
    /// The dimension n.
    pub n: usize,
    /// The population size λ.
    pub lambda: usize,
    /// The parent number μ.
    pub mu: usize,
    /// The recombination weights w_1 ≥ … ≥ w_μ > 0, Σ w = 1.
    pub weights: Vec<f64>,
    /// μ_eff.
    pub mueff: f64,
    /// c_c.
    pub cc: f64,
    /// c_σ.
    pub cs: f64,
    /// c_1.
    pub c1: f64,
    /// c_μ.
    pub cmu: f64,
    /// d_σ.
    pub damps: f64,
    /// E‖N(0, I)‖.
    pub chi_n: f64,
    /// The seed of the candidates' random streams.
    pub seed: u64,
    /// Generations told so far (the next `ask` draws generation `generation`).
    pub generation: u64,
    /// Objective evaluations told so far.
    pub evaluations: u64,
    /// The mean m.
    pub mean: Vec<f64>,
    /// The step size σ.
    pub sigma: f64,
    /// The evolution path p_c.
    pub pc: Vec<f64>,
    /// The conjugate evolution path p_σ.
    pub ps: Vec<f64>,
    /// The covariance matrix C, row-major n × n.
    pub cov: Vec<f64>,
}

/// One generation's candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct Generation {
    /// The generation number (0-based).
    pub generation: u64,
    /// The λ candidates x_k = m + σ y_k.
    pub x: Vec<Vec<f64>>,
}

/// A problem with the settings or with a `tell`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CmaesError {
    /// No parameter to optimise.
    #[error("CMA-ES: no parameter to optimise")]
    NoParameters,
    /// An initial mean that is not finite.
    #[error("CMA-ES: the initial mean is not finite (coordinate {index} = {value})")]
    Mean {
        /// The coordinate.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An initial step size that is not positive and finite.
    #[error("CMA-ES: the initial step size must be positive, not {sigma}")]
    StepSize {
        /// σ as given.
        sigma: f64,
    },
    /// A population of fewer than two candidates.
    #[error("CMA-ES: the population must have at least 2 candidates, not {lambda}")]
    Population {
        /// λ as given.
        lambda: usize,
    },
    /// `tell` for another generation than the current one.
    #[error("CMA-ES: told generation {told} while at generation {current}")]
    Generation {
        /// The batch's generation.
        told: u64,
        /// The strategy's.
        current: u64,
    },
    /// `tell` without one objective value (or one candidate) per member of the population.
    #[error("CMA-ES: expected {want} {what}, got {got}")]
    Count {
        /// `objective values` or `candidates`.
        what: &'static str,
        /// How many were told.
        got: usize,
        /// λ.
        want: usize,
    },
}

impl Cmaes {
    /// A strategy at `mean` with step size `sigma`, population `lambda` (`None`: the default),
    /// C = I.
    ///
    /// # Errors
    /// [`CmaesError::NoParameters`] for an empty mean, [`CmaesError::Mean`] for a non-finite
    /// one, [`CmaesError::StepSize`] for σ ≤ 0, [`CmaesError::Population`] for λ < 2.
    pub fn new(
        mean: &[f64],
        sigma: f64,
        lambda: Option<usize>,
        seed: u64,
    ) -> Result<Self, CmaesError> {
        let n = mean.len();
        if n == 0 {
            return Err(CmaesError::NoParameters);
        }
        if let Some(index) = mean.iter().position(|m| !m.is_finite()) {
            return Err(CmaesError::Mean {
                index,
                value: mean[index],
            });
        }
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(CmaesError::StepSize { sigma });
        }
        let lambda = lambda.unwrap_or_else(|| default_population(n));
        if lambda < 2 {
            return Err(CmaesError::Population { lambda });
        }
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let mut cov = vec![0.0; n * n];
        for i in 0..n {
            cov[i * n + i] = 1.0;
        }
        Ok(Self {
            n,
            lambda,
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
            seed,
            generation: 0,
            evaluations: 0,
            mean: mean.to_vec(),
            sigma,
            pc: vec![0.0; n],
            ps: vec![0.0; n],
            cov,
        })
    }

    fn cov_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.n, self.n, &self.cov)
    }

    /// B and D of C = B D² Bᵀ (D the square roots of the eigenvalues, floored at 0).
    fn eigen(&self) -> (DMatrix<f64>, DVector<f64>) {
        let e = SymmetricEigen::new(self.cov_matrix());
        let d = e.eigenvalues.map(|v| v.max(0.0).sqrt());
        (e.eigenvectors, d)
    }

    /// The candidates of the current generation. Depends on the state alone (see the module
    /// docs), so calling it twice gives the same candidates.
    #[must_use]
    pub fn ask(&self) -> Generation {
        let (b, d) = self.eigen();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.generation);
        let x = (0..self.lambda)
            .map(|_| {
                let z = DVector::from_iterator(self.n, (0..self.n).map(|_| normal(&mut rng)));
                let y = &b * z.component_mul(&d);
                (0..self.n)
                    .map(|i| self.mean[i] + self.sigma * y[i])
                    .collect()
            })
            .collect();
        Generation {
            generation: self.generation,
            x,
        }
    }

    /// Updates the distribution from `batch`'s candidates and their objective values (minimised;
    /// NaN ranks last), Tutorial Eqs. (39)–(47).
    ///
    /// # Errors
    /// [`CmaesError::Generation`] when `batch` is not the current generation,
    /// [`CmaesError::Count`] when `f` or `batch` has not λ entries.
    pub fn tell(&mut self, batch: &Generation, f: &[f64]) -> Result<(), CmaesError> {
        if batch.generation != self.generation {
            return Err(CmaesError::Generation {
                told: batch.generation,
                current: self.generation,
            });
        }
        for (what, got) in [("objective values", f.len()), ("candidates", batch.x.len())] {
            if got != self.lambda {
                return Err(CmaesError::Count {
                    what,
                    got,
                    want: self.lambda,
                });
            }
        }
        let order = ranking(f);
        let n = self.n;
        let old = DVector::from_column_slice(&self.mean);
        let ys: Vec<DVector<f64>> = order[..self.mu]
            .iter()
            .map(|&k| (DVector::from_column_slice(&batch.x[k]) - &old) / self.sigma)
            .collect();
        let mut yw = DVector::zeros(n);
        for (w, y) in self.weights.iter().zip(&ys) {
            yw += y * *w;
        }
        let mean = &old + &yw * self.sigma;

        let (b, d) = self.eigen();
        let dinv = d.map(|v| if v > 0.0 { 1.0 / v } else { 0.0 });
        let c_inv_sqrt = &b * DMatrix::from_diagonal(&dinv) * b.transpose();
        let mut ps = DVector::from_column_slice(&self.ps);
        ps = ps * (1.0 - self.cs)
            + (&c_inv_sqrt * &yw) * (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        let g1 = (self.generation + 1) as f64;
        let hsig_lhs = ps.norm() / (1.0 - (1.0 - self.cs).powf(2.0 * g1)).sqrt() / self.chi_n;
        let hsig = hsig_lhs < 1.4 + 2.0 / (n as f64 + 1.0);
        let mut pc = DVector::from_column_slice(&self.pc);
        pc *= 1.0 - self.cc;
        if hsig {
            pc += &yw * (self.cc * (2.0 - self.cc) * self.mueff).sqrt();
        }
        let c = self.cov_matrix();
        let delta_h = if hsig { 0.0 } else { self.cc * (2.0 - self.cc) };
        let mut rank_mu = DMatrix::zeros(n, n);
        for (w, y) in self.weights.iter().zip(&ys) {
            rank_mu += (y * y.transpose()) * *w;
        }
        let mut c_new = &c * (1.0 - self.c1 - self.cmu)
            + (&pc * pc.transpose() + &c * delta_h) * self.c1
            + rank_mu * self.cmu;
        // Keep C exactly symmetric against round-off.
        for i in 0..n {
            for j in 0..i {
                let v = 0.5 * (c_new[(i, j)] + c_new[(j, i)]);
                c_new[(i, j)] = v;
                c_new[(j, i)] = v;
            }
        }
        self.sigma *= ((self.cs / self.damps) * (ps.norm() / self.chi_n - 1.0)).exp();
        self.mean = mean.iter().copied().collect();
        self.ps = ps.iter().copied().collect();
        self.pc = pc.iter().copied().collect();
        self.cov = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| c_new[(i, j)])
            .collect();
        self.generation += 1;
        self.evaluations += self.lambda as u64;
        Ok(())
    }

    /// σ times the largest standard deviation of C's diagonal: the search's widest coordinate
    /// spread (the tutorial's TolX criterion compares it with a tolerance).
    #[must_use]
    pub fn spread(&self) -> f64 {
        let n = self.n;
        self.sigma
            * (0..n)
                .map(|i| self.cov[i * n + i].max(0.0).sqrt())
                .fold(0.0, f64::max)
    }
}

/// The candidate indices from best to worst (NaN last, ties by index).
#[must_use]
pub fn ranking(f: &[f64]) -> Vec<usize> {
    let key = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    let mut order: Vec<usize> = (0..f.len()).collect();
    order.sort_by(|&a, &b| key(f[a]).total_cmp(&key(f[b])).then(a.cmp(&b)));
    order
}

/// A standard normal deviate by Box–Muller (one of the pair; the other is dropped so that each
/// deviate costs two uniforms whatever came before).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // u1 in (0, 1]: ln never sees 0.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimise(
        f: impl Fn(&[f64]) -> f64,
        x0: &[f64],
        sigma: f64,
        lambda: Option<usize>,
        seed: u64,
        f_stop: f64,
        max_evals: u64,
    ) -> (f64, u64) {
        let mut es = Cmaes::new(x0, sigma, lambda, seed).unwrap();
        let mut best = f64::INFINITY;
        while es.evaluations < max_evals {
            let g = es.ask();
            let v: Vec<f64> = g.x.iter().map(|x| f(x)).collect();
            for (k, &fv) in v.iter().enumerate() {
                if fv < best {
                    best = fv;
                }
                if fv <= f_stop {
                    return (fv, es.evaluations + k as u64 + 1);
                }
            }
            es.tell(&g, &v).unwrap();
        }
        (best, es.evaluations)
    }

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|w| 100.0 * (w[0] * w[0] - w[1]).powi(2) + (w[0] - 1.0).powi(2))
            .sum()
    }

    fn rastrigin(x: &[f64]) -> f64 {
        10.0 * x.len() as f64
            + x.iter()
                .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos())
                .sum::<f64>()
    }

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }

    #[test]
    fn settings_and_tells_that_do_not_fit_are_named() {
        let e = Cmaes::new(&[0.0, f64::NAN], 0.5, None, 1).expect_err("mean");
        assert_eq!(
            e.to_string(),
            "CMA-ES: the initial mean is not finite (coordinate 1 = NaN)"
        );
        assert_eq!(
            Cmaes::new(&[0.0], 0.5, Some(1), 1),
            Err(CmaesError::Population { lambda: 1 })
        );
        let mut es = Cmaes::new(&[0.0, 0.0], 0.5, Some(4), 1).expect("es");
        let g = es.ask();
        assert_eq!(
            es.tell(&g, &[0.0; 3]),
            Err(CmaesError::Count {
                what: "objective values",
                got: 3,
                want: 4
            })
        );
    }

    #[test]
    fn default_parameters_are_the_tutorials() {
        // n = 10: λ = 10, μ = 5, μ_eff ≈ 3.17 (the tutorial's Table 1 formulas).
        let es = Cmaes::new(&[0.0; 10], 1.0, None, 1).unwrap();
        assert_eq!((es.lambda, es.mu), (10, 5));
        assert!((es.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((es.mueff - 3.1672).abs() < 1e-3, "{}", es.mueff);
        assert!(es.weights.windows(2).all(|w| w[0] > w[1]));
    }

    #[test]
    fn ask_depends_on_the_state_alone() {
        let es = Cmaes::new(&[0.3, -0.2, 0.5], 0.4, Some(6), 42).unwrap();
        let copy: Cmaes = serde_json::from_str(&serde_json::to_string(&es).unwrap()).unwrap();
        assert_eq!(es.ask(), copy.ask());
        let mut a = es.clone();
        let g = a.ask();
        let f: Vec<f64> = g.x.iter().map(|x| sphere(x)).collect();
        a.tell(&g, &f).unwrap();
        let b: Cmaes = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        assert_eq!(a, b, "the JSON state round-trips bit for bit");
        assert_eq!(a.ask(), b.ask());
    }

    fn ellipsoid(x: &[f64]) -> f64 {
        // Hansen's `ff.elli`: condition 1e6, f = Σ 1e6^((i−1)/(n−1)) x_i².
        let n = x.len();
        x.iter()
            .enumerate()
            .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1).max(1) as f64) * v * v)
            .sum()
    }

    /// Evaluations to reach `f_stop` from `x0` with σ0 `sigma` (default λ), median of 11 seeds
    /// (a run that never reaches it counts as infinitely many).
    fn median_evaluations(f: fn(&[f64]) -> f64, x0: &[f64], sigma: f64, f_stop: f64) -> f64 {
        let counts: Vec<f64> = (0..11)
            .map(|s| {
                let (v, e) = minimise(f, x0, sigma, None, s, f_stop, 100_000);
                if v <= f_stop { e as f64 } else { f64::INFINITY }
            })
            .collect();
        median(counts)
    }

    /// The published counts are those of Hansen's reference implementation `purecma.py`
    /// (pycma 3.0.0, `cma/purecma.py`): its `fmin` docstring shows `ff.elli` in 3-D from
    /// x0 = 0.5, σ0 = 0.3, default λ, at f = 4.8e-13 after 1400 evaluations; its `test()`
    /// doctest has `ff.rosenbrock` in 4-D from x0 = 0.5, σ0 = 0.5 reach its best, f < 1e-12,
    /// at evaluation 1664. Each is one seeded run of an implementation that differs from the
    /// tutorial's in d_σ (2μ_eff/λ + 0.3 + c_σ there); the count of one run scatters by about
    /// ±15 % between seeds here. Tolerance: the median of 11 seeds within a factor 1.5. Measured:
    /// ellipsoid 1200, Rosenbrock 1537.
    #[test]
    fn ellipsoid_and_rosenbrock_in_the_published_number_of_evaluations() {
        let elli = median_evaluations(ellipsoid, &[0.5; 3], 0.3, 4.8e-13);
        assert!(
            (1400.0 / 1.5..=1400.0 * 1.5).contains(&elli),
            "ellipsoid: median {elli}"
        );
        let rosen = median_evaluations(rosenbrock, &[0.5; 4], 0.5, 1e-12);
        assert!(
            (1664.0 / 1.5..=1664.0 * 1.5).contains(&rosen),
            "Rosenbrock: median {rosen}"
        );
    }

    /// The sphere, in the ellipsoid's setting above (3-D, x0 = 0.5, σ0 = 0.3, to 4.8e-13).
    /// No published count for it was at hand; the sphere is the ellipsoid at condition 1, so
    /// CMA-ES, which need not learn C there, must reach the target in fewer evaluations than
    /// the published ellipsoid's 1400, and in 10-D (x0 = 1, σ0 = 1, to 1e-10) it must converge
    /// at all within 20 n² evaluations (the order of the budget purecma's `fmin` allows,
    /// 1e3 n², is far above). Measured: 543 (3-D), 1616 (10-D).
    #[test]
    fn sphere_is_solved_faster_than_the_published_ellipsoid() {
        let sphere3 = median_evaluations(sphere, &[0.5; 3], 0.3, 4.8e-13);
        assert!(sphere3 < 1400.0, "sphere 3-D: median {sphere3}");
        let sphere10 = median_evaluations(sphere, &[1.0; 10], 1.0, 1e-10);
        assert!(sphere10 < 2000.0, "sphere 10-D: median {sphere10}");
    }

    /// Rastrigin, n = 5, x0 = 3, σ0 = 2: multimodal; Hansen and Kern (2004, PPSN VIII,
    /// "Evaluating the CMA evolution strategy on multimodal test functions") show that on
    /// Rastrigin the chance of the global minimum rises with the population size, which is
    /// what IPOP-CMA-ES's restarts with doubled λ rest on (Auger and Hansen 2005). Measured
    /// here (10 seeds, f ≤ 1e-8 within 1e5 evaluations): default λ = 8: 0, λ = 50: 2,
    /// λ = 100: 6, λ = 200: 9, λ = 400: 10. Checked: λ = 200 finds it in at least 8 of 10,
    /// the default in at most 3.
    #[test]
    fn rastrigin_needs_a_large_population_as_published() {
        let success = |lambda: Option<usize>| {
            (0..10)
                .filter(|&s| {
                    minimise(rastrigin, &[3.0; 5], 2.0, lambda, s, 1e-8, 100_000).0 <= 1e-8
                })
                .count()
        };
        let large = success(Some(200));
        let small = success(None);
        assert!(
            large >= 8,
            "λ = 200: {large} of 10 found the global minimum"
        );
        assert!(
            small <= 3,
            "default λ: {small} of 10 found the global minimum"
        );
    }

    #[test]
    fn tell_checks_its_input() {
        let mut es = Cmaes::new(&[0.0, 0.0], 0.5, Some(4), 0).unwrap();
        let g = es.ask();
        assert!(es.tell(&g, &[1.0, 2.0]).is_err());
        es.tell(&g, &[1.0, f64::NAN, 0.5, 2.0]).unwrap();
        assert!(es.tell(&g, &[1.0; 4]).is_err(), "a generation is told once");
        assert!(Cmaes::new(&[], 1.0, None, 0).is_err());
        assert!(Cmaes::new(&[0.0], 0.0, None, 0).is_err());
        assert!(Cmaes::new(&[0.0], 1.0, Some(1), 0).is_err());
        assert_eq!(ranking(&[2.0, f64::NAN, 1.0, 1.0]), vec![2, 3, 0, 1]);
    }
}

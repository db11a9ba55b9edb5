//! The stimulation noise of (44): its spec and its seeded stream.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The stimulation noise of Sect. 3.3, (44): u^noise = (1 + p_k) u, p_k uniform in
/// (−amplitude, amplitude], redrawn by `redraw` from a seeded ChaCha8 stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSpec {
    /// Half-width of the uniform distribution (0.5 in the paper).
    pub amplitude: f64,
    /// When the factors are redrawn.
    pub redraw: NoiseRedraw,
    /// Seed of the random stream.
    pub seed: u64,
}

/// When the noise factors of (44) are redrawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseRedraw {
    /// Every `period` seconds of simulated time, as time events: the integrator ends a step on
    /// each redraw and restarts there (docs/model.md §4's reading of the paper's "100 Hz": 10 ms).
    Period(f64),
    /// After every `every`-th accepted integration step: the paper's own rule ("at every tenth
    /// full integration time-step", Sect. 3.3). With `restart` the integrator starts afresh at
    /// each redraw, as at every other jump in the right-hand side; a restarted Adams method
    /// begins with short steps, so ten steps span less than ten times h_max and the redraws
    /// come faster than the 100 Hz the paper equates them with. Without `restart` the method
    /// carries its difference table across the jump and its error control shortens the steps
    /// so far that the next redraw comes sooner still: the redraws feed on themselves. Either
    /// way the rate depends on the solver and its tolerances.
    Steps {
        /// Accepted steps between two redraws.
        every: u32,
        /// Whether the integrator restarts at each redraw.
        restart: bool,
    },
}

#[derive(Debug, Clone)]
pub(super) struct Noise {
    pub(super) spec: NoiseSpec,
    rng: ChaCha8Rng,
    /// Index of the current sample (with a period: the sample drawn at t = index · period).
    pub(super) index: u64,
    /// Accepted steps since the last redraw ([`NoiseRedraw::Steps`]).
    pub(super) steps: u32,
}

impl Noise {
    pub(super) fn new(spec: NoiseSpec) -> Self {
        Self {
            spec,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            index: 0,
            steps: 0,
        }
    }
    pub(super) fn draw(&mut self, p: &mut [f64]) {
        for x in p.iter_mut() {
            // random() is in [0, 1), so a − 2a·r is in (−a, a].
            let r: f64 = self.rng.random();
            *x = self.spec.amplitude * (1.0 - 2.0 * r);
        }
    }
}

//! One figure's sheet of claims: the standing claims every run carries, and the claims of
//! Figs. 5–8 on their metrics.

use std::fmt::Write as _;

use super::{Claim, Limits};
use crate::sim::metrics::Metrics;

/// Collects the claims of one figure.
pub(super) struct Sheet<'a> {
    /// The figure's name (`fig5` … `fig8`), the claim keys' prefix.
    pub(super) fig: &'a str,
    /// Its metrics.
    pub(super) m: &'a Metrics,
    /// The claims so far.
    pub(super) out: Vec<Claim>,
}

impl Sheet<'_> {
    /// The metric, NaN when it is missing.
    fn get(&self, key: &str) -> f64 {
        self.m.get(key).unwrap_or(f64::NAN)
    }

    /// Adds a claim about the runs with metric suffixes `runs`. Only the standing claim itself
    /// (`runs` empty) holds for a run that ended early: every other claim is the paper's about
    /// a run that lasts, so it does not hold when one of its runs ended before `stand_s`, and
    /// says so beside its value.
    fn push(
        &mut self,
        runs: &[&str],
        key: &str,
        text: String,
        mut measured: String,
        mut holds: bool,
        lim: &Limits,
    ) {
        for suf in runs {
            let stood = self.get(&format!("stood_s{suf}"));
            // A missing (NaN) stood time counts as ended.
            let lasted = stood >= lim.stand_s - 1e-9;
            if !lasted {
                holds = false;
                let _ = write!(measured, " (its run ended at {stood:.2} s)");
                break;
            }
        }
        self.out.push(Claim {
            key: format!("{}.{key}", self.fig),
            text,
            measured,
            holds,
        });
    }

    /// `value` within `[lo, hi]` (false for NaN).
    fn within(value: f64, lo: f64, hi: f64) -> bool {
        value >= lo && value <= hi
    }

    /// The three standing claims of run `run` (metric suffix `suf`, `label` in the text).
    fn stands(&mut self, run: &str, label: &str, suf: &str, lim: &Limits) {
        self.stands_with(run, label, suf, lim, false);
    }

    /// [`Sheet::stands`]; with `x_only` the pelvis bound is on its antero-posterior excursion
    /// (`pelvis_drift_x_max_m`), for a movement that lowers the pelvis on purpose.
    fn stands_with(&mut self, run: &str, label: &str, suf: &str, lim: &Limits, x_only: bool) {
        let s = self.get(&format!("stood_s{suf}"));
        self.push(
            &[],
            &format!("{run}.stands"),
            format!("{label} stands {} s", lim.stand_s),
            format!("{s:.2} s"),
            s >= lim.stand_s - 1e-9,
            lim,
        );
        let (metric, within) = if x_only {
            ("pelvis_drift_x_max_m", " in x (its descent is the task)")
        } else {
            ("pelvis_drift_max_m", "")
        };
        self.within_cm(
            suf,
            &format!("{run}.pelvis"),
            format!(
                "{label}: pelvis within {} cm of its start{within}",
                lim.pelvis_drift_max_m * 100.0
            ),
            (metric, lim.pelvis_drift_max_m, 2),
            lim,
        );
        self.within_cm(
            suf,
            &format!("{run}.contacts"),
            format!(
                "{label}: no foot contact slides more than {} cm",
                lim.contact_slide_max_m * 100.0
            ),
            ("contact_slide_max_m", lim.contact_slide_max_m, 3),
            lim,
        );
    }

    /// The claim `key` of run `suf` that the distance `metric{suf}` \[m\] lies within
    /// `[0, bound]`, shown in cm with `digits` decimals.
    fn within_cm(
        &mut self,
        suf: &str,
        key: &str,
        text: String,
        (metric, bound, digits): (&str, f64, usize),
        lim: &Limits,
    ) {
        let d = self.get(&format!("{metric}{suf}"));
        self.push(
            &[suf],
            key,
            text,
            format!("{:.digits$} cm", d * 100.0),
            Self::within(d, 0.0, bound),
            lim,
        );
    }

    pub(super) fn fig5(&mut self, lim: &Limits) {
        self.stands("stance", "stance", "", lim);
        let f = self.get("freq_main_hz");
        let (f0, f1) = lim.freq_main_hz;
        self.push(
            &[""],
            "stance.frequency",
            format!("main sway frequency within {f0}–{f1} Hz"),
            format!("{f:.2} Hz"),
            Self::within(f, f0, f1),
            lim,
        );
        let (hp, kn, an) = (
            self.get("sway_hp_fe_deg"),
            self.get("sway_kn_fe_deg"),
            self.get("sway_an_fe_deg"),
        );
        self.push(
            &[""],
            "stance.hp_sway_largest",
            "Hp sway larger than Kn and An sway".into(),
            format!("Hp / Kn / An {hp:.2} / {kn:.2} / {an:.2}°"),
            hp > kn && hp > an,
            lim,
        );
        let c = self.get("corr_kn_an");
        self.push(
            &[""],
            "stance.kn_an_in_phase",
            "Kn and An in phase".into(),
            format!("r = {c:+.3}"),
            c > 0.0,
            lim,
        );
        let c = self.get("corr_hp_an");
        self.push(
            &[""],
            "stance.hp_anti_phase",
            "Hp in anti-phase to An".into(),
            format!("r = {c:+.3}"),
            c < 0.0,
            lim,
        );
    }

    pub(super) fn fig6(&mut self, lim: &Limits) {
        self.stands("noise", "noise", "", lim);
        let dd = self.get("hp_angle_rms_diff_deg");
        self.push(
            &[""],
            "noise.hp_angle",
            format!(
                "Hp angle RMS difference to the unperturbed run below {}°",
                lim.noise_hp_angle_rms_diff_max_deg
            ),
            format!("{dd:.2}°"),
            dd < lim.noise_hp_angle_rms_diff_max_deg,
            lim,
        );
        let (a, b) = (
            self.get("tau_err_rms_hp_nm"),
            self.get("tau_err_rms_hp_nm_unperturbed"),
        );
        let r = a / b;
        let (r0, r1) = lim.noise_tau_err_rms_ratio;
        self.push(
            &[""],
            "noise.tau_err_ratio",
            format!("noise raises the Hp torque-error RMS {r0}–{r1}×"),
            format!("{a:.3} / {b:.3} N m = {r:.1}×"),
            Self::within(r, r0, r1),
            lim,
        );
    }

    pub(super) fn fig7(&mut self, lim: &Limits) {
        for (run, zeta, suf) in [
            ("m005", "−0.05", "_m005"),
            ("0", "0", "_0"),
            ("p02", "0.2", "_p02"),
        ] {
            self.stands(&format!("zeta_{run}"), &format!("ζ^θ = {zeta}"), suf, lim);
        }
        for (run, suf, raises) in [("p02", "_p02", true), ("m005", "_m005", false)] {
            let zeta = if raises { "0.2" } else { "−0.05" };
            for (stim, name) in [("stim_hp_fx_mean", "Hp Fx"), ("stim_hp_ex_mean", "Hp Ex")] {
                let (v, zero) = (
                    self.get(&format!("{stim}{suf}")),
                    self.get(&format!("{stim}_0")),
                );
                let (verb, holds) = if raises {
                    ("raises", v > zero)
                } else {
                    ("lowers", v < zero)
                };
                self.push(
                    &[suf, "_0"],
                    &format!("zeta_{run}.{}", stim.trim_end_matches("_mean")),
                    format!("ζ^θ = {zeta} {verb} the mean {name} stimulation"),
                    format!("{v:.4} against {zero:.4} at ζ^θ = 0"),
                    holds,
                    lim,
                );
            }
            let d =
                (self.get(&format!("an_fe_mean_deg{suf}")) - self.get("an_fe_mean_deg_0")).abs();
            self.push(
                &[suf, "_0"],
                &format!("zeta_{run}.an_angle"),
                format!(
                    "ζ^θ = {zeta}: the mean An angle moves less than {}°",
                    lim.cocontraction_an_shift_max_deg
                ),
                format!("{d:.2}°"),
                d < lim.cocontraction_an_shift_max_deg,
                lim,
            );
        }
    }

    pub(super) fn fig8(&mut self, lim: &Limits) {
        for (run, bound) in [
            ("slow", lim.squat_angle_rms_max_deg_slow),
            ("fast", lim.squat_angle_rms_max_deg_fast),
        ] {
            let suf = format!("_{run}");
            let squat = format!("squat_{run}");
            self.stands_with(&squat, &format!("{run} squat"), &suf, lim, true);
            let errs: Vec<f64> = ["hp", "kn", "an"]
                .iter()
                .map(|j| self.get(&format!("angle_rms_err_{j}_deg{suf}")))
                .collect();
            self.push(
                &[&suf],
                &format!("{squat}.tracking"),
                format!("{run} squat: Hp, Kn and An track their ramps within {bound}° RMS"),
                format!(
                    "Hp / Kn / An {:.2} / {:.2} / {:.2}°",
                    errs[0], errs[1], errs[2]
                ),
                errs.iter().all(|&e| Self::within(e, 0.0, bound)),
                lim,
            );
            self.within_cm(
                &suf,
                &format!("{squat}.hip"),
                format!(
                    "{run} squat: the hip within {} cm of its initial x",
                    lim.squat_hip_x_drift_max_m * 100.0
                ),
                ("hip_x_drift_max_m", lim.squat_hip_x_drift_max_m, 2),
                lim,
            );
        }
    }
}

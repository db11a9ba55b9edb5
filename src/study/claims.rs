//! The paper's qualitative claims (Sect. 4; `golden/paper.toml`, table `[claims]`), evaluated
//! on a reproduced figure's metrics.
//!
//! Each figure carries the claims its runs can show:
//!
//! | figure | claims |
//! |---|---|
//! | Fig. 5, stance | stands 30 s, pelvis within its bound of the start, no contact sliding beyond its bound; main frequency in its band; Hp sway larger than Kn and An sway; Kn and An in phase, Hp in anti-phase |
//! | Fig. 6, noise | stands as above; the Hp angle RMS difference to the unperturbed run below its bound; the Hp torque-error RMS raised by a factor in its band |
//! | Fig. 7, ζ^θ −0.05 / 0 / 0.2 | each run stands as above; ζ^θ = 0.2 raises and −0.05 lowers the mean Hp Fx and Hp Ex stimulations against ζ^θ = 0; the mean An angle moves less than its bound |
//! | Fig. 8, slow / fast squat | each stands as above, the pelvis bounded in x only (the squat lowers it on purpose); Hp, Kn and An track their nominal ramps within the RMS bound; the hip stays within its bound of its initial x |
//!
//! A claim whose metric is missing or not finite does not hold, and neither does any claim
//! about a run that ended before its 30 s (a fall or a failed integration) but the one that it
//! stands: the paper's claims are about runs that last. The figure binaries print the claims with the comparison table
//! (`figN-compare.md`), and the tests of `verification/sim.rs` assert them through
//! [`claims`], so what is printed is what is tested.
//!
//! The claims this model is known to miss are listed with their reasons in `golden/paper.toml`'s
//! `[expected_failures]` ([`expected_failures`]); [`against_expectation`] names every claim that
//! departs from that list either way (a listed claim that starts to hold, an unlisted one that
//! fails), so the list is checked, not trusted.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::paper::{Figure, PAPER_TOML};
use crate::sim::metrics::Metrics;

/// The bounds of the claims, `golden/paper.toml`'s `[claims]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Seconds every scenario stands \[s\].
    pub stand_s: f64,
    /// Largest distance of the pelvis from its start \[m\].
    pub pelvis_drift_max_m: f64,
    /// Largest slide of a foot contact \[m\].
    pub contact_slide_max_m: f64,
    /// Band of the stance's main sway frequency \[Hz\].
    pub freq_main_hz: (f64, f64),
    /// Band of the factor by which the noise raises the Hp torque-error RMS.
    pub noise_tau_err_rms_ratio: (f64, f64),
    /// Bound of the Hp angle RMS difference between the noise and the unperturbed run \[°\].
    pub noise_hp_angle_rms_diff_max_deg: f64,
    /// Bound of the co-contraction runs' shift of the mean An angle \[°\].
    pub cocontraction_an_shift_max_deg: f64,
    /// RMS tracking bound of the slow squat's joint angles \[°\].
    pub squat_angle_rms_max_deg_slow: f64,
    /// RMS tracking bound of the fast squat's joint angles \[°\].
    pub squat_angle_rms_max_deg_fast: f64,
    /// Bound of the hip's distance from its initial x in the squats \[m\].
    pub squat_hip_x_drift_max_m: f64,
}

impl Limits {
    /// The bounds from a `paper.toml` text's `[claims]` table.
    ///
    /// # Errors
    /// A message naming the key that is missing or not a number (a pair for the bands).
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let t: toml::Table = toml::from_str(text).map_err(|e| format!("paper.toml: {e}"))?;
        let c = t
            .get("claims")
            .and_then(toml::Value::as_table)
            .ok_or("paper.toml: no table [claims]")?;
        let num = |k: &str| -> Result<f64, String> {
            c.get(k)
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .ok_or_else(|| format!("paper.toml [claims]: `{k}` is missing or not a number"))
        };
        let pair = |k: &str| -> Result<(f64, f64), String> {
            let bad = || format!("paper.toml [claims]: `{k}` is not a pair of numbers");
            let a = c.get(k).and_then(toml::Value::as_array).ok_or_else(bad)?;
            match a.as_slice() {
                [lo, hi] => Ok((
                    lo.as_float().ok_or_else(bad)?,
                    hi.as_float().ok_or_else(bad)?,
                )),
                _ => Err(bad()),
            }
        };
        Ok(Self {
            stand_s: num("stand_s")?,
            pelvis_drift_max_m: num("pelvis_drift_max_m")?,
            contact_slide_max_m: num("contact_slide_max_m")?,
            freq_main_hz: pair("freq_main_hz")?,
            noise_tau_err_rms_ratio: pair("noise_tau_err_rms_ratio")?,
            noise_hp_angle_rms_diff_max_deg: num("noise_hp_angle_rms_diff_max_deg")?,
            cocontraction_an_shift_max_deg: num("cocontraction_an_shift_max_deg")?,
            squat_angle_rms_max_deg_slow: num("squat_angle_rms_max_deg_slow")?,
            squat_angle_rms_max_deg_fast: num("squat_angle_rms_max_deg_fast")?,
            squat_hip_x_drift_max_m: num("squat_hip_x_drift_max_m")?,
        })
    }

    /// The bounds of the `golden/paper.toml` compiled into the program.
    ///
    /// # Errors
    /// As [`Limits::from_toml`] (a unit test keeps the compiled-in file well-formed).
    pub fn paper() -> Result<Self, String> {
        Self::from_toml(PAPER_TOML)
    }
}

/// One claim on one figure's runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// A stable key: `figN.<run>.<claim>`, e.g. `fig7.zeta_p02.stands` or
    /// `fig6.noise.tau_err_ratio`.
    pub key: String,
    /// What the paper claims, in words.
    pub text: String,
    /// What the run shows.
    pub measured: String,
    /// Whether the run shows it.
    pub holds: bool,
}

/// Collects the claims of one figure.
struct Sheet<'a> {
    fig: &'a str,
    m: &'a Metrics,
    out: Vec<Claim>,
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

    fn fig5(&mut self, lim: &Limits) {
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

    fn fig6(&mut self, lim: &Limits) {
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

    fn fig7(&mut self, lim: &Limits) {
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

    fn fig8(&mut self, lim: &Limits) {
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

/// The claims of the figure named `fig` (`fig5` … `fig8`) on its metrics `m`; none for another
/// name.
#[must_use]
pub fn claims_of(fig: &str, m: &Metrics, lim: &Limits) -> Vec<Claim> {
    let mut sheet = Sheet {
        fig,
        m,
        out: Vec::new(),
    };
    match fig {
        "fig5" => sheet.fig5(lim),
        "fig6" => sheet.fig6(lim),
        "fig7" => sheet.fig7(lim),
        "fig8" => sheet.fig8(lim),
        _ => {}
    }
    sheet.out
}

/// The claims of a reproduced figure.
#[must_use]
pub fn claims(fig: &Figure, lim: &Limits) -> Vec<Claim> {
    claims_of(&fig.name, &fig.metrics, lim)
}

/// The claims expected to fail, from a `paper.toml` text's `[expected_failures]` table: each
/// claim key with the reason it fails in this model. No table means none is expected to fail.
///
/// # Errors
/// A message naming the entry whose value is not a string, or the TOML error.
pub fn expected_failures_from_toml(text: &str) -> Result<BTreeMap<String, String>, String> {
    let t: toml::Table = toml::from_str(text).map_err(|e| format!("paper.toml: {e}"))?;
    let Some(v) = t.get("expected_failures") else {
        return Ok(BTreeMap::new());
    };
    let table = v
        .as_table()
        .ok_or("paper.toml: `expected_failures` is not a table")?;
    table
        .iter()
        .map(|(k, v)| {
            v.as_str()
                .map(|why| (k.clone(), why.to_string()))
                .ok_or_else(|| {
                    format!("paper.toml [expected_failures]: `{k}` needs its reason as a string")
                })
        })
        .collect()
}

/// The claims expected to fail, from the `golden/paper.toml` compiled into the program.
///
/// # Errors
/// As [`expected_failures_from_toml`].
pub fn expected_failures() -> Result<BTreeMap<String, String>, String> {
    expected_failures_from_toml(PAPER_TOML)
}

/// Every departure of `claims` from the `expected` failures: a listed claim that holds, an
/// unlisted claim that fails, and a listed key that is none of `claims`' keys. Empty when the
/// runs fail exactly the listed claims.
#[must_use]
pub fn against_expectation(claims: &[Claim], expected: &BTreeMap<String, String>) -> Vec<String> {
    let mut out: Vec<String> = claims
        .iter()
        .filter(|c| c.holds == expected.contains_key(&c.key))
        .map(|c| {
            let why = if c.holds {
                "holds but is listed as expected to fail"
            } else {
                "fails but is not listed"
            };
            format!("{}: {why}: {} — {}", c.key, c.text, c.measured)
        })
        .collect();
    out.extend(
        expected
            .keys()
            .filter(|k| !claims.iter().any(|c| &c.key == *k))
            .map(|k| format!("{k}: listed as expected to fail, but no such claim")),
    );
    out
}

/// The claims as a Markdown section: a count and a table of claim, synmove, holds.
#[must_use]
pub fn markdown(claims: &[Claim]) -> String {
    let held = claims.iter().filter(|c| c.holds).count();
    let mut s = format!(
        "## The paper's claims\n\n{held} of {} hold (bounds: `golden/paper.toml`, `[claims]`).\n\n\
         | claim | synmove | holds |\n|---|---|---|\n",
        claims.len()
    );
    for c in claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            c.text,
            c.measured,
            if c.holds { "yes" } else { "**no**" }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(pairs: &[(&str, f64)]) -> Metrics {
        let mut m = Metrics::default();
        for (k, v) in pairs {
            m.put(*k, *v);
        }
        m
    }

    #[test]
    fn expected_failures_are_checked_both_ways() {
        let claim = |key: &str, holds: bool| Claim {
            key: key.to_string(),
            text: String::new(),
            measured: String::new(),
            holds,
        };
        let expected = expected_failures_from_toml(
            "[expected_failures]\n\"fig5.stance.pelvis\" = \"settles 5.07 cm forward\"\n",
        )
        .expect("parses");
        assert_eq!(expected.len(), 1);
        let ok = [
            claim("fig5.stance.pelvis", false),
            claim("fig5.stance.stands", true),
        ];
        assert!(against_expectation(&ok, &expected).is_empty());
        // A listed claim that starts to hold, an unlisted one that fails, a key that is none.
        let both = [
            claim("fig5.stance.pelvis", true),
            claim("fig5.stance.stands", false),
        ];
        let d = against_expectation(&both, &expected);
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(d[0].contains("holds but is listed") && d[1].contains("fails but is not listed"));
        let none = against_expectation(&[claim("fig6.noise.stands", true)], &expected);
        assert!(
            none.len() == 1 && none[0].contains("no such claim"),
            "{none:?}"
        );
        assert!(
            expected_failures_from_toml("[claims]\n")
                .expect("no table")
                .is_empty()
        );
        let bad = expected_failures_from_toml("[expected_failures]\n\"a.b\" = 1\n");
        assert!(bad.is_err_and(|e| e.contains("`a.b`")));
        assert!(expected_failures().is_ok());
    }

    #[test]
    fn the_compiled_in_paper_toml_has_every_bound() {
        let l = Limits::paper().expect("paper.toml [claims]");
        assert_eq!(l.stand_s, 30.0);
        assert_eq!(l.pelvis_drift_max_m, 0.05);
        assert_eq!(l.freq_main_hz, (0.2, 0.6));
        assert_eq!(l.noise_tau_err_rms_ratio, (2.0, 10.0));
        assert_eq!(l.squat_hip_x_drift_max_m, 0.03);
    }

    #[test]
    fn a_missing_or_malformed_bound_is_named() {
        let e = Limits::from_toml("[claims]\nstand_s = 30.0\n").expect_err("incomplete");
        assert!(e.contains("pelvis_drift_max_m"), "{e}");
        let text = PAPER_TOML.replace("freq_main_hz = [0.2, 0.6]", "freq_main_hz = 0.4");
        let e = Limits::from_toml(&text).expect_err("not a pair");
        assert!(e.contains("freq_main_hz"), "{e}");
        assert!(Limits::from_toml("x = 1").is_err());
    }

    /// Stance metrics that meet every claim; each claim then fails when its metric alone is
    /// moved past its bound, and only that claim.
    #[test]
    fn each_stance_claim_turns_on_its_own_metric() {
        let lim = Limits::paper().expect("bounds");
        let good = [
            ("stood_s", 30.0),
            ("pelvis_drift_max_m", 0.04),
            ("contact_slide_max_m", 0.001),
            ("freq_main_hz", 0.37),
            ("sway_hp_fe_deg", 1.0),
            ("sway_kn_fe_deg", 0.4),
            ("sway_an_fe_deg", 0.4),
            ("corr_kn_an", 0.9),
            ("corr_hp_an", -0.9),
        ];
        let all = claims_of("fig5", &metrics(&good), &lim);
        assert_eq!(all.len(), 7);
        assert!(all.iter().all(|c| c.holds), "{all:?}");
        for (k, bad, claim) in [
            ("pelvis_drift_max_m", 0.06, "fig5.stance.pelvis"),
            ("contact_slide_max_m", 0.02, "fig5.stance.contacts"),
            ("freq_main_hz", 0.7, "fig5.stance.frequency"),
            ("sway_kn_fe_deg", 1.5, "fig5.stance.hp_sway_largest"),
            ("corr_kn_an", -0.1, "fig5.stance.kn_an_in_phase"),
            ("corr_hp_an", 0.1, "fig5.stance.hp_anti_phase"),
            ("freq_main_hz", f64::NAN, "fig5.stance.frequency"),
        ] {
            let moved: Vec<(&str, f64)> = good
                .iter()
                .map(|&(n, v)| (n, if n == k { bad } else { v }))
                .collect();
            let failing: Vec<String> = claims_of("fig5", &metrics(&moved), &lim)
                .into_iter()
                .filter(|c| !c.holds)
                .map(|c| c.key)
                .collect();
            assert_eq!(failing, [claim], "{k} = {bad}");
        }
        // A run that ended early holds none of its claims, and says when it ended.
        let ended: Vec<(&str, f64)> = good
            .iter()
            .map(|&(n, v)| (n, if n == "stood_s" { 12.5 } else { v }))
            .collect();
        let all = claims_of("fig5", &metrics(&ended), &lim);
        assert!(all.iter().all(|c| !c.holds), "{all:?}");
        assert!(
            all[1..]
                .iter()
                .all(|c| c.measured.ends_with("(its run ended at 12.50 s)")),
            "{all:?}"
        );
    }

    #[test]
    fn the_noise_ratio_and_the_cocontraction_directions_are_two_sided() {
        let lim = Limits::paper().expect("bounds");
        let noise = |ratio: f64| {
            metrics(&[
                ("stood_s", 30.0),
                ("pelvis_drift_max_m", 0.01),
                ("contact_slide_max_m", 0.0),
                ("hp_angle_rms_diff_deg", 1.0),
                ("tau_err_rms_hp_nm", 0.1 * ratio),
                ("tau_err_rms_hp_nm_unperturbed", 0.1),
            ])
        };
        let ratio_holds = |r: f64| {
            claims_of("fig6", &noise(r), &lim)
                .iter()
                .find(|c| c.key == "fig6.noise.tau_err_ratio")
                .expect("ratio claim")
                .holds
        };
        assert!(ratio_holds(5.0) && ratio_holds(2.0) && ratio_holds(10.0));
        assert!(!ratio_holds(1.5) && !ratio_holds(25.0));

        // ζ^θ = 0.2 must raise, −0.05 lower; swapping them fails all four direction claims.
        let coc = |p02: f64, m005: f64| {
            let mut v = Vec::new();
            for (suf, s) in [("_m005", m005), ("_0", 0.1), ("_p02", p02)] {
                v.push((format!("stood_s{suf}"), 30.0));
                v.push((format!("pelvis_drift_max_m{suf}"), 0.01));
                v.push((format!("contact_slide_max_m{suf}"), 0.0));
                v.push((format!("stim_hp_fx_mean{suf}"), s));
                v.push((format!("stim_hp_ex_mean{suf}"), s));
                v.push((format!("an_fe_mean_deg{suf}"), -6.5));
            }
            let mut m = Metrics::default();
            for (k, x) in v {
                m.put(k, x);
            }
            claims_of("fig7", &m, &lim)
        };
        assert!(coc(0.2, 0.05).iter().all(|c| c.holds));
        let swapped: Vec<String> = coc(0.05, 0.2)
            .into_iter()
            .filter(|c| !c.holds)
            .map(|c| c.key)
            .collect();
        assert_eq!(
            swapped,
            [
                "fig7.zeta_p02.stim_hp_fx",
                "fig7.zeta_p02.stim_hp_ex",
                "fig7.zeta_m005.stim_hp_fx",
                "fig7.zeta_m005.stim_hp_ex"
            ]
        );
    }

    #[test]
    fn the_markdown_counts_the_claims_that_hold() {
        let c = |holds| Claim {
            key: "k".into(),
            text: "t".into(),
            measured: "m".into(),
            holds,
        };
        let md = markdown(&[c(true), c(false), c(true)]);
        assert!(md.contains("2 of 3 hold"), "{md}");
        assert!(md.contains("| t | m | **no** |"), "{md}");
    }
}

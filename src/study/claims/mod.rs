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

mod sheet;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::paper::{Figure, PAPER_TOML};
use crate::sim::metrics::Metrics;
use sheet::Sheet;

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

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
use crate::model::FieldPath;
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
    /// The bounds from the `[claims]` table of a `paper.toml` text, reported under the name
    /// `origin`.
    ///
    /// # Errors
    /// A [`ClaimsError`] naming the file, and the key and its line that is missing or not a
    /// number (a pair for the bands).
    pub fn from_toml(origin: &str, text: &str) -> Result<Self, ClaimsError> {
        let t = parse(origin, text)?;
        let c = t
            .get("claims")
            .and_then(toml::Value::as_table)
            .ok_or_else(|| ClaimsError::NoTable {
                file: origin.to_string(),
                line: line_of(text, &["claims"]),
                table: "claims",
            })?;
        let bad = |key: &str, pair: bool| ClaimsError::Bound {
            file: origin.to_string(),
            line: line_of(text, &["claims", key]),
            key: key.to_string(),
            pair,
        };
        let num = |k: &str| -> Result<f64, ClaimsError> {
            c.get(k)
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .ok_or_else(|| bad(k, false))
        };
        let pair = |k: &str| -> Result<(f64, f64), ClaimsError> {
            let a = c
                .get(k)
                .and_then(toml::Value::as_array)
                .ok_or_else(|| bad(k, true))?;
            match a.as_slice() {
                [lo, hi] => Ok((
                    lo.as_float().ok_or_else(|| bad(k, true))?,
                    hi.as_float().ok_or_else(|| bad(k, true))?,
                )),
                _ => Err(bad(k, true)),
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
    pub fn paper() -> Result<Self, ClaimsError> {
        Self::from_toml(PAPER_ORIGIN, PAPER_TOML)
    }
}

/// The name the compiled-in `golden/paper.toml` is reported under.
pub const PAPER_ORIGIN: &str = "golden/paper.toml";

/// Why the claims' bounds or the expected failures cannot be read from a `paper.toml`: the
/// file, and the key and its line where there is one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClaimsError {
    /// The text is not TOML.
    #[error("{file}: not TOML")]
    Toml {
        /// The file.
        file: String,
        /// The TOML parser's error (with its line and column).
        #[source]
        source: toml::de::Error,
    },
    /// A table that is missing or is not a table.
    #[error("{}: no table [{table}]", at(file, *line))]
    NoTable {
        /// The file.
        file: String,
        /// The 1-based line of a key of that name that is not a table.
        line: Option<usize>,
        /// The table.
        table: &'static str,
    },
    /// A bound of `[claims]` that is missing or not a number (a pair of numbers for a band).
    #[error(
        "{}: [claims]: `{key}` is {}",
        at(file, *line),
        if *pair { "not a pair of numbers" } else { "missing or not a number" }
    )]
    Bound {
        /// The file.
        file: String,
        /// The 1-based line of the key, or of `[claims]` when the key is missing.
        line: Option<usize>,
        /// The key.
        key: String,
        /// Whether a pair `[low, high]` was wanted.
        pair: bool,
    },
    /// An expected failure whose value is not its reason as a string.
    #[error("{}: [expected_failures]: `{key}` needs its reason as a string", at(file, *line))]
    Reason {
        /// The file.
        file: String,
        /// The 1-based line of the entry.
        line: Option<usize>,
        /// The claim key.
        key: String,
    },
}

/// `file:line`, or `file` where the line is not known.
fn at(file: &str, line: Option<usize>) -> String {
    line.map_or_else(|| file.to_string(), |l| format!("{file}:{l}"))
}

/// A `paper.toml` text as a table.
fn parse(origin: &str, text: &str) -> Result<toml::Table, ClaimsError> {
    toml::from_str(text).map_err(|source| ClaimsError::Toml {
        file: origin.to_string(),
        source,
    })
}

/// The 1-based line where `keys` (a path of table keys) is written, or where its deepest
/// written prefix is.
fn line_of(text: &str, keys: &[&str]) -> Option<usize> {
    let path = keys.iter().fold(FieldPath::root(), |p, k| p.key(k));
    crate::model::locate(text, &path).map(|(line, _)| line)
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

/// The claims expected to fail, from the `[expected_failures]` table of a `paper.toml` text
/// (reported under the name `origin`): each claim key with the reason it fails in this model.
/// No table means none is expected to fail.
///
/// # Errors
/// A [`ClaimsError`]: the TOML error, a value that is not a table, or the entry (with its line)
/// whose value is not a string.
pub fn expected_failures_from_toml(
    origin: &str,
    text: &str,
) -> Result<BTreeMap<String, String>, ClaimsError> {
    const TABLE: &str = "expected_failures";
    let t = parse(origin, text)?;
    let Some(v) = t.get(TABLE) else {
        return Ok(BTreeMap::new());
    };
    let table = v.as_table().ok_or_else(|| ClaimsError::NoTable {
        file: origin.to_string(),
        line: line_of(text, &[TABLE]),
        table: TABLE,
    })?;
    table
        .iter()
        .map(|(k, v)| {
            v.as_str()
                .map(|why| (k.clone(), why.to_string()))
                .ok_or_else(|| ClaimsError::Reason {
                    file: origin.to_string(),
                    line: line_of(text, &[TABLE, k]),
                    key: k.clone(),
                })
        })
        .collect()
}

/// The claims expected to fail, from the `golden/paper.toml` compiled into the program.
///
/// # Errors
/// As [`expected_failures_from_toml`].
pub fn expected_failures() -> Result<BTreeMap<String, String>, ClaimsError> {
    expected_failures_from_toml(PAPER_ORIGIN, PAPER_TOML)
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

//! Fig. 6: stance under stimulation noise against the unperturbed stance.

use super::*;

/// Fig. 6, stance under noise against the unperturbed stance.
#[must_use]
pub fn fig6(noise: &ScenarioRun, stance: &ScenarioRun) -> Figure {
    let t = noise.result.trace.time.clone();
    let w = span(noise, 10.0, 30.0);
    let mut data = Vec::new();
    for j in ["Hp", "Kn", "An"] {
        data.push((
            format!("{j}_FE_l"),
            "deg",
            deg(col(noise, &format!("q.{j}_FE_l"))),
        ));
        data.push((
            format!("{j}_FE_l.unperturbed"),
            "deg",
            deg(col(stance, &format!("q.{j}_FE_l"))),
        ));
    }
    data.extend(tau_err_columns(noise));
    for m in ["Hp_Fx_l", "Hp_Ex_l"] {
        data.push((format!("u.{m}"), "-", col(noise, &format!("u.{m}"))));
    }
    let trace = data_trace(&t, data);
    let get = |n: &str| trace.column(n).unwrap_or_default();
    let s = |label: &str, n: &str| {
        let (x, y) = cut(&t, &get(n), w);
        Series::new(label, x, y)
    };
    let d = |label: &str, n: &str| {
        let (x, y) = cut(&t, &get(n), w);
        Series::dashed(label, x, y)
    };
    let mut panels = vec![
        lines(
            "FE angles (left), noise vs unperturbed (dashed)",
            "deg",
            vec![
                s("Hp", "Hp_FE_l"),
                s("Kn", "Kn_FE_l"),
                s("An", "An_FE_l"),
                d("Hp unpert.", "Hp_FE_l.unperturbed"),
                d("Kn unpert.", "Kn_FE_l.unperturbed"),
                d("An unpert.", "An_FE_l.unperturbed"),
            ],
        ),
        lines(
            "torque errors τ^err (left)",
            "N m",
            vec![
                s("Hp", "tau_err.Hp_FE_l"),
                s("Kn", "tau_err.Kn_FE_l"),
                s("An", "tau_err.An_FE_l"),
            ],
        ),
        lines(
            "Hp stimulations",
            "u",
            vec![s("Hp Fx", "u.Hp_Fx_l"), s("Hp Ex", "u.Hp_Ex_l")],
        ),
    ];
    note_if_short(&mut panels, noise, 30.0);
    let mut m = Metrics::default();
    put_common(&mut m, noise, "");
    let ws = span(stance, 10.0, 30.0);
    let w_common = (w.0.max(ws.0), w.1.min(ws.1));
    let hp_n = window(&trace, "Hp_FE_l", w_common.0, w_common.1).1;
    let hp_s = window(&trace, "Hp_FE_l.unperturbed", w_common.0, w_common.1).1;
    m.put("hp_angle_rms_diff_deg", rms_difference(&hp_n, &hp_s));
    m.put(
        "tau_err_rms_hp_nm",
        rms(&window(&noise.result.trace, "tau_err.Hp_FE_l", w.0, w.1).1),
    );
    m.put(
        "tau_err_rms_hp_nm_unperturbed",
        rms(&window(&stance.result.trace, "tau_err.Hp_FE_l", ws.0, ws.1).1),
    );
    // The mean time between two noise redraws over the run: 10 ms for the paper's "100 Hz",
    // shorter when the redraw follows the integration steps (Sect. 3.3).
    let redraws = noise.result.events.noise;
    let simulated = t.last().copied().unwrap_or(0.0);
    m.put(
        "noise_redraw_interval_mean_ms",
        if redraws > 0 {
            1e3 * simulated / redraws as f64
        } else {
            f64::NAN
        },
    );
    let title = format!("Fig. 6 — stance with stimulation noise ({})", ending(noise));
    Figure {
        name: "fig6".into(),
        svg: render_with(&title, subtitle(&[noise, stance]).as_deref(), &panels, 3)
            .unwrap_or_default(),
        identification: identification(&[noise, stance]),
        data: trace,
        metrics: m,
        endings: vec![ending(noise), ending(stance)],
        provenance: vec![noise.scenario.provenance(), stance.scenario.provenance()],
    }
}

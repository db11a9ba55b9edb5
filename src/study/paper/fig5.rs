//! Fig. 5 of Walter et al. (2021): quiet stance, 10–30 s.

use super::*;

/// Fig. 5, stance (10–30 s).
#[must_use]
pub fn fig5(stance: &ScenarioRun) -> Figure {
    let r = stance;
    let t = r.result.trace.time.clone();
    let w = span(r, 10.0, 30.0);
    let trace = data_trace(&t, stance_columns(r));
    let mut panels = stance_panels(&t, &trace, w);
    note_if_short(&mut panels, r, 30.0);
    let mut m = Metrics::default();
    put_common(&mut m, r, "");
    put_window_metrics(&mut m, &trace, w);
    let title = format!(
        "Fig. 5 — quiet stance, {:.0}–{:.1} s ({})",
        w.0,
        w.1,
        ending(r)
    );
    Figure {
        name: "fig5".into(),
        svg: render_with(&title, subtitle(&[r]).as_deref(), &panels, 2).unwrap_or_default(),
        identification: identification(&[r]),
        data: trace,
        metrics: m,
        endings: vec![ending(r)],
        provenance: vec![r.scenario.provenance()],
    }
}

/// The figure's data columns (name, unit, values) from the run `r`: the COM error in cm, the
/// FE angles in degrees, the left torque errors, and the left ankle's CE length, λ^θ,
/// stimulations and forces.
fn stance_columns(r: &ScenarioRun) -> Vec<(String, &'static str, Vec<f64>)> {
    let mut data = Vec::new();
    data.push((
        "com_err".to_string(),
        "cm",
        col(r, "com_err").iter().map(|x| 100.0 * x).collect(),
    ));
    for j in ["Hp", "Kn", "An"] {
        for s in ["l", "r"] {
            data.push((
                format!("{j}_FE_{s}"),
                "deg",
                deg(col(r, &format!("q.{j}_FE_{s}"))),
            ));
        }
    }
    data.extend(tau_err_columns(r));
    data.push(("l_ce.An_Ex_l".into(), "m", col(r, "l_ce.An_Ex_l")));
    data.push((
        "lambda_theta.An_Ex_l".into(),
        "m",
        col(r, "lambda_theta.An_Ex_l"),
    ));
    for m in ["An_Ex_l", "An_Fx_l"] {
        data.push((format!("u.{m}"), "-", col(r, &format!("u.{m}"))));
        data.push((format!("f_mtu.{m}"), "N", col(r, &format!("f_mtu.{m}"))));
    }
    data
}

/// The six panels of the data `trace` (on the times `t`) cut to the window `w`.
fn stance_panels(t: &[f64], trace: &Trace, w: (f64, f64)) -> Vec<Panel> {
    let get = |n: &str| trace.column(n).unwrap_or_default();
    let s = |label: &str, n: &str| {
        let (x, y) = cut(t, &get(n), w);
        Series::new(label, x, y)
    };
    vec![
        lines(
            "COM error x_COM − x_COM^des",
            "cm",
            vec![s("COM error", "com_err")],
        ),
        lines(
            "FE angles",
            "deg",
            vec![
                s("Hp l", "Hp_FE_l"),
                s("Kn l", "Kn_FE_l"),
                s("An l", "An_FE_l"),
                s("Hp r", "Hp_FE_r"),
                s("Kn r", "Kn_FE_r"),
                s("An r", "An_FE_r"),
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
            "An Ex: l_CE and λ^θ",
            "m",
            vec![s("l_CE", "l_ce.An_Ex_l"), {
                let (x, y) = cut(t, &get("lambda_theta.An_Ex_l"), w);
                Series::dashed("λ^θ", x, y)
            }],
        ),
        lines(
            "An stimulations",
            "u",
            vec![s("An Ex", "u.An_Ex_l"), s("An Fx", "u.An_Fx_l")],
        ),
        lines(
            "An MTU forces",
            "N",
            vec![s("An Ex", "f_mtu.An_Ex_l"), s("An Fx", "f_mtu.An_Fx_l")],
        ),
    ]
}

/// The metrics over the window `w` of the data `trace`: COM error, sway, main frequency,
/// torque errors, the ankle forces and the joints' correlations.
fn put_window_metrics(m: &mut Metrics, trace: &Trace, w: (f64, f64)) {
    let wv = |n: &str| window(trace, n, w.0, w.1);
    let (tt, hp) = wv("Hp_FE_l");
    let (_, kn) = wv("Kn_FE_l");
    let (_, an) = wv("An_FE_l");
    m.put("com_err_max_m", max_abs(&wv("com_err").1) / 100.0);
    m.put("sway_hp_fe_deg", sway(&hp));
    m.put("sway_kn_fe_deg", sway(&kn));
    m.put("sway_an_fe_deg", sway(&an));
    m.put("freq_main_hz", main_frequency(&tt, &hp));
    m.put("tau_err_max_hp_nm", max_abs(&wv("tau_err.Hp_FE_l").1));
    m.put("tau_err_max_kn_nm", max_abs(&wv("tau_err.Kn_FE_l").1));
    m.put("tau_err_max_an_nm", max_abs(&wv("tau_err.An_FE_l").1));
    let ex = wv("f_mtu.An_Ex_l").1;
    let fx = wv("f_mtu.An_Fx_l").1;
    m.put("an_ex_force_mean_n", mean(&ex));
    m.put("an_ex_force_p2p_n", peak_to_peak(&ex));
    m.put("an_fx_force_mean_n", mean(&fx));
    m.put("an_fx_force_p2p_n", peak_to_peak(&fx));
    m.put("corr_kn_an", correlation(&kn, &an));
    m.put("corr_hp_an", correlation(&hp, &an));
}

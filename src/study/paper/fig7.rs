//! Fig. 7: joint co-contraction ζ^θ = −0.05, 0 and 0.2 on the legs.

use super::*;

/// The ζ^θ values of Fig. 7 with their metric suffixes.
pub const COCONTRACTION: [(&str, &str, f64); 3] = [
    ("cocontraction-m005", "_m005", -0.05),
    ("stance", "_0", 0.0),
    ("cocontraction-p02", "_p02", 0.2),
];

/// Fig. 7, joint co-contraction: three columns ζ^θ = −0.05, 0, 0.2 (runs in that order).
#[must_use]
pub fn fig7(runs: &[&ScenarioRun; 3]) -> Figure {
    let t = runs[1].result.trace.time.clone();
    let mut data = Vec::new();
    for (r, (_, suf, _)) in runs.iter().zip(COCONTRACTION) {
        data.push((format!("An_FE_l{suf}"), "deg", deg(col(r, "q.An_FE_l"))));
        for mt in ["Hp_Fx_l", "Hp_Ex_l"] {
            data.push((format!("u.{mt}{suf}"), "-", col(r, &format!("u.{mt}"))));
            data.push((
                format!("f_mtu.{mt}{suf}"),
                "N",
                col(r, &format!("f_mtu.{mt}")),
            ));
        }
    }
    let longest = runs
        .iter()
        .map(|r| r.result.trace.time.clone())
        .max_by_key(Vec::len)
        .unwrap_or(t);
    // Columns of runs that ended earlier are padded with NaN to the longest run.
    let n = longest.len();
    for c in &mut data {
        c.2.resize(n, f64::NAN);
    }
    let trace = data_trace(&longest, data);
    let mut panels = Vec::new();
    let mut m = Metrics::default();
    let mut rows: Vec<Vec<Panel>> = vec![Vec::new(), Vec::new(), Vec::new()];
    for (r, (_, suf, z)) in runs.iter().zip(COCONTRACTION) {
        let w = span(r, 10.0, 30.0);
        let get = |nm: &str| trace.column(nm).unwrap_or_default();
        let s = |label: &str, nm: &str| {
            let (x, y) = cut(&longest, &get(nm), w);
            Series::new(label, x, y)
        };
        rows[0].push(lines(
            &format!("ζ^θ = {z}: An FE angle (left)"),
            "deg",
            vec![s("An", &format!("An_FE_l{suf}"))],
        ));
        rows[1].push(lines(
            &format!("ζ^θ = {z}: Hp stimulations"),
            "u",
            vec![
                s("Hp Fx", &format!("u.Hp_Fx_l{suf}")),
                s("Hp Ex", &format!("u.Hp_Ex_l{suf}")),
            ],
        ));
        rows[2].push(lines(
            &format!("ζ^θ = {z}: Hp MTU forces"),
            "N",
            vec![
                s("Hp Fx", &format!("f_mtu.Hp_Fx_l{suf}")),
                s("Hp Ex", &format!("f_mtu.Hp_Ex_l{suf}")),
            ],
        ));
        put_common(&mut m, r, suf);
        let wv = |nm: &str| window(&trace, nm, w.0, w.1).1;
        m.put(
            format!("stim_hp_fx_mean{suf}"),
            mean(&wv(&format!("u.Hp_Fx_l{suf}"))),
        );
        m.put(
            format!("stim_hp_ex_mean{suf}"),
            mean(&wv(&format!("u.Hp_Ex_l{suf}"))),
        );
        m.put(
            format!("an_fe_mean_deg{suf}"),
            mean(&wv(&format!("An_FE_l{suf}"))),
        );
    }
    for row in rows {
        panels.extend(row);
    }
    let endings: Vec<String> = runs.iter().map(|r| ending(r)).collect();
    Figure {
        name: "fig7".into(),
        svg: render_with(
            "Fig. 7 — joint co-contraction ζ^θ = −0.05 / 0 / 0.2",
            subtitle(runs).as_deref(),
            &panels,
            3,
        )
        .unwrap_or_default(),
        identification: identification(runs),
        data: trace,
        metrics: m,
        endings,
        provenance: runs.iter().map(|r| r.scenario.provenance()).collect(),
    }
}

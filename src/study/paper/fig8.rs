//! Fig. 8: the slow and the fast squat, with J^λθ of the slow one.

use super::*;

/// The squat plan of a scenario's model (its `[controller.squat]`), if any.
#[must_use]
pub fn squat_plan(s: &Scenario) -> Option<SquatPlan> {
    let q = s.model.controller.as_ref()?.squat.as_ref()?;
    Some(SquatPlan {
        t_start: q.t_start,
        phase_duration: q.phase_duration,
        ankle_amplitude: q.ankle_amplitude_deg.to_radians(),
        shank_thigh_ratio: q.shank_length / q.thigh_length,
        k_factor: q.k_factor,
    })
}

/// The left-leg MTUs and DoFs of the J^λθ heat maps.
pub const LEFT_LEG_MTUS: [&str; 8] = [
    "Hp_AA_Fx_l",
    "Hp_AA_Ex_l",
    "Hp_Fx_l",
    "Hp_Ex_l",
    "Kn_Fx_l",
    "Kn_Ex_l",
    "An_Fx_l",
    "An_Ex_l",
];
/// The left-leg DoFs of the heat maps.
pub const LEFT_LEG_DOFS: [&str; 4] = ["Hp_AA_l", "Hp_FE_l", "Kn_FE_l", "An_FE_l"];

/// The columns of a figure's data file: name, unit, values.
type DataColumns = Vec<(String, &'static str, Vec<f64>)>;

/// Fig. 8, slow and fast squats; `dofs`/`mtus` are the controller's names (for the heat maps).
#[must_use]
pub fn fig8(slow: &ScenarioRun, fast: &ScenarioRun, dofs: &[String], mtus: &[String]) -> Figure {
    let mut panels = Vec::new();
    let mut m = Metrics::default();
    let longest = if slow.result.trace.len() >= fast.result.trace.len() {
        slow.result.trace.time.clone()
    } else {
        fast.result.trace.time.clone()
    };
    let mut data = Vec::new();
    for (r, suf) in [(slow, "_slow"), (fast, "_fast")] {
        squat(r, suf, &mut m, &mut data, &mut panels);
    }
    let n = longest.len();
    for c in &mut data {
        c.2.resize(n, f64::NAN);
    }
    heat_maps(slow, dofs, mtus, &mut m, &mut panels);
    let trace = data_trace(&longest, data);
    let endings = vec![ending(slow), ending(fast)];
    Figure {
        name: "fig8".into(),
        svg: render_with(
            "Fig. 8 — slow and fast squat",
            subtitle(&[slow, fast]).as_deref(),
            &panels,
            2,
        )
        .unwrap_or_default(),
        identification: identification(&[slow, fast]),
        data: trace,
        metrics: m,
        endings,
        provenance: vec![slow.scenario.provenance(), fast.scenario.provenance()],
    }
}

/// One squat run `r`: its left FE angles against the nominal ramps and its left flexor
/// forces (two panels, and their data columns), and its metrics, each name ending in `suf`.
fn squat(
    r: &ScenarioRun,
    suf: &str,
    m: &mut Metrics,
    data: &mut DataColumns,
    panels: &mut Vec<Panel>,
) {
    let t = &r.result.trace.time;
    let plan = squat_plan(&r.scenario);
    let ankle0 = (-5.0f64).to_radians();
    let nominal: Vec<[f64; 3]> = t
        .iter()
        .map(|&tt| plan.map_or([f64::NAN; 3], |p| p.nominal(tt, ankle0)))
        .collect();
    let mut angle = Vec::new();
    for (i, j) in ["Hp", "Kn", "An"].iter().enumerate() {
        let th = deg(col(r, &format!("q.{j}_FE_l")));
        let nom: Vec<f64> = nominal.iter().map(|n| n[i].to_degrees()).collect();
        let err: Vec<f64> = th.iter().zip(&nom).map(|(a, b)| a - b).collect();
        m.put(
            format!("angle_rms_err_{}_deg{suf}", j.to_lowercase()),
            rms(&err),
        );
        angle.push(Series::new(j.to_string(), t.clone(), th.clone()));
        angle.push(Series::dashed(
            format!("{j} nominal"),
            t.clone(),
            nom.clone(),
        ));
        data.push((format!("{j}_FE_l{suf}"), "deg", th));
        data.push((format!("{j}_FE_l.nominal{suf}"), "deg", nom));
    }
    let hip = col(r, "hip.x");
    let h0 = hip.first().copied().unwrap_or(f64::NAN);
    m.put(
        format!("hip_x_drift_max_m{suf}"),
        hip.iter().map(|x| (x - h0).abs()).fold(0.0, f64::max),
    );
    put_common(m, r, suf);
    // The squat lowers the pelvis on purpose: its standing claim bounds the pelvis's
    // antero-posterior excursion only (ARCHITECTURE.md, "The paper's claims").
    let px = col(r, "pelvis.x");
    let px0 = px.first().copied().unwrap_or(f64::NAN);
    m.put(
        format!("pelvis_drift_x_max_m{suf}"),
        px.iter().map(|x| (x - px0).abs()).fold(0.0, f64::max),
    );
    panels.push(lines(
        &format!("{}: FE angles (left) and nominal ramps", r.scenario.name),
        "deg",
        angle,
    ));
    let mut forces = Vec::new();
    for mt in ["Hp_Fx_l", "Kn_Fx_l", "An_Fx_l"] {
        let f = col(r, &format!("f_mtu.{mt}"));
        forces.push(Series::new(mt.replace("_l", ""), t.clone(), f.clone()));
        data.push((format!("f_mtu.{mt}{suf}"), "N", f));
    }
    panels.push(lines(
        &format!("{}: flexor forces (left)", r.scenario.name),
        "N",
        forces,
    ));
}

/// Heat maps of the left leg's J^λθ at 5, 17.5, 25 s of the slow squat, on one colour range
/// over all its snapshots, with their entries as metrics (a note where the run ended before).
fn heat_maps(
    slow: &ScenarioRun,
    dofs: &[String],
    mtus: &[String],
    m: &mut Metrics,
    panels: &mut Vec<Panel>,
) {
    let rows: Vec<usize> = LEFT_LEG_MTUS
        .iter()
        .filter_map(|n| mtus.iter().position(|m| m == n))
        .collect();
    let cols: Vec<usize> = LEFT_LEG_DOFS
        .iter()
        .filter_map(|n| dofs.iter().position(|d| d == n))
        .collect();
    let mut range: f64 = 0.0;
    for s in &slow.result.snapshots {
        for &i in &rows {
            for &j in &cols {
                range = range.max(s.j_lambda_theta[(i, j)].abs());
            }
        }
    }
    for &ts in &[5.0, 17.5, 25.0] {
        match slow
            .result
            .snapshots
            .iter()
            .find(|s| (s.t - ts).abs() < 1e-9)
        {
            Some(s) => {
                let values: Vec<f64> = rows
                    .iter()
                    .flat_map(|&i| cols.iter().map(move |&j| (i, j)))
                    .map(|(i, j)| s.j_lambda_theta[(i, j)])
                    .collect();
                for (k, &i) in rows.iter().enumerate() {
                    for (l, &j) in cols.iter().enumerate() {
                        m.put(
                            format!("j_lambda_theta_t{ts}.{}.{}", mtus[i], dofs[j]),
                            values[k * cols.len() + l],
                        );
                    }
                }
                panels.push(Panel::Heat {
                    title: format!("J^λθ left leg, t = {ts} s [m/rad]"),
                    rows: rows.iter().map(|&i| mtus[i].clone()).collect(),
                    cols: cols.iter().map(|&j| dofs[j].clone()).collect(),
                    values,
                    range,
                });
            }
            None => panels.push(Panel::Note {
                title: format!("J^λθ left leg, t = {ts} s"),
                text: format!("{} ended before t = {ts} s", slow.scenario.name),
            }),
        }
    }
}

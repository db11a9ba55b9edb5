//! What an identification writes: the identified model, the convergence figure, the
//! held-out validation and the report.

use super::*;

/// The model file of the best candidate: the built-in model with the config's fixed model
/// overrides and the parameters applied, under a provenance comment.
///
/// # Errors
/// [`IdentifyError::NoGeneration`] for a checkpoint without a best candidate,
/// [`IdentifyError::Refit`] when the best candidate's data cannot be refitted,
/// [`IdentifyError::Sim`] when the overrides do not apply to the model.
pub fn identified_model(cfg: &Config, cp: &Checkpoint) -> Result<String, IdentifyError> {
    let best = cp.best.as_ref().ok_or(IdentifyError::NoGeneration)?;
    let (mut sets, refit) =
        Evaluator::new(cfg)
            .prepare(&best.params)
            .map_err(|e| IdentifyError::Refit {
                what: "the best candidate",
                source: Box::new(e),
            })?;
    sets.extend(fit_provenance_sets(
        &refit,
        &anderson_origin(cfg, &best.params),
    ));
    let model_sets: Vec<(String, toml::Value)> = sets
        .iter()
        .map(|s| split_set(s))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .filter(|(k, _)| !is_scenario_key(k))
        .collect();
    let mut model = apply_model_overrides(&ModelFile::default_source(), &model_sets)?;
    model.model.name = format!("{}-identified", model.model.name);
    model.model.description = format!(
        "{}, with values identified by synmove identify on {} ({})",
        model.model.description,
        cfg.training.join(", "),
        cfg.origin
    );
    model.identification = Some(crate::model::Identification {
        config: cfg.origin.clone(),
        seed: cfg.seed,
        generations: cp.es.generation,
        stopped: cp
            .stopped
            .clone()
            .unwrap_or_else(|| "not stopped".to_string()),
        objective: best.evaluation.objective,
        training: cfg.training.clone(),
        held_out: cfg.held_out.clone(),
    });
    let body = toml::to_string(&model).map_err(IdentifyError::ModelToml)?;
    let mut head = String::new();
    let _ = writeln!(
        head,
        "# IDENTIFIED model (synmove identify), not the data-identified default: the built-in \
         model with\n# the values below, found by CMA-ES on the training scenarios {} only.",
        cfg.training.join(", ")
    );
    let _ = writeln!(
        head,
        "# config: {}\n# seed: {}\n# generations: {} ({})\n# objective: {:e} (best of generation {})\n# held out (never in the objective): {}",
        cfg.origin,
        cfg.seed,
        cp.es.generation,
        cp.stopped.as_deref().unwrap_or("not stopped"),
        best.evaluation.objective,
        best.generation,
        if cfg.held_out.is_empty() {
            "none".into()
        } else {
            cfg.held_out.join(", ")
        }
    );
    let _ = writeln!(head, "#\n# | parameter | value | bounds | prior |");
    let _ = writeln!(head, "# | --- | --- | --- | --- |");
    for (p, v) in cfg.params.iter().zip(&best.params) {
        let _ = writeln!(
            head,
            "# | {} | {} | [{}, {}] | {} ± {} |",
            p.name(),
            toml::Value::Float(*v),
            short(p.lower),
            short(p.upper),
            short(p.mean),
            short(p.sd)
        );
    }
    let fixed: Vec<&String> = cfg.sets.iter().collect();
    if !fixed.is_empty() {
        let _ = writeln!(head, "#\n# fixed overrides of every run:");
        for s in fixed {
            let _ = writeln!(head, "#   {s}");
        }
    }
    let _ = writeln!(head);
    Ok(head + &body)
}

/// The convergence figure: best and median objective (log10) and σ by generation.
///
/// # Errors
/// [`IdentifyError::Render`] when plotters cannot draw it.
pub fn convergence_svg(cfg: &Config, cp: &Checkpoint) -> Result<String, IdentifyError> {
    let g: Vec<f64> = cp.history.iter().map(|r| r.generation as f64).collect();
    let lg = |v: f64| if v > 0.0 { v.log10() } else { f64::NAN };
    let best: Vec<f64> = cp.history.iter().map(|r| lg(r.best)).collect();
    let median: Vec<f64> = cp.history.iter().map(|r| lg(r.median)).collect();
    let mut so_far = f64::INFINITY;
    let overall: Vec<f64> = cp
        .history
        .iter()
        .map(|r| {
            so_far = so_far.min(r.best);
            lg(so_far)
        })
        .collect();
    let sigma: Vec<f64> = cp.history.iter().map(|r| r.sigma).collect();
    let spread: Vec<f64> = cp.history.iter().map(|r| r.spread).collect();
    let panels = vec![
        Panel::Lines {
            title: "objective J (log10)".into(),
            x_label: "generation".into(),
            y_label: "log10 J".into(),
            series: vec![
                Series::new("generation best", g.clone(), best),
                Series::new("generation median", g.clone(), median),
                Series::dashed("best so far", g.clone(), overall),
            ],
        },
        Panel::Lines {
            title: "step size (normalised box)".into(),
            x_label: "generation".into(),
            y_label: "σ, spread".into(),
            series: vec![
                Series::new("σ", g.clone(), sigma),
                Series::dashed("σ·max √C_ii", g, spread),
            ],
        },
    ];
    render(
        &format!(
            "synmove identify {} — training: {} (seed {})",
            cfg.name,
            cfg.training.join(", "),
            cfg.seed
        ),
        &panels,
        2,
    )
    .map_err(IdentifyError::Render)
}

/// The held-out claims of a validation: one per held-out figure run.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    /// The figure.
    pub figure: String,
    /// Its claims on the held-out scenarios.
    pub held_out: Vec<Claim>,
    /// Its other claims (on training scenarios or on neither), shown apart.
    pub other: Vec<Claim>,
    /// How each run ended, or the error that stopped the figure.
    pub endings: Vec<String>,
}

/// Runs the figures that cover `cfg`'s held-out scenarios once, with the best candidate's
/// values, and sorts their claims into held-out and other.
#[must_use]
pub fn validate(cfg: &Config, p: &[f64], on_figure: &mut dyn FnMut(&str)) -> Vec<Validation> {
    let sets = Evaluator::new(cfg).sets(p);
    // Each figure once, in the order its first held-out scenario is listed.
    let mut figs: Vec<&str> = Vec::new();
    for f in cfg.held_out.iter().filter_map(|s| claim_figure(s)) {
        if !figs.contains(&f) {
            figs.push(f);
        }
    }
    let prefixes: Vec<&str> = cfg
        .held_out
        .iter()
        .filter_map(|s| claim_prefix(s))
        .collect();
    let lim = Limits::paper();
    figs.into_iter()
        .map(|fig| {
            on_figure(fig);
            let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let sets = sets.clone().map_err(StudyError::from)?;
                reproduce(
                    fig,
                    &sets,
                    cfg.validation_duration,
                    &mut |_, _| {},
                    &mut |_| {},
                )
            }))
            .unwrap_or_else(|_| Err(SimError::Panicked(format!("the held-out {fig}")).into()));
            match (built, &lim) {
                (Ok(f), Ok(lim)) => {
                    let (held_out, other) = claims(&f, lim)
                        .into_iter()
                        .partition(|c| prefixes.iter().any(|p| c.key.starts_with(p)));
                    Validation {
                        figure: fig.to_string(),
                        held_out,
                        other,
                        endings: f.endings,
                    }
                }
                (Err(e), _) => Validation {
                    figure: fig.to_string(),
                    held_out: Vec::new(),
                    other: Vec::new(),
                    endings: vec![format!("not run: {}", crate::sim::chain_message(&e))],
                },
                (_, Err(e)) => Validation {
                    figure: fig.to_string(),
                    held_out: Vec::new(),
                    other: Vec::new(),
                    endings: vec![format!("no claims: {}", crate::sim::chain_message(e))],
                },
            }
        })
        .collect()
}

pub(super) fn claim_rows(out: &mut String, claims: &[Claim]) {
    let _ = writeln!(out, "| claim | paper | measured | holds |");
    let _ = writeln!(out, "| --- | --- | --- | --- |");
    for c in claims {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} |",
            c.key,
            c.text,
            c.measured,
            if c.holds { "yes" } else { "**no**" }
        );
    }
}

/// The report: the search, the best candidate term by term, then the held-out validation.
#[must_use]
pub fn report_markdown(cfg: &Config, cp: &Checkpoint, validation: Option<&[Validation]>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Identification `{}`\n", cfg.name);
    let _ = writeln!(
        s,
        "Config `{}`, seed {}, population {}, {} generations ({}), {} evaluations.\n",
        cfg.origin,
        cfg.seed,
        cp.es.lambda,
        cp.es.generation,
        cp.stopped.as_deref().unwrap_or("not stopped"),
        cp.es.evaluations
    );
    let _ = writeln!(
        s,
        "**Training** (the only scenarios the objective ran): {}.  \n**Held out** (run once \
         below on the best candidate, never fed back): {}.\n",
        cfg.training.join(", "),
        if cfg.held_out.is_empty() {
            "none".to_string()
        } else {
            cfg.held_out.join(", ")
        }
    );
    if let Some(b) = &cp.best {
        let _ = writeln!(
            s,
            "## Best candidate (generation {}): J = {:e}\n",
            b.generation, b.evaluation.objective
        );
        let _ = writeln!(s, "| parameter | value | bounds | prior | why |");
        let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
        for (p, v) in cfg.params.iter().zip(&b.params) {
            let _ = writeln!(
                s,
                "| `{}` | {:.6} | [{}, {}] | {} ± {} | {} |",
                p.name(),
                v,
                short(p.lower),
                short(p.upper),
                short(p.mean),
                short(p.sd),
                p.why.replace('\n', " ")
            );
        }
        let _ = writeln!(s, "\n| objective term | contribution |\n| --- | --- |");
        for (k, c) in &b.evaluation.terms {
            let _ = writeln!(s, "| `{k}` | {c:.6e} |");
        }
        let _ = writeln!(
            s,
            "\n| training metric | value | target |\n| --- | --- | --- |"
        );
        for (k, v) in &b.evaluation.metrics {
            let target = cfg
                .terms
                .iter()
                .find(|t| t.metric == *k)
                .map_or(String::new(), |t| format!("{}", t.target));
            let _ = writeln!(s, "| `{k}` | {v:.6} | {target} |");
        }
    }
    let _ = writeln!(s, "\n## Held-out validation\n");
    match validation {
        None => {
            let _ = writeln!(
                s,
                "Not run (`[validation] run = false` or no held-out scenario)."
            );
        }
        Some(v) => {
            if let Some(d) = cfg.validation_duration {
                let _ = writeln!(
                    s,
                    "The held-out runs were cut to {d} s (`[validation] duration`): claims about \
                     30 s of standing cannot hold in them.\n"
                );
            }
            for f in v {
                let held = f.held_out.iter().filter(|c| c.holds).count();
                let _ = writeln!(
                    s,
                    "### {} — held out: {held} of {} claims hold\n",
                    f.figure,
                    f.held_out.len()
                );
                for e in &f.endings {
                    let _ = writeln!(s, "- {e}");
                }
                let _ = writeln!(s);
                claim_rows(&mut s, &f.held_out);
                if !f.other.is_empty() {
                    let _ = writeln!(
                        s,
                        "\nThe same figure's claims on scenarios that are not held out \
                         (training, or neither), for reference — not a validation:\n"
                    );
                    claim_rows(&mut s, &f.other);
                }
                let _ = writeln!(s);
            }
        }
    }
    s
}

/// Writes `convergence.svg`, `identified.toml` and `identify-report.md` (after the held-out
/// validation, if the config asks for it).
pub(super) fn write_outputs(
    cfg: &Config,
    out: &Path,
    cp: &Checkpoint,
    on_validation: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>, IdentifyError> {
    let mut written = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<(), IdentifyError> {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
        written.push(p);
        Ok(())
    };
    put("convergence.svg", &convergence_svg(cfg, cp)?)?;
    put("identified.toml", &identified_model(cfg, cp)?)?;
    let validation = match &cp.best {
        Some(b) if cfg.validate && !cfg.held_out.is_empty() => {
            Some(validate(cfg, &b.params, on_validation))
        }
        _ => None,
    };
    if interrupt::pending().is_some() {
        // A stop cut the held-out runs short: no report from them (a resume redoes them).
        return Ok(written);
    }
    put(
        "identify-report.md",
        &report_markdown(cfg, cp, validation.as_deref()),
    )?;
    Ok(written)
}

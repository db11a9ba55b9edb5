//! Fuzzed inputs, zero panics: mutated copies of the built-in model file, of every built-in
//! scenario and of a sweep grid, and mutated `--set` strings, each must load or be rejected
//! with an error that names the file and the line (or, for an override, the key), within a
//! time bound, without a panic; a mutated model that loads either runs a few milliseconds to a
//! finite trace or ends with a named reason, never a silent NaN.
//!
//! The cases are drawn by proptest (a [`TestRunner`] per worker thread, seeded, so every
//! execution draws the same cases). `SYNMOVE_FUZZ_CASES` sets the number (default 10 000, the
//! CI slice); `SYNMOVE_FUZZ_CASES=1000000 cargo test --release --test fuzz -- --nocapture`
//! runs a million and prints the rejects by class. A case that takes longer than
//! `SYNMOVE_FUZZ_CASE_SECONDS` (default 20 s; a case takes about 2 ms) is a hang: the
//! watchdog prints it and aborts the test.
//!
//! Mutations: a line deleted or duplicated; a number replaced by NaN, ±inf, 0, −1, 1e308,
//! 1e-308, 1e309 or a word; a table duplicated or renamed; a key renamed; the text truncated at
//! a random byte; a byte that is not UTF-8 inserted; and for `--set`, keys with unknown names,
//! indices out of range, unknown element names, malformed paths, and odd values. One to three
//! mutations per case.

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use synmove::model::file::DEFAULT_DHM;
use synmove::model::{ModelFile, ModelSource};
use synmove::sim::scenario::BUILT_IN;
use synmove::sim::{ClosedLoop, RunOptions, Scenario, run};
use synmove::study::sweep::Grid;

/// The grid mutated: the example grid of docs/cli.md ("Parameter sweeps").
const GRID: &str = include_str!("../scenarios/sweeps/stance-gains.toml");

/// What a case mutates.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// The built-in model file.
    Model,
    /// Built-in scenario `i` ([`BUILT_IN`]).
    Scenario(usize),
    /// The sweep grid.
    Grid,
    /// A `--set` string on the stance scenario.
    Set,
}

/// The replacements for a number.
const ODD_NUMBERS: [&str; 14] = [
    "nan", "+nan", "inf", "-inf", "+inf", "0", "0.0", "-1", "-1.0", "1e308", "1e-308", "1e309",
    "-1e308", "\"text\"",
];

/// The replacements for a bare value in `--set`.
const ODD_VALUES: [&str; 18] = [
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "1e308",
    "1e-308",
    "-0.0",
    "text",
    "\"text\"",
    "[]",
    "[1, 2]",
    "{}",
    "{ a = 1 }",
    "true",
    "",
    "1979-05-27",
    "=",
];

/// Keys that exist, for `--set` (scenario keys and model keys, by index and by name).
const KEYS: [&str; 16] = [
    "controller.tip.g_hp",
    "controller.dof[Hp_FE_l].zeta_theta",
    "controller.dof[Kn_FE_l].tau.i",
    "mtu[An_Ex_l].l_ce_opt",
    "mtu[3].f_max",
    "body[3].mass",
    "body[0].inertia",
    "muscle_model.varpi_opt",
    "world.gravity",
    "noise.seed",
    "noise.amplitude",
    "solver.rtol",
    "solver.h_max",
    "output.rate_hz",
    "scenario.duration",
    "fall.pelvis_drop",
];

/// One mutation; positions are taken modulo what they index.
#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    ReplaceNumber(usize, usize),
    DuplicateTable(usize),
    RenameTable(usize, usize),
    RenameKey(usize),
    Truncate(usize),
    InvalidUtf8(usize, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let pos = any::<usize>();
    prop_oneof![
        1 => pos.prop_map(Mutation::DeleteLine),
        1 => pos.prop_map(Mutation::DuplicateLine),
        3 => (pos, 0..ODD_NUMBERS.len()).prop_map(|(a, b)| Mutation::ReplaceNumber(a, b)),
        1 => pos.prop_map(Mutation::DuplicateTable),
        1 => (pos, pos).prop_map(|(a, b)| Mutation::RenameTable(a, b)),
        1 => pos.prop_map(Mutation::RenameKey),
        1 => pos.prop_map(Mutation::Truncate),
        1 => (pos, prop_oneof![Just(0xffu8), Just(0xc3), Just(0x80), Just(0xed), Just(0xf4)])
            .prop_map(|(a, b)| Mutation::InvalidUtf8(a, b)),
    ]
}

/// A mutated `--set`: a key (kept, or with a segment renamed, an index out of range, an
/// unknown element name, a malformed path) and a value (its own or an odd one).
#[derive(Debug, Clone)]
struct SetCase {
    key: usize,
    key_mutation: u8,
    value: usize,
    pos: usize,
}

fn set_case() -> impl Strategy<Value = SetCase> {
    (
        0..KEYS.len(),
        0u8..8,
        0..ODD_VALUES.len() + 3,
        any::<usize>(),
    )
        .prop_map(|(key, key_mutation, value, pos)| SetCase {
            key,
            key_mutation,
            value,
            pos,
        })
}

impl SetCase {
    fn render(&self) -> String {
        let key = KEYS[self.key];
        let key = match self.key_mutation {
            0 | 1 => key.to_string(),
            2 => {
                // An unknown name: one segment misspelt.
                let segs: Vec<&str> = key.split('.').collect();
                let k = self.pos % segs.len();
                segs.iter()
                    .enumerate()
                    .map(|(i, s)| {
                        if i == k {
                            format!("{s}x")
                        } else {
                            (*s).to_string()
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(".")
            }
            3 => key.replace("[3]", "[99]").replace("[0]", "[1000000]") + ".x",
            4 => key.replace("_l]", "_q]").replace('[', "[Nope"),
            5 => key.replace('.', ".."),
            6 => format!("{key}["),
            _ => format!("{key}[0]"),
        };
        let value = match self.value {
            v if v < ODD_VALUES.len() => ODD_VALUES[v].to_string(),
            v if v == ODD_VALUES.len() => "1.0".to_string(),
            v if v == ODD_VALUES.len() + 1 => "0.5".to_string(),
            _ => return key, // no `=` at all
        };
        format!("{key}={value}")
    }
}

/// The byte offsets of the numbers in `text` (after `=`, `[`, `,` or a space, outside strings
/// and comments: close enough for a mutation).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let start_ok = i == 0 || matches!(b[i - 1], b'=' | b' ' | b'[' | b',');
        let c = b[i];
        if start_ok
            && (c.is_ascii_digit()
                || ((c == b'-' || c == b'+') && i + 1 < b.len() && b[i + 1].is_ascii_digit()))
        {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'.' | b'-' | b'+' | b'_'))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Byte offsets of every line start.
fn line_starts(text: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        text.iter()
            .enumerate()
            .filter(|(_, c)| **c == b'\n')
            .map(|(i, _)| i + 1)
            .filter(|&i| i < text.len()),
    );
    v
}

fn line_range(text: &[u8], k: usize) -> std::ops::Range<usize> {
    let starts = line_starts(text);
    let k = k % starts.len();
    let end = starts.get(k + 1).copied().unwrap_or(text.len());
    starts[k]..end
}

/// The header lines (`[x]`, `[[x]]`) and where each section ends.
fn tables(text: &[u8]) -> Vec<std::ops::Range<usize>> {
    let starts = line_starts(text);
    let heads: Vec<usize> = starts
        .iter()
        .copied()
        .filter(|&s| text.get(s) == Some(&b'['))
        .collect();
    heads
        .iter()
        .enumerate()
        .map(|(i, &s)| s..heads.get(i + 1).copied().unwrap_or(text.len()))
        .collect()
}

fn apply(text: &mut Vec<u8>, m: &Mutation) {
    if text.is_empty() {
        return;
    }
    match *m {
        Mutation::DeleteLine(k) => {
            let r = line_range(text, k);
            text.drain(r);
        }
        Mutation::DuplicateLine(k) => {
            let r = line_range(text, k);
            let line = text[r.clone()].to_vec();
            text.splice(r.end..r.end, line);
        }
        Mutation::ReplaceNumber(k, v) => {
            let Ok(s) = std::str::from_utf8(text) else {
                return;
            };
            let spans = number_spans(s);
            if spans.is_empty() {
                return;
            }
            let (a, b) = spans[k % spans.len()];
            text.splice(a..b, ODD_NUMBERS[v].bytes());
        }
        Mutation::DuplicateTable(k) => {
            let t = tables(text);
            if t.is_empty() {
                return;
            }
            let r = t[k % t.len()].clone();
            let section = text[r.clone()].to_vec();
            text.splice(r.end..r.end, section);
        }
        Mutation::RenameTable(k, j) => {
            let t = tables(text);
            if t.is_empty() {
                return;
            }
            let r = t[k % t.len()].clone();
            let head_end = text[r.start..]
                .iter()
                .position(|&c| c == b'\n')
                .map_or(r.end, |p| r.start + p);
            let other = t[j % t.len()].clone();
            let other_end = text[other.start..]
                .iter()
                .position(|&c| c == b'\n')
                .map_or(other.end, |p| other.start + p);
            let mut head = text[other.start..other_end].to_vec();
            if j % 3 == 0 {
                // An unknown name.
                let close = head.iter().position(|&c| c == b']').unwrap_or(head.len());
                head.splice(close..close, *b"zz");
            }
            text.splice(r.start..head_end, head);
        }
        Mutation::RenameKey(k) => {
            let r = line_range(text, k);
            if let Some(eq) = text[r.clone()].iter().position(|&c| c == b'=') {
                let at = r.start + eq;
                let at = if at > r.start && text[at - 1] == b' ' {
                    at - 1
                } else {
                    at
                };
                text.splice(at..at, *b"_x");
            }
        }
        Mutation::Truncate(k) => {
            let n = k % text.len();
            text.truncate(n);
        }
        Mutation::InvalidUtf8(k, byte) => {
            let n = k % (text.len() + 1);
            text.insert(n, byte);
        }
    }
}

/// What a case gave.
enum Verdict {
    /// It loaded (and, if it was run, ran to a finite trace or a named ending).
    Loaded,
    /// Rejected with this message.
    Rejected(String),
    /// A defect: the message names it.
    Defect(String),
}

/// The class of a rejection, from its message.
fn classify(msg: &str) -> &'static str {
    let m = msg.to_ascii_lowercase();
    if m.contains("not utf-8") {
        "UTF-8"
    } else if m.contains("unknown field") || m.contains("unknown variant") {
        "unknown key"
    } else if m.contains("no key `")
        || m.contains("index out of range")
        || m.contains("no element named")
        || m.contains("is not a table")
        || m.contains("is not an array")
        || m.contains("not arrays")
        || m.contains("empty segment")
        || m.contains("unclosed `[`")
        || m.contains("unexpected `")
        || m.contains("expected key=value")
    {
        "unknown or malformed key path"
    } else if m.contains("missing field") {
        "missing field"
    } else if m.contains("invalid type") || m.contains("expected a") || m.contains("invalid length")
    {
        "wrong type"
    } else if m.contains("duplicate") || m.contains("twice") || m.contains("already") {
        "duplicate key, table or name"
    } else if m.contains("setting up the simulation") {
        "setup (after validation)"
    } else if m.contains("must")
        || m.contains("finite")
        || m.contains("out of range")
        || m.contains("positive")
        || m.contains("invalid value")
        || m.contains("more than")
        || m.contains("zero-length")
        || m.contains("overflowed")
    {
        "invalid value"
    } else if m.contains("invalid")
        || m.contains("expected")
        || m.contains("unclosed")
        || m.contains("unterminated")
        || m.contains("eof")
    {
        "TOML syntax"
    } else {
        "other (named)"
    }
}

/// Whether an error from a file target names the file and a line: `origin:LINE`.
fn names_file_and_line(msg: &str, origin: &str) -> bool {
    msg.match_indices(origin).any(|(i, _)| {
        let rest = &msg[i + origin.len()..];
        rest.strip_prefix(':')
            .is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit()))
    })
}

/// A short bounded run of a model or scenario that loaded: 5 ms at 1 kHz, at most 2 000 steps
/// per sample. Finite trace, or a named ending.
fn bounded_run(sc_run: &RunOptions, model: &ModelFile) -> Option<String> {
    let (mut sys, x0) = match ClosedLoop::new(model, None) {
        Ok(s) => s,
        Err(e) => {
            let m = e.to_string();
            return m
                .trim()
                .is_empty()
                .then(|| "a setup error without a message".into());
        }
    };
    if x0.iter().any(|x| !x.is_finite()) {
        return Some("a non-finite initial state passed the set-up".into());
    }
    let mut opts = sc_run.clone();
    opts.duration = 0.005;
    opts.rate_hz = 1000.0;
    opts.record = vec!["q.*".into(), "com_err".into(), "f_mtu.*".into()];
    opts.ode.max_steps = 2000;
    opts.snapshots.clear();
    match run(&mut sys, &x0, &opts, &mut |_| {}) {
        Err(e) => e
            .to_string()
            .trim()
            .is_empty()
            .then(|| "an unnamed run error".into()),
        Ok(r) => {
            if let Some(e) = r.ending_error() {
                return e
                    .to_string()
                    .trim()
                    .is_empty()
                    .then(|| "an unnamed ending".into());
            }
            let n = r.trace.columns.len().max(1);
            let nan = r.trace.values.iter().position(|v| !v.is_finite());
            nan.map(|i| {
                format!(
                    "a completed run with a non-finite `{}`",
                    r.trace.columns[i % n].name
                )
            })
        }
    }
}

fn case(target: Target, muts: &[Mutation], set: &SetCase, run_it: bool) -> Verdict {
    match target {
        Target::Set => {
            let s = set.render();
            let key = s
                .split_once('=')
                .map_or(s.as_str(), |(k, _)| k)
                .trim()
                .to_string();
            match Scenario::from_text(
                "<built-in stance>",
                BUILT_IN[0].1,
                None,
                std::slice::from_ref(&s),
                None,
            ) {
                Ok(sc) => {
                    if let Some(d) = run_it.then(|| bounded_run(&sc.run, &sc.model)).flatten() {
                        return Verdict::Defect(format!("--set {s}: {d}"));
                    }
                    Verdict::Loaded
                }
                Err(e) => {
                    let m = e.to_string();
                    if m.contains("--set") || m.contains(&key) || m.contains("field `") {
                        Verdict::Rejected(m)
                    } else {
                        Verdict::Defect(format!("--set {s}: the error names no key: {m}"))
                    }
                }
            }
        }
        _ => {
            let (origin, base): (String, &str) = match target {
                Target::Model => ("fuzz/dhm.toml".into(), DEFAULT_DHM),
                Target::Scenario(i) => (format!("fuzz/{}.toml", BUILT_IN[i].0), BUILT_IN[i].1),
                _ => ("fuzz/grid.toml".into(), GRID),
            };
            let mut bytes = base.as_bytes().to_vec();
            for m in muts {
                apply(&mut bytes, m);
            }
            let src = match ModelSource::from_bytes(origin.clone(), &bytes) {
                Ok(s) => s,
                Err(e) => return located(&e.to_string(), &origin, muts),
            };
            let result: Result<Option<(RunOptions, ModelFile)>, String> = match target {
                Target::Model => ModelFile::load(&src)
                    .map(|m| Some((RunOptions::default(), m)))
                    .map_err(|e| e.to_string()),
                Target::Scenario(_) => Scenario::from_text(&src.origin, &src.text, None, &[], None)
                    .map(|sc| Some((sc.run, sc.model)))
                    .map_err(|e| e.to_string()),
                _ => Grid::from_source(&src, None)
                    .map(|_| None)
                    .map_err(|e| e.to_string()),
            };
            match result {
                Ok(Some((opts, model))) if run_it => match bounded_run(&opts, &model) {
                    Some(d) => Verdict::Defect(format!("{origin} {muts:?}: {d}")),
                    None => Verdict::Loaded,
                },
                Ok(_) => Verdict::Loaded,
                Err(m) => located(&m, &origin, muts),
            }
        }
    }
}

/// A rejection of a file, checked to name the file and the line, or a field of the model the
/// file's values reach (a scenario's `[set]` keys are checked in the model they change).
fn located(msg: &str, origin: &str, muts: &[Mutation]) -> Verdict {
    if names_file_and_line(msg, origin)
        || (msg.contains("(with overrides)") && msg.contains("field `"))
        || msg.contains("model override `")
    {
        Verdict::Rejected(msg.to_string())
    } else {
        Verdict::Defect(format!("{origin} {muts:?}: the error names no line: {msg}"))
    }
}

#[derive(Default)]
struct Tally {
    cases: u64,
    loaded: u64,
    ran: u64,
    rejects: BTreeMap<&'static str, u64>,
    examples: BTreeMap<&'static str, Vec<String>>,
    defects: Vec<String>,
    panics: Vec<String>,
    slowest: (f64, String),
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The fuzz slice (module docs): every case loads or is rejected naming its file and line (or
/// its key), none panics, none hangs, none lets a NaN through a run.
#[test]
fn fuzzed_inputs_load_or_fail_naming_the_file_and_line_without_a_panic() {
    let cases = env_u64("SYNMOVE_FUZZ_CASES", 10_000);
    let bound = Duration::from_secs(env_u64("SYNMOVE_FUZZ_CASE_SECONDS", 20));
    let workers = std::thread::available_parallelism()
        .map_or(1, std::num::NonZero::get)
        .clamp(1, 8);
    // Panics are caught and counted; keep their default report off the terminal.
    std::panic::set_hook(Box::new(|_| {}));
    let tally = Mutex::new(Tally::default());
    let started: Vec<AtomicU64> = (0..workers).map(|_| AtomicU64::new(0)).collect();
    let current: Vec<Mutex<String>> = (0..workers).map(|_| Mutex::new(String::new())).collect();
    let finished = AtomicBool::new(false);
    let epoch = Instant::now();
    let t0 = Instant::now();
    std::thread::scope(|scope| {
        // The watchdog: a case running longer than the bound is a hang.
        scope.spawn(|| {
            while !finished.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(200));
                let now = epoch.elapsed().as_millis() as u64;
                for (w, s) in started.iter().enumerate() {
                    let s = s.load(Ordering::Relaxed);
                    if s != 0 && now.saturating_sub(s) > bound.as_millis() as u64 {
                        let what = current[w].lock().map(|c| c.clone()).unwrap_or_default();
                        eprintln!("fuzz: a case ran longer than {bound:?} (a hang): {what}");
                        std::process::abort();
                    }
                }
            }
        });
        let mut handles = Vec::new();
        for w in 0..workers {
            let (tally, started, current) = (&tally, &started[w], &current[w]);
            let n = cases / workers as u64 + u64::from((w as u64) < cases % workers as u64);
            handles.push(scope.spawn(move || {
                let mut seed = [0u8; 32];
                seed[0] = w as u8;
                seed[1] = 0x5e;
                let mut runner = TestRunner::new_with_rng(
                    Config {
                        cases: u32::try_from(n).unwrap_or(u32::MAX),
                        failure_persistence: None,
                        max_shrink_iters: 0,
                        ..Config::default()
                    },
                    TestRng::from_seed(RngAlgorithm::ChaCha, &seed),
                );
                let n_targets = BUILT_IN.len() + 3;
                let strategy = (
                    0..n_targets,
                    proptest::collection::vec(mutation(), 1..=3),
                    set_case(),
                    0u8..8,
                );
                let _ = runner.run(&strategy, |(t, muts, set, r)| {
                    let target = match t {
                        0 => Target::Model,
                        1 => Target::Grid,
                        2 => Target::Set,
                        i => Target::Scenario(i - 3),
                    };
                    let what = match target {
                        Target::Set => format!("--set {}", set.render()),
                        _ => format!("{target:?} {muts:?}"),
                    };
                    if let Ok(mut c) = current.lock() {
                        c.clone_from(&what);
                    }
                    let t_case = Instant::now();
                    started.store(epoch.elapsed().as_millis().max(1) as u64, Ordering::Relaxed);
                    let verdict = std::panic::catch_unwind(AssertUnwindSafe(|| {
                        case(target, &muts, &set, r == 0)
                    }));
                    started.store(0, Ordering::Relaxed);
                    let secs = t_case.elapsed().as_secs_f64();
                    let mut t = tally
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner);
                    t.cases += 1;
                    if t.cases % 50_000 == 0 {
                        // Progress of a long run: the counts so far.
                        eprintln!(
                            "fuzz: {} cases, {} loaded, {} rejected, {} panics, {} defects",
                            t.cases,
                            t.loaded,
                            t.rejects.values().sum::<u64>(),
                            t.panics.len(),
                            t.defects.len()
                        );
                    }
                    if secs > t.slowest.0 {
                        t.slowest = (secs, what.clone());
                    }
                    match verdict {
                        Ok(Verdict::Loaded) => {
                            t.loaded += 1;
                            t.ran += u64::from(r == 0);
                        }
                        Ok(Verdict::Rejected(m)) => {
                            let class = classify(&m);
                            *t.rejects.entry(class).or_default() += 1;
                            let ex = t.examples.entry(class).or_default();
                            if ex.len() < 2 {
                                ex.push(m.lines().next().unwrap_or_default().to_string());
                            }
                        }
                        Ok(Verdict::Defect(d)) => {
                            if t.defects.len() < 50 {
                                eprintln!("fuzz: defect: {d}");
                            }
                            t.defects.push(d);
                        }
                        Err(p) => {
                            let msg = p
                                .downcast_ref::<&str>()
                                .map(ToString::to_string)
                                .or_else(|| p.downcast_ref::<String>().cloned())
                                .unwrap_or_default();
                            t.panics.push(format!("{what}: {msg}"));
                        }
                    }
                    Ok(())
                });
            }));
        }
        for h in handles {
            let _ = h.join();
        }
        finished.store(true, Ordering::Relaxed);
    });
    let _ = std::panic::take_hook();
    let t = tally
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rejected: u64 = t.rejects.values().sum();
    eprintln!(
        "fuzz: {} cases in {:.1} s on {workers} threads: {} loaded ({} of them run 5 ms), {rejected} rejected, {} panics, {} defects; slowest case {:.3} s ({})",
        t.cases,
        t0.elapsed().as_secs_f64(),
        t.loaded,
        t.ran,
        t.panics.len(),
        t.defects.len(),
        t.slowest.0,
        t.slowest.1
    );
    for (class, n) in &t.rejects {
        eprintln!("  rejected, {class}: {n}");
        for e in t.examples.get(class).into_iter().flatten() {
            eprintln!("      e.g. {e}");
        }
    }
    for d in t.defects.iter().take(20) {
        eprintln!("  defect: {d}");
    }
    for p in t.panics.iter().take(20) {
        eprintln!("  panic: {p}");
    }
    assert_eq!(t.cases, cases, "every case ran");
    assert!(t.panics.is_empty(), "{} panics", t.panics.len());
    assert!(t.defects.is_empty(), "{} defects", t.defects.len());
}

/// Loads stance with `sets` and runs it for `duration` s: `Err(message)` when it is refused,
/// else how the run ended (`completed` with every sample finite, or the named reason).
fn absurd(sets: &[&str], duration: f64) -> Result<String, String> {
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
    let mut sc = Scenario::from_text("<built-in stance>", BUILT_IN[0].1, None, &sets, None)
        .map_err(|e| e.to_string())?;
    sc.run.duration = duration;
    let r = sc.simulate(&mut |_| {}).map_err(|e| e.to_string())?;
    match r.ending_error() {
        Some(e) => Ok(e.to_string()),
        None => {
            assert!(
                r.trace.values.iter().all(|v| v.is_finite()),
                "{sets:?}: a completed run with a non-finite sample"
            );
            Ok("completed".into())
        }
    }
}

/// Models that parse but are physically absurd are refused before the run with an error that
/// names the field, or run to a named ending: never a panic, never a silent NaN.
///
/// - a body of 1e-9 kg with a limb's inertia: refused (its radius of gyration would be
///   kilometres); with its inertia scaled down too it is a tiny point-like body, which runs;
/// - an MTU of zero length (two path points at one place) or a zero optimal fibre length or
///   tendon slack length: refused, naming the MTU's field;
/// - a contact point 16 cm below the sole: the body is placed with that point on the ground
///   (the lowest contact carries the weight at t = 0), the other contacts in the air, and the
///   run ends within 3 s with a named fall or a named failure at its time.
#[test]
fn absurd_models_are_refused_by_name_or_end_their_run_with_a_named_reason() {
    let e = absurd(&["body[3].mass=1e-9"], 0.1).expect_err("a nanogram limb");
    assert!(
        e.contains("field `body[3].mass`") && e.contains("radius of gyration"),
        "{e}"
    );
    let ending = absurd(
        &["body[3].mass=1e-9", "body[3].inertia=[1e-12, 1e-12, 1e-12]"],
        0.2,
    )
    .expect("a point-like body loads");
    assert!(!ending.is_empty());
    let e = absurd(
        &[
            "mtu[An_Fx_l].path=[{ body = \"shank_l\", at = [0.068, 0.085, 0.3181] }, \
           { body = \"shank_l\", at = [0.068, 0.085, 0.3181] }]",
        ],
        0.1,
    )
    .expect_err("a zero-length MTU");
    assert!(
        e.contains("field `mtu[0].path[1].at`") && e.contains("zero-length"),
        "{e}"
    );
    for key in ["l_ce_opt", "l_see0", "f_max"] {
        let e = absurd(&[&format!("mtu[An_Fx_l].{key}=0")], 0.1).expect_err(key);
        assert!(e.contains(&format!("field `mtu[0].{key}`")), "{e}");
    }
    // Either a named fall or a named failure of the run with its time (with the identified
    // leg muscles the ankle's K_θ turns singular at 0.25 s, the body on one heel point).
    let ending =
        absurd(&["contact[heel_lat_l].point=[-0.1085, 0.0391, -0.2]"], 3.0).unwrap_or_else(|e| e);
    assert!(
        (ending.contains("fell") && ending.contains("pelvis"))
            || (ending.starts_with("t = ") && ending.contains(" s: ")),
        "{ending}"
    );
}

//! The import rule between the crate's top-level modules: layers import one way.
//!
//! ```text
//! cli (main.rs, src/cli/, src/bin/) → study → report → sim → {control, plant, ode}
//!                                                      sim → model → {plant, control}
//! every layer → layout
//! ```
//!
//! Every `src/**/*.rs` is read, assigned to its top-level module (the first component of its
//! path below `src/`; `main.rs`, `src/cli/` and `src/bin/` are `cli`, `lib.rs` is the crate
//! root), stripped of comments and string literals, and searched for the modules it names:
//! `crate::X` in `use` declarations and in fully qualified paths in code, the items of grouped
//! imports `use crate::{X, Y::…}`, and `super::` chains that climb out of the top-level module
//! (`super::X` in `src/plant/mod.rs`). A reference to a module that [`ALLOWED`] does not list
//! for the file's layer fails the test with `file:line`. Doc links and comments are not
//! imports and are not checked.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The top-level modules below `cli`, the layers of the library.
const LAYERS: [&str; 8] = [
    "study", "report", "sim", "model", "control", "plant", "ode", "layout",
];

/// The import rule: each layer and the other layers its files may name. A layer may always
/// name itself; `cli` (the binary: `main.rs`, `src/cli/`, `src/bin/`) and the crate root
/// (`lib.rs`, which only declares the modules) may name every layer. `layout` (the named
/// state vectors) is a leaf below all of them: every layer may name it, it names none.
///
/// | layer     | may import                                         |
/// |-----------|----------------------------------------------------|
/// | `cli`     | everything                                         |
/// | `study`   | report, sim, model, control, plant, ode, layout    |
/// | `report`  | sim, model, control, plant, ode, layout            |
/// | `sim`     | model, control, plant, ode, layout                 |
/// | `model`   | control, plant, layout                             |
/// | `control` | layout                                             |
/// | `plant`   | layout                                             |
/// | `ode`     | layout                                             |
/// | `layout`  | nothing                                            |
const ALLOWED: &[(&str, &[&str])] = &[
    (
        "study",
        &[
            "report", "sim", "model", "control", "plant", "ode", "layout",
        ],
    ),
    (
        "report",
        &["sim", "model", "control", "plant", "ode", "layout"],
    ),
    ("sim", &["model", "control", "plant", "ode", "layout"]),
    ("model", &["control", "plant", "layout"]),
    ("control", &["layout"]),
    ("plant", &["layout"]),
    ("ode", &["layout"]),
    ("layout", &[]),
];

/// One reference against the rule.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Violation {
    file: String,
    line: usize,
    from: String,
    to: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}: `{}` imports `{}` ({} may import: {})",
            self.file,
            self.line,
            self.from,
            self.to,
            self.from,
            allowed(&self.from).map_or_else(
                || "everything".to_string(),
                |a| if a.is_empty() {
                    "nothing".to_string()
                } else {
                    a.join(", ")
                }
            )
        )
    }
}

/// The layers `layer` may import; `None` for one that may import everything (`cli`, the root).
fn allowed(layer: &str) -> Option<&'static [&'static str]> {
    ALLOWED.iter().find(|(l, _)| *l == layer).map(|(_, a)| *a)
}

/// The layer of a file, from its path relative to `src/` (with `/` separators), and the
/// depth of its module below the crate root (`plant/mod.rs` and `plant.rs` are 1,
/// `plant/assembly.rs` is 2).
fn layer_of(rel: &str) -> (String, usize) {
    let parts: Vec<&str> = rel.split('/').collect();
    let first = parts[0].trim_end_matches(".rs");
    let layer = match first {
        "main" | "cli" | "bin" => "cli",
        "lib" => "root",
        other => other,
    };
    let last = parts[parts.len() - 1];
    let depth = if parts.len() == 1 {
        usize::from(!matches!(first, "lib" | "main"))
    } else if last == "mod.rs" {
        parts.len() - 1
    } else {
        parts.len()
    };
    (layer.to_string(), depth)
}

/// The text with comments, string and character literals replaced by spaces (line breaks
/// kept, so positions keep their line numbers).
fn strip(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, ch: char| out.push(if ch == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (next == Some('"') || next == Some('#'))
            && (i == 0
                || !is_ident(c[i - 1])
                || (c[i - 1] == 'b' && (i < 2 || !is_ident(c[i - 2]))))
            && raw_string_hashes(&c, i + 1).is_some()
        {
            let hashes = raw_string_hashes(&c, i + 1).unwrap_or(0);
            // r, the hashes and the opening quote.
            for _ in 0..hashes + 2 {
                out.push(' ');
            }
            i += hashes + 2;
            while i < c.len() {
                if c[i] == '"' && (0..hashes).all(|h| c.get(i + 1 + h) == Some(&'#')) {
                    for _ in 0..=hashes {
                        out.push(' ');
                    }
                    i += hashes + 1;
                    break;
                }
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\u{..}'), or else a lifetime ('a).
            let end = if next == Some('\\') {
                (i + 2..c.len()).find(|&j| c[j] == '\'')
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    for _ in i..=e {
                        out.push(' ');
                    }
                    i = e + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The number of `#` of a raw string literal whose `#`s (or quote) start at `i`, if one does.
fn raw_string_hashes(c: &[char], i: usize) -> Option<usize> {
    let hashes = c[i..].iter().take_while(|&&ch| ch == '#').count();
    (c.get(i + hashes) == Some(&'"')).then_some(hashes)
}

fn is_ident(ch: char) -> bool {
    ch.is_alphanumeric() || ch == '_'
}

/// The identifier starting at `i` after optional whitespace, and where it ends.
fn ident_at(c: &[char], mut i: usize) -> Option<(String, usize, usize)> {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    let start = i;
    while i < c.len() && is_ident(c[i]) {
        i += 1;
    }
    (i > start).then(|| (c[start..i].iter().collect(), start, i))
}

/// Skips whitespace from `i` and a `::` after it; the position after the `::`, if there is one.
fn path_sep(c: &[char], mut i: usize) -> Option<usize> {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    (c.get(i) == Some(&':') && c.get(i + 1) == Some(&':')).then_some(i + 2)
}

/// The top-level modules a (stripped) source text names, with their positions (character
/// index): `crate::X`, the first segments of `crate::{X, Y::…}`, and `super::…::X` where the
/// `super`s climb to the crate root from a file at module depth `depth`.
fn references(stripped: &str, depth: usize) -> Vec<(String, usize)> {
    let c: Vec<char> = stripped.chars().collect();
    let mut refs = Vec::new();
    // Inline modules (`mod tests { … }`) deepen the module of the code inside them.
    let mut inline: Vec<usize> = Vec::new();
    let mut braces = 0usize;
    let mut i = 0;
    while i < c.len() {
        if c[i] == '{' {
            braces += 1;
            i += 1;
            continue;
        }
        if c[i] == '}' {
            if inline.last() == Some(&braces) {
                inline.pop();
            }
            braces = braces.saturating_sub(1);
            i += 1;
            continue;
        }
        if !is_ident(c[i]) || (i > 0 && is_ident(c[i - 1])) {
            i += 1;
            continue;
        }
        let Some((word, _, end)) = ident_at(&c, i) else {
            i += 1;
            continue;
        };
        match word.as_str() {
            "mod" => {
                if let Some((_, _, e)) = ident_at(&c, end) {
                    let mut j = e;
                    while j < c.len() && c[j].is_whitespace() {
                        j += 1;
                    }
                    if c.get(j) == Some(&'{') {
                        inline.push(braces + 1);
                    }
                }
            }
            "crate" => {
                if let Some(after) = path_sep(&c, end) {
                    collect_first_segments(&c, after, &mut refs);
                }
            }
            "super" => {
                // Count the chain `super::super::…`.
                let mut ups = 1;
                let mut at = end;
                let mut next = None;
                while let Some(after) = path_sep(&c, at) {
                    match ident_at(&c, after) {
                        Some((w, _, e)) if w == "super" => {
                            ups += 1;
                            at = e;
                        }
                        _ => {
                            next = Some(after);
                            break;
                        }
                    }
                }
                if let Some(after) = next
                    && ups >= depth + inline.len()
                {
                    collect_first_segments(&c, after, &mut refs);
                }
                i = at;
                continue;
            }
            _ => {}
        }
        i = end;
    }
    refs
}

/// After a `crate::` at `i`: the module named there, or each first segment of a group.
fn collect_first_segments(c: &[char], mut i: usize, refs: &mut Vec<(String, usize)>) {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    if c.get(i) == Some(&'{') {
        let mut depth = 0usize;
        let mut expect = true;
        while i < c.len() {
            match c[i] {
                '{' => {
                    depth += 1;
                    expect = depth == 1;
                }
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        break;
                    }
                }
                ',' if depth == 1 => expect = true,
                ch if expect && is_ident(ch) => {
                    if let Some((w, start, e)) = ident_at(c, i) {
                        refs.push((w, start));
                        i = e;
                        expect = false;
                        continue;
                    }
                }
                ch if !ch.is_whitespace() => expect = false,
                _ => {}
            }
            i += 1;
        }
    } else if let Some((w, start, _)) = ident_at(c, i) {
        refs.push((w, start));
    }
}

/// The violations of the rule in the files given as (path relative to `src/`, text).
fn violations(files: &[(String, String)]) -> Vec<Violation> {
    let mut out = Vec::new();
    for (rel, text) in files {
        let (layer, depth) = layer_of(rel);
        let Some(ok) = allowed(&layer) else {
            continue;
        };
        let stripped = strip(text);
        let line_starts: Vec<usize> = std::iter::once(0)
            .chain(
                stripped
                    .chars()
                    .enumerate()
                    .filter(|(_, ch)| *ch == '\n')
                    .map(|(i, _)| i + 1),
            )
            .collect();
        for (to, at) in references(&stripped, depth) {
            if to == layer || !LAYERS.contains(&to.as_str()) || ok.contains(&to.as_str()) {
                continue;
            }
            let line = line_starts.partition_point(|&s| s <= at);
            out.push(Violation {
                file: format!("src/{rel}"),
                line,
                from: layer.clone(),
                to,
            });
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn layers_import_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    let files: Vec<(String, String)> = paths
        .iter()
        .map(|p| {
            let rel = p
                .strip_prefix(&src)
                .expect("below src/")
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            let text =
                std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (rel, text)
        })
        .collect();
    // Every top-level module is a layer of the table (or the binary's `cli`).
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (rel, _) in &files {
        *seen.entry(layer_of(rel).0).or_default() += 1;
    }
    for layer in seen.keys() {
        assert!(
            layer == "cli" || layer == "root" || allowed(layer).is_some(),
            "src/{layer}: a top-level module the import rule does not know; add it to ALLOWED"
        );
    }
    for layer in LAYERS {
        assert!(
            seen.contains_key(layer),
            "no files of layer `{layer}` found"
        );
    }
    let v = violations(&files);
    assert!(
        v.is_empty(),
        "imports against the layer rule:\n{}",
        v.iter().map(|v| format!("  {v}\n")).collect::<String>()
    );
}

#[test]
fn the_checker_catches_imports_against_the_rule() {
    let file = |rel: &str, text: &str| (rel.to_string(), text.to_string());
    let files = [
        // The plant named the model's file types …
        file(
            "plant/assembly.rs",
            "use super::skeleton::Data;\nuse crate::model::ModelFile;\n",
        ),
        // … and the simulation the paper's claims.
        file("sim/sweep.rs", "use crate::report::claims;\n"),
        // Grouped imports, qualified paths in code, `super` climbing to the root.
        file(
            "plant/contact.rs",
            "use crate::{\n    plant::Skeleton,\n    ode::{History, Adams},\n};\n",
        ),
        file(
            "control/mod.rs",
            "fn f() {\n    let x = crate::sim::run(1);\n    let y = super::plant::Data::new();\n}\n",
        ),
        file(
            "plant/dynamics/rnea.rs",
            "mod tests {\n    use super::super::super::super::sim::Trace;\n    use super::super::super::kinematics;\n}\n",
        ),
        // Not imports: comments, strings, doc links, allowed edges, the binary.
        file(
            "sim/run.rs",
            "//! See [`crate::report::write_atomic`].\n/* crate::study::paper */\nconst S: &str = \"crate::report::paper\";\nconst C: char = '\"';\nuse crate::plant::Data;\nuse crate::{model::ModelFile, ode::Adams};\n",
        ),
        // Raw strings and lifetimes do not hide what follows them.
        file(
            "ode/driver.rs",
            "const R: &str = r#\"use crate::sim::Trace;\"#;\nfn f<'a>(x: &'a str) -> &'a str { x }\nuse crate::control::Controller;\n",
        ),
        // The leaf: every layer may name it, and it names none.
        file(
            "control/signals.rs",
            "use crate::layout::Layout;\nuse crate::{layout::Layout as L, control::Pid};\n",
        ),
        file(
            "layout.rs",
            "use crate::control::StateLayout;\nmod tests {\n    use super::*;\n}\nfn f() { super::ode::step(); }\n",
        ),
        file("cli/sweep.rs", "use crate::study::sweep::Grid;\n"),
        file("main.rs", "use synmove::study;\n"),
    ];
    let v = violations(&files);
    let got: Vec<(String, usize, String)> = v
        .iter()
        .map(|v| (v.file.clone(), v.line, v.to.clone()))
        .collect();
    let want = [
        ("src/plant/assembly.rs", 2, "model"),
        ("src/sim/sweep.rs", 1, "report"),
        ("src/plant/contact.rs", 3, "ode"),
        ("src/control/mod.rs", 2, "sim"),
        ("src/control/mod.rs", 3, "plant"),
        ("src/plant/dynamics/rnea.rs", 2, "sim"),
        ("src/ode/driver.rs", 3, "control"),
        ("src/layout.rs", 1, "control"),
        ("src/layout.rs", 5, "ode"),
    ];
    let want: Vec<(String, usize, String)> = want
        .iter()
        .map(|(f, l, t)| ((*f).to_string(), *l, (*t).to_string()))
        .collect();
    assert_eq!(got, want, "{v:#?}");
    let message = v[0].to_string();
    assert!(
        message.contains("src/plant/assembly.rs:2") && message.contains("plant may import: layout"),
        "{message}"
    );
    let message = v[7].to_string();
    assert!(
        message.contains("src/layout.rs:1") && message.contains("layout may import: nothing"),
        "{message}"
    );
}

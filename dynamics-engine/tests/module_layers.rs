//! The engine's modules form layers: no module reaches, through `crate::`/`super::`/`self::` paths, a module that
//! reaches back to it. Checked on the source text (comments stripped), at two levels:
//! - between the top-level modules of `src/` (a folder and its `mod.rs` count as one module);
//! - between the sibling files of each folder (the folder's `mod.rs` is left out: it declares and re-exports its
//!   children, and the children may name its items).
//!
//! `lib.rs` and `main.rs` are the roots and are left out. Run `cargo test -p dynamics-engine --test module_layers`
//! to see any cycle, printed as a chain of modules.
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Removes `//` comments (doc comments included) and `/* */` blocks, keeping string literals intact enough for
/// path scanning (a `crate::` inside a string is rare and would only add an edge).
fn strip_comments(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let b = src.as_bytes();
    let mut i = 0;
    let mut in_str = false;
    while i < b.len() {
        let c = b[i];
        if in_str {
            out.push(c as char);
            if c == b'\\' && i + 1 < b.len() {
                out.push(b[i + 1] as char);
                i += 2;
                continue;
            }
            if c == b'"' {
                in_str = false;
            }
            i += 1;
            continue;
        }
        if c == b'"' {
            in_str = true;
            out.push('"');
            i += 1;
        } else if c == b'/' && i + 1 < b.len() && b[i + 1] == b'/' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'/' && i + 1 < b.len() && b[i + 1] == b'*' {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else {
            out.push(c as char);
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every path the text names that starts with `crate`, `super` or `self`, as its segments, with `use` trees
/// (`use crate::{a::X, b::{Y, Z}}`) expanded.
fn named_paths(text: &str) -> Vec<Vec<String>> {
    // Tokenize into identifiers, `::`, `{`, `}`, `,` and everything else as a separator.
    #[derive(Clone, PartialEq, Debug)]
    enum Tok {
        Id(String),
        Sep,
        Open,
        Close,
        Comma,
        Other,
    }
    let chars: Vec<char> = text.chars().collect();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if is_ident(c) {
            let s = i;
            while i < chars.len() && is_ident(chars[i]) {
                i += 1;
            }
            toks.push(Tok::Id(chars[s..i].iter().collect()));
            continue;
        }
        match c {
            ':' if i + 1 < chars.len() && chars[i + 1] == ':' => {
                toks.push(Tok::Sep);
                i += 2;
                continue;
            }
            '{' => toks.push(Tok::Open),
            '}' => toks.push(Tok::Close),
            ',' => toks.push(Tok::Comma),
            c if c.is_whitespace() => {}
            _ => toks.push(Tok::Other),
        }
        i += 1;
    }

    // Parses a use tree at `k` with `prefix`, pushing complete paths; returns the index after the tree.
    fn tree(toks: &[Tok], mut k: usize, prefix: &[String], out: &mut Vec<Vec<String>>) -> usize {
        let mut path = prefix.to_vec();
        loop {
            match toks.get(k) {
                Some(Tok::Id(s)) => {
                    path.push(s.clone());
                    k += 1;
                    if toks.get(k) == Some(&Tok::Sep) {
                        k += 1;
                        continue;
                    }
                    out.push(path);
                    return k;
                }
                Some(Tok::Open) => {
                    k += 1;
                    loop {
                        match toks.get(k) {
                            Some(Tok::Close) => {
                                k += 1;
                                break;
                            }
                            Some(Tok::Comma) => k += 1,
                            None => break,
                            _ => {
                                let before = k;
                                k = tree(toks, k, &path, out);
                                if k == before {
                                    k += 1;
                                }
                            }
                        }
                    }
                    out.push(path);
                    return k;
                }
                _ => {
                    out.push(path);
                    return k;
                }
            }
        }
    }

    let mut out = Vec::new();
    let mut k = 0;
    while k < toks.len() {
        if let Tok::Id(s) = &toks[k] {
            let starts = (s == "crate" || s == "super" || s == "self") && toks.get(k + 1) == Some(&Tok::Sep);
            let preceded_by_sep = k > 0 && toks[k - 1] == Tok::Sep;
            if starts && !preceded_by_sep {
                k = tree(&toks, k, &[], &mut out);
                continue;
            }
        }
        k += 1;
    }
    out
}

/// A source file as its module path under `src/` (`["run", "coupling"]` for `src/run/coupling.rs` or
/// `src/run/coupling/mod.rs`).
fn module_path(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs").to_string();
    if stem != "mod" {
        parts.push(stem);
    }
    parts
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Resolves a named path, seen from module `from`, to an absolute module path prefix.
fn absolute(from: &[String], path: &[String]) -> Vec<String> {
    let mut base: Vec<String> = Vec::new();
    let mut rest = path;
    match path.first().map(String::as_str) {
        Some("crate") => rest = &path[1..],
        Some("self") | Some("super") => {
            // The module `self` refers to: the file's own module.
            base = from.to_vec();
            while let Some(seg) = rest.first() {
                match seg.as_str() {
                    "self" => rest = &rest[1..],
                    "super" => {
                        base.pop();
                        rest = &rest[1..];
                    }
                    _ => break,
                }
            }
        }
        _ => {}
    }
    base.extend(rest.iter().cloned());
    base
}

fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    // Depth-first search with colours; returns the first cycle found.
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        colour: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        colour.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in graph.get(n).into_iter().flatten() {
            match colour.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|s| s == m).unwrap();
                    let mut cycle = stack[at..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(m, graph, colour, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(n.to_string(), 2);
        None
    }
    let mut colour = BTreeMap::new();
    for n in graph.keys() {
        if colour.get(n.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, graph, &mut colour, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn engine_modules_form_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();

    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_path(&src, f)).collect();
    // Longest known module that prefixes `p`.
    let resolve = |p: &[String]| -> Option<Vec<String>> {
        (1..=p.len()).rev().map(|n| p[..n].to_vec()).find(|m| modules.contains(m))
    };

    // Level 1: top-level modules. Level 2: siblings inside each folder, keyed by the folder.
    let mut top: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut siblings: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for f in &files {
        let from = module_path(&src, f);
        if from.is_empty() || from == ["main"] {
            continue; // lib.rs / main.rs: the roots
        }
        let text = strip_comments(&fs::read_to_string(f).unwrap());
        top.entry(from[0].clone()).or_default();
        for p in named_paths(&text) {
            let abs = absolute(&from, &p);
            let Some(to) = resolve(&abs) else { continue };
            if to[0] != from[0] {
                top.entry(from[0].clone()).or_default().insert(to[0].clone());
            }
            // Sibling edge: the same parent folder, two different children. A folder's `mod.rs` is the parent
            // itself (`from`/`to` no longer than the common prefix) and so never makes one.
            let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
            if from.len() > common && to.len() > common {
                siblings
                    .entry(from[..common].to_vec())
                    .or_default()
                    .entry(from[common].clone())
                    .or_default()
                    .insert(to[common].clone());
            }
        }
    }

    let mut problems = Vec::new();
    if let Some(c) = find_cycle(&top) {
        problems.push(format!("top-level cycle: {}", c.join(" -> ")));
    }
    for (parent, g) in &siblings {
        if let Some(c) = find_cycle(g) {
            let at = if parent.is_empty() { "src".to_string() } else { parent.join("/") };
            problems.push(format!("cycle inside {at}/: {}", c.join(" -> ")));
        }
    }
    assert!(problems.is_empty(), "module import cycles:\n{}", problems.join("\n"));
}

#[test]
fn the_scanner_sees_use_trees_and_inline_paths() {
    let text = strip_comments(
        "use crate::{a::X, b::{c::Y, Z}};\n// crate::hidden::Q\nfn f() { super::d::g(); let v = crate::e::H; }",
    );
    let paths: Vec<String> = named_paths(&text).iter().map(|p| p.join("::")).collect();
    for want in ["crate::a::X", "crate::b::c::Y", "crate::b::Z", "super::d::g", "crate::e::H"] {
        assert!(paths.iter().any(|p| p == want), "{want} not in {paths:?}");
    }
    assert!(!paths.iter().any(|p| p.contains("hidden")), "{paths:?}");
    // A two-module cycle is found; a chain is not a cycle.
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    assert!(find_cycle(&g).is_none());
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(find_cycle(&g).unwrap(), ["a", "b", "c", "a"]);
}

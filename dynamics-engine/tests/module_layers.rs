//! The engine's modules form layers: no module reaches, through `crate::`/`super::`/`self::` paths, a module that
//! reaches back to it. Checked on the source text (comments stripped), at two levels:
//! - between the top-level modules of `src/` (a folder and its `mod.rs` count as one module);
//! - between the sibling files of each folder (the folder's `mod.rs` is left out: it declares and re-exports its
//!   children, and the children may name its items).
//!
//! `lib.rs` and `main.rs` are the roots and are left out, and so are `#[cfg(test)]` items (unit tests may drive a
//! module through a higher layer). Run `cargo test -p dynamics-engine --test module_layers`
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

/// Removes `#[cfg(test)]` items (unit-test modules and test-only functions): they are not part of the library's
/// import graph, and a unit test may drive its module through a higher layer.
fn strip_test_items(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let mut rest = src;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let item = &rest[at..];
        // The item ends at the `;` or the brace that closes its first `{`, whichever comes first.
        let mut depth = 0usize;
        let mut end = item.len();
        for (i, c) in item.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = i + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = i + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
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
            let starts =
                (s == "crate" || s == "super" || s == "self") && toks.get(k + 1) == Some(&Tok::Sep);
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
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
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

/// The strongly connected components of more than one module (each is a set of modules that reach each other),
/// or a module that names itself through a path, by Tarjan's algorithm.
fn cycles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct Tarjan<'a> {
        graph: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<String, usize>,
        low: BTreeMap<String, usize>,
        stack: Vec<String>,
        on_stack: BTreeSet<String>,
        next: usize,
        found: Vec<Vec<String>>,
    }
    impl Tarjan<'_> {
        fn visit(&mut self, n: &str) {
            self.index.insert(n.to_string(), self.next);
            self.low.insert(n.to_string(), self.next);
            self.next += 1;
            self.stack.push(n.to_string());
            self.on_stack.insert(n.to_string());
            for m in self.graph.get(n).into_iter().flatten() {
                if !self.index.contains_key(m) {
                    self.visit(m);
                    let l = self.low[m].min(self.low[n]);
                    self.low.insert(n.to_string(), l);
                } else if self.on_stack.contains(m) {
                    let l = self.index[m].min(self.low[n]);
                    self.low.insert(n.to_string(), l);
                }
            }
            if self.low[n] == self.index[n] {
                let mut scc = Vec::new();
                loop {
                    let m = self.stack.pop().unwrap();
                    self.on_stack.remove(&m);
                    let done = m == n;
                    scc.push(m);
                    if done {
                        break;
                    }
                }
                let self_loop = self.graph.get(n).is_some_and(|s| s.contains(n));
                if scc.len() > 1 || self_loop {
                    scc.sort();
                    self.found.push(scc);
                }
            }
        }
    }
    let mut t = Tarjan {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        found: Vec::new(),
    };
    for n in graph.keys() {
        if !t.index.contains_key(n) {
            t.visit(n);
        }
    }
    t.found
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
        (1..=p.len())
            .rev()
            .map(|n| p[..n].to_vec())
            .find(|m| modules.contains(m))
    };

    // Edges between siblings: the top-level modules of `src/` are the siblings of the root, the files of a
    // folder are siblings of each other.
    let mut siblings: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for f in &files {
        let from = module_path(&src, f);
        if from.is_empty() || from == ["main"] {
            continue; // lib.rs / main.rs: the roots
        }
        let text = strip_test_items(&strip_comments(&fs::read_to_string(f).unwrap()));
        for p in named_paths(&text) {
            let abs = absolute(&from, &p);
            let Some(to) = resolve(&abs) else { continue };
            // A folder's `mod.rs` is the parent itself (`from`/`to` no longer than the common prefix) and so
            // never makes a sibling edge.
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
    for (parent, g) in &siblings {
        for c in cycles(g) {
            let at = if parent.is_empty() {
                "src".to_string()
            } else {
                format!("src/{}", parent.join("/"))
            };
            let edges: Vec<String> = c
                .iter()
                .flat_map(|a| {
                    g[a].iter()
                        .filter(|b| c.contains(b))
                        .map(move |b| format!("{a} -> {b}"))
                })
                .collect();
            problems.push(format!(
                "in {at}/: {{{}}} reach each other ({})",
                c.join(", "),
                edges.join("; ")
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "module import cycles:\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_scanner_sees_use_trees_and_inline_paths() {
    let text = strip_test_items(&strip_comments(
        "use crate::{a::X, b::{c::Y, Z}};\n// crate::hidden::Q\nfn f() { super::d::g(); let v = crate::e::H; }\n\
         #[cfg(test)]\nmod tests { use crate::hidden::T; fn t() { if x { crate::hidden::u() } } }\n\
         #[cfg(test)]\nuse crate::hidden::V;\nfn g() { crate::f::I }",
    ));
    let paths: Vec<String> = named_paths(&text).iter().map(|p| p.join("::")).collect();
    for want in [
        "crate::a::X",
        "crate::b::c::Y",
        "crate::b::Z",
        "super::d::g",
        "crate::e::H",
        "crate::f::I",
    ] {
        assert!(paths.iter().any(|p| p == want), "{want} not in {paths:?}");
    }
    assert!(!paths.iter().any(|p| p.contains("hidden")), "{paths:?}");
    // A three-module cycle is found; a chain is not a cycle.
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    g.entry("d".into()).or_default().insert("a".into());
    assert!(cycles(&g).is_empty());
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(cycles(&g), [["a", "b", "c"]]);
}

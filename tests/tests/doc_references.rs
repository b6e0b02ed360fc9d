//! The repository stands alone: every Markdown document that a tracked file names (`docs/theory/coupling.md`,
//! `BENCHMARKS.md`, `../README.md`) exists in the repository, relative to the naming file's folder or to the
//! repository root. A citation of a document a user who clones the repository does not have fails here.
use std::path::{Path, PathBuf};
use std::process::Command;

/// Names that are not references: a placeholder in a usage line.
const NOT_REFERENCES: &[&str] = &["OURS.md", "OUR_TABLE.md"];

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn tracked_files(root: &Path) -> Vec<PathBuf> {
    let out = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(["ls-files", "-z"])
        .output()
        .expect("git ls-files");
    assert!(out.status.success(), "git ls-files failed");
    out.stdout
        .split(|&b| b == 0)
        .filter(|s| !s.is_empty())
        .map(|s| root.join(String::from_utf8_lossy(s).into_owned()))
        .collect()
}

/// Every `name.md` token of the text: runs of path characters ending in `.md` (not followed by a word character).
fn md_tokens(text: &str) -> Vec<String> {
    let is_path = |c: char| c.is_ascii_alphanumeric() || "_./-".contains(c);
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if !is_path(chars[i]) {
            i += 1;
            continue;
        }
        let s = i;
        while i < chars.len() && is_path(chars[i]) {
            i += 1;
        }
        let mut tok: String = chars[s..i].iter().collect();
        while tok.ends_with('.') {
            tok.pop();
        }
        let url = s >= 3 && chars[s - 3..s].iter().collect::<String>() == "://";
        if tok.ends_with(".md") && tok.len() > 3 && !url && !tok.starts_with('/') {
            out.push(tok);
        }
    }
    out
}

#[test]
fn every_named_document_is_in_the_repository() {
    let root = repo_root();
    let text_ext = [
        "rs", "md", "sh", "py", "toml", "json", "yaml", "yml", "txt", "service", "env", "conf",
    ];
    let mut missing = Vec::new();
    for f in tracked_files(&root) {
        let ext = f.extension().and_then(|e| e.to_str()).unwrap_or("");
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // This file's own examples are not references.
        if f.ends_with("tests/tests/doc_references.rs")
            || (!text_ext.contains(&ext) && name != "run")
        {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        let dir = f.parent().unwrap();
        for (line_no, line) in text.lines().enumerate() {
            for tok in md_tokens(line) {
                if NOT_REFERENCES.contains(&tok.as_str()) {
                    continue;
                }
                if !(dir.join(&tok).is_file() || root.join(&tok).is_file()) {
                    let rel = f.strip_prefix(&root).unwrap().display().to_string();
                    missing.push(format!("{rel}:{}: {tok}", line_no + 1));
                }
            }
        }
    }
    assert!(
        missing.is_empty(),
        "documents named but not in the repository:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_scanner_finds_references_and_skips_urls() {
    let toks = md_tokens(
        "see `docs/theory/coupling.md` §2, [x](../README.md). http://h/a.md and BENCHMARKS.md.",
    );
    assert_eq!(
        toks,
        ["docs/theory/coupling.md", "../README.md", "BENCHMARKS.md"]
    );
}

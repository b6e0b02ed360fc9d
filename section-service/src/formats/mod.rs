//! Readers and writers of other section tools' input files (docs/formats.md): VABS homogenization input
//! ([`vabs`]: read, write, and a VABS-style `.K` report of an analysed section) and BECAS's 2-D input
//! folder ([`becas`]: read) and OpenFAST BeamDyn blade files ([`beamdyn`]: read, with the frame change).
//!
//! Every reader error is a [`FormatError`]: the 1-based line and column of the first token that is wrong
//! (or of the place where a missing one was expected), a snake_case code and a message. A caller turns it
//! into a [`SectionError`] naming its own field (the file path on the command line, `vabs` or
//! `becas.n2d` in an HTTP body) with [`FormatError::into_section_error`].
pub mod beamdyn;
pub mod becas;
pub mod vabs;

use crate::error::SectionError;
use shared::Material;

/// The ten orthotropic constants in the order both VABS and BECAS list them.
pub(crate) const ORTHOTROPIC_NAMES: [&str; 10] = [
    "E1", "E2", "E3", "G12", "G13", "G23", "nu12", "nu13", "nu23", "rho",
];

/// An orthotropic material from its constants in [`ORTHOTROPIC_NAMES`] order.
#[allow(non_snake_case)] // the field names of `Material::Orthotropic`
pub(crate) fn orthotropic(x: [f64; 10]) -> Material {
    let [E1, E2, E3, G12, G13, G23, nu12, nu13, nu23, rho] = x;
    Material::Orthotropic {
        E1,
        E2,
        E3,
        G12,
        G13,
        G23,
        nu12,
        nu13,
        nu23,
        rho,
    }
}

/// A reader error at a place in the text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct FormatError {
    /// snake_case: `malformed_vabs`, `unsupported_vabs`, `malformed_becas`, `malformed_beamdyn`, or the code of a mesh
    /// validation error (e.g. `inverted_element`) traced back to the line that defines the item.
    pub code: String,
    /// 1-based.
    pub line: usize,
    /// 1-based, in characters.
    pub column: usize,
    pub message: String,
}

impl FormatError {
    pub fn new(code: &str, line: usize, column: usize, message: impl Into<String>) -> Self {
        FormatError {
            code: code.to_string(),
            line,
            column,
            message: message.into(),
        }
    }

    /// The library error whose `field` is `field` and whose message starts with the line and column.
    pub fn into_section_error(self, field: &str) -> SectionError {
        SectionError::input(&self.code, field, self.to_string())
    }

    /// True for errors of the text itself (HTTP 400), false for well-formed input that describes an
    /// invalid section (HTTP 422).
    pub fn is_syntax(&self) -> bool {
        self.code.starts_with("malformed_")
    }
}

/// One whitespace-separated token with its place.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Token<'a> {
    pub text: &'a str,
    pub line: usize,
    pub column: usize,
}

/// One non-blank line (comments removed) as tokens.
#[derive(Debug, Clone)]
pub(crate) struct Line<'a> {
    pub number: usize,
    /// Column just after the last character of the line's content (where a missing token belongs).
    pub end_column: usize,
    pub tokens: Vec<Token<'a>>,
    /// The text after the comment marker, trimmed (empty without a comment).
    pub comment: &'a str,
}

/// The lines of `text`: `comment` starts a comment that runs to the end of the line; `separators`
/// beside whitespace split tokens (BECAS files may use commas). Blank lines are dropped.
pub(crate) fn lines<'a>(text: &'a str, comment: &[char], separators: &[char]) -> Vec<Line<'a>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let (content, comment_text) = match raw.find(|c| comment.contains(&c)) {
            Some(at) => (&raw[..at], raw[at + 1..].trim()),
            None => (raw, ""),
        };
        let mut tokens = Vec::new();
        let mut start: Option<(usize, usize)> = None; // (byte, column)
        let mut column = 0;
        for (b, c) in content.char_indices() {
            column += 1;
            let split = c.is_whitespace() || separators.contains(&c);
            match (split, start) {
                (true, Some((s, col))) => {
                    tokens.push(Token {
                        text: &content[s..b],
                        line: i + 1,
                        column: col,
                    });
                    start = None;
                }
                (false, None) => start = Some((b, column)),
                _ => {}
            }
        }
        if let Some((s, col)) = start {
            tokens.push(Token {
                text: &content[s..],
                line: i + 1,
                column: col,
            });
        }
        if !tokens.is_empty() {
            let end_column = content.trim_end().chars().count() + 1;
            out.push(Line {
                number: i + 1,
                end_column,
                tokens,
                comment: comment_text,
            });
        }
    }
    out
}

/// A token cut to 40 characters for messages.
pub(crate) fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}...", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// A Fortran real: also `1.5D3` / `1.5d3` (double-precision exponent letter). Finite values only.
pub(crate) fn parse_real(s: &str) -> Option<f64> {
    let v: f64 = s
        .parse()
        .ok()
        .or_else(|| s.replace(['D', 'd'], "e").parse().ok())?;
    v.is_finite().then_some(v)
}

/// The shortest text that reads back as exactly `v` (Rust's float formatting round-trips), in
/// exponent form outside `[1e-4, 1e15)` so that lines stay short; Fortran list-directed input reads both.
pub(crate) fn real_text(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

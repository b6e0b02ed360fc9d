//! OpenFAST BeamDyn blade input files: reader into our frame and ordering, and the frame change both
//! ways (docs/formats.md §BeamDyn; the writer is `blade::output::beamdyn_blade`).
//!
//! Layout read (the one OpenFAST's `BD_ReadBladeFile` reads): two header lines (any text; the second is
//! the title), a divider, `station_total`, `damp_type` (0 none, 1 stiffness-proportional, 2 modal), a
//! divider, two table-header lines and the six `mu` values; then, in files of OpenFAST 4 and later, the
//! modal block (a divider, `n_modes`, a line with the `n_modes` values of `zeta`); a divider; then per
//! station `eta`, six rows of the stiffness matrix and six rows of the mass matrix. A value line holds
//! its value(s) first; what follows on the line is a comment. Blank lines between records are ignored
//! (BeamDyn itself skips exactly one line after each matrix). A divider is a line whose first token
//! starts with `--`.
//!
//! The frame change: BeamDyn's section axes are z along the blade, x towards the suction side, y towards
//! the trailing edge; ours are x1 along the blade, x2 towards the leading edge, x3 towards the suction
//! side. So `(x, y, z) = (x3, −x2, x1)` and, in the orders `[Fx, Fy, Fz, Mx, My, Mz]` and
//! `[F1, F2, F3, M1, M2, M3]`, `K_BD[i][j] = s_i s_j K[p_i][p_j]` with `p = (2, 1, 0, 5, 4, 3)` and
//! `s = (+, −, +, +, −, +)`: a proper rotation (determinant +1) applied to forces and moments alike. The
//! map is its own inverse (`p` is an involution and `s_{p_i} = s_i`), so [`from_beamdyn`] and
//! [`to_beamdyn`] are the same formula; both only permute and negate, so a round trip is exact.
use super::{clip, parse_real, FormatError};
use nalgebra::Matrix6;

const MALFORMED: &str = "malformed_beamdyn";

/// The position of each BeamDyn component in our order (`p` above).
const P: [usize; 6] = [2, 1, 0, 5, 4, 3];
/// The sign of each BeamDyn component against ours (`s` above).
const S: [f64; 6] = [1.0, -1.0, 1.0, 1.0, -1.0, 1.0];

/// A 6x6 in our frame and order `[F1, F2, F3, M1, M2, M3]` as BeamDyn's `[Fx, Fy, Fz, Mx, My, Mz]`.
pub fn to_beamdyn(k: &[[f64; 6]; 6]) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| S[i] * S[j] * k[P[i]][P[j]])
}

/// A 6x6 in BeamDyn's frame and order as ours (the inverse of [`to_beamdyn`], the same formula).
pub fn from_beamdyn(k: &Matrix6<f64>) -> [[f64; 6]; 6] {
    let mut out = [[0.0; 6]; 6];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = S[P[i]] * S[P[j]] * k[(P[i], P[j])];
        }
    }
    out
}

/// BeamDyn's `damp_type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DampType {
    /// 0: no structural damping.
    None,
    /// 1: the damping matrix of a section is `diag(mu) K` (stiffness-proportional).
    StiffnessProportional,
    /// 2: modal damping with the ratios `zeta` (fractions of critical) of the first modes.
    Modal,
}

/// One station of a blade file, in our frame and order.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BeamDynStation {
    /// Fraction of the reference line's length, 0 at the root and 1 at the tip.
    pub eta: f64,
    /// The Timoshenko stiffness `[F1, F2, F3, M1, M2, M3]` against `[γ11, γ12, γ13, κ1, κ2, κ3]`.
    pub timoshenko_stiffness: [[f64; 6]; 6],
    /// The mass matrix in the same order.
    pub mass_matrix: [[f64; 6]; 6],
}

/// A BeamDyn blade file as read ([`parse_beamdyn_blade`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BeamDynBlade {
    /// The second header line, trimmed.
    pub title: String,
    pub damp_type: DampType,
    /// The six stiffness-proportional coefficients in BeamDyn's order (`mu1..mu6` scale the rows of
    /// `[Fx, Fy, Fz, Mx, My, Mz]`), as read whatever `damp_type` is.
    pub mu: [f64; 6],
    /// The modal damping ratios (empty when the file has no modal block, as before OpenFAST 4).
    pub zeta: Vec<f64>,
    pub stations: Vec<BeamDynStation>,
}

/// One non-blank line as tokens with 1-based columns.
struct Line<'a> {
    number: usize,
    end_column: usize,
    tokens: Vec<(&'a str, usize)>,
}

impl Line<'_> {
    fn is_divider(&self) -> bool {
        self.tokens.first().is_some_and(|t| t.0.starts_with("--"))
    }
    fn has_word(&self, w: &str) -> bool {
        self.tokens.iter().any(|t| t.0.eq_ignore_ascii_case(w))
    }
}

fn split(number: usize, raw: &str) -> Line<'_> {
    let mut tokens = Vec::new();
    let mut start: Option<(usize, usize)> = None;
    let mut column = 0;
    for (b, c) in raw.char_indices() {
        column += 1;
        // BeamDyn's list-directed reads also split at commas.
        let sep = c.is_whitespace() || c == ',';
        match (sep, start) {
            (true, Some((s, col))) => {
                tokens.push((&raw[s..b], col));
                start = None;
            }
            (false, None) => start = Some((b, column)),
            _ => {}
        }
    }
    if let Some((s, col)) = start {
        tokens.push((&raw[s..], col));
    }
    Line {
        number,
        end_column: raw.trim_end().chars().count() + 1,
        tokens,
    }
}

struct Cursor<'a> {
    lines: Vec<Line<'a>>,
    pos: usize,
    /// Where the text ends, for "expected X" at the end of the file.
    end: (usize, usize),
}

impl<'a> Cursor<'a> {
    fn eof(&self, what: &str) -> FormatError {
        FormatError::new(
            MALFORMED,
            self.end.0,
            self.end.1,
            format!("unexpected end of file: expected {what}"),
        )
    }
    fn peek(&self) -> Option<&Line<'a>> {
        self.lines.get(self.pos)
    }
    fn next(&mut self, what: &str) -> Result<&Line<'a>, FormatError> {
        let at = self.pos;
        if at >= self.lines.len() {
            return Err(self.eof(what));
        }
        self.pos += 1;
        Ok(&self.lines[at])
    }
    /// The next line, which must be a divider.
    fn divider(&mut self, what: &str) -> Result<(), FormatError> {
        let line = self.next(what)?;
        if !line.is_divider() {
            let (t, c) = line.tokens[0];
            return Err(FormatError::new(
                MALFORMED,
                line.number,
                c,
                format!(
                    "expected {what} (a line starting with --), found '{}'",
                    clip(t)
                ),
            ));
        }
        Ok(())
    }
    /// A line whose first `n` tokens are reals (the rest is a comment).
    fn reals(&mut self, n: usize, what: &str) -> Result<Vec<f64>, FormatError> {
        let line = self.next(what)?;
        if line.tokens.len() < n {
            return Err(FormatError::new(
                MALFORMED,
                line.number,
                line.end_column,
                format!(
                    "expected {n} numbers ({what}), the line has {}",
                    line.tokens.len()
                ),
            ));
        }
        line.tokens[..n]
            .iter()
            .map(|&(t, c)| {
                parse_real(t).ok_or_else(|| {
                    FormatError::new(
                        MALFORMED,
                        line.number,
                        c,
                        format!("{what}: '{}' is not a finite number", clip(t)),
                    )
                })
            })
            .collect()
    }
    /// A line whose first token is an integer; returns it with its place.
    fn int(&mut self, what: &str) -> Result<(i64, usize, usize), FormatError> {
        let line = self.next(what)?;
        let (t, c) = line.tokens[0];
        let v = t.parse().map_err(|_| {
            FormatError::new(
                MALFORMED,
                line.number,
                c,
                format!("{what}: '{}' is not an integer", clip(t)),
            )
        })?;
        Ok((v, line.number, c))
    }
    /// A line that must hold exactly `n` reals (a matrix row).
    fn row(&mut self, n: usize, what: &str) -> Result<Vec<f64>, FormatError> {
        let (number, extra) = {
            let line = self.peek().ok_or_else(|| self.eof(what))?;
            (line.number, line.tokens.get(n).copied())
        };
        if let Some((t, c)) = extra {
            return Err(FormatError::new(
                MALFORMED,
                number,
                c,
                format!("unexpected value '{}': {what} has {n} values", clip(t)),
            ));
        }
        self.reals(n, what)
    }
}

/// Parse a BeamDyn blade input file (module doc; docs/formats.md). Matrices come out in our frame and
/// order. Errors name the line and column of the first wrong token (code `malformed_beamdyn`).
pub fn parse_beamdyn_blade(text: &str) -> Result<BeamDynBlade, FormatError> {
    let raw: Vec<&str> = text.lines().collect();
    if raw.len() < 2 {
        return Err(FormatError::new(
            MALFORMED,
            raw.len().max(1),
            1,
            "unexpected end of file: expected the two header lines",
        ));
    }
    let title = raw[1].trim().to_string();
    let lines: Vec<Line> = raw
        .iter()
        .enumerate()
        .skip(2)
        .map(|(i, r)| split(i + 1, r))
        .filter(|l| !l.tokens.is_empty())
        .collect();
    let end = (
        raw.len(),
        raw.last().map_or(1, |l| l.trim_end().chars().count() + 1),
    );
    let mut cur = Cursor { lines, pos: 0, end };
    cur.divider("the blade-parameters divider")?;
    let (n, line, col) = cur.int("station_total")?;
    if n < 2 {
        return Err(FormatError::new(
            MALFORMED,
            line,
            col,
            format!("station_total must be at least 2 (root and tip), got {n}"),
        ));
    }
    let station_total = n as usize;
    let (d, line, col) = cur.int("damp_type")?;
    let damp_type = match d {
        0 => DampType::None,
        1 => DampType::StiffnessProportional,
        2 => DampType::Modal,
        _ => {
            return Err(FormatError::new(
                MALFORMED,
                line,
                col,
                format!(
                    "damp_type must be 0 (none), 1 (stiffness-proportional) or 2 (modal), got {d}"
                ),
            ))
        }
    };
    cur.divider("the damping divider")?;
    // The two table-header lines (`mu1 ... mu6`, `(-) ...`).
    for what in ["the mu table header", "the mu units line"] {
        let line = cur.next(what)?;
        if line.is_divider() || parse_real(line.tokens[0].0).is_some() {
            return Err(FormatError::new(
                MALFORMED,
                line.number,
                line.tokens[0].1,
                format!("expected {what} (two text lines before the mu values)"),
            ));
        }
    }
    let mu: [f64; 6] = cur.reals(6, "mu1..mu6")?.try_into().expect("six values");
    cur.divider("a divider after the mu values")?;
    // OpenFAST 4 added the modal block: `n_modes` then the zeta line, before the properties divider.
    let modal_block = cur
        .peek()
        .is_some_and(|l| !l.is_divider() && l.has_word("n_modes"))
        || cur.peek().is_some_and(|l| {
            !l.is_divider() && cur.lines.get(cur.pos + 2).is_some_and(Line::is_divider)
        });
    let mut zeta = Vec::new();
    if modal_block {
        let (n_modes, line, col) = cur.int("n_modes")?;
        if n_modes < 0 {
            return Err(FormatError::new(
                MALFORMED,
                line,
                col,
                format!("n_modes must not be negative, got {n_modes}"),
            ));
        }
        let n_modes = n_modes as usize;
        if n_modes > 0 {
            zeta = cur.reals(n_modes, "zeta (one value per mode)")?;
        } else {
            cur.next("the zeta line")?;
        }
        cur.divider("the distributed-properties divider")?;
    }
    if damp_type == DampType::Modal && zeta.is_empty() {
        return Err(FormatError::new(
            MALFORMED,
            line,
            col,
            "damp_type 2 (modal) needs the modal block with n_modes > 0 and its zeta values",
        ));
    }
    let mut stations: Vec<BeamDynStation> = Vec::with_capacity(station_total);
    for k in 0..station_total {
        let what = format!("station {} of {station_total}: eta", k + 1);
        let (number, column) = {
            let l = cur.peek().ok_or_else(|| cur.eof(&what))?;
            (l.number, l.tokens[0].1)
        };
        let eta = cur.reals(1, &what)?[0];
        let bad_eta = |msg: String| FormatError::new(MALFORMED, number, column, msg);
        if !(0.0..=1.0).contains(&eta) {
            return Err(bad_eta(format!("eta {eta} is outside [0, 1]")));
        }
        if k == 0 && eta != 0.0 {
            return Err(bad_eta(format!(
                "the first station's eta must be 0, got {eta}"
            )));
        }
        if k + 1 == station_total && eta != 1.0 {
            return Err(bad_eta(format!(
                "the last station's eta must be 1, got {eta}"
            )));
        }
        if let Some(prev) = stations.last() {
            if eta <= prev.eta {
                return Err(bad_eta(format!(
                    "eta {eta} does not increase (the previous station is at {})",
                    prev.eta
                )));
            }
        }
        let mut mats = [Matrix6::zeros(), Matrix6::zeros()];
        for (m, name) in mats.iter_mut().zip(["stiffness", "mass"]) {
            for i in 0..6 {
                let row = cur.row(
                    6,
                    &format!("station {}: {name} matrix row {}", k + 1, i + 1),
                )?;
                for (j, v) in row.into_iter().enumerate() {
                    m[(i, j)] = v;
                }
            }
        }
        stations.push(BeamDynStation {
            eta,
            timoshenko_stiffness: from_beamdyn(&mats[0]),
            mass_matrix: from_beamdyn(&mats[1]),
        });
    }
    if let Some(l) = cur.peek() {
        let (t, c) = l.tokens[0];
        return Err(FormatError::new(
            MALFORMED,
            l.number,
            c,
            format!(
                "unexpected '{}' after the last of station_total = {station_total} stations",
                clip(t)
            ),
        ));
    }
    Ok(BeamDynBlade {
        title,
        damp_type,
        mu,
        zeta,
        stations,
    })
}

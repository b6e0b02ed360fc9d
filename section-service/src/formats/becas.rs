//! BECAS 2-D input (`N2D.in`, `E2D.in`, `EMAT.in`, `MATPROPS.in`) into a [`Mesh`] (docs/formats.md).
//!
//! BECAS's section axes are `(x, y)` with the beam axis `z`; ours are `(x2, x3)` with the beam axis `x1`.
//! `(x, y, z) = (x2, x3, x1)` is a cyclic relabelling (both frames right-handed), so coordinates are
//! kept as they are and BECAS's material axes at zero angles (1 = z, 2 = x, 3 = y) are ours at
//! θ1 = θ3 = 0. The fibre-plane angle (about the beam axis, from x toward y) is θ1 and the fibre angle
//! (from the beam axis toward the in-plane direction) is θ3, both unchanged.
//!
//! Elements are Q4 (a row of five columns, or nine with zeros in columns 6–9) or Q8 (corners, then
//! mid-side node `k` between corners `k` and `k + 1`, our order); clockwise elements are reversed.
//! `MATPROPS.in` row `i` is material `i` (named `"i"`): `E1 E2 E3 G12 G13 G23 nu12 nu13 nu23 rho`,
//! further columns (strengths in newer BECAS versions) are ignored. Text after `%` or `#` is a comment;
//! commas separate values like spaces.
use super::{clip, lines, orthotropic, parse_real, FormatError, Line, Token, ORTHOTROPIC_NAMES};
use crate::error::SectionError;
use crate::mesh_gen::{reverse_orientation, signed_area};
use crate::validate::validate;
use serde::{Deserialize, Serialize};
use shared::{Element, Mesh};
use std::collections::{BTreeMap, HashMap};

const MALFORMED: &str = "malformed_becas";

/// The four input files' texts. In an HTTP body: `{"becas": {"n2d", "e2d", "emat", "matprops"}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BecasFiles {
    pub n2d: String,
    pub e2d: String,
    pub emat: String,
    pub matprops: String,
}

/// Which of the four files an error is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BecasFile {
    N2d,
    E2d,
    Emat,
    Matprops,
}

impl BecasFile {
    /// The file's name in a BECAS folder.
    pub fn file_name(self) -> &'static str {
        match self {
            BecasFile::N2d => "N2D.in",
            BecasFile::E2d => "E2D.in",
            BecasFile::Emat => "EMAT.in",
            BecasFile::Matprops => "MATPROPS.in",
        }
    }
    /// The key of [`BecasFiles`] in an HTTP body.
    pub fn key(self) -> &'static str {
        match self {
            BecasFile::N2d => "n2d",
            BecasFile::E2d => "e2d",
            BecasFile::Emat => "emat",
            BecasFile::Matprops => "matprops",
        }
    }
}

/// A BECAS reader error: the file and the place in it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {source}", .file.file_name())]
pub struct BecasError {
    pub file: BecasFile,
    #[source]
    pub source: FormatError,
}

impl BecasError {
    /// The library error with field `prefix` + the file (`becas.e2d` for prefix `becas.`, or a folder
    /// path plus `/E2D.in`), its message starting with the line and column.
    pub fn into_section_error(self, field: &str) -> SectionError {
        self.source.into_section_error(field)
    }
}

fn err(t: &Token, msg: impl Into<String>) -> FormatError {
    FormatError::new(MALFORMED, t.line, t.column, msg)
}

fn in_file(file: BecasFile) -> impl Fn(FormatError) -> BecasError {
    move |source| BecasError { file, source }
}

fn int(t: &Token, what: &str) -> Result<i64, FormatError> {
    t.text
        .parse()
        .map_err(|_| err(t, format!("{what}: '{}' is not an integer", clip(t.text))))
}

fn real(t: &Token, what: &str) -> Result<f64, FormatError> {
    parse_real(t.text).ok_or_else(|| {
        err(
            t,
            format!("{what}: '{}' is not a finite number", clip(t.text)),
        )
    })
}

fn need(l: &Line, n: usize, what: &str) -> Result<(), FormatError> {
    if l.tokens.len() < n {
        return Err(FormatError::new(
            MALFORMED,
            l.number,
            l.end_column,
            format!(
                "expected {n} values ({what}), the line has {}",
                l.tokens.len()
            ),
        ));
    }
    Ok(())
}

fn exact(l: &Line, n: usize, what: &str) -> Result<(), FormatError> {
    need(l, n, what)?;
    if let Some(t) = l.tokens.get(n) {
        return Err(err(
            t,
            format!("unexpected value '{}': {what} has {n} values", clip(t.text)),
        ));
    }
    Ok(())
}

fn empty(file: BecasFile) -> BecasError {
    BecasError {
        file,
        source: FormatError::new(MALFORMED, 1, 1, "the file holds no rows"),
    }
}

/// Parse the four BECAS input texts (module doc). The mesh is validated; a validation error is
/// reported at the `E2D.in` row of the element (or the `N2D.in` row of the node, the `MATPROPS.in` row
/// of the material).
pub fn parse_becas(files: &BecasFiles) -> Result<Mesh, BecasError> {
    let seps = [','];
    let comments = ['%', '#'];
    // Nodes.
    let f = BecasFile::N2d;
    let rows = lines(&files.n2d, &comments, &seps);
    if rows.is_empty() {
        return Err(empty(f));
    }
    let mut nodes = Vec::with_capacity(rows.len());
    let mut index: HashMap<i64, usize> = HashMap::new();
    let mut node_lines = Vec::with_capacity(rows.len());
    for l in &rows {
        exact(l, 3, "node x y").map_err(in_file(f))?;
        let id = int(&l.tokens[0], "node number").map_err(in_file(f))?;
        let x = real(&l.tokens[1], "x").map_err(in_file(f))?;
        let y = real(&l.tokens[2], "y").map_err(in_file(f))?;
        if index.insert(id, nodes.len()).is_some() {
            return Err(in_file(f)(err(
                &l.tokens[0],
                format!("node {id} is given twice"),
            )));
        }
        nodes.push([x, y]);
        node_lines.push((l.number, l.tokens[0].column));
    }
    // Materials.
    let f = BecasFile::Matprops;
    let rows = lines(&files.matprops, &comments, &seps);
    if rows.is_empty() {
        return Err(empty(f));
    }
    let mut materials = BTreeMap::new();
    let mut material_lines = HashMap::new();
    let names = ORTHOTROPIC_NAMES;
    for (i, l) in rows.iter().enumerate() {
        need(l, 10, "E1 E2 E3 G12 G13 G23 nu12 nu13 nu23 rho").map_err(in_file(f))?;
        let mut x = [0.0; 10];
        for k in 0..10 {
            x[k] = real(&l.tokens[k], names[k]).map_err(in_file(f))?;
        }
        let name = (i + 1).to_string();
        material_lines.insert(name.clone(), (l.number, 1));
        materials.insert(name, orthotropic(x));
    }
    // Element materials and angles.
    let f = BecasFile::Emat;
    let rows = lines(&files.emat, &comments, &seps);
    let mut emat: HashMap<i64, (String, f64, f64)> = HashMap::new();
    for l in &rows {
        exact(l, 4, "element material fiber_angle fiber_plane_angle").map_err(in_file(f))?;
        let id = int(&l.tokens[0], "element number").map_err(in_file(f))?;
        let mat = int(&l.tokens[1], "material number").map_err(in_file(f))?;
        if mat < 1 || mat as usize > materials.len() {
            return Err(in_file(f)(err(
                &l.tokens[1],
                format!(
                    "material {mat} is not a row of MATPROPS.in ({} rows)",
                    materials.len()
                ),
            )));
        }
        let fibre = real(&l.tokens[2], "fiber angle").map_err(in_file(f))?;
        let plane = real(&l.tokens[3], "fiber plane angle").map_err(in_file(f))?;
        if emat.insert(id, (mat.to_string(), fibre, plane)).is_some() {
            return Err(in_file(f)(err(
                &l.tokens[0],
                format!("element {id} is given twice"),
            )));
        }
    }
    // Elements.
    let f = BecasFile::E2d;
    let rows = lines(&files.e2d, &comments, &seps);
    if rows.is_empty() {
        return Err(empty(f));
    }
    let mut elements = Vec::with_capacity(rows.len());
    let mut element_lines = Vec::with_capacity(rows.len());
    let mut seen = HashMap::new();
    for l in &rows {
        let n = if l.tokens.len() == 5 { 5 } else { 9 };
        exact(l, n, "element and 4 (Q4) or 8 (Q8) node numbers").map_err(in_file(f))?;
        let id = int(&l.tokens[0], "element number").map_err(in_file(f))?;
        if seen.insert(id, l.number).is_some() {
            return Err(in_file(f)(err(
                &l.tokens[0],
                format!("element {id} is given twice"),
            )));
        }
        let mut ids = Vec::with_capacity(8);
        for t in &l.tokens[1..] {
            ids.push((int(t, "node number").map_err(in_file(f))?, t));
        }
        // Q4 with zeros in the mid-side columns; otherwise all eight are nodes.
        let count = if ids[4..].iter().all(|(v, _)| *v == 0) {
            4
        } else {
            8
        };
        let mut conn = Vec::with_capacity(count);
        for (v, t) in &ids[..count] {
            let a = index
                .get(v)
                .ok_or_else(|| in_file(f)(err(t, format!("node {v} is not in N2D.in"))))?;
            conn.push(*a);
        }
        let (material, fibre, plane) = emat.get(&id).cloned().ok_or_else(|| BecasError {
            file: BecasFile::Emat,
            source: FormatError::new(
                MALFORMED,
                rows_end(&files.emat),
                1,
                format!("element {id} (E2D.in line {}) has no row", l.number),
            ),
        })?;
        let mut el = Element {
            nodes: conn,
            material,
            theta1_deg: plane,
            theta3_deg: fibre,
        };
        if signed_area(&nodes, &el.nodes) < 0.0 {
            reverse_orientation(&mut el.nodes);
        }
        elements.push(el);
        element_lines.push((l.number, l.tokens[0].column));
    }
    let mesh = Mesh {
        nodes,
        elements,
        materials,
        initial_curvature: None,
    };
    if let Err(e) = validate(&mesh) {
        let info = e.info();
        let field = info.field.as_deref().unwrap_or("");
        let index = |prefix: &str| {
            field
                .strip_prefix(prefix)
                .and_then(|r| r.split(']').next())
                .and_then(|i| i.parse::<usize>().ok())
        };
        let (file, (line, column)) = if let Some(i) = index("elements[") {
            (BecasFile::E2d, element_lines[i])
        } else if let Some(i) = index("nodes[") {
            (BecasFile::N2d, node_lines[i])
        } else if let Some(m) = field
            .strip_prefix("materials.")
            .and_then(|r| r.split('.').next())
        {
            (
                BecasFile::Matprops,
                material_lines.get(m).copied().unwrap_or((1, 1)),
            )
        } else {
            (BecasFile::E2d, (1, 1))
        };
        return Err(BecasError {
            file,
            source: FormatError::new(&info.code, line, column, info.message.clone()),
        });
    }
    Ok(mesh)
}

/// The number of the last line of `text` (1 for an empty text).
fn rows_end(text: &str) -> usize {
    text.lines().count().max(1)
}

/// Read the four files of a BECAS input folder. Errors name the file path (`DIR/E2D.in`).
pub fn read_becas_dir(dir: &std::path::Path) -> Result<Mesh, SectionError> {
    let read = |f: BecasFile| {
        let p = dir.join(f.file_name());
        std::fs::read_to_string(&p).map_err(|e| {
            SectionError::input(
                "unreadable_file",
                p.display().to_string(),
                format!("cannot read: {e}"),
            )
        })
    };
    let files = BecasFiles {
        n2d: read(BecasFile::N2d)?,
        e2d: read(BecasFile::E2d)?,
        emat: read(BecasFile::Emat)?,
        matprops: read(BecasFile::Matprops)?,
    };
    parse_becas(&files).map_err(|e| {
        let field = dir.join(e.file.file_name()).display().to_string();
        e.into_section_error(&field)
    })
}

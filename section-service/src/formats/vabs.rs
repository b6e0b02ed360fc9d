//! VABS homogenization input (`.sg` / `.dat`): reader into a [`Mesh`], writer from one, and a
//! VABS-style `.K` report of an analysed [`Section`] (docs/formats.md describes every rule below).
//!
//! Reading follows the layout of VABS's manual: the optional first line `format_flag nlayer` (files
//! without it, whose first line holds three flags, are read as the old format), the analysis flags, the
//! geometry flags, `nnode nelem nmate`, the nodes, the 9-node connectivity with 0 for absent nodes, the
//! element properties (new format: `elem layer theta1` and the layer table `layer material theta3`; old
//! format: `elem material theta3 theta1(9)`) and the material blocks. Text after `!` is a comment.
//! Each record is one line; the constants of a material may span lines. Nodes `k` become index `k − 1`;
//! elements come out in the order of their numbers.
//!
//! With `curve_flag` = 1 the next line's `k1 k2 k3` become the mesh's `initial_curvature` (and the writer
//! writes a nonzero one back the same way). Rejected with the line and column of the flag: damping (or
//! VABS III's recover flag), thermal analysis, oblique sections and the Vlasov model. The trapeze flag is read and has no
//! effect (the trapeze law is always available from the analysed section).

// Index loops mirror the record layouts and the matrix index formulas (VABS slot k, Voigt position i).
#![allow(clippy::needless_range_loop)]

use super::{
    clip, lines, orthotropic, parse_real, real_text, FormatError, Line, Token, ORTHOTROPIC_NAMES,
};
use crate::analysis::Section;
use crate::centres::transfer_matrix;
use crate::element::ElementKind;
use crate::error::SectionError;
use crate::mass::mass_matrix;
use crate::validate::validate;
use nalgebra::{Matrix2, Matrix4, Matrix6};
use shared::matrix::{mat4_to_na, mat6_to_na};
use shared::{Element, Material, Mesh};
use std::collections::{BTreeMap, HashMap};

const MALFORMED: &str = "malformed_vabs";
const UNSUPPORTED: &str = "unsupported_vabs";

/// Our Voigt position `[11, 22, 33, 23, 13, 12]` of each entry of VABS's strain order
/// `[11, 12, 13, 22, 23, 33]` (VABS manual, anisotropic Hooke's law; both with engineering shears).
pub const VABS_TO_VOIGT: [usize; 6] = [0, 5, 4, 1, 3, 2];

/// The trailing comment on a material's first line that carries its name (`! name: cfrp`).
const NAME_MARK: &str = "name:";

fn err(code: &str, t: &Token, msg: impl Into<String>) -> FormatError {
    FormatError::new(code, t.line, t.column, msg)
}

/// The records of the file, one non-blank line each.
struct Cursor<'a> {
    lines: Vec<Line<'a>>,
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn eof(&self, what: &str) -> FormatError {
        let (line, column) = self
            .lines
            .last()
            .map_or((1, 1), |l| (l.number, l.end_column));
        FormatError::new(
            MALFORMED,
            line,
            column,
            format!("unexpected end of file: expected {what}"),
        )
    }

    fn peek(&self) -> Option<&Line<'a>> {
        self.lines.get(self.pos)
    }

    /// The next line, which must hold exactly `n` values.
    fn record(&mut self, n: usize, what: &str) -> Result<Line<'a>, FormatError> {
        let line = self
            .lines
            .get(self.pos)
            .cloned()
            .ok_or_else(|| self.eof(what))?;
        self.pos += 1;
        if line.tokens.len() < n {
            return Err(FormatError::new(
                MALFORMED,
                line.number,
                line.end_column,
                format!(
                    "expected {n} values ({what}), the line has {}",
                    line.tokens.len()
                ),
            ));
        }
        if let Some(t) = line.tokens.get(n) {
            return Err(err(
                MALFORMED,
                t,
                format!("unexpected value '{}': {what} has {n} values", clip(t.text)),
            ));
        }
        Ok(line)
    }

    /// `n` values from the next lines (a list-directed read that may span lines); the line holding the
    /// last of them must end there.
    fn stream(&mut self, n: usize, what: &str) -> Result<Vec<Token<'a>>, FormatError> {
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let line = self.lines.get(self.pos).ok_or_else(|| self.eof(what))?;
            self.pos += 1;
            let need = n - out.len();
            if let Some(t) = line.tokens.get(need) {
                return Err(err(
                    MALFORMED,
                    t,
                    format!("unexpected value '{}': {what} has {n} values", clip(t.text)),
                ));
            }
            out.extend(line.tokens.iter().copied());
        }
        Ok(out)
    }
}

fn int(t: &Token, what: &str) -> Result<i64, FormatError> {
    t.text.parse().map_err(|_| {
        err(
            MALFORMED,
            t,
            format!("{what}: '{}' is not an integer", clip(t.text)),
        )
    })
}

fn real(t: &Token, what: &str) -> Result<f64, FormatError> {
    parse_real(t.text).ok_or_else(|| {
        err(
            MALFORMED,
            t,
            format!("{what}: '{}' is not a finite number", clip(t.text)),
        )
    })
}

/// An integer in `lo..=hi`.
fn int_in(t: &Token, what: &str, lo: i64, hi: i64) -> Result<i64, FormatError> {
    let v = int(t, what)?;
    if v < lo || v > hi {
        return Err(err(
            MALFORMED,
            t,
            format!("{what} must lie in {lo}..={hi}, got {v}"),
        ));
    }
    Ok(v)
}

/// A 0/1 flag; `1` is an error with `unsupported` as its reason when given.
fn flag(t: &Token, what: &str, unsupported: Option<&str>) -> Result<bool, FormatError> {
    let v = int_in(t, what, 0, 1)? == 1;
    if let (true, Some(why)) = (v, unsupported) {
        return Err(err(UNSUPPORTED, t, format!("{what} = 1: {why}")));
    }
    Ok(v)
}

/// Where each item of the mesh came from, to trace validation errors back to the file.
struct Origins {
    node_lines: Vec<(usize, usize)>,
    element_lines: Vec<(usize, usize)>,
    material_lines: BTreeMap<String, (usize, usize)>,
    /// The `k1 k2 k3` line, when `curve_flag` is 1.
    curvature_line: Option<(usize, usize)>,
}

/// One material block as read.
struct RawMaterial {
    name: String,
    material: Material,
    at: (usize, usize),
}

/// Parse a VABS homogenization input (module doc; docs/formats.md). The mesh is validated
/// ([`crate::mesh::validate`]) and a validation error is reported at the line that defines the item.
pub fn parse_vabs(text: &str) -> Result<Mesh, FormatError> {
    let mut cur = Cursor {
        lines: lines(text, &['!'], &[]),
        pos: 0,
    };
    // Line 1 `format_flag nlayer` exists since VABS 3; a first line of three flags is an older file.
    let first = cur
        .peek()
        .ok_or_else(|| cur.eof("format_flag nlayer"))?
        .clone();
    let (new_format, nlayer) = if first.tokens.len() == 2 {
        cur.pos += 1;
        let new = int_in(&first.tokens[0], "format_flag", 0, 1)? == 1;
        let nlayer = int(&first.tokens[1], "nlayer")?;
        if new && nlayer < 1 {
            return Err(err(
                MALFORMED,
                &first.tokens[1],
                format!("nlayer must be at least 1 in the new format, got {nlayer}"),
            ));
        }
        (new, nlayer.max(0) as usize)
    } else {
        (false, 0)
    };
    let l = cur.record(3, "Timoshenko_flag damping_flag thermal_flag")?;
    flag(&l.tokens[0], "Timoshenko_flag", None)?;
    flag(
        &l.tokens[1],
        "damping_flag (recover_flag in VABS III)",
        Some("damping and recovery runs are not supported; set it to 0"),
    )?;
    match int(&l.tokens[2], "thermal_flag")? {
        0 => {}
        3 => {
            return Err(err(
                UNSUPPORTED,
                &l.tokens[2],
                "thermal_flag = 3: thermoelastic analysis is not supported",
            ))
        }
        v => {
            return Err(err(
                MALFORMED,
                &l.tokens[2],
                format!("thermal_flag must be 0 or 3, got {v}"),
            ))
        }
    }
    let l = cur.record(4, "curve_flag oblique_flag trapeze_flag Vlasov_flag")?;
    let curved = flag(&l.tokens[0], "curve_flag", None)?;
    flag(
        &l.tokens[1],
        "oblique_flag",
        Some("oblique reference sections are not supported"),
    )?;
    flag(&l.tokens[2], "trapeze_flag", None)?;
    flag(
        &l.tokens[3],
        "Vlasov_flag",
        Some("the Vlasov model is not supported"),
    )?;
    // curve_flag = 1: the next line holds the twist rate k1 and the curvatures k2, k3 (VABS manual)
    let (initial_curvature, curvature_line) = if curved {
        let l = cur.record(3, "k1 k2 k3")?;
        let k: [f64; 3] = [
            real(&l.tokens[0], "k1")?,
            real(&l.tokens[1], "k2")?,
            real(&l.tokens[2], "k3")?,
        ];
        let at = (l.tokens[0].line, l.tokens[0].column);
        (
            Some(shared::InitialCurvature {
                k1: k[0],
                k2: k[1],
                k3: k[2],
            }),
            Some(at),
        )
    } else {
        (None, None)
    };
    let l = cur.record(3, "nnode nelem nmate")?;
    let nnode = int_in(&l.tokens[0], "nnode", 1, i64::from(u32::MAX))? as usize;
    let nelem = int_in(&l.tokens[1], "nelem", 1, i64::from(u32::MAX))? as usize;
    let nmate = int_in(&l.tokens[2], "nmate", 1, i64::from(u32::MAX))? as usize;
    // Every node, element, element property, layer and material takes at least one line: counts the
    // file cannot hold are refused before anything is allocated for them.
    let remaining = cur.lines.len() - cur.pos;
    let needed =
        nnode as u64 + 2 * nelem as u64 + nmate as u64 + if new_format { nlayer as u64 } else { 0 };
    if needed > remaining as u64 {
        return Err(err(
            MALFORMED,
            &l.tokens[0],
            format!(
                "nnode = {nnode}, nelem = {nelem} and nmate = {nmate} need at least {needed} more lines; the file has {remaining}"
            ),
        ));
    }

    // Nodes: every number 1..=nnode once, in any order.
    let mut nodes = vec![[f64::NAN; 2]; nnode];
    let mut node_lines = vec![(0, 0); nnode];
    for _ in 0..nnode {
        let l = cur.record(3, "node_no x2 x3")?;
        let id = int_in(&l.tokens[0], "node number", 1, nnode as i64)? as usize - 1;
        if node_lines[id].0 != 0 {
            return Err(err(
                MALFORMED,
                &l.tokens[0],
                format!(
                    "node {} is given twice (first on line {})",
                    id + 1,
                    node_lines[id].0
                ),
            ));
        }
        nodes[id] = [real(&l.tokens[1], "x2")?, real(&l.tokens[2], "x3")?];
        node_lines[id] = (l.number, l.tokens[0].column);
    }

    // Connectivity.
    let mut conn: Vec<Option<(Line, [usize; 9])>> = vec![None; nelem];
    for _ in 0..nelem {
        let l = cur.record(10, "elem_no and nine node numbers")?;
        let id = int_in(&l.tokens[0], "element number", 1, nelem as i64)? as usize - 1;
        if let Some((first, _)) = &conn[id] {
            return Err(err(
                MALFORMED,
                &l.tokens[0],
                format!(
                    "element {} is given twice (first on line {})",
                    id + 1,
                    first.number
                ),
            ));
        }
        let mut n = [0usize; 9];
        for k in 0..9 {
            n[k] = int_in(
                &l.tokens[k + 1],
                "node number (0 = absent)",
                0,
                nnode as i64,
            )? as usize;
        }
        for k in 0..3 {
            if n[k] == 0 {
                return Err(err(
                    MALFORMED,
                    &l.tokens[k + 1],
                    format!("corner node {} of an element cannot be absent (0)", k + 1),
                ));
            }
        }
        if n[3] == 0 {
            for k in [7, 8] {
                if n[k] != 0 {
                    return Err(err(
                        MALFORMED,
                        &l.tokens[k + 1],
                        format!(
                            "node {} must be 0 in a triangle (node_4 = 0); VABS's triangles have 3 or 6 nodes",
                            k + 1
                        ),
                    ));
                }
            }
        }
        conn[id] = Some((l, n));
    }

    // Element properties: (line, material reference, theta1, theta3 or layer).
    enum Prop {
        /// Layer number, θ1, column of the layer number.
        Layer(i64, f64, usize),
        Direct(i64, f64, f64),
    }
    let mut props: Vec<Option<(usize, usize, Prop)>> = (0..nelem).map(|_| None).collect();
    for _ in 0..nelem {
        let (l, id) = if new_format {
            let l = cur.record(3, "elem_no layer_type theta_1")?;
            let id = int_in(&l.tokens[0], "element number", 1, nelem as i64)? as usize - 1;
            let layer = int(&l.tokens[1], "layer_type")?;
            let th1 = real(&l.tokens[2], "theta_1")?;
            let column = l.tokens[1].column;
            (l, (id, Prop::Layer(layer, th1, column)))
        } else {
            let l = cur.record(12, "elem_no material_type theta_3 theta_1(1..9)")?;
            let id = int_in(&l.tokens[0], "element number", 1, nelem as i64)? as usize - 1;
            let mat = int(&l.tokens[1], "material_type")?;
            let th3 = real(&l.tokens[2], "theta_3")?;
            let th: Vec<f64> = (0..9)
                .map(|k| real(&l.tokens[3 + k], "theta_1"))
                .collect::<Result<_, _>>()?;
            // theta_1(2) = 540 marks a uniform angle, held in theta_1(1); otherwise the nodal angles
            // of the element's nodes must agree (an angle varying inside an element is not supported).
            let th1 = if th[1] == 540.0 {
                th[0]
            } else {
                let present = conn[id].as_ref().map_or([0; 9], |c| c.1);
                let mut vals = (0..9).filter(|&k| present[k] != 0).map(|k| (k, th[k]));
                let (_, v0) = vals.next().unwrap_or((0, th[0]));
                if let Some((k, _)) = vals.find(|&(_, v)| v != v0) {
                    return Err(err(
                        UNSUPPORTED,
                        &l.tokens[3 + k],
                        "a layer-plane angle varying within an element is not supported; give one angle in theta_1(1) and 540 in theta_1(2)",
                    ));
                }
                v0
            };
            (l, (id, Prop::Direct(mat, th3, th1)))
        };
        let (id, p) = id;
        if props[id].is_some() {
            return Err(err(
                MALFORMED,
                &l.tokens[0],
                format!("the properties of element {} are given twice", id + 1),
            ));
        }
        props[id] = Some((l.number, l.tokens[0].column, p));
    }
    let mut layers: HashMap<i64, (i64, f64, Token)> = HashMap::new();
    for _ in 0..if new_format { nlayer } else { 0 } {
        let l = cur.record(3, "layer_id mate_type theta_3")?;
        let id = int(&l.tokens[0], "layer_id")?;
        let mat = int(&l.tokens[1], "mate_type")?;
        let th3 = real(&l.tokens[2], "theta_3")?;
        if layers.insert(id, (mat, th3, l.tokens[1])).is_some() {
            return Err(err(
                MALFORMED,
                &l.tokens[0],
                format!("layer {id} is given twice"),
            ));
        }
    }

    // Materials.
    let mut mats: HashMap<i64, RawMaterial> = HashMap::new();
    for _ in 0..nmate {
        let l = cur.record(2, "mat_id orth")?;
        let id = int(&l.tokens[0], "mat_id")?;
        let orth = int_in(
            &l.tokens[1],
            "orth (0 isotropic, 1 orthotropic, 2 anisotropic)",
            0,
            2,
        )?;
        let name = match l.comment.strip_prefix(NAME_MARK) {
            Some(n) if !n.trim().is_empty() => n.trim().to_string(),
            _ => id.to_string(),
        };
        let material = match orth {
            0 => {
                let v = cur.stream(3, "the isotropic constants E nu rho")?;
                Material::Isotropic {
                    E: real(&v[0], "E")?,
                    nu: real(&v[1], "nu")?,
                    rho: real(&v[2], "rho")?,
                }
            }
            1 => {
                let v = cur.stream(
                    10,
                    "the orthotropic constants E1 E2 E3 G12 G13 G23 nu12 nu13 nu23 rho",
                )?;
                let names = ORTHOTROPIC_NAMES;
                let mut x = [0.0; 10];
                for k in 0..10 {
                    x[k] = real(&v[k], names[k])?;
                }
                orthotropic(x)
            }
            _ => {
                let v = cur.stream(22, "the 21 anisotropic constants c11 … c66 and rho")?;
                let mut cv = [[0.0; 6]; 6];
                let mut k = 0;
                for i in 0..6 {
                    for j in i..6 {
                        let c = real(&v[k], &format!("c{}{}", i + 1, j + 1))?;
                        cv[i][j] = c;
                        cv[j][i] = c;
                        k += 1;
                    }
                }
                let mut co = [[0.0; 6]; 6];
                for i in 0..6 {
                    for j in 0..6 {
                        co[VABS_TO_VOIGT[i]][VABS_TO_VOIGT[j]] = cv[i][j];
                    }
                }
                let c = (0..6)
                    .flat_map(|i| (i..6).map(move |j| (i, j)))
                    .map(|(i, j)| co[i][j])
                    .collect();
                Material::Anisotropic {
                    C: c,
                    rho: real(&v[21], "rho")?,
                }
            }
        };
        if let Some(other) = mats.values().find(|m| m.name == name) {
            return Err(err(
                MALFORMED,
                &l.tokens[0],
                format!(
                    "material name '{}' is used twice (also on line {})",
                    clip(&name),
                    other.at.0
                ),
            ));
        }
        let raw = RawMaterial {
            name,
            material,
            at: (l.number, l.tokens[0].column),
        };
        if mats.insert(id, raw).is_some() {
            return Err(err(
                MALFORMED,
                &l.tokens[0],
                format!("material {id} is given twice"),
            ));
        }
    }
    if let Some(l) = cur.peek() {
        return Err(err(
            MALFORMED,
            &l.tokens[0],
            "unexpected content after the last material block",
        ));
    }

    // Assemble the mesh.
    let name_of = |id: i64, t: &Token| -> Result<String, FormatError> {
        mats.get(&id).map(|m| m.name.clone()).ok_or_else(|| {
            err(
                MALFORMED,
                t,
                format!("material {id} is not defined (nmate = {nmate})"),
            )
        })
    };
    let mut elements = Vec::with_capacity(nelem);
    let mut element_lines = Vec::with_capacity(nelem);
    let mut raw_nodes: Vec<(ElementKind, Vec<usize>, [usize; 9])> = Vec::with_capacity(nelem);
    for e in 0..nelem {
        let (l, n) = conn[e]
            .as_ref()
            .expect("every element number was read once");
        let (pl, pc, p) = props[e].as_ref().expect("checked above");
        let at = Token {
            text: "",
            line: *pl,
            column: *pc,
        };
        let (material, theta1, theta3) = match p {
            Prop::Direct(mat, th3, th1) => (name_of(*mat, &at)?, *th1, *th3),
            Prop::Layer(layer, th1, column) => {
                let (mat, th3, mt) = layers.get(layer).ok_or_else(|| {
                    err(
                        MALFORMED,
                        &Token {
                            column: *column,
                            ..at
                        },
                        format!("layer {layer} is not in the layer table"),
                    )
                })?;
                (name_of(*mat, mt)?, *th1, *th3)
            }
        };
        let tri = n[3] == 0;
        let corners = if tri { 3 } else { 4 };
        let mids = &n[4..4 + corners];
        let centre = if tri { 0 } else { n[8] };
        let kind = match (
            tri,
            mids.iter().any(|&m| m != 0) || centre != 0,
            centre != 0,
        ) {
            (true, false, _) => ElementKind::Tri3,
            (true, true, _) => ElementKind::Tri6,
            (false, false, _) => ElementKind::Quad4,
            (false, true, false) => ElementKind::Quad8,
            (false, true, true) => ElementKind::Quad9,
        };
        raw_nodes.push((kind, Vec::new(), *n));
        elements.push(Element {
            nodes: Vec::new(),
            material,
            theta1_deg: theta1,
            theta3_deg: theta3,
        });
        element_lines.push((l.number, l.tokens[0].column));
    }
    // Mid-side nodes present anywhere, by edge; an absent one is taken from there (a neighbour that has
    // it) or placed at the edge's midpoint once and shared by every element that lacks it.
    let edge = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut mid_of: HashMap<(usize, usize), usize> = HashMap::new();
    for (kind, _, n) in &raw_nodes {
        let c = kind.corners();
        for k in 0..c {
            if n[4 + k] != 0 && kind.is_quadratic() {
                mid_of
                    .entry(edge(n[k] - 1, n[(k + 1) % c] - 1))
                    .or_insert(n[4 + k] - 1);
            }
        }
    }
    let mut filled: HashMap<(usize, usize), usize> = HashMap::new();
    for (e, (kind, list, n)) in raw_nodes.iter_mut().enumerate() {
        let c = kind.corners();
        list.extend(n[..c].iter().map(|&a| a - 1));
        if kind.is_quadratic() {
            for k in 0..c {
                let (a, b) = (n[k] - 1, n[(k + 1) % c] - 1);
                let m = if n[4 + k] != 0 {
                    n[4 + k] - 1
                } else if let Some(&m) = mid_of.get(&edge(a, b)) {
                    m
                } else {
                    let m = nodes.len();
                    nodes.push([
                        0.5 * (nodes[a][0] + nodes[b][0]),
                        0.5 * (nodes[a][1] + nodes[b][1]),
                    ]);
                    mid_of.insert(edge(a, b), m);
                    filled.insert(edge(a, b), e);
                    m
                };
                list.push(m);
            }
            if *kind == ElementKind::Quad9 {
                list.push(n[8] - 1);
            }
        }
        elements[e].nodes = list.clone();
    }
    // A placed mid-side node on an edge shared with a linear element would leave that edge
    // incompatible (VABS's transition elements join linear and quadratic regions; ours do not).
    for (e, (kind, list, _)) in raw_nodes.iter().enumerate() {
        if kind.is_quadratic() {
            continue;
        }
        let c = kind.corners();
        for k in 0..c {
            if let Some(&q) = filled.get(&edge(list[k], list[(k + 1) % c])) {
                let (line, column) = element_lines[e];
                return Err(FormatError::new(
                    UNSUPPORTED,
                    line,
                    column,
                    format!(
                        "element {} is linear and shares the edge of nodes {} and {} with element {} (line {}), whose mid-side node there is absent: transition elements between linear and quadratic elements are not supported",
                        e + 1,
                        list[k] + 1,
                        list[(k + 1) % c] + 1,
                        q + 1,
                        element_lines[q].0
                    ),
                ));
            }
        }
    }
    let materials: BTreeMap<String, Material> = mats
        .values()
        .map(|m| (m.name.clone(), m.material.clone()))
        .collect();
    let origins = Origins {
        node_lines,
        element_lines,
        material_lines: mats.values().map(|m| (m.name.clone(), m.at)).collect(),
        curvature_line,
    };
    let mesh = Mesh {
        nodes,
        elements,
        materials,
        initial_curvature,
    };
    if let Err(e) = validate(&mesh) {
        return Err(trace(&e, &origins));
    }
    Ok(mesh)
}

/// A validation error of the mesh, placed at the line that defines the element, node or material.
fn trace(e: &SectionError, o: &Origins) -> FormatError {
    let info = e.info();
    let field = info.field.as_deref().unwrap_or("");
    let index = |prefix: &str| {
        field
            .strip_prefix(prefix)
            .and_then(|r| r.split(']').next())
            .and_then(|i| i.parse::<usize>().ok())
    };
    let at = if let Some(i) = index("elements[") {
        o.element_lines
            .get(i)
            .map(|&p| (p, format!("element {}", i + 1)))
    } else if let Some(i) = index("nodes[") {
        o.node_lines.get(i).map(|&p| (p, format!("node {}", i + 1)))
    } else if let Some(rest) = field.strip_prefix("materials.") {
        o.material_lines
            .iter()
            .filter(|(name, _)| rest.starts_with(name.as_str()))
            .max_by_key(|(name, _)| name.len())
            .map(|(name, &p)| (p, format!("material '{}'", clip(name))))
    } else if field.starts_with("initial_curvature") {
        o.curvature_line.map(|p| (p, "k1 k2 k3".to_string()))
    } else {
        None
    };
    match at {
        Some(((line, column), what)) => FormatError::new(
            &info.code,
            line,
            column,
            format!("{what}: {}", info.message),
        ),
        None => FormatError::new(&info.code, 1, 1, info.message.clone()),
    }
}

/// Write `mesh` as a VABS input in the new format (one layer per distinct material and θ3). Material
/// names travel as a trailing `! name: …` comment on the material's first line, so that reading the text
/// back gives an equal [`Mesh`]. Errors name the mesh field: an invalid mesh (validation), a 16-node
/// element (VABS has none), a material name with line breaks or surrounding spaces.
pub fn write_vabs(mesh: &Mesh) -> Result<String, SectionError> {
    let valid = validate(mesh)?;
    for (e, kind) in valid.kinds.iter().enumerate() {
        if *kind == ElementKind::Quad16 {
            return Err(SectionError::input(
                "unsupported_element",
                format!("elements[{e}].nodes"),
                "VABS has no 16-node element; write the mesh with quad8 or quad9 elements",
            ));
        }
        if *kind == ElementKind::Tri10 {
            return Err(SectionError::input(
                "unsupported_element",
                format!("elements[{e}].nodes"),
                "VABS has no 10-node triangle; write the mesh with tri6, quad8 or quad9 elements",
            ));
        }
    }
    let mut mat_id = BTreeMap::new();
    for (i, name) in mesh.materials.keys().enumerate() {
        if name.is_empty() || name.trim() != name || name.chars().any(char::is_control) {
            return Err(SectionError::input(
                "unwritable_name",
                format!("materials.{name}"),
                "a material name written to VABS must be non-empty, without control characters and without surrounding spaces",
            ));
        }
        mat_id.insert(name.as_str(), i + 1);
    }
    let mut layers: Vec<(usize, f64)> = Vec::new();
    let mut layer_of = Vec::with_capacity(mesh.elements.len());
    for el in &mesh.elements {
        let key = (mat_id[el.material.as_str()], el.theta3_deg);
        let l = match layers
            .iter()
            .position(|&(m, t)| m == key.0 && t.to_bits() == key.1.to_bits())
        {
            Some(l) => l,
            None => {
                layers.push(key);
                layers.len() - 1
            }
        };
        layer_of.push(l + 1);
    }
    let mut s = String::new();
    let mut line = |t: String| {
        s.push_str(&t);
        s.push('\n');
    };
    line(format!("1 {}", layers.len()));
    line("1 0 0".into());
    match mesh.curvature() {
        None => line("0 0 0 0".into()),
        Some(k) => {
            line("1 0 0 0".into());
            line(format!(
                "{} {} {}",
                real_text(k.k1),
                real_text(k.k2),
                real_text(k.k3)
            ));
        }
    }
    line(format!(
        "{} {} {}",
        mesh.nodes.len(),
        mesh.elements.len(),
        mesh.materials.len()
    ));
    for (i, p) in mesh.nodes.iter().enumerate() {
        line(format!("{} {} {}", i + 1, real_text(p[0]), real_text(p[1])));
    }
    for (e, el) in mesh.elements.iter().enumerate() {
        let mut n = [0usize; 9];
        let c = valid.kinds[e].corners();
        for (k, &a) in el.nodes.iter().enumerate() {
            // Corners, then VABS's slots 5.. for the mid-side nodes (a triangle's slot 4 stays 0), centre 9.
            let slot = if k < c { k } else { 4 + (k - c) };
            n[slot] = a + 1;
        }
        let cols: Vec<String> = n.iter().map(usize::to_string).collect();
        line(format!("{} {}", e + 1, cols.join(" ")));
    }
    for (e, el) in mesh.elements.iter().enumerate() {
        line(format!(
            "{} {} {}",
            e + 1,
            layer_of[e],
            real_text(el.theta1_deg)
        ));
    }
    for (l, (m, th3)) in layers.iter().enumerate() {
        line(format!("{} {} {}", l + 1, m, real_text(*th3)));
    }
    for (name, m) in &mesh.materials {
        let id = mat_id[name.as_str()];
        let tag = if *name == id.to_string() {
            String::new()
        } else {
            format!(" ! {NAME_MARK} {name}")
        };
        let r = |v: &[f64]| {
            v.iter()
                .map(|&x| real_text(x))
                .collect::<Vec<_>>()
                .join(" ")
        };
        match m {
            Material::Isotropic { E, nu, rho } => {
                line(format!("{id} 0{tag}"));
                line(r(&[*E, *nu]));
                line(r(&[*rho]));
            }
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
            } => {
                line(format!("{id} 1{tag}"));
                line(r(&[*E1, *E2, *E3]));
                line(r(&[*G12, *G13, *G23]));
                line(r(&[*nu12, *nu13, *nu23]));
                line(r(&[*rho]));
            }
            Material::Anisotropic { C, rho } => {
                let mut co = [[0.0; 6]; 6];
                let mut k = 0;
                for i in 0..6 {
                    for j in i..6 {
                        co[i][j] = C[k];
                        co[j][i] = C[k];
                        k += 1;
                    }
                }
                line(format!("{id} 2{tag}"));
                for i in 0..6 {
                    let row: Vec<f64> = (i..6)
                        .map(|j| co[VABS_TO_VOIGT[i]][VABS_TO_VOIGT[j]])
                        .collect();
                    line(r(&row));
                }
                line(r(&[*rho]));
            }
        }
    }
    Ok(s)
}

/// Fortran `ES20.10`: 20 characters, one digit before the point, 10 after, exponent with sign and at
/// least two digits.
fn es(v: f64) -> String {
    let t = format!("{v:.10E}");
    let (m, e) = t.split_once('E').unwrap_or((&t, "0"));
    let e: i32 = e.parse().unwrap_or(0);
    let sign = if e < 0 { '-' } else { '+' };
    format!("{:>20}", format!("{m}E{sign}{:02}", e.abs()))
}

/// The angle (degrees) turning the axes of the symmetric 2x2 `a` to its principal axes, and the two
/// principal values: with `larger_first` the first value is the larger (angle in (−90°, 90°]), else the
/// principal axes are those nearest the mesh axes (angle in [−45°, 45°]).
fn principal(a: &Matrix2<f64>, larger_first: bool) -> (f64, f64, f64) {
    let (p, b, q) = (a[(0, 0)], a[(0, 1)], a[(1, 1)]);
    let scale = p.abs().max(q.abs());
    let quarter = std::f64::consts::FRAC_PI_4;
    let phi = if (2.0 * b).abs() <= 1e-12 * scale {
        if p >= q || !larger_first {
            0.0
        } else {
            std::f64::consts::FRAC_PI_2
        }
    } else if larger_first {
        0.5 * (2.0 * b).atan2(p - q)
    } else if p == q {
        quarter.copysign(b)
    } else {
        0.5 * (2.0 * b / (p - q)).atan()
    };
    let (s, c) = phi.sin_cos();
    let first = c * c * p + 2.0 * c * s * b + s * s * q;
    let second = s * s * p - 2.0 * c * s * b + c * c * q;
    (phi.to_degrees(), first, second)
}

/// A VABS-style `.K` report of `section` (headings, `=` rules and matrix blocks as VABS prints them;
/// docs/formats.md lists the blocks). Numbers are about the mesh origin in the mesh's units.
pub fn k_report(section: &Section) -> String {
    let p = &section.properties;
    let mut s = String::new();
    let rule = format!(" {}", "=".repeat(60));
    let title = |s: &mut String, t: &str| {
        s.push_str(&format!("\n {t}\n{rule}\n\n"));
    };
    let rows6 = |s: &mut String, m: &Matrix6<f64>| {
        for i in 0..6 {
            s.push(' ');
            for j in 0..6 {
                s.push_str(&es(m[(i, j)]));
            }
            s.push('\n');
        }
    };
    let rows4 = |s: &mut String, m: &Matrix4<f64>| {
        for i in 0..4 {
            s.push(' ');
            for j in 0..4 {
                s.push_str(&es(m[(i, j)]));
            }
            s.push('\n');
        }
    };
    let value = |s: &mut String, label: &str, v: f64| {
        s.push_str(&format!(" {label:<40}{}\n", es(v)));
    };
    // A point as VABS 4 prints it: both coordinates on the line after the heading's blank line.
    let point = |s: &mut String, [x2, x3]: [f64; 2]| {
        s.push_str(&format!(" {}{}\n", es(x2), es(x3)));
    };
    // VABS's sentence for the angle of principal axes (readers take the number before "degrees").
    let axes = |s: &mut String, what: &str, deg: f64| {
        s.push_str(&format!(
            " The principal {what} axes rotated from user coordinate system by {} degrees about the positive direction of x1 axis.\n",
            es(deg).trim()
        ));
    };
    // VABS prints the mass matrix as ours is (docs/theory/section-analysis.md §2.10), the product
    // of inertia at (5, 6) as −∫ρ x2 x3 dA, about the origin and about the mass centre alike.
    // the moments as the analysis integrated them (with the metric of an initially curved beam): read
    // back from the mass matrix, which holds them unchanged (§2.10)
    let m_own = mat6_to_na(&p.mass_matrix);
    let mm = [
        m_own[(0, 0)],
        0.0,
        0.0,
        m_own[(4, 4)],
        m_own[(5, 5)],
        -m_own[(4, 5)],
    ];
    let [xm2, xm3] = p.mass_center;
    title(&mut s, "The 6X6 Mass Matrix");
    rows6(&mut s, &m_own);
    title(&mut s, "The Mass Center of the Cross Section");
    point(&mut s, [xm2, xm3]);
    let mu = mm[0];
    let mc = mass_matrix(&[
        mu,
        0.0,
        0.0,
        mm[3] - mu * xm3 * xm3,
        mm[4] - mu * xm2 * xm2,
        mm[5] - mu * xm2 * xm3,
    ]);
    title(&mut s, "The 6X6 Mass Matrix at the Mass Center");
    rows6(&mut s, &mc);
    let (angle, i22, i33) = principal(
        &Matrix2::new(mc[(4, 4)], mc[(4, 5)], mc[(5, 4)], mc[(5, 5)]),
        false,
    );
    title(
        &mut s,
        "The Mass Properties with respect to Principal Inertial Axes",
    );
    value(&mut s, "Mass per unit span                     =", mu);
    value(
        &mut s,
        "Mass moment of inertia i11             =",
        i22 + i33,
    );
    value(&mut s, "Principal mass moments of inertia i22  =", i22);
    value(&mut s, "Principal mass moments of inertia i33  =", i33);
    axes(&mut s, "inertial", angle);
    let rg = if mu > 0.0 {
        ((i22 + i33) / mu).sqrt()
    } else {
        0.0
    };
    value(&mut s, "The mass-weighted radius of gyration   =", rg);
    let (mut a, mut g2, mut g3) = (0.0, 0.0, 0.0);
    for el in &section.model.elements {
        for q in &el.points {
            a += q.weight;
            g2 += q.weight * q.x2;
            g3 += q.weight * q.x3;
        }
    }
    title(&mut s, "The Geometric Center of the Cross Section");
    point(&mut s, [g2 / a, g3 / a]);
    title(&mut s, "The Area of the Cross Section");
    value(&mut s, "Area =", p.area);
    let a4 = mat4_to_na(&p.classical_stiffness);
    let f4 = a4.try_inverse().unwrap_or_else(Matrix4::zeros);
    title(
        &mut s,
        "Classical Stiffness Matrix (1-extension; 2-twist; 3,4-bending)",
    );
    rows4(&mut s, &a4);
    title(
        &mut s,
        "Classical Compliance Matrix (1-extension; 2-twist; 3,4-bending)",
    );
    rows4(&mut s, &f4);
    let [xt2, xt3] = p.tension_center;
    title(&mut s, "The Tension Center of the Cross Section");
    point(&mut s, [xt2, xt3]);
    s.push('\n');
    value(
        &mut s,
        "The extension stiffness EA             =",
        1.0 / (f4[(0, 0)] - xt2 * f4[(0, 3)] + xt3 * f4[(0, 2)]),
    );
    value(
        &mut s,
        "The torsional stiffness GJ             =",
        1.0 / f4[(1, 1)],
    );
    // Softest bending axis first, as `principal_bending_angle_deg` of the properties.
    let (bend, c22, c33) = principal(
        &Matrix2::new(f4[(2, 2)], f4[(2, 3)], f4[(3, 2)], f4[(3, 3)]),
        true,
    );
    value(
        &mut s,
        "Principal bending stiffness EI22       =",
        1.0 / c22,
    );
    value(
        &mut s,
        "Principal bending stiffness EI33       =",
        1.0 / c33,
    );
    axes(&mut s, "bending", bend);
    let k6 = mat6_to_na(&p.timoshenko_stiffness);
    let f6 = k6.try_inverse().unwrap_or_else(Matrix6::zeros);
    title(
        &mut s,
        "Timoshenko Stiffness Matrix (1-extension; 2,3-shear, 4-twist; 5,6-bending)",
    );
    rows6(&mut s, &k6);
    title(
        &mut s,
        "Timoshenko Compliance Matrix (1-extension; 2,3-shear, 4-twist; 5,6-bending)",
    );
    rows6(&mut s, &f6);
    let [xs2, xs3] = p.shear_center;
    title(
        &mut s,
        "The Generalized Shear Center of the Cross Section in the User Coordinate System",
    );
    point(&mut s, [xs2, xs3]);
    s.push('\n');
    // Shear compliance about the shear centre (forces move with the reference point, K_P = T K Tᵀ).
    let t = transfer_matrix(p.shear_center);
    let fs = (t * k6 * t.transpose())
        .try_inverse()
        .unwrap_or_else(Matrix6::zeros);
    let (shear, s22, s33) = principal(
        &Matrix2::new(fs[(1, 1)], fs[(1, 2)], fs[(2, 1)], fs[(2, 2)]),
        false,
    );
    value(
        &mut s,
        "Principal shear stiffness GA22         =",
        1.0 / s22,
    );
    value(
        &mut s,
        "Principal shear stiffness GA33         =",
        1.0 / s33,
    );
    axes(&mut s, "shear", shear);
    s
}

//! Reader of Gmsh `.msh` version 4 ASCII files (format 4.1, and 4.0) into a cross-section [`Mesh`].
//!
//! What is read: `$MeshFormat`, `$PhysicalNames`, `$Entities` (the physical groups of each surface),
//! `$Nodes` and `$Elements`; other sections are skipped. Gmsh x, y become x2, x3 (every node must have
//! z = 0 up to round-off). Only 2-D elements become section elements, of Gmsh types 2 (tri3), 3 (quad4),
//! 9 (tri6), 10 (quad9), 16 (quad8), 21 (tri10, cubic) and 36 (quad16, bicubic), whose local node
//! orders (corners, then edge nodes with edge i joining corners i and i+1, then the Q9 centre, the
//! Tri10 centroid or the Q16 interior nodes)
//! already are the wire order of `docs/http-api.md` and of [`crate::element`];
//! points and lines are ignored; volumes and other 2-D types are errors. Clockwise elements are reversed
//! to counter-clockwise (by the sign of [`crate::mesh_gen::signed_area`]). Only nodes used by a section
//! element are kept, numbered 0-based in increasing Gmsh tag order.
//!
//! Materials: an element takes its surface's physical groups; a group is resolved, in order, through the
//! [`GroupAssignment`] map keyed by the group's name, then by its number (as text), then by a material
//! of the same name as the group. An element of a surface in no physical group takes the only material
//! when there is exactly one. Errors name the file line.
use crate::error::SectionError;
use crate::mesh_gen::{reverse_orientation, signed_area, ElementKind};
use shared::{Element, Material, Mesh};
use std::collections::{BTreeMap, HashMap};

/// Material and VABS orientation (`docs/theory/section-analysis.md` §2.8) given to the elements of one physical group.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupAssignment {
    pub material: String,
    pub theta1_deg: f64,
    pub theta3_deg: f64,
}

impl GroupAssignment {
    pub fn material(name: impl Into<String>) -> Self {
        GroupAssignment {
            material: name.into(),
            theta1_deg: 0.0,
            theta3_deg: 0.0,
        }
    }
}

impl std::str::FromStr for GroupAssignment {
    type Err = String;
    /// `MATERIAL[,theta1=DEG][,theta3=DEG]`, e.g. `cfrp,theta3=45`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut parts = s.split(',');
        let material = parts.next().unwrap_or("").trim();
        if material.is_empty() {
            return Err(format!("'{s}': empty material name"));
        }
        let mut a = GroupAssignment::material(material);
        for p in parts {
            let (k, v) = p
                .split_once('=')
                .ok_or_else(|| format!("'{p}': expected theta1=DEG or theta3=DEG"))?;
            let deg: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| format!("'{p}': '{v}' is not a finite number of degrees"))?;
            match k.trim() {
                "theta1" | "theta1_deg" => a.theta1_deg = deg,
                "theta3" | "theta3_deg" => a.theta3_deg = deg,
                other => return Err(format!("'{other}': expected theta1 or theta3")),
            }
        }
        Ok(a)
    }
}

/// The count a section header (at line `n0`) announces against what its blocks hold.
fn check_total(n0: usize, what: &str, total: usize, count: usize) -> Result<(), SectionError> {
    if count != total {
        return Err(err_at(
            n0,
            format!("the header announces {total} {what} but the blocks hold {count}"),
        ));
    }
    Ok(())
}

fn err_at(line: usize, msg: impl Into<String>) -> SectionError {
    SectionError::input("malformed_msh", format!("line {line}"), msg)
}

/// A well-formed file whose element cannot be given a material.
fn err_material(line: usize, msg: impl Into<String>) -> SectionError {
    SectionError::input("unknown_material", format!("line {line}"), msg)
}

/// The file as numbered lines (1-based), blank lines skipped.
struct Lines<'a> {
    lines: Vec<(usize, &'a str)>,
    pos: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        let lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty())
            .collect();
        Lines { lines, pos: 0 }
    }

    fn last_line(&self) -> usize {
        self.lines.last().map_or(1, |l| l.0)
    }

    fn next(&mut self, what: &str) -> Result<(usize, &'a str), SectionError> {
        match self.lines.get(self.pos) {
            Some(&l) => {
                self.pos += 1;
                Ok(l)
            }
            None => Err(err_at(
                self.last_line(),
                format!("unexpected end of file: expected {what}"),
            )),
        }
    }

    /// The next line split into tokens.
    fn tokens(&mut self, what: &str) -> Result<(usize, Vec<&'a str>), SectionError> {
        let (n, l) = self.next(what)?;
        Ok((n, l.split_whitespace().collect()))
    }

    fn expect_end(&mut self, section: &str) -> Result<(), SectionError> {
        let end = format!("$End{section}");
        let (n, l) = self.next(&end)?;
        if l == end {
            Ok(())
        } else {
            Err(err_at(n, format!("expected '{end}', found '{}'", clip(l))))
        }
    }
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}...", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

fn num<T: std::str::FromStr>(
    tokens: &[&str],
    i: usize,
    line: usize,
    what: &str,
) -> Result<T, SectionError> {
    let t = tokens.get(i).ok_or_else(|| {
        err_at(
            line,
            format!("expected {what} as field {} of the line", i + 1),
        )
    })?;
    t.parse()
        .map_err(|_| err_at(line, format!("{what}: '{}' is not a valid number", clip(t))))
}

#[derive(Clone, Copy, PartialEq)]
enum Version {
    V40,
    V41,
}

struct RawElement {
    line: usize,
    tag: u64,
    surface: i64,
    kind: ElementKind,
    nodes: Vec<u64>,
}

/// Parse the text of a `.msh` v4 ASCII file (see the module doc for the rules).
pub fn parse_msh(
    text: &str,
    materials: BTreeMap<String, Material>,
    groups: &BTreeMap<String, GroupAssignment>,
) -> Result<Mesh, SectionError> {
    let mut lines = Lines::new(text);
    let (n, first) = lines.next("$MeshFormat")?;
    if first != "$MeshFormat" {
        return Err(err_at(
            n,
            format!(
                "not a Gmsh .msh file: expected '$MeshFormat', found '{}'",
                clip(first)
            ),
        ));
    }
    let (n, fmt) = lines.tokens("the format line 'version file-type data-size'")?;
    let version = match fmt.first().copied() {
        Some("4.1") => Version::V41,
        Some("4" | "4.0") => Version::V40,
        Some(v) => {
            return Err(err_at(
                n,
                format!(
                    "unsupported .msh version {v}: only 4.1 and 4.0 ASCII are read \
                     (re-export with `gmsh -format msh41` or Mesh.MshFileVersion = 4.1)"
                ),
            ))
        }
        None => return Err(err_at(n, "missing the .msh version")),
    };
    let file_type: i64 = num(&fmt, 1, n, "file-type")?;
    if file_type != 0 {
        return Err(err_at(
            n,
            "binary .msh files are not supported: save as ASCII (Mesh.Binary = 0)",
        ));
    }
    lines.expect_end("MeshFormat")?;

    let mut physical_names: HashMap<(i64, i64), String> = HashMap::new();
    let mut surface_groups: HashMap<i64, Vec<i64>> = HashMap::new();
    let mut nodes_by_tag: HashMap<u64, ([f64; 3], usize)> = HashMap::new();
    let mut raw: Vec<RawElement> = Vec::new();
    let mut seen_nodes = false;
    let mut seen_elements = false;

    while lines.pos < lines.lines.len() {
        let (n, header) = lines.next("a section")?;
        match header {
            "$PhysicalNames" => {
                let (n0, t) = lines.tokens("the number of physical names")?;
                let count: usize = num(&t, 0, n0, "number of physical names")?;
                for _ in 0..count {
                    let (ln, l) = lines.next("a physical name 'dim tag \"name\"'")?;
                    let mut it = l.splitn(3, char::is_whitespace);
                    let t: Vec<&str> = [it.next(), it.next()].into_iter().flatten().collect();
                    let dim: i64 = num(&t, 0, ln, "physical dimension")?;
                    let tag: i64 = num(&t, 1, ln, "physical tag")?;
                    let name = it.next().unwrap_or("").trim();
                    if name.len() < 2 || !name.starts_with('"') || !name.ends_with('"') {
                        return Err(err_at(ln, "expected a quoted physical name"));
                    }
                    physical_names.insert((dim, tag), name[1..name.len() - 1].to_string());
                }
                lines.expect_end("PhysicalNames")?;
            }
            "$Entities" => {
                let (n0, t) = lines.tokens("the entity counts")?;
                let counts: Vec<usize> = (0..4)
                    .map(|i| num(&t, i, n0, "entity count"))
                    .collect::<Result<_, _>>()?;
                for _ in 0..counts[0] + counts[1] {
                    lines.next("a point or curve entity")?;
                }
                for _ in 0..counts[2] {
                    let (ln, t) = lines.tokens("a surface entity")?;
                    let tag: i64 = num(&t, 0, ln, "surface tag")?;
                    let np: usize = num(&t, 7, ln, "number of physical tags")?;
                    let phys = (0..np)
                        .map(|k| num::<i64>(&t, 8 + k, ln, "physical tag").map(i64::abs))
                        .collect::<Result<Vec<_>, _>>()?;
                    surface_groups.insert(tag, phys);
                }
                for _ in 0..counts[3] {
                    lines.next("a volume entity")?;
                }
                lines.expect_end("Entities")?;
            }
            "$Nodes" => {
                seen_nodes = true;
                read_nodes(&mut lines, version, &mut nodes_by_tag)?;
            }
            "$Elements" => {
                seen_elements = true;
                read_elements(&mut lines, version, &mut raw)?;
            }
            h if h.starts_with("$End") => {
                return Err(err_at(n, format!("'{}' without its section", clip(h))));
            }
            h if h.starts_with('$') => {
                // A section we do not need ($Periodic, $NodeData, ...): skip to its end.
                let end = format!("$End{}", &h[1..]);
                loop {
                    let (_, l) = lines.next(&end)?;
                    if l == end {
                        break;
                    }
                }
            }
            other => {
                return Err(err_at(
                    n,
                    format!("expected a section header '$...', found '{}'", clip(other)),
                ))
            }
        }
    }
    if !seen_nodes {
        return Err(err_at(lines.last_line(), "no $Nodes section"));
    }
    if !seen_elements {
        return Err(err_at(lines.last_line(), "no $Elements section"));
    }
    if raw.is_empty() {
        return Err(err_at(
            lines.last_line(),
            "no 2-D elements (types 2, 3, 9, 10, 16, 36) in the file",
        ));
    }

    // Keep the nodes used by section elements, in tag order.
    let mut used: Vec<u64> = Vec::new();
    for e in &raw {
        for t in &e.nodes {
            if !nodes_by_tag.contains_key(t) {
                return Err(err_at(
                    e.line,
                    format!(
                        "element {} uses node tag {t}, which is not in $Nodes",
                        e.tag
                    ),
                ));
            }
            used.push(*t);
        }
    }
    used.sort_unstable();
    used.dedup();
    let index: HashMap<u64, usize> = used.iter().enumerate().map(|(i, &t)| (t, i)).collect();
    let extent = used
        .iter()
        .map(|t| {
            let p = nodes_by_tag[t].0;
            p[0].abs().max(p[1].abs())
        })
        .fold(0.0f64, f64::max);
    let mut nodes = Vec::with_capacity(used.len());
    for t in &used {
        let (p, line) = nodes_by_tag[t];
        if p[2].abs() > 1e-9 * extent.max(f64::MIN_POSITIVE) {
            return Err(err_at(
                line,
                format!(
                    "node {t} has z = {}: a cross-section mesh must lie in the z = 0 plane",
                    p[2]
                ),
            ));
        }
        nodes.push([p[0], p[1]]);
    }

    let resolve = |group: i64| -> Option<GroupAssignment> {
        let name = physical_names.get(&(2, group));
        if let Some(a) = name.and_then(|nm| groups.get(nm)) {
            return Some(a.clone());
        }
        if let Some(a) = groups.get(&group.to_string()) {
            return Some(a.clone());
        }
        name.filter(|nm| materials.contains_key(*nm))
            .map(|nm| GroupAssignment::material(nm.clone()))
    };
    let only_material = (materials.len() == 1).then(|| materials.keys().next().unwrap().clone());
    let mut elements = Vec::with_capacity(raw.len());
    for e in raw {
        let phys = surface_groups.get(&e.surface).cloned().unwrap_or_default();
        let assignment = if phys.is_empty() {
            match &only_material {
                Some(m) => GroupAssignment::material(m.clone()),
                None => {
                    return Err(err_material(
                        e.line,
                        format!(
                            "element {} lies in surface {}, which is in no physical group, and \
                             there is not exactly one material to give it",
                            e.tag, e.surface
                        ),
                    ))
                }
            }
        } else {
            match phys.iter().find_map(|&g| resolve(g)) {
                Some(a) => a,
                None => {
                    let g = phys[0];
                    let label = physical_names
                        .get(&(2, g))
                        .map_or(format!("{g}"), |nm| format!("'{nm}' ({g})"));
                    return Err(err_material(
                        e.line,
                        format!(
                            "element {}: physical group {label} has no material (map it with \
                             --material-map GROUP=MATERIAL or name a material after it)",
                            e.tag
                        ),
                    ));
                }
            }
        };
        if !materials.contains_key(&assignment.material) {
            return Err(err_material(
                e.line,
                format!(
                    "element {}: material '{}' is not among the given materials",
                    e.tag, assignment.material
                ),
            ));
        }
        let mut ids: Vec<usize> = e.nodes.iter().map(|t| index[t]).collect();
        if signed_area(&nodes, &ids) < 0.0 {
            reverse_orientation(&mut ids);
        }
        debug_assert_eq!(ids.len(), e.kind.nodes());
        elements.push(Element {
            nodes: ids,
            material: assignment.material,
            theta1_deg: assignment.theta1_deg,
            theta3_deg: assignment.theta3_deg,
        });
    }
    Ok(Mesh {
        nodes,
        elements,
        materials,
        initial_curvature: None,
    })
}

/// Read a `.msh` file from disk; errors carry the path.
pub fn read_msh(
    path: &std::path::Path,
    materials: BTreeMap<String, Material>,
    groups: &BTreeMap<String, GroupAssignment>,
) -> Result<Mesh, SectionError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        SectionError::input(
            "unreadable_file",
            path.display().to_string(),
            format!("cannot read: {e}"),
        )
    })?;
    parse_msh(&text, materials, groups).map_err(|e| {
        let info = e.info();
        SectionError::input(
            &info.code,
            format!(
                "{}:{}",
                path.display(),
                info.field
                    .as_deref()
                    .unwrap_or("")
                    .trim_start_matches("line ")
            ),
            info.message.clone(),
        )
    })
}

/// The first two numbers of the header line of a 4.x `$Nodes` / `$Elements` section: the number of
/// blocks and the total count of entities, after the header's line (for [`check_total`]); `blocks` and
/// `entities` name them in the errors.
fn block_counts(
    lines: &mut Lines<'_>,
    section: &str,
    blocks: &str,
    entities: &str,
) -> Result<(usize, usize, usize), SectionError> {
    let (n0, t) = lines.tokens(&format!("the ${section} header"))?;
    let n_blocks = num(&t, 0, n0, &format!("number of {blocks}"))?;
    let total = num(&t, 1, n0, &format!("number of {entities}"))?;
    Ok((n0, n_blocks, total))
}

fn read_nodes(
    lines: &mut Lines<'_>,
    version: Version,
    out: &mut HashMap<u64, ([f64; 3], usize)>,
) -> Result<(), SectionError> {
    let (n0, blocks, total) = block_counts(lines, "Nodes", "node blocks", "nodes")?;
    let mut count = 0usize;
    for _ in 0..blocks {
        let (bn, b) = lines.tokens("a node block header")?;
        let in_block: usize = num(&b, 3, bn, "number of nodes in the block")?;
        let mut insert = |tag: u64, p: [f64; 3], line: usize| -> Result<(), SectionError> {
            if let Some((_, first)) = out.insert(tag, (p, line)) {
                return Err(err_at(
                    line,
                    format!("node tag {tag} appears twice (first on line {first})"),
                ));
            }
            Ok(())
        };
        let coords = |t: &[&str], off: usize, line: usize| -> Result<[f64; 3], SectionError> {
            let mut p = [0.0f64; 3];
            for (k, name) in ["x", "y", "z"].iter().enumerate() {
                p[k] = num(t, off + k, line, &format!("node coordinate {name}"))?;
                if !p[k].is_finite() {
                    return Err(err_at(
                        line,
                        format!("node coordinate {name} is not finite"),
                    ));
                }
            }
            Ok(p)
        };
        match version {
            Version::V41 => {
                let mut tags = Vec::with_capacity(in_block);
                for _ in 0..in_block {
                    let (ln, t) = lines.tokens("a node tag")?;
                    if t.len() != 1 {
                        return Err(err_at(ln, "expected one node tag on the line"));
                    }
                    tags.push(num::<u64>(&t, 0, ln, "node tag")?);
                }
                for tag in tags {
                    let (ln, t) = lines.tokens("node coordinates 'x y z'")?;
                    insert(tag, coords(&t, 0, ln)?, ln)?;
                }
            }
            Version::V40 => {
                for _ in 0..in_block {
                    let (ln, t) = lines.tokens("a node 'tag x y z'")?;
                    let tag = num::<u64>(&t, 0, ln, "node tag")?;
                    insert(tag, coords(&t, 1, ln)?, ln)?;
                }
            }
        }
        count += in_block;
    }
    check_total(n0, "nodes", total, count)?;
    lines.expect_end("Nodes")
}

fn read_elements(
    lines: &mut Lines<'_>,
    version: Version,
    out: &mut Vec<RawElement>,
) -> Result<(), SectionError> {
    let (n0, blocks, total) = block_counts(lines, "Elements", "element blocks", "elements")?;
    let mut count = 0usize;
    for _ in 0..blocks {
        let (bn, b) = lines.tokens("an element block header")?;
        // 4.1: entityDim entityTag type count; 4.0: entityTag entityDim type count.
        let (dim, entity): (i64, i64) = match version {
            Version::V41 => (
                num(&b, 0, bn, "entity dimension")?,
                num(&b, 1, bn, "entity tag")?,
            ),
            Version::V40 => (
                num(&b, 1, bn, "entity dimension")?,
                num(&b, 0, bn, "entity tag")?,
            ),
        };
        let gmsh_type: i64 = num(&b, 2, bn, "element type")?;
        let in_block: usize = num(&b, 3, bn, "number of elements in the block")?;
        let kind = match (dim, gmsh_type) {
            (0 | 1, _) => None,
            (2, 2) => Some(ElementKind::Tri3),
            (2, 3) => Some(ElementKind::Quad4),
            (2, 9) => Some(ElementKind::Tri6),
            (2, 21) => Some(ElementKind::Tri10),
            (2, 10) => Some(ElementKind::Quad9),
            (2, 16) => Some(ElementKind::Quad8),
            (2, 36) => Some(ElementKind::Quad16),
            (2, t) => {
                return Err(err_at(
                    bn,
                    format!(
                        "unsupported 2-D element type {t} (supported: 2 tri3, 3 quad4, 9 tri6, \
                         10 quad9, 16 quad8, 21 tri10, 36 quad16)"
                    ),
                ))
            }
            (d, _) => {
                return Err(err_at(
                    bn,
                    format!("{d}-D elements: a cross-section mesh is 2-D"),
                ))
            }
        };
        for _ in 0..in_block {
            let (ln, t) = lines.tokens("an element line 'tag node...'")?;
            let Some(kind) = kind else { continue };
            let tag: u64 = num(&t, 0, ln, "element tag")?;
            if t.len() != 1 + kind.nodes() {
                return Err(err_at(
                    ln,
                    format!(
                        "element {tag} of type {gmsh_type} ({kind}) needs {} node tags, found {}",
                        kind.nodes(),
                        t.len() - 1
                    ),
                ));
            }
            let nodes = (1..t.len())
                .map(|k| num::<u64>(&t, k, ln, "node tag"))
                .collect::<Result<Vec<_>, _>>()?;
            out.push(RawElement {
                line: ln,
                tag,
                surface: entity,
                kind,
                nodes,
            });
        }
        count += in_block;
    }
    check_total(n0, "elements", total, count)?;
    lines.expect_end("Elements")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn materials(names: &[&str]) -> BTreeMap<String, Material> {
        names
            .iter()
            .map(|n| {
                (
                    n.to_string(),
                    Material::Isotropic {
                        E: 1e9,
                        nu: 0.3,
                        rho: 1000.0,
                    },
                )
            })
            .collect()
    }

    /// Two unit squares side by side: surface 1 (physical "web") is one quad4 listed clockwise;
    /// surface 2 (physical 7, unnamed) is two tri3. Node tags are not contiguous (10.., with an unused
    /// node 99 of a point entity) to exercise the compaction.
    const TWO_SQUARES: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
2 5 \"web\"
1 6 \"edge line\"
$EndPhysicalNames
$Entities
1 0 2 0
1 0 0 0 0
1 0 0 0 1 1 0 1 5 4 1 2 3 4
2 1 0 0 2 1 0 1 7 4 5 6 7 8
$EndEntities
$Nodes
3 7 10 99
0 1 0 1
99
5 5 0
2 1 0 3
10
11
12
0 0 0
1 0 0
1 1 0
2 2 0 3
13
14
15
0 1 0
2 0 0
2 1 0
$EndNodes
$Elements
3 4 1 4
1 3 1 1
1 10 99
2 1 3 1
4 10 13 12 11
2 2 2 2
2 11 14 15
3 11 15 12
$EndElements
";

    #[test]
    fn reads_groups_compacts_nodes_and_orients_ccw() {
        let mut groups = BTreeMap::new();
        groups.insert(
            "7".to_string(),
            "skin,theta3=45".parse::<GroupAssignment>().unwrap(),
        );
        let m = parse_msh(TWO_SQUARES, materials(&["web", "skin"]), &groups).unwrap();
        // Node 99 (point entity, only used by a line) is dropped; tags 10..15 -> 0..5.
        assert_eq!(m.nodes.len(), 6);
        assert_eq!(m.nodes[0], [0.0, 0.0]);
        assert_eq!(m.nodes[3], [0.0, 1.0]);
        assert_eq!(m.elements.len(), 3);
        // The clockwise quad 10 13 12 11 is reversed to 10 11 12 13 (counter-clockwise).
        assert_eq!(m.elements[0].nodes, vec![0, 1, 2, 3]);
        assert_eq!(m.elements[0].material, "web");
        assert_eq!(m.elements[1].material, "skin");
        assert_eq!(m.elements[1].theta3_deg, 45.0);
        // Closed form: total area 2 (two unit squares), every element counter-clockwise.
        let areas: Vec<f64> = m
            .elements
            .iter()
            .map(|e| signed_area(&m.nodes, &e.nodes))
            .collect();
        assert!(areas.iter().all(|&a| a > 0.0));
        assert!((areas.iter().sum::<f64>() - 2.0).abs() < 1e-15);
    }

    #[test]
    fn unmapped_group_is_a_clear_error_with_the_line() {
        let e = parse_msh(TWO_SQUARES, materials(&["web", "skin"]), &BTreeMap::new()).unwrap_err();
        assert_eq!(e.info().field.as_deref(), Some("line 42"));
        assert!(e.info().message.contains("physical group 7"), "{e}");
    }

    #[test]
    fn quadratic_elements_v41_and_v40() {
        // One quad8 (type 16) and one tri6 (type 9) sharing the edge x = 1, no physical groups and one
        // material; the tri6 is listed clockwise with its mid-nodes in Gmsh's edge order.
        let v41 = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 11 1 11\n2 1 0 11\n\
            1\n2\n3\n4\n5\n6\n7\n8\n9\n10\n11\n\
            0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0 0\n1 0.5 0\n0.5 1 0\n0 0.5 0\n2 0 0\n1.5 0 0\n1.5 0.5 0\n\
            $EndNodes\n$Elements\n2 2 1 2\n2 1 16 1\n1 1 2 3 4 5 6 7 8\n2 1 9 1\n2 2 3 9 6 11 10\n\
            $EndElements\n";
        let m = parse_msh(v41, materials(&["steel"]), &BTreeMap::new()).unwrap();
        assert_eq!(m.elements[0].nodes, (0..8).collect::<Vec<_>>());
        // Clockwise tri 2,3,9 (mids 6: 2-3, 11: 3-9, 10: 9-2) becomes 2,9,3 with mids 10, 11, 6.
        assert_eq!(m.elements[1].nodes, vec![1, 8, 2, 9, 10, 5]);
        let area: f64 = m
            .elements
            .iter()
            .map(|e| signed_area(&m.nodes, &e.nodes))
            .sum();
        // Closed form: unit square + right triangle of legs 1 and 1 = 1.5.
        assert!((area - 1.5).abs() < 1e-15);

        let v40 = "$MeshFormat\n4 0 8\n$EndMeshFormat\n$Nodes\n1 4\n1 2 0 4\n\
            1 0 0 0\n2 2 0 0\n3 2 1 0\n4 0 1 0\n$EndNodes\n$Elements\n1 1\n1 2 3 1\n1 1 2 3 4\n\
            $EndElements\n";
        let m = parse_msh(v40, materials(&["steel"]), &BTreeMap::new()).unwrap();
        assert!((signed_area(&m.nodes, &m.elements[0].nodes) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn bicubic_quadrangles_type_36() {
        // Two 3x3 squares side by side ([0,3]x[0,3], [3,6]x[0,3]) as Gmsh 16-node quadrangles on the
        // integer lattice x, y = 0..6, 0..3 (tag 1 + 7y + x). Element 1 is counter-clockwise in Gmsh's
        // type-36 order (corners, edge k's two nodes from corner k towards k+1, interior nodes from the
        // one nearest corner 0); element 2 lists the same kind of order clockwise, starting at (3,0).
        let mut text =
            String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 28 1 28\n2 1 0 28\n");
        for tag in 1..=28 {
            text += &format!("{tag}\n");
        }
        for y in 0..4 {
            for x in 0..7 {
                text += &format!("{x} {y} 0\n");
            }
        }
        text += "$EndNodes\n$Elements\n1 2 1 2\n2 1 36 2\n\
                 1 1 4 25 22 2 3 11 18 24 23 15 8 9 10 17 16\n\
                 2 4 25 28 7 11 18 26 27 21 14 6 5 12 19 20 13\n$EndElements\n";
        let m = parse_msh(&text, materials(&["steel"]), &BTreeMap::new()).unwrap();
        assert_eq!(m.nodes.len(), 28);
        assert_eq!(m.nodes[24], [3.0, 3.0]);
        let zero_based = |tags: &[usize]| tags.iter().map(|t| t - 1).collect::<Vec<_>>();
        assert_eq!(
            m.elements[0].nodes,
            zero_based(&[1, 4, 25, 22, 2, 3, 11, 18, 24, 23, 15, 8, 9, 10, 17, 16])
        );
        // Element 2 turned counter-clockwise, written out by hand in the type-36 order from (3,0):
        // corners (3,0) (6,0) (6,3) (3,3); edges (4,0) (5,0) | (6,1) (6,2) | (5,3) (4,3) | (3,2) (3,1);
        // interior (4,1) (5,1) (5,2) (4,2).
        assert_eq!(
            m.elements[1].nodes,
            zero_based(&[4, 7, 28, 25, 5, 6, 14, 21, 27, 26, 18, 11, 12, 13, 20, 19])
        );
        // Closed forms of the 6 x 3 rectangle [0,6]x[0,3] (E = 1e9, ρ = 1000 of `materials`): A = 18,
        // EA, the bending stiffnesses about the coordinate origin (the stiffness reference point)
        // E∫x3² dA = E·6·3³/3 = 54E and E∫x2² dA = E·3·6³/3 = 216E, mass ρA; the bicubic elements
        // integrate these polynomial fields exactly, so only round-off (1e-9) separates them.
        let p = crate::analyze(&m, &shared::api::SectionOptions::default())
            .unwrap()
            .properties;
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        let e = 1e9;
        assert!(rel(p.area, 18.0) < 1e-12);
        assert!(rel(p.timoshenko_stiffness[0][0], e * 18.0) < 1e-9);
        assert!(rel(p.classical_stiffness[2][2], 54.0 * e) < 1e-9);
        assert!(rel(p.classical_stiffness[3][3], 216.0 * e) < 1e-9);
        assert!(rel(p.mass_per_length, 1000.0 * 18.0) < 1e-12);
        assert_eq!(p.mesh_stats.element_types.get("quad16"), Some(&2));
    }

    #[test]
    fn cubic_triangles_type_21() {
        // The square [0,3]² on the integer lattice (tag 1 + 4y + x) as two Gmsh 10-node triangles
        // (type 21: corners, edge k's two nodes from corner k towards k+1, the centroid): element 1
        // counter-clockwise (0,0) (3,0) (3,3); element 2 clockwise (0,0) (0,3) (3,3).
        let mut text =
            String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 16 1 16\n2 1 0 16\n");
        for tag in 1..=16 {
            text += &format!("{tag}\n");
        }
        for y in 0..4 {
            for x in 0..4 {
                text += &format!("{x} {y} 0\n");
            }
        }
        text += "$EndNodes\n$Elements\n1 2 1 2\n2 1 21 2\n\
                 1 1 4 16 2 3 8 12 11 6 7\n\
                 2 1 13 16 5 9 14 15 11 6 10\n$EndElements\n";
        let m = parse_msh(&text, materials(&["steel"]), &BTreeMap::new()).unwrap();
        assert_eq!(m.nodes.len(), 16);
        let zero_based = |tags: &[usize]| tags.iter().map(|t| t - 1).collect::<Vec<_>>();
        assert_eq!(
            m.elements[0].nodes,
            zero_based(&[1, 4, 16, 2, 3, 8, 12, 11, 6, 7])
        );
        // Element 2 turned counter-clockwise by hand: corners (0,0) (3,3) (0,3); edges (1,1) (2,2) |
        // (2,3) (1,3) | (0,2) (0,1); centroid (1,2).
        assert_eq!(
            m.elements[1].nodes,
            zero_based(&[1, 16, 13, 6, 11, 15, 14, 9, 5, 10])
        );
        // Closed forms of the 3 x 3 square about the origin: A = 9, EA, E∫x3² dA = E∫x2² dA = 27E,
        // mass ρA; the cubic space holds the quadratic Poisson warping, so only round-off remains.
        let p = crate::analyze(&m, &shared::api::SectionOptions::default())
            .unwrap()
            .properties;
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        let e = 1e9;
        assert!(rel(p.area, 9.0) < 1e-12);
        assert!(rel(p.timoshenko_stiffness[0][0], e * 9.0) < 1e-9);
        assert!(rel(p.classical_stiffness[2][2], 27.0 * e) < 1e-9);
        assert!(rel(p.classical_stiffness[3][3], 27.0 * e) < 1e-9);
        assert!(rel(p.mass_per_length, 1000.0 * 9.0) < 1e-12);
        assert_eq!(p.mesh_stats.element_types.get("tri10"), Some(&2));
    }

    #[test]
    fn malformed_files_name_the_line() {
        let mats = || materials(&["steel"]);
        let none = BTreeMap::new();
        let line_of = |text: &str| {
            let e = parse_msh(text, mats(), &none).unwrap_err();
            (
                e.info().field.clone().unwrap_or_default(),
                e.info().message.clone(),
            )
        };
        let head = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
        let (l, msg) = line_of("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
        assert_eq!(l, "line 2");
        assert!(msg.contains("2.2"), "{msg}");
        let (l, _) = line_of("hello\n");
        assert_eq!(l, "line 1");
        // Coordinate not a number on line 8.
        let (l, msg) = line_of(&format!(
            "{head}$Nodes\n1 1 1 1\n2 1 0 1\n1\n0 zero 0\n$EndNodes\n"
        ));
        assert_eq!(l, "line 8", "{msg}");
        assert!(msg.contains("coordinate y"), "{msg}");
        // Missing $EndNodes (file ends).
        let (l, msg) = line_of(&format!("{head}$Nodes\n1 1 1 1\n2 1 0 1\n1\n0 0 0\n"));
        assert!(msg.contains("$EndNodes"), "{l}: {msg}");
        // Element with a wrong node count, and with an unknown node tag.
        let nodes = "$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n0 1 0\n$EndNodes\n";
        let (l, msg) = line_of(&format!(
            "{head}{nodes}$Elements\n1 1 1 1\n2 1 2 1\n1 1 2\n$EndElements\n"
        ));
        assert_eq!(l, "line 17", "{msg}");
        assert!(msg.contains("needs 3 node tags"), "{msg}");
        let (l, msg) = line_of(&format!(
            "{head}{nodes}$Elements\n1 1 1 1\n2 1 2 1\n1 1 2 7\n$EndElements\n"
        ));
        assert_eq!(l, "line 17");
        assert!(msg.contains("node tag 7"), "{msg}");
        // Unsupported 2-D type (20 = the 9-node incomplete cubic triangle) and 3-D elements.
        let (l, msg) = line_of(&format!(
            "{head}{nodes}$Elements\n1 1 1 1\n2 1 20 1\n1 1 2 3 1 1 1 1 1 1\n$EndElements\n"
        ));
        assert_eq!(l, "line 16");
        assert!(msg.contains("type 20"), "{msg}");
        let (l, _) = line_of(&format!(
            "{head}{nodes}$Elements\n1 1 1 1\n3 1 4 1\n1 1 2 3 1\n$EndElements\n"
        ));
        assert_eq!(l, "line 16");
        // Node off the z = 0 plane.
        let (l, msg) = line_of(&format!(
            "{head}$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0.5\n0 1 0\n$EndNodes\n\
             $Elements\n1 1 1 1\n2 1 2 1\n1 1 2 3\n$EndElements\n"
        ));
        assert_eq!(l, "line 11");
        assert!(msg.contains("z = 0"), "{msg}");
        // No section elements at all.
        let (_, msg) = line_of(&format!(
            "{head}{nodes}$Elements\n1 1 1 1\n1 1 1 1\n1 1 2\n$EndElements\n"
        ));
        assert!(msg.contains("no 2-D elements"), "{msg}");
    }

    #[test]
    fn group_assignment_syntax() {
        let a: GroupAssignment = "cfrp,theta1=90,theta3=-45".parse().unwrap();
        assert_eq!(
            a,
            GroupAssignment {
                material: "cfrp".into(),
                theta1_deg: 90.0,
                theta3_deg: -45.0
            }
        );
        assert!("".parse::<GroupAssignment>().is_err());
        assert!("cfrp,theta2=3".parse::<GroupAssignment>().is_err());
        assert!("cfrp,theta3=abc".parse::<GroupAssignment>().is_err());
    }
}

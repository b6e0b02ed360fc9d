//! Structured lattice builder shared by the generators.
//!
//! Cells `(i, j)` span `[u_i, u_{i+1}] x [v_j, v_{j+1}]` in parametric coordinates; `map` sends `(u, v)` to
//! `(x2, x3)`. Quadratic elements use the "fine" lattice with the parametric midpoints added (fine index
//! `I = 2i (+1)`), cubic (Q16) elements the one with the parametric thirds added (`I = 3i (+1, +2)`), so
//! edge nodes of curved maps lie on the curve. With `periodic_u` the last `u`
//! breakpoint is the first one (closed tube): fine index `I` is taken modulo `p·nu` (`p` the edge order).
use super::{reverse_orientation, signed_area, Diagonal, ElementKind};
use shared::{Element, Material, Mesh};
use std::collections::BTreeMap;

/// What fills one cell: `None` is a hole.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CellFill {
    pub material: String,
    pub theta1_deg: f64,
    pub theta3_deg: f64,
}

pub(crate) struct Lattice<'a> {
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub periodic_u: bool,
    pub kind: ElementKind,
    pub diagonal: Diagonal,
    pub map: &'a dyn Fn(f64, f64) -> [f64; 2],
    pub fill: &'a dyn Fn(usize, usize) -> Option<CellFill>,
}

impl Lattice<'_> {
    pub fn build(&self, materials: BTreeMap<String, Material>) -> Mesh {
        let p = self.kind.edge_order();
        let nu = self.u.len() - 1;
        let nv = self.v.len() - 1;
        let fine_u = p * nu + if self.periodic_u { 0 } else { 1 };
        let fine_v = p * nv + 1;
        let wrap = |i: usize| if self.periodic_u { i % (p * nu) } else { i };
        let lin = |i: usize, j: usize| j * fine_u + wrap(i);
        let coord = |breaks: &[f64], fi: usize| {
            let (k, r) = (fi / p, fi % p);
            if r == 0 {
                breaks[k]
            } else if 2 * r == p {
                0.5 * (breaks[k] + breaks[k + 1])
            } else {
                let t = r as f64 / p as f64;
                (1.0 - t) * breaks[k] + t * breaks[k + 1]
            }
        };

        // Elements as lists of fine-lattice points, before node numbering.
        let mut raw: Vec<(Vec<(usize, usize)>, CellFill)> = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let Some(fill) = (self.fill)(i, j) else {
                    continue;
                };
                let (i0, j0) = (p * i, p * j);
                let c = [(i0, j0), (i0 + p, j0), (i0 + p, j0 + p), (i0, j0 + p)];
                let mid = |a: (usize, usize), b: (usize, usize)| ((a.0 + b.0) / 2, (a.1 + b.1) / 2);
                let with_mids = |corners: &[(usize, usize)]| {
                    let mut pts = corners.to_vec();
                    if p == 2 {
                        let n = corners.len();
                        for k in 0..n {
                            pts.push(mid(corners[k], corners[(k + 1) % n]));
                        }
                    }
                    pts
                };
                match self.kind {
                    ElementKind::Quad4 | ElementKind::Quad8 => {
                        raw.push((with_mids(&c), fill));
                    }
                    ElementKind::Quad9 => {
                        let mut pts = with_mids(&c);
                        pts.push((i0 + 1, j0 + 1));
                        raw.push((pts, fill));
                    }
                    ElementKind::Quad16 => {
                        // Gmsh type-36 order: corners, edge k's nodes at 1/3 and 2/3 from corner k
                        // to corner k + 1, then the interior points counter-clockwise from corner 0's.
                        let mut pts = c.to_vec();
                        for k in 0..4 {
                            let (a, b) = (c[k], c[(k + 1) % 4]);
                            for t in 1..3 {
                                let at = |x: usize, y: usize| (x * (3 - t) + y * t) / 3;
                                pts.push((at(a.0, b.0), at(a.1, b.1)));
                            }
                        }
                        pts.extend([
                            (i0 + 1, j0 + 1),
                            (i0 + 2, j0 + 1),
                            (i0 + 2, j0 + 2),
                            (i0 + 1, j0 + 2),
                        ]);
                        raw.push((pts, fill));
                    }
                    ElementKind::Tri3 | ElementKind::Tri6 | ElementKind::Tri10 => {
                        let (t1, t2) = match self.diagonal {
                            Diagonal::Right => ([c[0], c[1], c[2]], [c[0], c[2], c[3]]),
                            Diagonal::Left => ([c[0], c[1], c[3]], [c[1], c[2], c[3]]),
                        };
                        // Tri10 (Gmsh type 21): edge nodes at 1/3 and 2/3 from corner k to k + 1,
                        // then the centroid; on the cubic lattice they are all lattice points.
                        let cubic = |t: [(usize, usize); 3]| {
                            let mut pts = t.to_vec();
                            for k in 0..3 {
                                let (a, b) = (t[k], t[(k + 1) % 3]);
                                for s in 1..3 {
                                    let at = |x: usize, y: usize| (x * (3 - s) + y * s) / 3;
                                    pts.push((at(a.0, b.0), at(a.1, b.1)));
                                }
                            }
                            pts.push((
                                (t[0].0 + t[1].0 + t[2].0) / 3,
                                (t[0].1 + t[1].1 + t[2].1) / 3,
                            ));
                            pts
                        };
                        let make = |t: [(usize, usize); 3]| {
                            if p == 3 {
                                cubic(t)
                            } else {
                                with_mids(&t)
                            }
                        };
                        raw.push((make(t1), fill.clone()));
                        raw.push((make(t2), fill));
                    }
                }
            }
        }

        // Number the used lattice points row by row, so that the node order is the lattice order.
        let mut used = vec![false; fine_u * fine_v];
        for (pts, _) in &raw {
            for &(i, j) in pts {
                used[lin(i, j)] = true;
            }
        }
        let mut index = vec![usize::MAX; fine_u * fine_v];
        let mut nodes = Vec::new();
        for j in 0..fine_v {
            for i in 0..fine_u {
                let k = lin(i, j);
                if used[k] {
                    index[k] = nodes.len();
                    nodes.push((self.map)(coord(&self.u, i), coord(&self.v, j)));
                }
            }
        }

        let elements = raw
            .into_iter()
            .map(|(pts, fill)| {
                let mut ids: Vec<usize> = pts.iter().map(|&(i, j)| index[lin(i, j)]).collect();
                // The map may reverse orientation (the tube's (φ, r) → (x2, x3) does): fix it here.
                if signed_area(&nodes, &ids) < 0.0 {
                    reverse_orientation(&mut ids);
                }
                Element {
                    nodes: ids,
                    material: fill.material,
                    theta1_deg: fill.theta1_deg,
                    theta3_deg: fill.theta3_deg,
                }
            })
            .collect();
        Mesh {
            nodes,
            elements,
            materials,
            initial_curvature: None,
        }
    }
}

/// `n` equal intervals from `a` to `b` (n + 1 breakpoints, both ends exact).
pub(crate) fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|k| {
            if k == n {
                b
            } else {
                a + (b - a) * k as f64 / n as f64
            }
        })
        .collect()
}

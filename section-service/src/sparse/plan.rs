//! The symbolic plan of the factorization of the pinned warping operator `Ē`: the pins that remove the null
//! modes of `E`, the free-dof order, the pattern of `Ē` with the source of each entry in `E`, and faer's
//! symbolic analysis. Value-free, so `analysis` builds it while `E` is being assembled.
use super::cholesky::{symbolic_cholesky, CholeskyBlock};
use crate::assembly::{sorted_pattern, WarpingView};
use crate::error::SectionError;
use faer::sparse::linalg::cholesky::SymbolicCholesky;
use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use std::sync::Arc;

/// Pins that remove the null modes of `E`: all components of node `a0` (node 0) and the in-plane
/// component, at the node farthest from `a0`, that the in-plane rotation moves most.
fn choose_pins(nodes: &[[f64; 2]]) -> [usize; 4] {
    let nn = nodes.len();
    let x = |a: usize| nodes[a];
    let p0 = x(0);
    let (mut a1, mut d1) = (0, -1.0);
    for a in 1..nn {
        let p = x(a);
        let d = (p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2);
        if d > d1 {
            a1 = a;
            d1 = d;
        }
    }
    let p1 = x(a1);
    // rotation θ moves a1 relative to a0 by θ(−dy, dx): pin the larger component
    let comp = if (p1[0] - p0[0]).abs() >= (p1[1] - p0[1]).abs() {
        2
    } else {
        1
    };
    [0, 1, 2, 3 * a1 + comp]
}

/// `true` when `w1` couples to `(w2, w3)` nowhere: every entry of `E` between the two is an exact zero
/// (isotropic and orthotropic elements). `E` is exactly symmetric (`assembly`), so the `w1` columns
/// suffice.
pub(crate) fn is_decoupled(m: &WarpingView) -> bool {
    let nn = m.e.nrows() / 3;
    let ecp = m.e.symbolic().col_ptr();
    let ev = m.e.val();
    (0..nn).all(|b| {
        ev[ecp[3 * b]..ecp[3 * b + 1]]
            .chunks_exact(3)
            .all(|v| v[1] == 0.0 && v[2] == 0.0)
    })
}

/// Everything about the factorization of the pinned warping operator `Ē` that does not depend on the
/// values of `E`: pins, the fill-reducing dof order, the pattern of `Ē` (upper triangle, in that order)
/// with the position in `E`'s values of each of its entries, and faer's symbolic analysis. It depends on
/// the mesh topology, the node coordinates (pins) and on whether `w1` couples to `(w2, w3)` at all, so
/// `analysis` builds it on the second thread while `E` is assembled.
///
/// Order: nodes in the node-AMD order ([`super::node_amd`]), each node's free dofs together (every dof graph
/// of the warping operator, coupled or split into w1 and (w2, w3), has the node graph's topology, so the
/// node order is as good for it). For a decoupled operator `Ē` is block diagonal: all w1 dofs first,
/// then all (w2, w3), each in the node order, so that each keeps its supernodes (interleaving them
/// would cut every supernode into 1- and 2-column pieces); the zero coupling blocks are left out and each
/// diagonal block gets its own pattern and symbolic analysis ([`PlanBlock`]), so that each is factored
/// and solved on its own. Without a node order (AMD failed) faer's own AMD on the dof graph is used
/// (per block).
pub struct FactorPlan {
    pub(crate) pinned: [usize; 4],
    /// Position of each dof among the free dofs in the factor's order (`usize::MAX` for pinned ones).
    pub(crate) free_index: Vec<usize>,
    /// The dof at each free position (the inverse of `free_index` on the free dofs).
    pub(crate) dof_of: Vec<usize>,
    decoupled: bool,
    /// The diagonal blocks of `Ē` in free order: one, or two (`w1`, `(w2, w3)`) when decoupled.
    pub(crate) blocks: Vec<PlanBlock>,
    /// Index into `E`'s values of each entry of `Ē`: block by block, each block's entries in the
    /// order of its pattern.
    pub(crate) source: Vec<usize>,
    /// Try the quadratic in-plane field for the `(w2, w3)` block's classical response before factoring
    /// it: the in-plane strains `[ε22, ε33, γ23]` per unit axial strain that leave the section free of
    /// in-plane stress (`inplane_quadratic`; [`FactorPlan::deferring_inplane`]).
    pub(crate) inplane_quadratic: Option<[f64; 3]>,
}

/// One diagonal block of `Ē`: free positions `start..start + ebar.ncols()`.
pub struct PlanBlock {
    pub(crate) start: usize,
    /// The block's upper triangle, indices relative to `start`.
    pub(crate) ebar: SymbolicSparseColMat<usize>,
    /// faer's symbolic analysis of `ebar`; `None` where the plan leaves it to the first factorization
    /// of the block ([`FactorPlan::deferring_inplane`]).
    pub(crate) symbolic: Option<Arc<SymbolicCholesky<usize>>>,
    /// Whether `ebar` is in the plan's own (node) order, or left to faer's AMD.
    prepermuted: bool,
}

impl PlanBlock {
    /// The block as a [`CholeskyBlock`] whose factorization waits for its first use, with the values
    /// `values` of its upper triangle.
    pub(crate) fn into_deferred(self, values: Vec<f64>) -> CholeskyBlock {
        CholeskyBlock::deferred(
            self.start,
            self.symbolic,
            self.ebar,
            values,
            self.prepermuted,
        )
    }

    /// The block's symbolic analysis, made now if the plan deferred it.
    pub(crate) fn symbolic(&self) -> Result<Arc<SymbolicCholesky<usize>>, SectionError> {
        match &self.symbolic {
            Some(s) => Ok(s.clone()),
            None => block_symbolic(&self.ebar, self.prepermuted),
        }
    }
}

/// faer's symbolic analysis of a block's upper triangle `ebar`.
pub(crate) fn block_symbolic(
    ebar: &SymbolicSparseColMat<usize>,
    prepermuted: bool,
) -> Result<Arc<SymbolicCholesky<usize>>, SectionError> {
    symbolic_cholesky(ebar.as_ref(), prepermuted)
        .map(Arc::new)
        .map_err(|e| {
            SectionError::input(
                "singular_system",
                "elements",
                format!("symbolic analysis: {e:?}"),
            )
        })
}

impl FactorPlan {
    /// The plan for the warping operator on the shared node-block `pattern` (`assembly`) with node
    /// graph `graph` (the node adjacency of `pattern`), node coordinates `nodes`, node order `order`
    /// (`None`: faer orders the dofs), and `decoupled` when every `w1`–`(w2, w3)` entry of `E` is zero.
    pub fn new(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        graph: SymbolicSparseColMatRef<'_, usize>,
        nodes: &[[f64; 2]],
        order: Option<Vec<usize>>,
        decoupled: bool,
    ) -> Result<Self, SectionError> {
        Self::deferring_inplane(pattern, graph, nodes, order, decoupled, None)
    }

    /// [`FactorPlan::new`]; with `inplane_quadratic` (for a decoupled operator: the in-plane strains per
    /// unit axial strain of a one-material section), the `(w2, w3)` block's classical response is to be
    /// tried with the quadratic in-plane field before that block is factored (`inplane_quadratic`), and
    /// its symbolic analysis is left to its first factorization, which that response may spare the
    /// analysis altogether.
    pub fn deferring_inplane(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        graph: SymbolicSparseColMatRef<'_, usize>,
        nodes: &[[f64; 2]],
        order: Option<Vec<usize>>,
        decoupled: bool,
        inplane_quadratic: Option<[f64; 3]>,
    ) -> Result<Self, SectionError> {
        let inplane_quadratic = inplane_quadratic.filter(|_| decoupled);
        let n = pattern.nrows();
        let nn = n / 3;
        let nf = n - 4;
        let pinned = choose_pins(nodes);
        let gcp = graph.col_ptr();
        let gri = graph.row_idx();
        let prepermuted = order.is_some();
        let perm = order.unwrap_or_else(|| (0..nn).collect());
        let groups: &[&[usize]] = if decoupled {
            &[&[0], &[1, 2]]
        } else {
            &[&[0, 1, 2]]
        };
        let mut free_index = vec![usize::MAX; n];
        let mut dof_of = Vec::with_capacity(nf);
        // free position where each group (block) starts, and the end
        let mut starts = Vec::with_capacity(groups.len() + 1);
        for comps in groups {
            starts.push(dof_of.len());
            for &node in &perm {
                for &c in comps.iter() {
                    let j = 3 * node + c;
                    if !pinned.contains(&j) {
                        free_index[j] = dof_of.len();
                        dof_of.push(j);
                    }
                }
            }
        }
        starts.push(nf);
        // Each node's neighbours (their positions `k` in the pattern) sorted by their place in the node
        // order: walking a column's neighbours in that order, group by group, visits the rows of `Ē` in
        // increasing order, so `Ē` is built sorted without a per-column sort.
        let mut node_pos = vec![0usize; nn];
        for (p, &node) in perm.iter().enumerate() {
            node_pos[node] = p;
        }
        let mut sorted_k: Vec<u32> = Vec::with_capacity(gri.len());
        for b in 0..nn {
            let first = sorted_k.len();
            sorted_k.extend(0..(gcp[b + 1] - gcp[b]) as u32);
            let nb = &gri[gcp[b]..gcp[b + 1]];
            sorted_k[first..].sort_unstable_by_key(|&k| node_pos[nb[k as usize]]);
        }
        let ecp = pattern.col_ptr();
        // entries of the coupled upper triangle (a decoupled one has 5/9 of them)
        let cap = pattern.row_idx().len() / 2 + n;
        let mut source = Vec::with_capacity(if decoupled { cap / 9 * 5 + n } else { cap });
        let mut blocks = Vec::with_capacity(groups.len());
        for w in starts.windows(2) {
            let (start, end) = (w[0], w[1]);
            let mut col_ptr = Vec::with_capacity(end - start + 1);
            let mut row_idx = Vec::with_capacity(cap * (end - start) / nf.max(1));
            col_ptr.push(0);
            for (fj, &j) in dof_of.iter().enumerate().take(end).skip(start) {
                let b = j / 3;
                let nb = &gri[gcp[b]..gcp[b + 1]];
                let ks = &sorted_k[gcp[b]..gcp[b + 1]];
                // a decoupled column only meets rows of its own group, i.e. of its own block
                let comps: &[usize] = match (decoupled, j % 3) {
                    (false, _) => &[0, 1, 2],
                    (true, 0) => &[0],
                    (true, _) => &[1, 2],
                };
                for &k in ks {
                    let a = nb[k as usize];
                    let mut past = false;
                    for &c in comps {
                        let fi = free_index[3 * a + c];
                        if fi == usize::MAX {
                            continue;
                        }
                        if fi > fj {
                            past = true;
                            break;
                        }
                        debug_assert!(fi >= start);
                        row_idx.push(fi - start);
                        source.push(ecp[j] + 3 * k as usize + c);
                    }
                    if past {
                        // the rows only grow from here on: the upper triangle of this column is done
                        break;
                    }
                }
                col_ptr.push(row_idx.len());
            }
            let m = end - start;
            // rows visited in increasing free position (the neighbours in node order, each node's
            // components in order), each once, all in `start..=fj`
            let ebar = sorted_pattern(m, m, col_ptr, row_idx);
            // the `(w2, w3)` block (the second) of a plan that tries the quadratic fields
            let symbolic = if inplane_quadratic.is_some() && !blocks.is_empty() {
                None
            } else {
                Some(block_symbolic(&ebar, prepermuted)?)
            };
            blocks.push(PlanBlock {
                start,
                ebar,
                symbolic,
                prepermuted,
            });
        }
        Ok(FactorPlan {
            pinned,
            free_index,
            dof_of,
            decoupled,
            blocks,
            source,
            inplane_quadratic,
        })
    }

    /// faer's symbolic analyses of the diagonal blocks, in order (those the plan made).
    pub fn symbolics(&self) -> impl Iterator<Item = &Arc<SymbolicCholesky<usize>>> {
        self.blocks.iter().filter_map(|b| b.symbolic.as_ref())
    }

    /// Whether the plan can factor `m`: a plan that splits the factor into `w1` and `(w2, w3)` parts
    /// needs every coupling entry of `E` to be zero.
    pub fn fits(&self, m: &WarpingView) -> bool {
        !self.decoupled || is_decoupled(m)
    }
}

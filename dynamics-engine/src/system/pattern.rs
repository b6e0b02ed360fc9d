//! The sparsity pattern of one model and scheme, fixed for the whole run.
//!
//! Unknown vector: per node `mode.node_dofs()` entries (Static/EPS `[Δx, r]`; EDS
//! `[Δx^ij, r^ij, Δx^jf, r^jf]`, r spatial Cayley increments), then per joint `levels × rows` scaled
//! multipliers (EDS: μ of level j, then λ of level f). Residual rows in the same order. Every element,
//! node and joint contributes one dense block over its local dofs; `pos_*` map each block entry
//! (row-major) to its slot in the CSC values.
use faer::sparse::{Pair, SymbolicSparseColMat};

use crate::model::{DynError, Model};
use crate::state::Scheme;

/// Sparsity pattern and the local dof lists of every block.
pub(crate) struct Pattern {
    pub n: usize,
    pub n_node: usize,
    pub joint_off: Vec<usize>,
    /// Offset of each joint's E_t rows in the E_t vector, and its length.
    pub et_off: Vec<usize>,
    pub n_et: usize,
    pub symbolic: SymbolicSparseColMat<usize>,
    pub pos_elem: Vec<Vec<usize>>,
    pub pos_node: Vec<Vec<usize>>,
    pub pos_joint: Vec<Vec<usize>>,
    /// Local dof lists: element nodes; joint `[a (if any), b, multipliers]`.
    pub dofs_elem: Vec<Vec<usize>>,
    pub dofs_joint: Vec<Vec<usize>>,
}

fn node_dof_list(node: usize, nd: usize) -> impl Iterator<Item = usize> {
    (0..nd).map(move |i| node * nd + i)
}

/// Pushes the dense block `dofs × dofs` and returns its range in `pairs`.
fn push_block(pairs: &mut Vec<Pair<usize, usize>>, dofs: &[usize]) -> std::ops::Range<usize> {
    let start = pairs.len();
    for &r in dofs {
        for &c in dofs {
            pairs.push(Pair { row: r, col: c });
        }
    }
    start..pairs.len()
}

impl Pattern {
    pub(crate) fn new(model: &Model, mode: Scheme) -> Result<Self, DynError> {
        let nd = mode.node_dofs();
        let lv = mode.levels();
        let n_node = model.nodes.len() * nd;
        let mut joint_off = Vec::with_capacity(model.joints.len());
        let mut off = n_node;
        for j in &model.joints {
            joint_off.push(off);
            off += lv * j.n_rows();
        }
        let n = off;
        let mut pairs: Vec<Pair<usize, usize>> = Vec::new();
        let mut blocks_elem = Vec::new();
        let mut dofs_elem = Vec::new();
        for e in &model.elements {
            let dofs: Vec<usize> = e.nodes.iter().flat_map(|&k| node_dof_list(k, nd)).collect();
            blocks_elem.push(push_block(&mut pairs, &dofs));
            dofs_elem.push(dofs);
        }
        let mut blocks_node = Vec::new();
        for k in 0..model.nodes.len() {
            let dofs: Vec<usize> = node_dof_list(k, nd).collect();
            blocks_node.push(push_block(&mut pairs, &dofs));
        }
        let mut blocks_joint = Vec::new();
        let mut dofs_joint = Vec::new();
        for (ji, j) in model.joints.iter().enumerate() {
            let mut dofs: Vec<usize> = Vec::new();
            if let Some(a) = j.a {
                dofs.extend(node_dof_list(a, nd));
            }
            dofs.extend(node_dof_list(j.b, nd));
            dofs.extend(joint_off[ji]..joint_off[ji] + lv * j.n_rows());
            blocks_joint.push(push_block(&mut pairs, &dofs));
            dofs_joint.push(dofs);
        }
        let (symbolic, _) = SymbolicSparseColMat::<usize>::try_new_from_indices(n, n, &pairs)
            .map_err(|e| DynError::input("model", format!("sparsity pattern: {e:?}")))?;
        let col_ptr = symbolic.col_ptr().to_vec();
        let row_idx = symbolic.row_idx().to_vec();
        let find = |p: &Pair<usize, usize>| -> usize {
            let s = &row_idx[col_ptr[p.col]..col_ptr[p.col + 1]];
            col_ptr[p.col] + s.binary_search(&p.row).expect("pattern entry")
        };
        let pos_of = |r: &std::ops::Range<usize>| -> Vec<usize> {
            pairs[r.clone()].iter().map(find).collect()
        };
        let pos_elem: Vec<Vec<usize>> = blocks_elem.iter().map(pos_of).collect();
        let pos_node: Vec<Vec<usize>> = blocks_node.iter().map(pos_of).collect();
        let pos_joint: Vec<Vec<usize>> = blocks_joint.iter().map(pos_of).collect();
        let mut et_off = Vec::with_capacity(model.joints.len());
        let mut n_et = 0;
        for j in &model.joints {
            et_off.push(n_et);
            n_et += lv * j.n_rows();
        }
        Ok(Pattern {
            n,
            n_node,
            joint_off,
            et_off,
            n_et,
            symbolic,
            pos_elem,
            pos_node,
            pos_joint,
            dofs_elem,
            dofs_joint,
        })
    }

    /// Number of stored entries.
    pub(crate) fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }
}

//! Fill-reducing orderings of the warping operator: the node graph of the shared node-block pattern
//! (`assembly`) and AMD on it (one vertex per node instead of three per dof).
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;
use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};

/// The node graph of the shared pattern: column `3b` of `E` lists each neighbour node `a` of node `b`
/// as the three rows `3a, 3a + 1, 3a + 2` (`assembly`), so neighbour `k` of `b` is row
/// `row_idx[col_ptr[3b] + 3k] / 3` and its entries in column `3b + c` start at `col_ptr[3b + c] + 3k`.
pub(crate) fn node_graph(
    pattern: SymbolicSparseColMatRef<'_, usize>,
) -> SymbolicSparseColMat<usize> {
    let nn = pattern.nrows() / 3;
    let ecp = pattern.col_ptr();
    let eri = pattern.row_idx();
    let mut col_ptr = Vec::with_capacity(nn + 1);
    let mut row_idx = Vec::with_capacity(eri.len() / 9 + 1);
    col_ptr.push(0);
    for b in 0..nn {
        row_idx.extend(
            eri[ecp[3 * b]..ecp[3 * b + 1]]
                .iter()
                .step_by(3)
                .map(|&r| r / 3),
        );
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(nn, nn, col_ptr, None, row_idx)
}

/// A fill-reducing node order for the factorization of the warping operator: AMD on the NODE graph of
/// its shared node-block pattern ([`node_graph`]; one vertex per node instead of three per node: the
/// analysis is ~9x smaller). Depends on the pattern only, not on the values. `None` if AMD fails.
pub fn node_amd(graph: SymbolicSparseColMatRef<'_, usize>) -> Option<Vec<usize>> {
    let nn = graph.ncols();
    let nnz = graph.row_idx().len();
    let (mut perm, mut perm_inv) = (vec![0usize; nn], vec![0usize; nn]);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(nn, nnz)).ok()?;
    amd::order(
        &mut perm,
        &mut perm_inv,
        graph,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .ok()?;
    Some(perm)
}

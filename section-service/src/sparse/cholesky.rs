//! The numeric sparse Cholesky factor `Ē = L Lᵀ` of an SPD matrix (faer's supernodal factorization) and its
//! multi-column solve, and the factor of a block-diagonal `Ē` as one such factor per diagonal block
//! ([`BlockCholesky`]).
use crate::assembly::sorted_pattern;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
#[cfg(test)]
use faer::sparse::SparseColMat;
use faer::sparse::{FaerError, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::{c64, Conj, Mat, Par, Side};
use std::sync::{Arc, OnceLock};

/// Sparse Cholesky `Ē = L Lᵀ` (in the plan's order) on faer's symbolic analysis, shared behind an `Arc`
/// with the plan that made it.
///
/// The supernodal variant (dense blocks, BLAS-3 updates and multi-column solves) is used at every size
/// (see `supernodal_threshold`).
#[derive(Debug, Clone)]
pub struct PinnedCholesky {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
}

/// Always the supernodal factorization: measured on the seed square (Q8, `section-service bench`, CPU
/// time per analysis), it beats the simplicial one at every size: 2.46–2.54 vs
/// 2.64–2.77 ms for the whole analysis of the 100-element mesh, 54–57 vs 91–97 ms at 1600 elements.
fn supernodal_threshold() -> SupernodalThreshold {
    SupernodalThreshold::FORCE_SUPERNODAL
}

/// faer's symbolic (supernodal) analysis of the UPPER triangle `pattern`: in the given order when
/// `prepermuted`, else with faer's AMD ordering.
pub(crate) fn symbolic_cholesky(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    prepermuted: bool,
) -> Result<SymbolicCholesky<usize>, FaerError> {
    let ord = if prepermuted {
        SymmetricOrdering::Identity
    } else {
        SymmetricOrdering::Amd
    };
    factorize_symbolic_cholesky(
        pattern,
        Side::Upper,
        ord,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: supernodal_threshold(),
            ..Default::default()
        },
    )
}

/// faer's threads only pay off on big factors: below `PARALLEL_DOFS` unknowns one section is sequential
/// (parallelism lives over sections, strain batches and requests); above, faer's global setting applies.
const PARALLEL_DOFS: usize = 200_000;

fn parallelism(n: usize) -> Par {
    if n < PARALLEL_DOFS {
        Par::Seq
    } else {
        faer::get_global_parallelism()
    }
}

/// The numeric LLᴴ values of `a` (its `side` triangle given; real: LLᵀ) on `symbolic`.
fn numeric_llt<T: ComplexField>(
    symbolic: &SymbolicCholesky<usize>,
    a: SparseColMatRef<'_, usize, T>,
    side: Side,
) -> Result<Vec<T>, String> {
    let mut values = vec![T::zero_impl(); symbolic.len_val()];
    let par = parallelism(symbolic.nrows());
    let mut mem =
        MemBuffer::try_new(symbolic.factorize_numeric_llt_scratch::<T>(par, Default::default()))
            .map_err(|e| format!("{e:?}"))?;
    symbolic
        .factorize_numeric_llt(
            &mut values,
            a,
            side,
            LltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|e| format!("{e:?}"))?;
    Ok(values)
}

/// `rhs ← (L Lᴴ)⁻¹ rhs` with the factor values `values` of `symbolic`, all columns at once (real: `L Lᵀ`).
fn solve_llt_in_place<T: ComplexField>(
    symbolic: &SymbolicCholesky<usize>,
    values: &[T],
    rhs: &mut Mat<T>,
) {
    let par = parallelism(symbolic.nrows());
    let mut mem = MemBuffer::new(symbolic.solve_in_place_scratch::<T>(rhs.ncols(), par));
    LltRef::new(symbolic, values).solve_in_place_with_conj(
        Conj::No,
        rhs.as_mut(),
        par,
        MemStack::new(&mut mem),
    );
}

impl PinnedCholesky {
    /// Symbolic analysis and numeric factorization of the UPPER triangle `a` (SPD) as one factor, in
    /// the given order: the old path against which the block solves are tested (`saddle`).
    #[cfg(test)]
    pub(crate) fn factor(a: &SparseColMat<usize, f64>, prepermuted: bool) -> Result<Self, String> {
        let symbolic =
            symbolic_cholesky(a.symbolic(), prepermuted).map_err(|e| format!("{e:?}"))?;
        Self::with_symbolic_ref(Arc::new(symbolic), a.as_ref())
    }

    /// Numeric factorization of the UPPER triangle `a` on an existing symbolic analysis of its pattern.
    pub fn with_symbolic_ref(
        symbolic: Arc<SymbolicCholesky<usize>>,
        a: SparseColMatRef<'_, usize, f64>,
    ) -> Result<Self, String> {
        let values = numeric_llt(&symbolic, a, Side::Upper)?;
        Ok(Self { symbolic, values })
    }

    /// The lower triangle (pattern and values) of the matrix whose UPPER triangle is `upper` with
    /// values `values`, for [`PinnedCholesky::from_lower`]: faer factors from the lower triangle and,
    /// handed the upper one, copies it into its workspace (at 10^5 Q8 elements 210 MB beside the
    /// factor; handed the lower one in the factor's order it reads it in place and never touches that
    /// part of the workspace). The entries are only moved, so the factor is the same bits. Rows of each
    /// column come out sorted (columns of `upper` are visited in increasing order).
    pub(crate) fn lower_triangle(
        upper: SymbolicSparseColMatRef<'_, usize>,
        values: &[f64],
    ) -> (SymbolicSparseColMat<usize>, Vec<f64>) {
        let n = upper.ncols();
        let (cp, ri) = (upper.col_ptr(), upper.row_idx());
        let mut col_ptr = vec![0usize; n + 1];
        for &r in ri {
            col_ptr[r + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let mut next = col_ptr.clone();
        let mut row_idx = vec![0usize; ri.len()];
        let mut val = vec![0.0; ri.len()];
        for i in 0..n {
            for p in cp[i]..cp[i + 1] {
                let j = ri[p];
                row_idx[next[j]] = i;
                val[next[j]] = values[p];
                next[j] += 1;
            }
        }
        // column `j` receives its rows `i` in the increasing order of the outer loop, each once
        let lower = sorted_pattern(n, n, col_ptr, row_idx);
        (lower, val)
    }

    /// Numeric factorization of the matrix whose LOWER triangle is `lower` (in the order of
    /// `symbolic`, [`PinnedCholesky::lower_triangle`]).
    pub(crate) fn from_lower(
        symbolic: Arc<SymbolicCholesky<usize>>,
        lower: SparseColMatRef<'_, usize, f64>,
    ) -> Result<Self, String> {
        let values = numeric_llt(&symbolic, lower, Side::Lower)?;
        Ok(Self { symbolic, values })
    }

    /// The symbolic analysis the factor was computed on (shared with [`HermitianCholesky`] factors of
    /// the same pattern).
    pub fn symbolic(&self) -> &Arc<SymbolicCholesky<usize>> {
        &self.symbolic
    }

    /// `rhs ← Ē⁻¹ rhs`, all columns at once.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        solve_llt_in_place(&self.symbolic, &self.values, rhs);
    }

    /// The energies `G_ij = b_iᵀ Ē⁻¹ b_j` of the first `energies` columns `b` of `rhs` (a symmetric
    /// `energies`×`energies` matrix) and the other columns solved in place (`rhs ← Ē⁻¹ rhs` there; the
    /// first columns are left overwritten). With `Ē = L Lᵀ`, `G = (L⁻¹b)ᵀ (L⁻¹b)`: one forward pass
    /// through the factor for every column, the backward pass only for the solved ones, so an energy
    /// costs half a solve. (A factor with a numeric permutation, which the plans here never make, takes
    /// a whole solve of every column and `G = bᵀ (Ē⁻¹ b)`.)
    pub fn solve_with_energies(&self, rhs: &mut Mat<f64>, energies: usize) -> Mat<f64> {
        let k = rhs.ncols();
        debug_assert!(energies <= k);
        let gram = |y: &Mat<f64>, b: &Mat<f64>| {
            Mat::<f64>::from_fn(energies, energies, |i, j| {
                crate::dense::dot(y.col_as_slice(i), b.col_as_slice(j))
            })
        };
        let symbolic = &*self.symbolic;
        let par = parallelism(symbolic.nrows());
        match (symbolic.raw(), symbolic.perm()) {
            (SymbolicCholeskyRaw::Supernodal(s), None) => {
                let llt = SupernodalLltRef::new(s, &self.values);
                let mut mem = MemBuffer::new(s.solve_in_place_scratch::<f64>(k, par));
                llt.l_solve_with_conj(Conj::No, rhs.as_mut(), par, MemStack::new(&mut mem));
                let g = gram(rhs, rhs);
                if energies < k {
                    llt.l_transpose_solve_with_conj(
                        Conj::No,
                        rhs.as_mut().subcols_mut(energies, k - energies),
                        par,
                        MemStack::new(&mut mem),
                    );
                }
                g
            }
            _ => {
                let b = Mat::<f64>::from_fn(rhs.nrows(), energies, |i, j| rhs[(i, j)]);
                self.solve_in_place(rhs);
                gram(&b, rhs)
            }
        }
    }
}

/// The factor of a block-diagonal `Ē` as one independent [`PinnedCholesky`] per diagonal block (the
/// `w1` and `(w2, w3)` blocks of a decoupled section, `super::FactorPlan`; one block otherwise), so that
/// each block is solved with the right-hand-side columns that load it (`saddle::SaddleSystem::solve_pinned`).
#[derive(Debug, Clone)]
pub struct BlockCholesky {
    blocks: Vec<CholeskyBlock>,
}

/// One diagonal block of a [`BlockCholesky`]: rows and columns `start..start + n` of `Ē`, `n` the size of
/// its symbolic analysis.
///
/// Its numeric factor is computed when the block is made, or, for a block whose response to the
/// analysis' own loads was found without it (`inplane_quadratic`), deferred: the block keeps its pattern
/// and values of `Ē` and is factored the first time a later solve loads it ([`CholeskyBlock::llt`]).
#[derive(Debug, Clone)]
pub struct CholeskyBlock {
    pub(crate) start: usize,
    rows: usize,
    factor: OnceLock<PinnedCholesky>,
    /// What a deferred factorization needs: the symbolic analysis if the plan made it, the block's
    /// upper triangle of `Ē` (pattern, values), and whether that pattern is in the plan's own order.
    deferred: Option<Deferred>,
}

#[derive(Debug, Clone)]
struct Deferred {
    symbolic: Option<Arc<SymbolicCholesky<usize>>>,
    ebar: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    prepermuted: bool,
}

impl CholeskyBlock {
    /// A block factored now.
    pub(crate) fn factored(start: usize, llt: PinnedCholesky) -> Self {
        Self {
            start,
            rows: llt.symbolic.nrows(),
            factor: OnceLock::from(llt),
            deferred: None,
        }
    }

    /// A block factored on first use, from the UPPER triangle `ebar` with values `values` (on
    /// `symbolic`, or on a symbolic analysis made then, in the given order when `prepermuted`). Only
    /// for an operator known to be positive definite (the caller's duty: a failure of the deferred
    /// factorization panics, as no later solve can report it).
    pub(crate) fn deferred(
        start: usize,
        symbolic: Option<Arc<SymbolicCholesky<usize>>>,
        ebar: SymbolicSparseColMat<usize>,
        values: Vec<f64>,
        prepermuted: bool,
    ) -> Self {
        Self {
            start,
            rows: ebar.ncols(),
            factor: OnceLock::new(),
            deferred: Some(Deferred {
                symbolic,
                ebar,
                values,
                prepermuted,
            }),
        }
    }

    /// The rows (and columns) of `Ē` that this block covers.
    pub fn rows(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.rows
    }

    /// The block's factor, computed now if it was deferred.
    pub fn llt(&self) -> &PinnedCholesky {
        self.factor.get_or_init(|| {
            let d = self
                .deferred
                .as_ref()
                .expect("a block without a factor keeps its values");
            let symbolic = match &d.symbolic {
                Some(s) => s.clone(),
                None => Arc::new(
                    symbolic_cholesky(d.ebar.as_ref(), d.prepermuted)
                        .expect("the symbolic analysis of a block the plan built"),
                ),
            };
            PinnedCholesky::with_symbolic_ref(
                symbolic,
                SparseColMatRef::new(d.ebar.as_ref(), &d.values),
            )
            .expect(
                "a deferred block is positive definite (edge-connected mesh, definite materials)",
            )
        })
    }

    /// Whether the numeric factor exists (a deferred block not yet needed has none).
    pub fn is_factored(&self) -> bool {
        self.factor.get().is_some()
    }

    /// Values of the factor, where it is known (factored, or its symbolic analysis made).
    fn len_val(&self) -> usize {
        match (self.factor.get(), &self.deferred) {
            (Some(f), _) => f.symbolic.len_val(),
            (
                None,
                Some(Deferred {
                    symbolic: Some(s), ..
                }),
            ) => s.len_val(),
            _ => 0,
        }
    }
}

impl BlockCholesky {
    /// The factor of blocks that tile `0..n` in order (checked in debug builds).
    pub(crate) fn new(blocks: Vec<CholeskyBlock>) -> Self {
        debug_assert!(blocks.windows(2).all(|w| w[0].rows().end == w[1].start));
        debug_assert!(blocks.first().is_none_or(|b| b.start == 0));
        Self { blocks }
    }

    /// The diagonal blocks, in row order.
    pub fn blocks(&self) -> &[CholeskyBlock] {
        &self.blocks
    }

    /// The factor of a coupled operator, which is one block (`None` for a split one).
    pub fn single(&self) -> Option<&PinnedCholesky> {
        match self.blocks.as_slice() {
            [only] => Some(only.llt()),
            _ => None,
        }
    }

    /// Stored values of the factor (all blocks; a deferred block counts once factored).
    pub fn len_val(&self) -> usize {
        self.blocks.iter().map(CholeskyBlock::len_val).sum()
    }
}

/// Sparse Cholesky `Ē = L Lᴴ` of a Hermitian positive definite matrix on the symbolic analysis of a
/// real [`PinnedCholesky`] of the same pattern (the shifted curved slice of `curved_shear`: the real
/// pinned curved operator's pattern, complex values).
#[derive(Debug, Clone)]
pub struct HermitianCholesky {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<c64>,
}

impl HermitianCholesky {
    /// Numeric factorization of the matrix whose LOWER triangle is `a` (the upper one its conjugate),
    /// in the order of `symbolic`'s pattern (read in place when that order is the caller's, as for
    /// [`PinnedCholesky::from_upper_owned`]).
    pub fn from_lower(
        symbolic: Arc<SymbolicCholesky<usize>>,
        a: SparseColMatRef<'_, usize, c64>,
    ) -> Result<Self, String> {
        let values = numeric_llt(&symbolic, a, Side::Lower)?;
        Ok(Self { symbolic, values })
    }

    /// `rhs ← Ē⁻¹ rhs`, all columns at once.
    pub fn solve_in_place(&self, rhs: &mut Mat<c64>) {
        solve_llt_in_place(&self.symbolic, &self.values, rhs);
    }
}

//! The numeric sparse Cholesky factor `Ē = L Lᵀ` of an SPD matrix (faer's supernodal factorization) and its
//! multi-column solve. The symbolic analysis is shared behind an `Arc`, so a matrix of the same pattern is
//! refactored without redoing it.
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{
    FaerError, SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef,
};
use faer::traits::ComplexField;
use faer::{c64, Conj, Mat, Par, Side};
use std::sync::Arc;

/// Sparse Cholesky `Ē = L Lᵀ` (AMD ordering) with its symbolic analysis shared behind an `Arc`, so that a
/// matrix with the same pattern can be refactored without redoing it ([`PinnedCholesky::refactor`]).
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

impl PinnedCholesky {
    /// Symbolic analysis and numeric factorization of the UPPER triangle `a` (SPD): as given when
    /// `prepermuted` (the caller ordered it for fill), else with faer's AMD ordering.
    pub fn factor(a: &SparseColMat<usize, f64>, prepermuted: bool) -> Result<Self, String> {
        let symbolic =
            symbolic_cholesky(a.symbolic(), prepermuted).map_err(|e| format!("{e:?}"))?;
        Self::with_symbolic(Arc::new(symbolic), a)
    }

    /// Numeric factorization of `a` on an existing symbolic analysis of the same pattern.
    pub fn with_symbolic(
        symbolic: Arc<SymbolicCholesky<usize>>,
        a: &SparseColMat<usize, f64>,
    ) -> Result<Self, String> {
        Self::with_symbolic_ref(symbolic, a.as_ref())
    }

    /// [`PinnedCholesky::with_symbolic`] of a borrowed matrix.
    pub fn with_symbolic_ref(
        symbolic: Arc<SymbolicCholesky<usize>>,
        a: SparseColMatRef<'_, usize, f64>,
    ) -> Result<Self, String> {
        let values = numeric_llt(&symbolic, a, Side::Upper)?;
        Ok(Self { symbolic, values })
    }

    /// [`PinnedCholesky::with_symbolic_ref`] of the matrix whose UPPER triangle is `upper` (pattern
    /// and values, consumed): the lower triangle is formed and `upper` freed first, because faer factors
    /// from the lower triangle and, handed the upper one, copies it into its workspace (at 10^5 Q8
    /// elements 210 MB beside the factor; handed the lower one in the factor's order it reads it in
    /// place and never touches that part of the workspace). The entries are only moved, so the factor
    /// is the same bits.
    pub(crate) fn from_upper_owned(
        symbolic: Arc<SymbolicCholesky<usize>>,
        upper: SymbolicSparseColMat<usize>,
        values: Vec<f64>,
    ) -> Result<Self, String> {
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
        drop((upper, values, next));
        let lower = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let factor = numeric_llt(
            &symbolic,
            SparseColMatRef::new(lower.as_ref(), &val),
            Side::Lower,
        )?;
        Ok(Self {
            symbolic,
            values: factor,
        })
    }

    /// A new factorization of a matrix with the same pattern (symbolic analysis reused).
    pub fn refactor(&self, a: &SparseColMat<usize, f64>) -> Result<Self, String> {
        Self::with_symbolic(self.symbolic.clone(), a)
    }

    /// The shared symbolic analysis.
    pub fn symbolic(&self) -> &Arc<SymbolicCholesky<usize>> {
        &self.symbolic
    }

    /// `rhs ← Ē⁻¹ rhs`, all columns at once.
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        let par = parallelism(self.symbolic.nrows());
        let mut mem = MemBuffer::new(
            self.symbolic
                .solve_in_place_scratch::<f64>(rhs.ncols(), par),
        );
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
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
        let par = parallelism(self.symbolic.nrows());
        let mut mem = MemBuffer::new(
            self.symbolic
                .solve_in_place_scratch::<c64>(rhs.ncols(), par),
        );
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
    }
}

//! The pinned saddle system of the linear analysis (`docs/theory/section-analysis.md` §2.5): ONE sparse Cholesky
//! factorization of the warping operator, on which the Giavotto compliance (`giavotto`), every classical
//! solve (§2.4, §2.6, extra strain modes) and the recovery are solved.
//!
//! The saddle system of §2.5 is `[[E, R, D],[Rᵀ, A, 0],[Dᵀ, 0, 0]]` in (u: warping, ψ: 6 rigid-section
//! strains, λ). Its zero-energy modes are the 4 null modes of `E` (3 translations, in-plane rotation) and,
//! because ψ is an unknown, the 2 out-of-plane rotations of the warping (`w1 = x2`, `w1 = x3`) paired with
//! opposite shear strains `2γ12`, `2γ13`. The §2.5 right-hand sides are orthogonal to all six modes (a
//! consequence of `M' = −e1 × F`: checked by hand for each mode and by the BECAS tests), so any gauge
//! gives the same compliance. We choose the gauge that keeps the factorization sparse and SPD:
//! - the 4 null modes of `E` are removed by pinning 4 dofs (w1, w2, w3 of one node and one in-plane
//!   component of the node farthest from it), leaving `Ē` symmetric positive definite → sparse Cholesky
//!   (`BlockCholesky`: supernodal, AMD on the node graph, the zero `w1`–`(w2, w3)` blocks of isotropic
//!   and orthotropic sections left out and the two diagonal blocks factored apart, `Ē` built directly
//!   in that order; everything but the numeric
//!   factorization is value-free, [`FactorPlan`]);
//! - the 2 shear strains of ψ are set to zero (their effect lives in the out-of-plane rotation modes of u),
//!   so only the 4 classical ψ remain, eliminated through their 4x4 Schur complement
//!   `Ā = A_cc − R_clᵀ Ē⁻¹ R_cl`, which is exactly the classical stiffness of §2.4.
//!
//! Bordering with dense rows inside a sparse LU would make the fill (and memory) explode; the Schur
//! complement keeps the dense part 4x4. Warping fields are finally normalized, where a caller needs a
//! definite gauge, to the area-weighted constraints `∫w dA = 0`, `∫(x2 w3 − x3 w2) dA = 0` (§2.3, VABS
//! `VᵀHΨ = 0`, docs/theory/nonlinear-laws.md `exact`).
use crate::assembly::{PatternMatrix, SectionMatrices, WarpingView, NPSI};
use crate::dense::{dot_cols, sub_comb4};
use crate::error::SectionError;
use crate::inplane_quadratic::quadratic_response;
use crate::pipeline::{self, Beside};
use crate::sparse::{
    is_decoupled, node_amd, node_graph, BlockCholesky, CholeskyBlock, FactorPlan, PinnedCholesky,
    PlanBlock,
};
use faer::sparse::SparseColMatRef;
use faer::Mat;
use nalgebra::{Matrix4, Matrix6};
use shared::matrix::CLASSICAL;

/// The factored, pinned warping operator `Ē` and the small matrices of the classical Schur complement.
#[derive(Debug, Clone)]
pub struct SaddleSystem {
    /// Warping dofs `n` (3 per node).
    pub n: usize,
    /// The 4 pinned dofs (their warping is zero in the pinned gauge).
    pub pinned: [usize; 4],
    /// Position of each dof among the free dofs in the factor's (fill-reducing) order (`usize::MAX` for
    /// pinned ones).
    pub free_index: Vec<usize>,
    /// The dof at each free position (inverse of `free_index` on the free dofs).
    dof_of: Vec<usize>,
    /// Sparse Cholesky of `Ē` (free dofs only), one factor per diagonal block of `Ē`.
    pub llt: BlockCholesky,
    /// `Ē⁻¹ R_cl` (n×4, zero at pinned dofs).
    pub(crate) zr: Mat<f64>,
    r_cl: Mat<f64>,
    /// Classical stiffness `Ā = A_cc − R_clᵀ Ē⁻¹ R_cl` (order `[γ11, κ1, κ2, κ3]`) and its inverse.
    pub a_cl: Matrix4<f64>,
    pub(crate) a_cl_inv: Matrix4<f64>,
    rt_d4_inv: Matrix4<f64>,
    d4t_r_inv: Matrix4<f64>,
    /// The four null modes of `E` and their constraint columns (the first four columns of
    /// `SectionMatrices::modes` and `::constraints`; the other two are never used here).
    modes: Mat<f64>,
    constraints: Mat<f64>,
}

/// Node coordinates `[x2, x3]` read back from the in-plane rotation mode (column 3 of `modes`).
fn node_coordinates(modes: &Mat<f64>) -> Vec<[f64; 2]> {
    (0..modes.nrows() / 3)
        .map(|a| [modes[(3 * a + 2, 3)], -modes[(3 * a + 1, 3)]])
        .collect()
}

/// The first `k` columns of `a`.
fn first_columns(a: &Mat<f64>, k: usize) -> Mat<f64> {
    columns(a, &(0..k).collect::<Vec<_>>())
}

/// The columns `cols` of `a`, in that order (copied column by column).
fn columns(a: &Mat<f64>, cols: &[usize]) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), cols.len());
    for (k, &j) in cols.iter().enumerate() {
        out.col_as_slice_mut(k).copy_from_slice(a.col_as_slice(j));
    }
    out
}

impl SaddleSystem {
    /// Pin, factor `Ē` (sparse Cholesky) and form the classical Schur complement.
    pub fn factor(m: &SectionMatrices) -> Result<Self, SectionError> {
        let view = m.warping_view();
        let graph = node_graph(m.e.symbolic());
        let plan = FactorPlan::new(
            m.e.symbolic(),
            graph.as_ref(),
            &node_coordinates(&m.modes),
            node_amd(graph.as_ref()),
            is_decoupled(&view),
        )?;
        Self::factor_planned(&view, plan)
    }

    /// Pin and factor a warping operator that may couple `w1` to `(w2, w3)` whatever the materials (the
    /// curved operator of `curved`: its `k` terms couple them on isotropic elements too), on a plan of
    /// its own. The pins are the straight beam's (they depend on the node coordinates only).
    pub(crate) fn factor_coupled(view: &WarpingView) -> Result<Self, SectionError> {
        let graph = node_graph(view.e.symbolic());
        let plan = FactorPlan::new(
            view.e.symbolic(),
            graph.as_ref(),
            &node_coordinates(view.modes),
            node_amd(graph.as_ref()),
            false,
        )?;
        Self::factor_planned_unchecked(view, plan)
    }

    /// [`SaddleSystem::factor`] on a [`FactorPlan`] of the same pattern. A plan made for a decoupled
    /// operator is only valid if `E` is: checked here (error otherwise).
    pub fn factor_planned(m: &WarpingView, plan: FactorPlan) -> Result<Self, SectionError> {
        if !plan.fits(m) {
            return Err(SectionError::numerical(
                "plan_mismatch",
                "the factorization plan assumed w1 decoupled from (w2, w3), but E couples them",
            ));
        }
        Self::factor_planned_unchecked(m, plan)
    }

    /// [`SaddleSystem::factor_planned`] without checking the plan's decoupling against the values of
    /// `E` (a pass over a third of `E`), for a plan whose decoupling comes from the materials
    /// (`assembly::w1_decoupled`), which guarantees the zeros. The plan is consumed: its index arrays are
    /// freed as soon as they are used (they are the size of `Ē`; at 10^5 elements, ~100 MB each).
    pub(crate) fn factor_planned_unchecked(
        m: &WarpingView,
        plan: FactorPlan,
    ) -> Result<Self, SectionError> {
        debug_assert!(plan.fits(m));
        let (plan, val) = Gathered::new(plan, m.e.val());
        Self::factor_gathered(plan, val, m.r, m.a, m.modes, m.constraints)
    }

    /// The first half of [`SaddleSystem::factor_planned_unchecked`] for an analysis that needs `E`
    /// for nothing else (`analysis::analyze_properties`): `Ē` is gathered from `e`, `e` (its values and
    /// its hold on the shared pattern) freed, and `Ē` factored from its lower triangle
    /// (`PinnedCholesky::lower_triangle`: no copy of it in faer's workspace), so that neither `E` nor
    /// `R` and the mode columns (which [`SaddleSystem::around_factor`] takes) sit beside the factor and
    /// its workspace. The plan's decoupling must come from the materials (as for `factor_planned_unchecked`).
    pub(crate) fn factor_alone(
        e: PatternMatrix,
        plan: FactorPlan,
    ) -> Result<BareFactor, SectionError> {
        let (plan, val) = Gathered::new(plan, e.val());
        drop(e);
        let Gathered {
            pinned,
            free_index,
            dof_of,
            blocks,
            inplane_quadratic,
        } = plan;
        let mut blocks: Vec<(PlanBlock, Vec<f64>)> = blocks.into_iter().zip(val).collect();
        // the `(w2, w3)` block of a plan that tries the quadratic fields waits for `R_cl`
        // (`around_factor`), unfactored
        let pending = match inplane_quadratic {
            Some(strain) if blocks.len() == 2 => blocks.pop().map(|(b, v)| (b, v, strain)),
            _ => None,
        };
        Ok(BareFactor {
            pinned,
            free_index,
            dof_of,
            blocks: factor_from_lower(blocks)?,
            pending,
        })
    }

    /// The second half: the system around the factor of [`SaddleSystem::factor_alone`], with `R`, `A`
    /// and the first four mode and constraint columns (at least four columns each). The same numbers
    /// as [`SaddleSystem::factor_planned_unchecked`] on the same operator: a `(w2, w3)` block left
    /// pending is tried with the quadratic fields on the same values, and factored here where they do
    /// not solve it.
    pub(crate) fn around_factor(
        f: BareFactor,
        r: &Mat<f64>,
        a: &Matrix6<f64>,
        modes: &Mat<f64>,
        constraints: &Mat<f64>,
    ) -> Result<Self, SectionError> {
        let rt_d4 = Matrix4::from_fn(|i, j| dot_cols(modes, i, constraints, j));
        let r_cl = columns(r, &CLASSICAL);
        let BareFactor {
            pinned,
            free_index,
            dof_of,
            mut blocks,
            pending,
        } = f;
        let mut solved = Vec::new();
        if let Some((b, values, strain)) = pending {
            let nodes = node_coordinates(modes);
            match quadratic_block_load(&b, &values, &dof_of, &pinned, &nodes, &r_cl, strain) {
                Some(load) => {
                    blocks.push(b.into_deferred(values));
                    solved = vec![None, Some(load)];
                }
                None => blocks.extend(factor_from_lower(vec![(b, values)])?),
            }
        }
        Self::complete(
            r.nrows(),
            pinned,
            free_index,
            dof_of,
            BlockCholesky::new(blocks),
            (r_cl, solved),
            a,
            rt_d4,
            first_columns(modes, 4),
            first_columns(constraints, 4),
        )
    }

    /// Factor the gathered `Ē` and form the classical Schur complement.
    fn factor_gathered(
        plan: Gathered,
        val: Vec<Vec<f64>>,
        r: &Mat<f64>,
        a: &Matrix6<f64>,
        modes: &Mat<f64>,
        constraints: &Mat<f64>,
    ) -> Result<Self, SectionError> {
        let Gathered {
            pinned,
            free_index,
            dof_of,
            blocks,
            inplane_quadratic,
        } = plan;
        let n = r.nrows();
        let parallel = pipeline::worth_a_second_thread(n);
        let r_cl = columns(r, &CLASSICAL);
        // a split section's first block (`w1`) is solved with its columns of `R_cl` by the job that
        // factors it (on a pool thread beside the `(w2, w3)` factor), the part of `zr` it owns
        let first_load = match blocks.as_slice() {
            [first, _, ..] => {
                let rows = first.start..first.start + first.ebar.ncols();
                BlockLoad::gather(&r_cl, &dof_of[rows])
            }
            _ => None,
        };
        // the `(w2, w3)` block's classical response without its factor, where the quadratic in-plane
        // fields solve it (`inplane_quadratic`); its factorization is then deferred to a later solve
        let nodes = if inplane_quadratic.is_some() {
            node_coordinates(modes)
        } else {
            Vec::new()
        };
        let known = inplane_quadratic.map(|strain| {
            let (dof_of, nodes, r_cl) = (&dof_of, &nodes, &r_cl);
            move |b: &PlanBlock, values: &[f64]| {
                quadratic_block_load(b, values, dof_of, &pinned, nodes, r_cl, strain)
            }
        });
        let (llt, solved) =
            factor_blocks(blocks, val, first_load, parallel, known).map_err(not_definite)?;
        let rt_d4 = Matrix4::from_fn(|i, j| dot_cols(modes, i, constraints, j));
        Self::complete(
            n,
            pinned,
            free_index,
            dof_of,
            llt,
            (r_cl, solved),
            a,
            rt_d4,
            first_columns(modes, 4),
            first_columns(constraints, 4),
        )
    }

    /// The system around the factor `llt`: `zr = Ē⁻¹R_cl` and the classical Schur complement;
    /// `rt_d4` is the 4x4 product of the four null modes `modes4` with their constraint columns.
    /// `(r_cl, solved)`: the four classical columns of `R` and, block by block, that block's part of
    /// `zr` where it is already solved (its [`BlockLoad`] of `r_cl`, solved).
    #[allow(clippy::too_many_arguments)]
    fn complete(
        n: usize,
        pinned: [usize; 4],
        free_index: Vec<usize>,
        dof_of: Vec<usize>,
        llt: BlockCholesky,
        (r_cl, solved): (Mat<f64>, Vec<Option<BlockLoad>>),
        a: &Matrix6<f64>,
        rt_d4: Matrix4<f64>,
        modes4: Mat<f64>,
        constraints4: Mat<f64>,
    ) -> Result<Self, SectionError> {
        debug_assert_eq!(r_cl.nrows(), n);
        let rt_d4_inv = rt_d4.try_inverse().ok_or_else(|| {
            SectionError::input(
                "singular_system",
                "elements",
                "rigid-mode constraints are singular",
            )
        })?;
        let mut sys = SaddleSystem {
            n,
            pinned,
            free_index,
            dof_of,
            llt,
            zr: Mat::zeros(n, 4),
            r_cl,
            a_cl: Matrix4::zeros(),
            a_cl_inv: Matrix4::zeros(),
            rt_d4_inv,
            d4t_r_inv: rt_d4_inv.transpose(),
            modes: modes4,
            constraints: constraints4,
        };
        sys.zr = sys.solve_pinned_with(&sys.r_cl, solved);
        let a_cl = Matrix4::from_fn(|i, j| {
            a[(CLASSICAL[i], CLASSICAL[j])] - dot_cols(&sys.r_cl, i, &sys.zr, j)
        });
        sys.a_cl = (a_cl + a_cl.transpose()) * 0.5;
        sys.a_cl_inv = sys.a_cl.try_inverse().ok_or_else(|| {
            SectionError::input(
                "singular_system",
                "elements",
                "classical stiffness is singular",
            )
        })?;
        if !sys.a_cl_inv.iter().all(|v| v.is_finite()) {
            return Err(SectionError::input(
                "singular_system",
                "elements",
                "the factorization produced non-finite values",
            ));
        }
        Ok(sys)
    }

    /// Free the four null-mode and constraint columns (2 x n×4) once the caller is done with
    /// [`SaddleSystem::solve_classical`] and [`SaddleSystem::zeroth_order_warping`], which need them (and
    /// panic after this); [`SaddleSystem::solve_pinned`] and [`SaddleSystem::solve_giavotto`] do not.
    /// For an analysis that wants the compliance alone (`analysis::analyze_properties`).
    pub(crate) fn release_classical_gauge(&mut self) {
        self.modes = Mat::zeros(0, 4);
        self.constraints = Mat::zeros(0, 4);
    }

    /// Put back the four null-mode and constraint columns freed by
    /// [`SaddleSystem::release_classical_gauge`] (the first four columns of `modes` and
    /// `constraints`, which must be the values the system was built with).
    pub(crate) fn restore_classical_gauge(&mut self, modes: &Mat<f64>, constraints: &Mat<f64>) {
        debug_assert_eq!(modes.nrows(), self.n);
        self.modes = first_columns(modes, 4);
        self.constraints = first_columns(constraints, 4);
    }

    /// `Ē⁻¹ f` in the pinned gauge: rows of `f` at pinned dofs are ignored, the result is zero there.
    ///
    /// Each diagonal block of `Ē` (`BlockCholesky`) is solved with the columns of `f` that are not
    /// exactly zero on its dofs: the response of a block to a zero load is exactly zero (a split
    /// section's `Ē⁻¹R_cl` has one column of four in the `w1` block, three in the `(w2, w3)` one; the
    /// second §2.5 solve has four zero columns of six, `giavotto`).
    pub fn solve_pinned(&self, f: &Mat<f64>) -> Mat<f64> {
        self.solve_pinned_with(f, Vec::new())
    }

    /// [`SaddleSystem::solve_pinned`] with some blocks' parts solved already (`solved[b]`: the
    /// response of block `b` to its [`BlockLoad`] of `f`).
    fn solve_pinned_with(&self, f: &Mat<f64>, solved: Vec<Option<BlockLoad>>) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.n, f.ncols());
        let mut known = solved.into_iter();
        for block in self.llt.blocks() {
            let dofs = &self.dof_of[block.rows()];
            let solved = match known.next().flatten() {
                Some(done) => done,
                None => match BlockLoad::gather(f, dofs) {
                    Some(load) => load.solve(block.llt()),
                    None => continue,
                },
            };
            for (q, &k) in solved.columns.iter().enumerate() {
                let dst = out.col_as_slice_mut(k);
                for (&v, &j) in solved.rhs.col_as_slice(q).iter().zip(dofs) {
                    dst[j] = v;
                }
            }
        }
        out
    }

    /// Solve the (gauge-fixed) Giavotto system `E u + R ψ = f`, `Rᵀ u + A ψ = g` for loads orthogonal
    /// to its six zero-energy modes (module doc), in the gauge `ψ_shear = 0`, pinned null modes.
    /// `f` is n×k, `g` 6×k (rows `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`); returns `(u, ψ)`.
    pub fn solve_giavotto(&self, f: &Mat<f64>, g: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
        // a zero warping load (the first §2.5 solve, recovery's force-derivative solve) loads no
        // block, so `solve_pinned` makes no triangular solve for it
        let mut u = self.solve_pinned(f);
        let psi = self.giavotto_strains(&mut u, g);
        (u, psi)
    }

    /// The classical `ψ` of [`SaddleSystem::solve_giavotto`] from the pinned response `u = Ē⁻¹f` to
    /// its warping load, and `u` corrected by them (`u −= Ē⁻¹R_cl ψ_cl`).
    fn giavotto_strains(&self, u: &mut Mat<f64>, g: &Mat<f64>) -> Mat<f64> {
        let k = u.ncols();
        let mut psi = Mat::<f64>::zeros(NPSI, k);
        for col in 0..k {
            let rhs = nalgebra::Vector4::from_fn(|i, _| {
                g[(CLASSICAL[i], col)] - dot_cols(&self.r_cl, i, u, col)
            });
            let pc = self.a_cl_inv * rhs;
            for i in 0..4 {
                psi[(CLASSICAL[i], col)] = pc[i];
            }
            let z: [&[f64]; 4] = std::array::from_fn(|i| self.zr.col_as_slice(i));
            for (r, ur) in u.col_as_slice_mut(col).iter_mut().enumerate() {
                *ur -= z[0][r] * pc[0] + z[1][r] * pc[1] + z[2][r] * pc[2] + z[3][r] * pc[3];
            }
        }
        psi
    }

    /// Classical warping: solve `E v + D4 μ = b` with `D4ᵀ v = 0` (the 4 area-weighted null-mode
    /// constraints of §2.3/VABS `VᵀHΨ = 0`) for each column of `b` (`n×k`), with the one factorization.
    ///
    /// For a strain mode `Γ_g` (3-D strain field per unit amplitude) the warping that minimizes the energy
    /// is `solve_classical(−∫(Γ_h N)ᵀ D Γ_g dA)`; `b` need not be orthogonal to the null modes (VABS's
    /// first-order right-hand side is not): `μ = (rᵀD4)⁻¹ rᵀ b` absorbs its null-mode part, the rest is
    /// solved in the pinned gauge and the null-mode part of `v` is then fixed by `D4ᵀ v = 0`.
    pub fn solve_classical(&self, b: &Mat<f64>) -> Mat<f64> {
        let mut v = self.solve_pinned(&self.classical_load(b));
        self.classical_gauge(&mut v);
        v
    }

    /// [`SaddleSystem::solve_giavotto`] of `(f, g)` and the classical energies
    /// `G_ij = b_iᵀ solve_classical(b_j)` of the loads `b` (n×kb, symmetric kb×kb) without their
    /// fields, in one forward pass through each block of the factor for all the columns and a backward
    /// pass for those of `f` alone (`PinnedCholesky::solve_with_energies`: an energy costs half a
    /// solve).
    ///
    /// With `b̄ = b − D4 μ` the load of the pinned solve (`classical_load`, `N4ᵀ b̄ = 0`) and `v` the
    /// constrained response (`D4ᵀ v = 0`), `bᵀ v = b̄ᵀ v = b̄ᵀ Ē⁻¹ b̄` (the `μ` and null-mode parts
    /// drop out), so the energy needs no gauge and no field.
    pub(crate) fn classical_energies_and_giavotto(
        &self,
        b: &Mat<f64>,
        f: &Mat<f64>,
        g: &Mat<f64>,
    ) -> (Mat<f64>, (Mat<f64>, Mat<f64>)) {
        let (kb, kf) = (b.ncols(), f.ncols());
        let bb = self.classical_load(b);
        let mut energy = Mat::<f64>::zeros(kb, kb);
        let mut u = Mat::<f64>::zeros(self.n, kf);
        let loads = |m: &Mat<f64>, dofs: &[usize]| -> Vec<usize> {
            (0..m.ncols())
                .filter(|&k| {
                    let src = m.col_as_slice(k);
                    dofs.iter().any(|&j| src[j] != 0.0)
                })
                .collect()
        };
        for block in self.llt.blocks() {
            let dofs = &self.dof_of[block.rows()];
            let (eb, ef) = (loads(&bb, dofs), loads(f, dofs));
            if eb.is_empty() && ef.is_empty() {
                continue;
            }
            let mut rhs = Mat::<f64>::zeros(dofs.len(), eb.len() + ef.len());
            let sources = eb.iter().map(|&k| bb.col_as_slice(k));
            for (q, src) in sources
                .chain(ef.iter().map(|&k| f.col_as_slice(k)))
                .enumerate()
            {
                for (d, &j) in rhs.col_as_slice_mut(q).iter_mut().zip(dofs) {
                    *d = src[j];
                }
            }
            let gram = block.llt().solve_with_energies(&mut rhs, eb.len());
            for (p, &i) in eb.iter().enumerate() {
                for (q, &j) in eb.iter().enumerate() {
                    energy[(i, j)] += gram[(p, q)];
                }
            }
            for (q, &k) in ef.iter().enumerate() {
                let dst = u.col_as_slice_mut(k);
                for (&v, &j) in rhs.col_as_slice(eb.len() + q).iter().zip(dofs) {
                    dst[j] = v;
                }
            }
        }
        let psi = self.giavotto_strains(&mut u, g);
        (energy, (u, psi))
    }

    /// The load of [`SaddleSystem::solve_classical`]'s pinned solve: `b − D4 μ`, `μ = (rᵀD4)⁻¹ rᵀ b`.
    fn classical_load(&self, b: &Mat<f64>) -> Mat<f64> {
        let mut bb = b.clone();
        for col in 0..b.ncols() {
            let rb = nalgebra::Vector4::from_fn(|q, _| dot_cols(&self.modes, q, b, col));
            let mu = self.rt_d4_inv * rb;
            sub_comb4(&mut bb, col, &self.constraints, &mu);
        }
        bb
    }

    /// The null-mode part of a pinned classical response fixed by `D4ᵀ v = 0`.
    fn classical_gauge(&self, v: &mut Mat<f64>) {
        for col in 0..v.ncols() {
            let d4v = nalgebra::Vector4::from_fn(|q, _| dot_cols(&self.constraints, q, v, col));
            let alpha = self.d4t_r_inv * d4v;
            sub_comb4(v, col, &self.modes, &alpha);
        }
    }
}

impl SaddleSystem {
    /// The classical zeroth-order warping per unit `[γ11, κ1, κ2, κ3]`, i.e. `solve_classical(−R_cl)`,
    /// from the stored `zr = Ē⁻¹R_cl` without another solve: the four null modes of `E` are orthogonal to
    /// `R` (`Γ_h` annihilates translations and the in-plane rotation for isoparametric elements), so the
    /// multiplier part `μ` of `solve_classical` vanishes up to round-off and only the null-mode
    /// normalization `D4ᵀ v = 0` remains to apply.
    pub fn zeroth_order_warping(&self) -> Mat<f64> {
        let mut v = Mat::<f64>::zeros(self.n, 4);
        for j in 0..4 {
            for (d, z) in v
                .col_as_slice_mut(j)
                .iter_mut()
                .zip(self.zr.col_as_slice(j))
            {
                *d = -z;
            }
        }
        for col in 0..4 {
            let d4v = nalgebra::Vector4::from_fn(|q, _| dot_cols(&self.constraints, q, &v, col));
            let alpha = self.d4t_r_inv * d4v;
            sub_comb4(&mut v, col, &self.modes, &alpha);
        }
        v
    }
}

/// The factor of `Ē` alone ([`SaddleSystem::factor_alone`]).
pub(crate) struct BareFactor {
    pinned: [usize; 4],
    free_index: Vec<usize>,
    dof_of: Vec<usize>,
    blocks: Vec<CholeskyBlock>,
    /// The `(w2, w3)` block (pattern, values of its upper triangle) of a plan that tries the quadratic
    /// field, not yet factored, and the plan's in-plane strain per unit axial strain.
    pending: Option<(PlanBlock, Vec<f64>, [f64; 3])>,
}

/// The factors of the blocks `blocks` (pattern, values of the upper triangle) from their lower
/// triangles (`PinnedCholesky::lower_triangle`): every block's lower triangle first, each upper one
/// freed as it is turned, then the factors.
fn factor_from_lower(
    blocks: Vec<(PlanBlock, Vec<f64>)>,
) -> Result<Vec<CholeskyBlock>, SectionError> {
    let mut lowers = Vec::with_capacity(blocks.len());
    for (b, values) in blocks {
        let lower = PinnedCholesky::lower_triangle(b.ebar.as_ref(), &values);
        drop(values);
        lowers.push((b.start, b.symbolic()?, lower));
    }
    lowers
        .into_iter()
        .map(|(start, symbolic, (pattern, values))| {
            let llt = PinnedCholesky::from_lower(
                symbolic,
                SparseColMatRef::new(pattern.as_ref(), &values),
            )?;
            Ok(CholeskyBlock::factored(start, llt))
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(not_definite)
}

/// The response of the block `b` (upper-triangle values `values`) to its columns of `r_cl` by the
/// quadratic in-plane field of in-plane strain `strain` per unit axial strain (`inplane_quadratic`),
/// if it solves them; `None` otherwise (and for a block that no column of `r_cl` loads).
fn quadratic_block_load(
    b: &PlanBlock,
    values: &[f64],
    dof_of: &[usize],
    pinned: &[usize; 4],
    nodes: &[[f64; 2]],
    r_cl: &Mat<f64>,
    strain: [f64; 3],
) -> Option<BlockLoad> {
    let dofs = &dof_of[b.start..b.start + b.ebar.ncols()];
    let load = BlockLoad::gather(r_cl, dofs)?;
    let rhs = quadratic_response(
        b.ebar.as_ref(),
        values,
        dofs,
        pinned,
        nodes,
        (&load.rhs, &load.columns),
        strain,
    )?;
    Some(BlockLoad {
        columns: load.columns,
        rhs,
    })
}

/// The columns of a load `f` that are not exactly zero on one diagonal block of `Ē` (`columns`) and
/// their rows on that block's dofs (`rhs`, in the block's order); after [`BlockLoad::solve`], the
/// block's response to them. A block's response to a zero load is exactly zero, so the other columns
/// need no solve.
struct BlockLoad {
    columns: Vec<usize>,
    rhs: Mat<f64>,
}

impl BlockLoad {
    /// The load of `f` on the block with dofs `dofs`; `None` if no column loads it.
    fn gather(f: &Mat<f64>, dofs: &[usize]) -> Option<Self> {
        let columns: Vec<usize> = (0..f.ncols())
            .filter(|&k| {
                let src = f.col_as_slice(k);
                dofs.iter().any(|&j| src[j] != 0.0)
            })
            .collect();
        if columns.is_empty() {
            return None;
        }
        let mut rhs = Mat::<f64>::zeros(dofs.len(), columns.len());
        for (q, &k) in columns.iter().enumerate() {
            let src = f.col_as_slice(k);
            for (d, &j) in rhs.col_as_slice_mut(q).iter_mut().zip(dofs) {
                *d = src[j];
            }
        }
        Some(Self { columns, rhs })
    }

    /// The block's response (`rhs ← Ē_block⁻¹ rhs`).
    fn solve(mut self, llt: &PinnedCholesky) -> Self {
        llt.solve_in_place(&mut self.rhs);
        self
    }
}

/// The factor of each diagonal block of `Ē` (patterns `blocks`, values `val`, one array per block)
/// and, block by block, the responses solved on the way: with `first_load`, the first block's response
/// to it (solved by the job that factors that block, right after it); with `known`, the second block's
/// response where `known` finds it without a factor (that block's factorization is then deferred,
/// [`CholeskyBlock::deferred`]). With two blocks and `parallel`, the first (`w1`) is factored (and
/// solved) on a pool thread beside the second (`(w2, w3)`) on this one (`pipeline::Beside`: run here if
/// no pool thread has taken it by then); each block is the same code on the same values either way, so
/// the same bits.
fn factor_blocks(
    blocks: Vec<PlanBlock>,
    val: Vec<Vec<f64>>,
    first_load: Option<BlockLoad>,
    parallel: bool,
    known: Option<impl FnOnce(&PlanBlock, &[f64]) -> Option<BlockLoad>>,
) -> Result<(BlockCholesky, Vec<Option<BlockLoad>>), String> {
    debug_assert_eq!(blocks.len(), val.len());
    let factor = |b: PlanBlock, values: Vec<f64>| -> Result<CholeskyBlock, String> {
        let symbolic = b.symbolic().map_err(|e| e.to_string())?;
        let llt = PinnedCholesky::with_symbolic_ref(
            symbolic,
            SparseColMatRef::new(b.ebar.as_ref(), &values),
        )?;
        Ok(CholeskyBlock::factored(b.start, llt))
    };
    let mut pairs = blocks.into_iter().zip(val);
    let first = pairs.next();
    let beside = first.map(|(b, values)| {
        // a single (coupled) block has nothing to run beside
        Beside::start(parallel && pairs.len() > 0, move || {
            let block = factor(b, values)?;
            let solved = first_load.map(|load| load.solve(block.llt()));
            Ok::<_, String>((block, solved))
        })
    });
    let mut known = known;
    let rest: Vec<Result<(CholeskyBlock, Option<BlockLoad>), String>> = pairs
        .map(|(b, v)| match known.take().and_then(|k| k(&b, &v)) {
            Some(load) => Ok((b.into_deferred(v), Some(load))),
            None => factor(b, v).map(|block| (block, None)),
        })
        .collect();
    let mut factors = Vec::with_capacity(rest.len() + 1);
    let mut solved = Vec::with_capacity(rest.len() + 1);
    if let Some((block, load)) = beside.map(Beside::result).transpose()? {
        factors.push(block);
        solved.push(load);
    }
    for r in rest {
        let (block, load) = r?;
        factors.push(block);
        solved.push(load);
    }
    Ok((BlockCholesky::new(factors), solved))
}

/// The error of a factorization that met a non-positive pivot.
fn not_definite(e: String) -> SectionError {
    SectionError::input(
        "singular_system",
        "elements",
        format!(
            "the warping operator is not positive definite after removing rigid modes (mechanism in \
             the mesh?): {e}"
        ),
    )
}

/// A [`FactorPlan`] whose values of `Ē` have been gathered from `E` (its source map is freed).
struct Gathered {
    pinned: [usize; 4],
    free_index: Vec<usize>,
    dof_of: Vec<usize>,
    blocks: Vec<PlanBlock>,
    /// [`FactorPlan::inplane_quadratic`].
    inplane_quadratic: Option<[f64; 3]>,
}

impl Gathered {
    /// The plan and the values of `Ē`, one array per block, taken from `E`'s values `ev`.
    fn new(plan: FactorPlan, ev: &[f64]) -> (Self, Vec<Vec<f64>>) {
        let FactorPlan {
            pinned,
            free_index,
            dof_of,
            blocks,
            source,
            inplane_quadratic,
            ..
        } = plan;
        let mut offset = 0;
        let val: Vec<Vec<f64>> = blocks
            .iter()
            .map(|b| {
                let nnz = b.ebar.row_idx().len();
                let v = source[offset..offset + nnz]
                    .iter()
                    .map(|&i| ev[i])
                    .collect();
                offset += nnz;
                v
            })
            .collect();
        debug_assert_eq!(offset, source.len());
        drop(source);
        (
            Gathered {
                pinned,
                free_index,
                dof_of,
                blocks,
                inplane_quadratic,
            },
            val,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::{assemble_warping, SharedPattern};
    use crate::mesh_gen;
    use crate::model::SectionModel;
    use faer::sparse::SymbolicSparseColMat;

    /// `|a − b| / max|a|` over two n×k blocks.
    fn rel_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let (mut d, mut s) = (0.0f64, 0.0f64);
        for k in 0..a.ncols() {
            for (x, y) in a.col_as_slice(k).iter().zip(b.col_as_slice(k)) {
                d = d.max((x - y).abs());
                s = s.max(x.abs());
            }
        }
        d / s
    }

    /// The classical energies by the forward half of the solve and the Giavotto solve beside them
    /// against their definitions by whole solves: `G_ij = b_iᵀ solve_classical(b_j)` (symmetric) and
    /// `solve_giavotto(f, g)`, on a split (isotropic) and a coupled (30° ply) section, with loads
    /// that are not orthogonal to the null modes (the multiplier part `μ` of `solve_classical`) and
    /// one column that loads only the `w1` block. Tolerance: round-off of a well-conditioned 8x5
    /// mesh's solves (the two differ in summation order only).
    #[test]
    fn classical_energies_are_the_loads_times_their_constrained_responses() {
        let meshes = crate::mesh_gen::test_support::split_and_coupled_rectangles(8, 5);
        for (case, mesh) in meshes.into_iter().enumerate() {
            let m = crate::assembly::assemble(&SectionModel::build(&mesh).unwrap());
            let sys = SaddleSystem::factor(&m).unwrap();
            assert_eq!(sys.llt.blocks().len(), 2 - case);
            let n = sys.n;
            let wave = |i: usize, k: usize| ((i * (k + 3)) as f64 * 0.37).sin() + 0.1 * k as f64;
            let b = Mat::<f64>::from_fn(n, 4, |i, k| {
                if k == 3 && i % 3 != 0 {
                    0.0
                } else {
                    wave(i, k)
                }
            });
            let f = Mat::<f64>::from_fn(n, 3, |i, k| wave(i, k + 5));
            let g = Mat::<f64>::from_fn(NPSI, 3, |i, k| (i + k) as f64 * 0.1);
            let (energy, (u, psi)) = sys.classical_energies_and_giavotto(&b, &f, &g);
            let v = sys.solve_classical(&b);
            let direct = Mat::<f64>::from_fn(4, 4, |i, j| dot_cols(&b, i, &v, j));
            let (du, dpsi) = sys.solve_giavotto(&f, &g);
            let de = rel_diff(&direct, &energy);
            let (dx, dy) = (rel_diff(&du, &u), rel_diff(&dpsi, &psi));
            eprintln!("case {case}: energies {de:e}, fields {dx:e}, strains {dy:e}");
            assert!(de < 1e-12, "case {case}: {de:e}");
            assert!(dx < 1e-12 && dy < 1e-12, "case {case}: {dx:e} {dy:e}");
            for i in 0..4 {
                for j in 0..4 {
                    assert_eq!(energy[(i, j)], energy[(j, i)]);
                }
            }
        }
    }

    /// A split (isotropic) section factored block by block and solved per block with the columns that
    /// load each block, against the path this replaced: ONE factor of the whole block-diagonal `Ē`
    /// (the same plan's blocks put back together, the same order), solved with every column at once;
    /// and against the coupled plan (`factor_coupled`: another dof order, one factor), an independent
    /// check that leaving out the coupling blocks is exact for this material.
    #[test]
    fn block_solves_agree_with_one_factor_of_the_whole_operator() {
        // aluminium, 7x4 Q8 on 0.1 m x 0.05 m
        let [mesh, _] = mesh_gen::test_support::split_and_coupled_rectangles(7, 4);
        let model = SectionModel::build(&mesh).unwrap();
        let pattern = SharedPattern::new(&model);
        let parts = assemble_warping(&model, &pattern);
        let view = parts.view();
        let new_plan = || {
            FactorPlan::new(
                pattern.symbolic().as_ref().as_ref(),
                pattern.node_graph(),
                &model.nodes,
                node_amd(pattern.node_graph()),
                true,
            )
            .unwrap()
        };
        let split = SaddleSystem::factor_planned(&view, new_plan()).unwrap();
        assert_eq!(split.llt.blocks().len(), 2);
        let n = split.n;
        // loads: the four classical columns of R (one in w1, three in (w2, w3)) and six dense
        // columns that load both blocks
        let mut f = Mat::<f64>::zeros(n, 10);
        for (q, &c) in CLASSICAL.iter().enumerate() {
            f.col_as_slice_mut(q)
                .copy_from_slice(view.r.col_as_slice(c));
        }
        for k in 4..10 {
            for (i, v) in f.col_as_slice_mut(k).iter_mut().enumerate() {
                *v = ((i * (k + 3)) as f64 * 0.37).sin();
            }
        }
        let x = split.solve_pinned(&f);

        // the old path: the whole block-diagonal upper triangle, one symbolic analysis, one factor
        let plan = new_plan();
        let nf = n - 4;
        let (mut col_ptr, mut row_idx) = (vec![0usize], Vec::new());
        for b in &plan.blocks {
            let (cp, ri) = (b.ebar.col_ptr(), b.ebar.row_idx());
            for j in 0..b.ebar.ncols() {
                row_idx.extend(ri[cp[j]..cp[j + 1]].iter().map(|r| r + b.start));
                col_ptr.push(row_idx.len());
            }
        }
        let whole = SymbolicSparseColMat::new_checked(nf, nf, col_ptr, None, row_idx);
        let val: Vec<f64> = plan.source.iter().map(|&i| view.e.val()[i]).collect();
        let llt =
            PinnedCholesky::factor(&faer::sparse::SparseColMat::new(whole, val), true).unwrap();
        let mut rhs = Mat::<f64>::zeros(nf, f.ncols());
        for k in 0..f.ncols() {
            for (i, &fi) in plan.free_index.iter().enumerate() {
                if fi != usize::MAX {
                    rhs[(fi, k)] = f[(i, k)];
                }
            }
        }
        llt.solve_in_place(&mut rhs);
        let mut x_old = Mat::<f64>::zeros(n, f.ncols());
        for k in 0..f.ncols() {
            for (i, &fi) in plan.free_index.iter().enumerate() {
                if fi != usize::MAX {
                    x_old[(i, k)] = rhs[(fi, k)];
                }
            }
        }
        // The same Cholesky of the same matrix in the same order: the blocks' factors are the whole
        // factor's diagonal blocks computed by the same supernodal kernels, and a column's solve does
        // not depend on the other columns, so the two agree to the bit except where faer's kernels
        // group the columns differently; 1e-14 of the largest entry is a few ulps of it.
        let d = rel_diff(&x_old, &x);
        assert!(d <= 1e-14, "block solves against one factor: {d:e}");
        // the torsion column does not load (w2, w3) and the other three do not load w1: exact zeros
        for (i, _) in plan
            .free_index
            .iter()
            .enumerate()
            .filter(|(_, &fi)| fi != usize::MAX)
        {
            let w1 = i % 3 == 0;
            for q in 0..4 {
                let torsion = CLASSICAL[q] == 3;
                if w1 != torsion {
                    assert_eq!(x[(i, q)], 0.0, "dof {i}, column {q}");
                }
            }
        }

        // the coupled plan: another order of the same matrix (with the exact zero coupling blocks
        // kept); backward-stable solves of one SPD system differ by about cond(Ē)·ε, and the
        // operator of this 7x4 mesh is far better conditioned than 1e6
        let coupled = SaddleSystem::factor_coupled(&view).unwrap();
        assert_eq!(coupled.llt.blocks().len(), 1);
        let d = rel_diff(&coupled.solve_pinned(&f), &x);
        assert!(d <= 1e-10, "split against coupled: {d:e}");
    }
}

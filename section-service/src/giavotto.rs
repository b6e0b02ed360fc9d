//! The Giavotto/BECAS equilibrium route to the 6x6 compliance (`section-analysis.md` §2.5, as in GXBeam
//! `compliance_matrix`), and every classical solve (§2.4, §2.6, extra strain modes), on ONE sparse
//! Cholesky factorization.
//!
//! The saddle system of §2.5 is `[[E, R, D],[Rᵀ, A, 0],[Dᵀ, 0, 0]]` in (u: warping, ψ: 6 rigid-section
//! strains, λ). Its zero-energy modes are the 4 null modes of `E` (3 translations, in-plane rotation) and,
//! because ψ is an unknown, the 2 out-of-plane rotations of the warping (`w1 = x2`, `w1 = x3`) paired with
//! opposite shear strains `2γ12`, `2γ13`. The §2.5 right-hand sides are orthogonal to all six modes (a
//! consequence of `M' = −e1 × F`: checked by hand for each mode and by the BECAS tests), so any gauge
//! gives the same compliance. We choose the gauge that keeps the factorization sparse and SPD:
//! - the 4 null modes of `E` are removed by pinning 4 dofs (w1, w2, w3 of one node and one in-plane
//!   component of the node farthest from it), leaving `Ē` symmetric positive definite → sparse Cholesky
//!   (`PinnedCholesky`: supernodal, AMD on the node graph, the zero `w1`–`(w2, w3)` blocks of isotropic
//!   and orthotropic sections left out, `Ē` built directly in that order; everything but the numeric
//!   factorization is value-free, [`FactorPlan`]);
//! - the 2 shear strains of ψ are set to zero (their effect lives in the out-of-plane rotation modes of u),
//!   so only the 4 classical ψ remain, eliminated through their 4x4 Schur complement
//!   `Ā = A_cc − R_clᵀ Ē⁻¹ R_cl`, which is exactly the classical stiffness of §2.4.
//!
//! Bordering with dense rows inside a sparse LU would make the fill (and memory) explode; the Schur
//! complement keeps the dense part 4x4. Warping fields are finally normalized, where a caller needs a
//! definite gauge, to the area-weighted constraints `∫w dA = 0`, `∫(x2 w3 − x3 w2) dA = 0` (§2.3, VABS
//! `VᵀHΨ = 0`, architecture.md §2 `exact`).
use crate::assembly::{SectionMatrices, WarpingView, CLASSICAL, NPSI};
use crate::error::SectionError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::{amd, SupernodalThreshold};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Mat, Par, Side};
use nalgebra::{Matrix4, Matrix6};
use std::sync::Arc;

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
    /// Sparse Cholesky of `Ē` (free dofs only).
    pub llt: PinnedCholesky,
    /// `Ē⁻¹ R_cl` (n×4, zero at pinned dofs).
    pub(crate) zr: Mat<f64>,
    r_cl: Mat<f64>,
    /// Classical stiffness `Ā = A_cc − R_clᵀ Ē⁻¹ R_cl` (order `[γ11, κ1, κ2, κ3]`) and its inverse.
    pub a_cl: Matrix4<f64>,
    pub(crate) a_cl_inv: Matrix4<f64>,
    rt_d4_inv: Matrix4<f64>,
    d4t_r_inv: Matrix4<f64>,
    modes: Mat<f64>,
    constraints: Mat<f64>,
}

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

impl PinnedCholesky {
    /// Symbolic analysis and numeric factorization of the UPPER triangle `a` (SPD): as given when
    /// `prepermuted` (the caller ordered it for fill), else with faer's AMD ordering.
    pub fn factor(a: &SparseColMat<usize, f64>, prepermuted: bool) -> Result<Self, String> {
        let ord = if prepermuted {
            SymmetricOrdering::Identity
        } else {
            SymmetricOrdering::Amd
        };
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Upper,
            ord,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: supernodal_threshold(),
                ..Default::default()
            },
        )
        .map_err(|e| format!("{e:?}"))?;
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
        let mut values = vec![0.0; symbolic.len_val()];
        let par = parallelism(symbolic.nrows());
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|e| format!("{e:?}"))?;
        symbolic
            .factorize_numeric_llt(
                &mut values,
                a,
                Side::Upper,
                LltRegularization::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| format!("{e:?}"))?;
        Ok(Self { symbolic, values })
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

/// `Σ a_i b_i` with eight independent partial sums (a fixed order, so the result is reproducible): one
/// running sum would make every dot product of a long column wait on the add latency.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ar.iter().zip(br) {
        tail += x * y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

fn dot_cols(a: &Mat<f64>, i: usize, b: &Mat<f64>, j: usize) -> f64 {
    dot(a.col_as_slice(i), b.col_as_slice(j))
}

/// `y[:, col] −= Σ_q a[:, q] c[q]` over the first 4 columns of `a`.
fn sub_comb4(y: &mut Mat<f64>, col: usize, a: &Mat<f64>, c: &nalgebra::Vector4<f64>) {
    for q in 0..4 {
        let cq = c[q];
        if cq == 0.0 {
            continue;
        }
        let aq = a.col_as_slice(q);
        for (yi, ai) in y.col_as_slice_mut(col).iter_mut().zip(aq) {
            *yi -= ai * cq;
        }
    }
}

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

/// The node graph of the shared pattern: column `3b` of `E` lists each neighbour node `a` of node `b`
/// as the three rows `3a, 3a + 1, 3a + 2` (`assembly`), so neighbour `k` of `b` is row
/// `row_idx[col_ptr[3b] + 3k] / 3` and its entries in column `3b + c` start at `col_ptr[3b + c] + 3k`.
fn node_graph(pattern: SymbolicSparseColMatRef<'_, usize>) -> SymbolicSparseColMat<usize> {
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

/// A fill-reducing node order for the factorization of the warping operator on `pattern` (the
/// shared node-block pattern of `assembly`): AMD on the NODE graph (one vertex per node instead of three
/// per node: the analysis is ~9x smaller). Depends on the pattern only, not on the values. `None` if AMD
/// fails.
pub fn node_order(pattern: SymbolicSparseColMatRef<'_, usize>) -> Option<Vec<usize>> {
    node_amd(node_graph(pattern).as_ref())
}

/// AMD on a node graph (see [`node_order`]).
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

/// `true` when `w1` couples to `(w2, w3)` nowhere: every entry of `E` between the two is an exact zero
/// (isotropic and orthotropic elements). `E` is exactly symmetric (`assembly`), so the `w1` columns
/// suffice.
fn is_decoupled(m: &WarpingView) -> bool {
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
/// Order: nodes in the node-AMD order ([`node_order`]), each node's free dofs together (every dof graph
/// of the warping operator, coupled or split into w1 and (w2, w3), has the node graph's topology, so the
/// node order is as good for it). For a decoupled operator the factor is two independent ones: all w1
/// dofs first, then all (w2, w3), each in the node order, so that each keeps its supernodes
/// (interleaving them would cut every supernode into 1- and 2-column pieces); the zero coupling blocks
/// are left out of `Ē`. Without a node order (AMD failed) faer's own AMD on the dof graph is used.
pub struct FactorPlan {
    pinned: [usize; 4],
    /// Position of each dof among the free dofs in the factor's order (`usize::MAX` for pinned ones).
    free_index: Vec<usize>,
    decoupled: bool,
    ebar: SymbolicSparseColMat<usize>,
    /// Index into `E`'s values of each entry of `Ē`.
    source: Vec<usize>,
    symbolic: Arc<SymbolicCholesky<usize>>,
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
        for comps in groups {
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
        let mut col_ptr = Vec::with_capacity(nf + 1);
        let cap = pattern.row_idx().len() / 2 + n;
        let (mut row_idx, mut source) = (Vec::with_capacity(cap), Vec::with_capacity(cap));
        col_ptr.push(0);
        for (fj, &j) in dof_of.iter().enumerate() {
            let b = j / 3;
            let nb = &gri[gcp[b]..gcp[b + 1]];
            let ks = &sorted_k[gcp[b]..gcp[b + 1]];
            // a decoupled column only meets rows of its own group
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
                    row_idx.push(fi);
                    source.push(ecp[j] + 3 * k as usize + c);
                }
                if past {
                    // the rows only grow from here on: the upper triangle of this column is done
                    break;
                }
            }
            col_ptr.push(row_idx.len());
        }
        let ebar = SymbolicSparseColMat::new_checked(nf, nf, col_ptr, None, row_idx);
        let ord = if prepermuted {
            SymmetricOrdering::Identity
        } else {
            SymmetricOrdering::Amd
        };
        let symbolic = factorize_symbolic_cholesky(
            ebar.as_ref(),
            Side::Upper,
            ord,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: supernodal_threshold(),
                ..Default::default()
            },
        )
        .map_err(|e| {
            SectionError::numerical("singular_system", format!("symbolic analysis: {e:?}"))
        })?;
        Ok(FactorPlan {
            pinned,
            free_index,
            decoupled,
            ebar,
            source,
            symbolic: Arc::new(symbolic),
        })
    }

    /// Whether the plan can factor `m`: a plan that splits the factor into `w1` and `(w2, w3)` parts
    /// needs every coupling entry of `E` to be zero.
    pub fn fits(&self, m: &WarpingView) -> bool {
        !self.decoupled || is_decoupled(m)
    }
}

/// Node coordinates `[x2, x3]` read back from the in-plane rotation mode (column 3 of `modes`).
fn node_coordinates(modes: &Mat<f64>) -> Vec<[f64; 2]> {
    (0..modes.nrows() / 3)
        .map(|a| [modes[(3 * a + 2, 3)], -modes[(3 * a + 1, 3)]])
        .collect()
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
        let FactorPlan {
            pinned,
            free_index,
            ebar,
            source,
            symbolic,
            ..
        } = plan;
        let n = m.e.nrows();
        let ev = m.e.val();
        let val: Vec<f64> = source.iter().map(|&i| ev[i]).collect();
        drop(source);
        let llt =
            PinnedCholesky::with_symbolic_ref(symbolic, SparseColMatRef::new(ebar.as_ref(), &val))
                .map_err(|e| {
                    SectionError::numerical(
                        "singular_system",
                        format!(
                        "the warping operator is not positive definite after removing rigid modes \
                         (mechanism in the mesh?): {e}"
                    ),
                    )
                })?;
        drop((val, ebar));
        let r_cl = Mat::<f64>::from_fn(n, 4, |i, j| m.r[(i, CLASSICAL[j])]);
        let rt_d4 = Matrix4::from_fn(|i, j| dot_cols(m.modes, i, m.constraints, j));
        let rt_d4_inv = rt_d4.try_inverse().ok_or_else(|| {
            SectionError::numerical("singular_system", "rigid-mode constraints are singular")
        })?;
        let mut sys = SaddleSystem {
            n,
            pinned,
            free_index,
            llt,
            zr: Mat::zeros(n, 4),
            r_cl,
            a_cl: Matrix4::zeros(),
            a_cl_inv: Matrix4::zeros(),
            rt_d4_inv,
            d4t_r_inv: rt_d4_inv.transpose(),
            modes: m.modes.clone(),
            constraints: m.constraints.clone(),
        };
        sys.zr = sys.solve_pinned(&sys.r_cl);
        let a_cl = Matrix4::from_fn(|i, j| {
            m.a[(CLASSICAL[i], CLASSICAL[j])] - dot_cols(&sys.r_cl, i, &sys.zr, j)
        });
        sys.a_cl = (a_cl + a_cl.transpose()) * 0.5;
        sys.a_cl_inv = sys.a_cl.try_inverse().ok_or_else(|| {
            SectionError::numerical("singular_system", "classical stiffness is singular")
        })?;
        if !sys.a_cl_inv.iter().all(|v| v.is_finite()) {
            return Err(SectionError::numerical(
                "singular_system",
                "the factorization produced non-finite values",
            ));
        }
        Ok(sys)
    }

    /// `Ē⁻¹ f` in the pinned gauge: rows of `f` at pinned dofs are ignored, the result is zero there.
    ///
    /// Columns of `f` that are exactly zero on the free dofs are not sent through the triangular solves:
    /// their response is exactly zero (the second §2.5 solve has four such columns of six, `giavotto`).
    pub fn solve_pinned(&self, f: &Mat<f64>) -> Mat<f64> {
        let nf = self.n - 4;
        let loaded: Vec<usize> = (0..f.ncols())
            .filter(|&k| {
                self.free_index
                    .iter()
                    .zip(f.col_as_slice(k))
                    .any(|(&fi, &v)| v != 0.0 && fi != usize::MAX)
            })
            .collect();
        let mut out = Mat::<f64>::zeros(self.n, f.ncols());
        if loaded.is_empty() {
            return out;
        }
        let mut rhs = Mat::<f64>::zeros(nf, loaded.len());
        for (q, &k) in loaded.iter().enumerate() {
            let src = f.col_as_slice(k);
            let dst = rhs.col_as_slice_mut(q);
            for (&fi, &v) in self.free_index.iter().zip(src) {
                if fi != usize::MAX {
                    dst[fi] = v;
                }
            }
        }
        self.llt.solve_in_place(&mut rhs);
        for (q, &k) in loaded.iter().enumerate() {
            let src = rhs.col_as_slice(q);
            let dst = out.col_as_slice_mut(k);
            for (&fi, d) in self.free_index.iter().zip(dst.iter_mut()) {
                if fi != usize::MAX {
                    *d = src[fi];
                }
            }
        }
        out
    }

    /// Solve the (gauge-fixed) Giavotto system `E u + R ψ = f`, `Rᵀ u + A ψ = g` for loads orthogonal
    /// to its six zero-energy modes (module doc), in the gauge `ψ_shear = 0`, pinned null modes.
    /// `f` is n×k, `g` 6×k (rows `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`); returns `(u, ψ)`.
    pub fn solve_giavotto(&self, f: &Mat<f64>, g: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
        let k = f.ncols();
        // a zero warping load (the first §2.5 solve, recovery's force-derivative solve) needs no
        // triangular solve: its pinned-gauge response is exactly zero
        let mut u = if (0..k).all(|c| f.col_as_slice(c).iter().all(|v| *v == 0.0)) {
            Mat::<f64>::zeros(self.n, k)
        } else {
            self.solve_pinned(f)
        };
        let mut psi = Mat::<f64>::zeros(NPSI, k);
        for col in 0..k {
            let rhs = nalgebra::Vector4::from_fn(|i, _| {
                g[(CLASSICAL[i], col)] - dot_cols(&self.r_cl, i, &u, col)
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
        (u, psi)
    }

    /// Classical warping: solve `E v + D4 μ = b` with `D4ᵀ v = 0` (the 4 area-weighted null-mode
    /// constraints of §2.3/VABS `VᵀHΨ = 0`) for each column of `b` (`n×k`), with the one factorization.
    ///
    /// For a strain mode `Γ_g` (3-D strain field per unit amplitude) the warping that minimizes the energy
    /// is `solve_classical(−∫(Γ_h N)ᵀ D Γ_g dA)`; `b` need not be orthogonal to the null modes (VABS's
    /// first-order right-hand side is not): `μ = (rᵀD4)⁻¹ rᵀ b` absorbs its null-mode part, the rest is
    /// solved in the pinned gauge and the null-mode part of `v` is then fixed by `D4ᵀ v = 0`.
    pub fn solve_classical(&self, b: &Mat<f64>) -> Mat<f64> {
        let k = b.ncols();
        let mut bb = b.clone();
        for col in 0..k {
            let rb = nalgebra::Vector4::from_fn(|q, _| dot_cols(&self.modes, q, b, col));
            let mu = self.rt_d4_inv * rb;
            sub_comb4(&mut bb, col, &self.constraints, &mu);
        }
        let mut v = self.solve_pinned(&bb);
        for col in 0..k {
            let d4v = nalgebra::Vector4::from_fn(|q, _| dot_cols(&self.constraints, q, &v, col));
            let alpha = self.d4t_r_inv * d4v;
            sub_comb4(&mut v, col, &self.modes, &alpha);
        }
        v
    }
}

impl SaddleSystem {
    /// The classical zeroth-order warping per unit `[γ11, κ1, κ2, κ3]`, i.e. `solve_classical(−R_cl)`,
    /// from the stored `zr = Ē⁻¹R_cl` without another solve: the four null modes of `E` are orthogonal to
    /// `R` (`Γ_h` annihilates translations and the in-plane rotation for isoparametric elements), so the
    /// multiplier part `μ` of `solve_classical` vanishes up to round-off and only the null-mode
    /// normalization `D4ᵀ v = 0` remains to apply.
    pub fn zeroth_order_warping(&self) -> Mat<f64> {
        let mut v = Mat::<f64>::from_fn(self.n, 4, |i, j| -self.zr[(i, j)]);
        for col in 0..4 {
            let d4v = nalgebra::Vector4::from_fn(|q, _| dot_cols(&self.constraints, q, &v, col));
            let alpha = self.d4t_r_inv * d4v;
            sub_comb4(&mut v, col, &self.modes, &alpha);
        }
        v
    }
}

/// Warping fields of the Giavotto solution per unit generalized force `[F1, F2, F3, M1, M2, M3]`
/// (column `j` = response to a unit force component `j`): `x` warping (n×6), `dx` its x1-derivative (n×6),
/// `y` the rigid-section strains ψ (6×6, rows `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`).
#[derive(Debug, Clone)]
pub struct GiavottoSolution {
    pub x: Mat<f64>,
    pub dx: Mat<f64>,
    pub y: Matrix6<f64>,
    /// 6x6 compliance, `[γ11, 2γ12, 2γ13, κ1, κ2, κ3] = compliance · [F1, F2, F3, M1, M2, M3]`.
    pub compliance: Matrix6<f64>,
}

/// `T_r` of §2.5 in VABS order: Saint-Venant equilibrium `M' = −e1 × F` gives `M2' = F3` and
/// `M3' = −F2` (constant forces, no distributed load).
fn t_r() -> Matrix6<f64> {
    let mut t = Matrix6::zeros();
    t[(4, 2)] = 1.0;
    t[(5, 1)] = -1.0;
    t
}

/// `(C z, Cᵀ z, M z)` for the n×4 block `z`, in ONE pass over the pattern that `E`, `C` and `M` share
/// (`assembly`): the three products cost one traversal of the index arrays instead of three.
fn shared_pattern_products4(m: &SectionMatrices, z: &Mat<f64>) -> [Mat<f64>; 3] {
    if m.split {
        shared_pattern_products4_split(m, z)
    } else {
        shared_pattern_products4_full(m, z)
    }
}

/// [`shared_pattern_products4`] for a split section (`SectionMatrices::split`): an entry of `C` is
/// exactly zero unless exactly one of its row and column is a `w1` dof, an entry of `M` unless both or
/// neither are, so each entry feeds either `M z` or `C z`, `Cᵀ z`. The skipped terms are products with
/// an exact zero, so the sums are the same bits as the full pass.
fn shared_pattern_products4_split(m: &SectionMatrices, z: &Mat<f64>) -> [Mat<f64>; 3] {
    let n = z.nrows();
    let cp = m.c.symbolic().col_ptr();
    let ri = m.c.symbolic().row_idx();
    let (cv, mv) = (m.c.val(), m.m.val());
    let zr: Vec<[f64; 4]> = (0..n).map(|i| std::array::from_fn(|q| z[(i, q)])).collect();
    let mut cz = vec![[0.0; 4]; n];
    let mut mz = vec![[0.0; 4]; n];
    let mut ctz = vec![[0.0; 4]; n];
    for j in 0..n {
        let zj = zr[j];
        let mut acc = [0.0; 4];
        let range = cp[j]..cp[j + 1];
        // rows come in node triples (3a, 3a + 1, 3a + 2) (`assembly::Pattern`)
        debug_assert!(
            range.len() % 3 == 0 && ri[range.clone()].iter().step_by(3).all(|r| r % 3 == 0)
        );
        for ((rows, cs), ms) in ri[range.clone()]
            .chunks_exact(3)
            .zip(cv[range.clone()].chunks_exact(3))
            .zip(mv[range].chunks_exact(3))
        {
            for t in 0..3 {
                let i = rows[t];
                if (t == 0) == (j % 3 == 0) {
                    let (mm, mzi) = (ms[t], &mut mz[i]);
                    for q in 0..4 {
                        mzi[q] += mm * zj[q];
                    }
                } else {
                    let (c, zi, czi) = (cs[t], zr[i], &mut cz[i]);
                    for q in 0..4 {
                        czi[q] += c * zj[q];
                        acc[q] += c * zi[q];
                    }
                }
            }
        }
        ctz[j] = acc;
    }
    let to_mat = |v: &[[f64; 4]]| Mat::<f64>::from_fn(n, 4, |i, q| v[i][q]);
    [to_mat(&cz), to_mat(&ctz), to_mat(&mz)]
}

/// [`shared_pattern_products4`] over every entry.
fn shared_pattern_products4_full(m: &SectionMatrices, z: &Mat<f64>) -> [Mat<f64>; 3] {
    let n = z.nrows();
    let cp = m.c.symbolic().col_ptr();
    let ri = m.c.symbolic().row_idx();
    debug_assert_eq!(cp, m.m.symbolic().col_ptr());
    let (cv, mv) = (m.c.val(), m.m.val());
    let zr: Vec<[f64; 4]> = (0..n).map(|i| std::array::from_fn(|q| z[(i, q)])).collect();
    let mut cz = vec![[0.0; 4]; n];
    let mut mz = vec![[0.0; 4]; n];
    let mut ctz = vec![[0.0; 4]; n];
    for j in 0..n {
        let zj = zr[j];
        let mut acc = [0.0; 4];
        let range = cp[j]..cp[j + 1];
        for ((&i, &c), &mm) in ri[range.clone()]
            .iter()
            .zip(&cv[range.clone()])
            .zip(&mv[range])
        {
            let zi = zr[i];
            let (czi, mzi) = (&mut cz[i], &mut mz[i]);
            for q in 0..4 {
                czi[q] += c * zj[q];
                mzi[q] += mm * zj[q];
                acc[q] += c * zi[q];
            }
        }
        ctz[j] = acc;
    }
    let to_mat = |v: &[[f64; 4]]| Mat::<f64>::from_fn(n, 4, |i, q| v[i][q]);
    [to_mat(&cz), to_mat(&ctz), to_mat(&mz)]
}

/// `aᵀ b` for an n×p and an n×q block.
fn tr_mul(a: &Mat<f64>, b: &Mat<f64>) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(a.ncols(), b.ncols(), |i, j| dot_cols(a, i, b, j))
}

/// The §2.5 steps: two multi-RHS solves with the factored `K`, then the compliance as a quadratic form.
///
/// The first solve (`E dX + R dY = 0`, `Rᵀ dX + A dY = T_r`) has a zero warping load, so in the gauge of
/// [`SaddleSystem::solve_giavotto`] its warping is `dX = −Ē⁻¹R_cl P = −zr P` (P the 4x6 classical strain
/// response): no triangular solve is needed, and every sparse product with `dX` is a product with the
/// four columns of `zr` (computed once, then combined). Only the second solve (6 right-hand sides) uses
/// the factor.
pub fn giavotto(m: &SectionMatrices, sys: &SaddleSystem) -> GiavottoSolution {
    let n = sys.n;
    let tr = t_r();
    // dY (classical rows) = Ā⁻¹ T_r,cl; dX = −zr P.
    let mut p = nalgebra::SMatrix::<f64, 4, 6>::zeros();
    let mut dy = Matrix6::zeros();
    for col in 0..NPSI {
        let g = nalgebra::Vector4::from_fn(|i, _| tr[(CLASSICAL[i], col)]);
        let pc = sys.a_cl_inv * g;
        for i in 0..4 {
            p[(i, col)] = pc[i];
            dy[(CLASSICAL[i], col)] = pc[i];
        }
    }
    let zr = &sys.zr;
    let dx = Mat::<f64>::from_fn(n, NPSI, |r, col| {
        -(0..4).map(|i| zr[(r, i)] * p[(i, col)]).sum::<f64>()
    });
    let [czr, ctzr, mzr] = shared_pattern_products4(m, zr);
    // rows u: (Cᵀ − C) dX + L dY = −((Cᵀ − C) zr) P + L dY;   rows ψ: I − Lᵀ dX
    let mut f2 = Mat::<f64>::zeros(n, NPSI);
    for j in 0..NPSI {
        let dst = f2.col_as_slice_mut(j);
        for q in 0..4 {
            let c = p[(q, j)];
            if c == 0.0 {
                continue;
            }
            for ((d, a), b) in dst
                .iter_mut()
                .zip(ctzr.col_as_slice(q))
                .zip(czr.col_as_slice(q))
            {
                *d -= (a - b) * c;
            }
        }
        add_block_times(&mut f2, j, &m.l, &dy, 1.0);
    }
    let ldx = small_tr_mul(&m.l, &dx);
    let g2 = Mat::<f64>::from_fn(
        NPSI,
        NPSI,
        |i, j| if i == j { 1.0 } else { 0.0 } - ldx[(i, j)],
    );
    let (x, yv) = sys.solve_giavotto(&f2, &g2);
    let y = Matrix6::from_fn(|i, j| yv[(i, j)]);

    // F = [X; dX; Y]ᵀ [[E, C, R], [Cᵀ, M, L], [Rᵀ, Lᵀ, A]] [X; dX; Y], term by term with dX = −zr P:
    // Xᵀ E X + (Xᵀ C dX + its transpose) + dXᵀ M dX + (Xᵀ R + dXᵀ L) Y + Yᵀ (Rᵀ X + Lᵀ dX + A Y).
    // Xᵀ E X without a product with E: X solves Ē X = f2 − R Y on the free dofs and is zero at the pinned
    // ones, so Xᵀ E X = Xᵀ (f2 − R Y) = Xᵀ f2 − (Rᵀ X)ᵀ Y (equal up to the solve's round-off).
    let rx = small_tr_mul(&m.r, &x);
    let xex = small_tr_mul(&x, &f2) - rx.transpose() * y;
    let xczr = tr_mul(&x, &czr); // 6x4
    let zmz = tr_mul(zr, &mzr); // 4x4
    let pd = nalgebra::DMatrix::from_fn(4, NPSI, |i, j| p[(i, j)]);
    let xcdx_d = -(&xczr * &pd);
    let dxmdx_d = pd.transpose() * zmz * &pd;
    let xcdx = Matrix6::from_fn(|i, j| xcdx_d[(i, j)]);
    let dxmdx = Matrix6::from_fn(|i, j| dxmdx_d[(i, j)]);
    let f = xex
        + xcdx
        + xcdx.transpose()
        + dxmdx
        + rx.transpose() * y
        + ldx.transpose() * y
        + y.transpose() * (rx + ldx + m.a * y);
    let compliance = (f + f.transpose()) * 0.5;
    GiavottoSolution {
        x,
        dx,
        y,
        compliance,
    }
}

/// `out[:, j] += s · a · b[:, j]` for an n×6 block `a` and a 6x6 `b`.
fn add_block_times(out: &mut Mat<f64>, j: usize, a: &Mat<f64>, b: &Matrix6<f64>, s: f64) {
    for q in 0..NPSI {
        let c = s * b[(q, j)];
        if c == 0.0 {
            continue;
        }
        for (o, v) in out.col_as_slice_mut(j).iter_mut().zip(a.col_as_slice(q)) {
            *o += v * c;
        }
    }
}

/// `Aᵀ B` of two n×6 blocks.
pub fn small_tr_mul(a: &Mat<f64>, b: &Mat<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| dot_cols(a, i, b, j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::assemble;
    use crate::mesh_gen::{self, ElementKind};
    use crate::model::SectionModel;
    use shared::Material;

    /// The split product skips only products with exact zeros of `C` and `M`: the same values as the
    /// full pass, bit for bit up to the sign of zero (an invariant of the implementation).
    #[test]
    fn the_split_products_equal_the_full_ones() {
        let iso = Material::Isotropic {
            E: 70e9,
            nu: 0.33,
            rho: 2700.0,
        };
        let mesh = mesh_gen::rectangle(0.1, 0.05, 5, 3, ElementKind::Quad8, "iso", iso).unwrap();
        let m = assemble(&SectionModel::build(&mesh).unwrap());
        assert!(m.split);
        let z = Mat::<f64>::from_fn(m.e.nrows(), 4, |i, q| ((7 * i + 3 * q) % 11) as f64 - 5.0);
        let split = shared_pattern_products4_split(&m, &z);
        let full = shared_pattern_products4_full(&m, &z);
        for (a, b) in split.iter().zip(&full) {
            for q in 0..4 {
                assert!(a.col_as_slice(q) == b.col_as_slice(q));
            }
        }
    }
}

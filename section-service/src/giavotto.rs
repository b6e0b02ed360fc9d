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
//!   with a fill-reducing (AMD) ordering;
//! - the 2 shear strains of ψ are set to zero (their effect lives in the out-of-plane rotation modes of u),
//!   so only the 4 classical ψ remain, eliminated through their 4x4 Schur complement
//!   `Ā = A_cc − R_clᵀ Ē⁻¹ R_cl`, which is exactly the classical stiffness of §2.4.
//!
//! Bordering with dense rows inside a sparse LU would make the fill (and memory) explode; the Schur
//! complement keeps the dense part 4x4. Warping fields are finally normalized, where a caller needs a
//! definite gauge, to the area-weighted constraints `∫w dA = 0`, `∫(x2 w3 − x3 w2) dA = 0` (§2.3, VABS
//! `VᵀHΨ = 0`, architecture.md §2 `exact`).
use crate::assembly::{spmm_add, spmm_t_add, SectionMatrices, CLASSICAL, NPSI};
use crate::error::SectionError;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Mat, Side};
use nalgebra::{Matrix4, Matrix6};

/// The factored, pinned warping operator `Ē` and the small matrices of the classical Schur complement.
#[derive(Debug, Clone)]
pub struct SaddleSystem {
    /// Warping dofs `n` (3 per node).
    pub n: usize,
    /// The 4 pinned dofs (their warping is zero in the pinned gauge).
    pub pinned: [usize; 4],
    /// Free-dof index of each dof (`usize::MAX` for pinned ones).
    pub free_index: Vec<usize>,
    /// Sparse Cholesky of `Ē` (free dofs only); its symbolic part can be reused for matrices with the
    /// same pattern.
    pub llt: Llt<usize, f64>,
    /// `Ē⁻¹ R_cl` (n×4, zero at pinned dofs).
    zr: Mat<f64>,
    r_cl: Mat<f64>,
    /// Classical stiffness `Ā = A_cc − R_clᵀ Ē⁻¹ R_cl` (order `[γ11, κ1, κ2, κ3]`) and its inverse.
    pub a_cl: Matrix4<f64>,
    a_cl_inv: Matrix4<f64>,
    rt_d4_inv: Matrix4<f64>,
    d4t_r_inv: Matrix4<f64>,
    modes: Mat<f64>,
    constraints: Mat<f64>,
}

fn dot_cols(a: &Mat<f64>, i: usize, b: &Mat<f64>, j: usize) -> f64 {
    a.col_as_slice(i)
        .iter()
        .zip(b.col_as_slice(j))
        .map(|(x, y)| x * y)
        .sum()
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
fn choose_pins(m: &SectionMatrices) -> [usize; 4] {
    let nn = m.e.nrows() / 3;
    let x = |a: usize| [m.modes[(3 * a + 2, 3)], -m.modes[(3 * a + 1, 3)]];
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

impl SaddleSystem {
    /// Pin, factor `Ē` (sparse Cholesky) and form the classical Schur complement.
    pub fn factor(m: &SectionMatrices) -> Result<Self, SectionError> {
        let n = m.e.nrows();
        let pinned = choose_pins(m);
        let mut free_index = vec![0usize; n];
        let mut nf = 0;
        for (i, f) in free_index.iter_mut().enumerate() {
            if pinned.contains(&i) {
                *f = usize::MAX;
            } else {
                *f = nf;
                nf += 1;
            }
        }
        let ecp = m.e.symbolic().col_ptr();
        let eri = m.e.symbolic().row_idx();
        let ev = m.e.val();
        let mut col_ptr = Vec::with_capacity(nf + 1);
        let mut row_idx = Vec::with_capacity(ev.len() / 2 + n);
        let mut val = Vec::with_capacity(ev.len() / 2 + n);
        col_ptr.push(0);
        for j in 0..n {
            let fj = free_index[j];
            if fj == usize::MAX {
                continue;
            }
            for p in ecp[j]..ecp[j + 1] {
                let fi = free_index[eri[p]];
                if fi != usize::MAX && fi >= fj {
                    row_idx.push(fi);
                    val.push(ev[p]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let sym = SymbolicSparseColMat::new_checked(nf, nf, col_ptr, None, row_idx);
        let ebar = SparseColMat::new(sym, val);
        let llt = ebar.sp_cholesky(Side::Lower).map_err(|e| {
            SectionError::numerical(
                "singular_system",
                format!(
                    "the warping operator is not positive definite after removing rigid modes \
                     (mechanism in the mesh?): {e:?}"
                ),
            )
        })?;
        let r_cl = Mat::<f64>::from_fn(n, 4, |i, j| m.r[(i, CLASSICAL[j])]);
        let rt_d4 = Matrix4::from_fn(|i, j| dot_cols(&m.modes, i, &m.constraints, j));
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
    pub fn solve_pinned(&self, f: &Mat<f64>) -> Mat<f64> {
        let nf = self.n - 4;
        let mut rhs = Mat::<f64>::zeros(nf, f.ncols());
        for k in 0..f.ncols() {
            let src = f.col_as_slice(k);
            let dst = rhs.col_as_slice_mut(k);
            for (&fi, &v) in self.free_index.iter().zip(src) {
                if fi != usize::MAX {
                    dst[fi] = v;
                }
            }
        }
        self.llt.solve_in_place(&mut rhs);
        let mut out = Mat::<f64>::zeros(self.n, f.ncols());
        for k in 0..f.ncols() {
            let src = rhs.col_as_slice(k);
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
        let mut u = self.solve_pinned(f);
        let mut psi = Mat::<f64>::zeros(NPSI, k);
        for col in 0..k {
            let rhs = nalgebra::Vector4::from_fn(|i, _| {
                g[(CLASSICAL[i], col)]
                    - (0..self.n)
                        .map(|r| self.r_cl[(r, i)] * u[(r, col)])
                        .sum::<f64>()
            });
            let pc = self.a_cl_inv * rhs;
            for i in 0..4 {
                psi[(CLASSICAL[i], col)] = pc[i];
            }
            for r in 0..self.n {
                let mut s = 0.0;
                for i in 0..4 {
                    s += self.zr[(r, i)] * pc[i];
                }
                u[(r, col)] -= s;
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

/// The §2.5 steps: two multi-RHS solves with the factored `K`, then the compliance as a quadratic form.
pub fn giavotto(m: &SectionMatrices, sys: &SaddleSystem) -> GiavottoSolution {
    let n = sys.n;
    let tr = t_r();
    let g1 = Mat::<f64>::from_fn(NPSI, NPSI, |i, j| tr[(i, j)]);
    let (dx, dyv) = sys.solve_giavotto(&Mat::<f64>::zeros(n, NPSI), &g1);
    let dy = Matrix6::from_fn(|i, j| dyv[(i, j)]);
    // rows u: (Cᵀ − C) dX + L dY;   rows ψ: I − Lᵀ dX
    let mut f2 = Mat::<f64>::zeros(n, NPSI);
    spmm_t_add(&m.c, &dx, &mut f2);
    let mut cdx = Mat::<f64>::zeros(n, NPSI);
    spmm_add(&m.c, &dx, &mut cdx);
    let ldx = small_tr_mul(&m.l, &dx);
    for j in 0..NPSI {
        add_block_times(&mut f2, j, &m.l, &dy, 1.0);
        for (fi, ci) in f2.col_as_slice_mut(j).iter_mut().zip(cdx.col_as_slice(j)) {
            *fi -= ci;
        }
    }
    let g2 = Mat::<f64>::from_fn(
        NPSI,
        NPSI,
        |i, j| if i == j { 1.0 } else { 0.0 } - ldx[(i, j)],
    );
    let (x, yv) = sys.solve_giavotto(&f2, &g2);
    let y = Matrix6::from_fn(|i, j| yv[(i, j)]);

    // F = [X; dX; Y]ᵀ [[E, C, R], [Cᵀ, M, L], [Rᵀ, Lᵀ, A]] [X; dX; Y]
    let mut top = Mat::<f64>::zeros(n, NPSI); // E X + C dX + R Y
    spmm_add(&m.e, &x, &mut top);
    spmm_add(&m.c, &dx, &mut top);
    let mut mid = Mat::<f64>::zeros(n, NPSI); // Cᵀ X + M dX + L Y
    spmm_t_add(&m.c, &x, &mut mid);
    spmm_add(&m.m, &dx, &mut mid);
    for j in 0..NPSI {
        add_block_times(&mut top, j, &m.r, &y, 1.0);
        add_block_times(&mut mid, j, &m.l, &y, 1.0);
    }
    let rx = small_tr_mul(&m.r, &x);
    let f = small_tr_mul(&x, &top) + small_tr_mul(&dx, &mid) + y.transpose() * (rx + ldx + m.a * y);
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

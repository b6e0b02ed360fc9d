//! The Giavotto/BECAS equilibrium route to the 6x6 compliance (`section-analysis.md` §2.5, as in GXBeam
//! `compliance_matrix`), on ONE sparse LU factorization of the saddle system
//!
//! ```text
//!     K = [[E,  R, D],
//!          [Rᵀ, A, 0],
//!          [Dᵀ, 0, 0]]     unknowns (u: n warping dofs, ψ: 6 rigid-section strains, λ: 6 multipliers)
//! ```
//!
//! Why six constraints and not four: with ψ among the unknowns the out-of-plane rotations of the warping
//! (`w1 = x2`, `w1 = x3`) combined with opposite shear strains `2γ12`, `2γ13` are zero-energy modes too, so
//! the 4 null-mode constraints of `E` alone (§2.3) leave `K` singular. The two extra rows fix that gauge;
//! they do not change the compliance (§2.3: "4 or 6 constraints give identical 6x6" is about this gauge).
//! All six constraints are area-weighted (`∫ Nᵀ m_k dA`, §2.3 `HΨ`), each column scaled to the magnitude of
//! `E`'s diagonal for pivoting.
//!
//! The same factorization also solves every classical (Euler–Bernoulli) problem `E v + D4 μ = b`,
//! `D4ᵀ v = 0` (4 area-weighted null-mode constraints, as VABS and §2.4), see [`SaddleSystem::solve_classical`]:
//! the shear strains of ψ are folded back into the out-of-plane rotation modes of `v`.
use crate::assembly::{spmm_add, spmm_t_add, SectionMatrices, CLASSICAL, NPSI};
use crate::error::SectionError;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;
use nalgebra::{Matrix4, Matrix6, SMatrix};

/// The factored saddle system plus the small matrices the classical solves need.
#[derive(Debug, Clone)]
pub struct SaddleSystem {
    /// Warping dofs `n`; the system size is `n + 12`.
    pub n: usize,
    lu: Lu<usize, f64>,
    /// Solutions for a unit ψ-row load on each classical strain (`(n+12)×4`).
    z: Mat<f64>,
    psi_cc_inv: Matrix4<f64>,
    rt_d4_inv: Matrix4<f64>,
    rho_t_d4: SMatrix<f64, 2, 4>,
    d4t_r_inv: Matrix4<f64>,
    /// Nodal rigid modes (`SectionMatrices::modes`) and unscaled constraint columns.
    modes: Mat<f64>,
    constraints: Mat<f64>,
}

fn dot_cols(a: &Mat<f64>, i: usize, b: &Mat<f64>, j: usize) -> f64 {
    let mut s = 0.0;
    for r in 0..a.nrows() {
        s += a[(r, i)] * b[(r, j)];
    }
    s
}

impl SaddleSystem {
    /// Build and factor `K` (sparse LU with partial pivoting and a fill-reducing column ordering).
    pub fn factor(m: &SectionMatrices) -> Result<Self, SectionError> {
        let n = m.e.nrows();
        let nt = n + 2 * NPSI;
        let ecp = m.e.symbolic().col_ptr();
        let eri = m.e.symbolic().row_idx();
        let ev = m.e.val();
        let mut emax: f64 = 0.0;
        for j in 0..n {
            for p in ecp[j]..ecp[j + 1] {
                if eri[p] == j {
                    emax = emax.max(ev[p].abs());
                }
            }
        }
        let mut scale = [1.0; NPSI];
        for (k, s) in scale.iter_mut().enumerate() {
            let cmax = (0..n).fold(0.0f64, |acc, i| acc.max(m.constraints[(i, k)].abs()));
            if cmax > 0.0 && emax > 0.0 {
                *s = emax / cmax;
            }
        }
        let mut col_ptr = Vec::with_capacity(nt + 1);
        let mut row_idx = Vec::with_capacity(ev.len() + 24 * n);
        let mut val = Vec::with_capacity(ev.len() + 24 * n);
        col_ptr.push(0);
        for j in 0..n {
            for p in ecp[j]..ecp[j + 1] {
                row_idx.push(eri[p]);
                val.push(ev[p]);
            }
            for q in 0..NPSI {
                let v = m.r[(j, q)];
                if v != 0.0 {
                    row_idx.push(n + q);
                    val.push(v);
                }
            }
            for k in 0..NPSI {
                let v = m.constraints[(j, k)];
                if v != 0.0 {
                    row_idx.push(n + NPSI + k);
                    val.push(scale[k] * v);
                }
            }
            col_ptr.push(row_idx.len());
        }
        for q in 0..NPSI {
            for i in 0..n {
                let v = m.r[(i, q)];
                if v != 0.0 {
                    row_idx.push(i);
                    val.push(v);
                }
            }
            for i in 0..NPSI {
                row_idx.push(n + i);
                val.push(m.a[(i, q)]);
            }
            col_ptr.push(row_idx.len());
        }
        for (k, &sk) in scale.iter().enumerate() {
            for i in 0..n {
                let v = m.constraints[(i, k)];
                if v != 0.0 {
                    row_idx.push(i);
                    val.push(sk * v);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let sym = SymbolicSparseColMat::new_checked(nt, nt, col_ptr, None, row_idx);
        let k = SparseColMat::new(sym, val);
        let lu = k.sp_lu().map_err(|e| {
            SectionError::numerical(
                "singular_system",
                format!("the section's saddle system could not be factored: {e:?}"),
            )
        })?;
        let mut z = Mat::<f64>::zeros(nt, 4);
        for (j, &c) in CLASSICAL.iter().enumerate() {
            z[(n + c, j)] = 1.0;
        }
        lu.solve_in_place(&mut z);
        let psi_cc = Matrix4::from_fn(|i, j| z[(n + CLASSICAL[i], j)]);
        let psi_cc_inv = psi_cc.try_inverse().ok_or_else(|| {
            SectionError::numerical("singular_system", "classical compliance is singular")
        })?;
        let rt_d4 = Matrix4::from_fn(|i, j| dot_cols(&m.modes, i, &m.constraints, j));
        let rt_d4_inv = rt_d4.try_inverse().ok_or_else(|| {
            SectionError::numerical("singular_system", "rigid-mode constraints are singular")
        })?;
        let rho_t_d4 =
            SMatrix::<f64, 2, 4>::from_fn(|i, j| dot_cols(&m.modes, 4 + i, &m.constraints, j));
        let sys = SaddleSystem {
            n,
            lu,
            z,
            psi_cc_inv,
            rt_d4_inv,
            rho_t_d4,
            d4t_r_inv: rt_d4_inv.transpose(),
            modes: m.modes.clone(),
            constraints: m.constraints.clone(),
        };
        if !sys.psi_cc_inv.iter().all(|v| v.is_finite()) {
            return Err(SectionError::numerical(
                "singular_system",
                "the factorization produced non-finite values",
            ));
        }
        Ok(sys)
    }

    /// Solve `K x = rhs` in place (`rhs` is `(n+12)×k`; rows `n..n+6` are ψ loads, the last 6 rows the
    /// (scaled) constraint right-hand sides).
    pub fn solve_in_place(&self, rhs: &mut Mat<f64>) {
        self.lu.solve_in_place(rhs);
    }

    /// Classical warping: solve `E v + D4 μ = b` with `D4ᵀ v = 0` (the 4 area-weighted null-mode
    /// constraints of §2.3/VABS `VᵀHΨ = 0`) for each column of `b` (`n×k`), with the factorization of `K`.
    ///
    /// For a strain mode `Γ_g` (3-D strain field per unit amplitude) the warping that minimizes the energy
    /// is `solve_classical(−∫(Γ_h N)ᵀ D Γ_g dA)`; `b` need not be orthogonal to the null modes (VABS's
    /// first-order right-hand side is not), `μ` then absorbs its null-mode part.
    ///
    /// Derivation (why this is exact): with the ψ-row load chosen as `ρᵀ(b − D4 μ)` on the shear rows and
    /// the classical ψ components driven to zero with the 4 stored unit solutions, the multipliers of the
    /// two extra (out-of-plane rotation) constraints vanish, and `v = u + ρ ψ_shear` satisfies the classical
    /// equations; the null-mode part is then fixed by `D4ᵀ v = 0`.
    pub fn solve_classical(&self, b: &Mat<f64>) -> Mat<f64> {
        let n = self.n;
        let k = b.ncols();
        let mut rhs = Mat::<f64>::zeros(n + 2 * NPSI, k);
        for col in 0..k {
            let mut rb = nalgebra::Vector4::zeros();
            let mut rhob = nalgebra::Vector2::zeros();
            for i in 0..n {
                let v = b[(i, col)];
                rhs[(i, col)] = v;
                if v != 0.0 {
                    for q in 0..4 {
                        rb[q] += self.modes[(i, q)] * v;
                    }
                    rhob[0] += self.modes[(i, 4)] * v;
                    rhob[1] += self.modes[(i, 5)] * v;
                }
            }
            let mu = self.rt_d4_inv * rb;
            let fs = rhob - self.rho_t_d4 * mu;
            rhs[(n + 1, col)] = fs[0];
            rhs[(n + 2, col)] = fs[1];
        }
        self.lu.solve_in_place(&mut rhs);
        let mut v = Mat::<f64>::zeros(n, k);
        for col in 0..k {
            let psi_cl = nalgebra::Vector4::from_fn(|i, _| rhs[(n + CLASSICAL[i], col)]);
            let c = -(self.psi_cc_inv * psi_cl);
            let mut s2 = rhs[(n + 1, col)];
            let mut s3 = rhs[(n + 2, col)];
            for j in 0..4 {
                s2 += self.z[(n + 1, j)] * c[j];
                s3 += self.z[(n + 2, j)] * c[j];
            }
            for i in 0..n {
                let mut u = rhs[(i, col)];
                for j in 0..4 {
                    u += self.z[(i, j)] * c[j];
                }
                v[(i, col)] = u + self.modes[(i, 4)] * s2 + self.modes[(i, 5)] * s3;
            }
            // fix the null-mode part: D4ᵀ (v − r α) = 0
            let d4v = nalgebra::Vector4::from_fn(|q, _| {
                (0..n)
                    .map(|i| self.constraints[(i, q)] * v[(i, col)])
                    .sum::<f64>()
            });
            let alpha = self.d4t_r_inv * d4v;
            for i in 0..n {
                let mut s = 0.0;
                for q in 0..4 {
                    s += self.modes[(i, q)] * alpha[q];
                }
                v[(i, col)] -= s;
            }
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
    let nt = n + 2 * NPSI;
    let tr = t_r();
    let mut s1 = Mat::<f64>::zeros(nt, NPSI);
    for i in 0..NPSI {
        for j in 0..NPSI {
            s1[(n + i, j)] = tr[(i, j)];
        }
    }
    sys.solve_in_place(&mut s1);
    let dx = Mat::<f64>::from_fn(n, NPSI, |i, j| s1[(i, j)]);
    let dy = Matrix6::from_fn(|i, j| s1[(n + i, j)]);
    // rows u: (Cᵀ − C) dX + L dY;   rows ψ: I − Lᵀ dX
    let mut u_rhs = Mat::<f64>::zeros(n, NPSI);
    spmm_t_add(&m.c, &dx, &mut u_rhs);
    let mut cdx = Mat::<f64>::zeros(n, NPSI);
    spmm_add(&m.c, &dx, &mut cdx);
    let ldx = small_tr_mul(&m.l, &dx);
    let mut s2 = Mat::<f64>::zeros(nt, NPSI);
    for j in 0..NPSI {
        for i in 0..n {
            let mut ldy = 0.0;
            for q in 0..NPSI {
                ldy += m.l[(i, q)] * dy[(q, j)];
            }
            s2[(i, j)] = u_rhs[(i, j)] - cdx[(i, j)] + ldy;
        }
        for i in 0..NPSI {
            s2[(n + i, j)] = if i == j { 1.0 } else { 0.0 } - ldx[(i, j)];
        }
    }
    sys.solve_in_place(&mut s2);
    let x = Mat::<f64>::from_fn(n, NPSI, |i, j| s2[(i, j)]);
    let y = Matrix6::from_fn(|i, j| s2[(n + i, j)]);

    // F = [X; dX; Y]ᵀ [[E, C, R], [Cᵀ, M, L], [Rᵀ, Lᵀ, A]] [X; dX; Y]
    let mut top = Mat::<f64>::zeros(n, NPSI); // E X + C dX + R Y
    spmm_add(&m.e, &x, &mut top);
    spmm_add(&m.c, &dx, &mut top);
    let mut mid = Mat::<f64>::zeros(n, NPSI); // Cᵀ X + M dX + L Y
    spmm_t_add(&m.c, &x, &mut mid);
    spmm_add(&m.m, &dx, &mut mid);
    for j in 0..NPSI {
        for i in 0..n {
            let (mut ry, mut ly) = (0.0, 0.0);
            for q in 0..NPSI {
                ry += m.r[(i, q)] * y[(q, j)];
                ly += m.l[(i, q)] * y[(q, j)];
            }
            top[(i, j)] += ry;
            mid[(i, j)] += ly;
        }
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

/// `Aᵀ B` of two n×6 blocks.
pub fn small_tr_mul(a: &Mat<f64>, b: &Mat<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| dot_cols(a, i, b, j))
}

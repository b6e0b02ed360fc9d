//! The VABS route to the generalized Timoshenko 6x6 (`docs/theory/section-analysis.md` §2.6): zeroth- and
//! first-order warping with 4 null-mode constraints, then the transformation to Timoshenko form.
//! An independent cross-check of the Giavotto route (same FE matrices, different algebra).
use crate::assembly::{spmm_add, spmm_t_add, SectionMatrices};
use crate::classical::{classical_stiffness, zeroth_order_warping};
use crate::saddle::SaddleSystem;
use faer::Mat;
use nalgebra::{Matrix2, Matrix4, Matrix6, SMatrix};
use shared::matrix::CLASSICAL;

fn tr4(a: &Mat<f64>, b: &Mat<f64>) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| (0..a.nrows()).map(|r| a[(r, i)] * b[(r, j)]).sum())
}

/// Timoshenko 6x6 stiffness in VABS order `[F1, F2, F3, M1, M2, M3]` x `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`.
pub fn vabs_timoshenko(m: &SectionMatrices, sys: &SaddleSystem) -> Option<Matrix6<f64>> {
    let n = sys.n;
    let v0 = zeroth_order_warping(m, sys);
    let a = classical_stiffness(m, &v0);
    let l4 = Mat::<f64>::from_fn(n, 4, |i, j| m.l[(i, CLASSICAL[j])]);
    // E V̂1 = (D_hlᵀ − D_hl) V̂0 + D_lε
    let mut cv0 = Mat::<f64>::zeros(n, 4);
    spmm_add(&m.c, &v0, &mut cv0);
    let mut ctv0 = Mat::<f64>::zeros(n, 4);
    spmm_t_add(&m.c, &v0, &mut ctv0);
    let b1 = Mat::<f64>::from_fn(n, 4, |i, j| ctv0[(i, j)] - cv0[(i, j)] + l4[(i, j)]);
    let v1 = sys.solve_classical(&b1);
    // B = V̂0ᵀ D_hl V̂0 + D_lεᵀ V̂0;  C = V̂0ᵀ D_ll V̂0 + V̂1ᵀ (D_hl V̂0 + D_hlᵀ V̂0 + D_lε)
    let bm = tr4(&v0, &cv0) + tr4(&l4, &v0);
    let mut mv0 = Mat::<f64>::zeros(n, 4);
    spmm_add(&m.m, &v0, &mut mv0);
    let s = Mat::<f64>::from_fn(n, 4, |i, j| cv0[(i, j)] + ctv0[(i, j)] + l4[(i, j)]);
    let cm = tr4(&v0, &mv0) + tr4(&v1, &s);
    let cm = (cm + cm.transpose()) * 0.5;
    let ainv = a.try_inverse()?;
    // P: rows γ11, κ1, κ2, κ3; columns 2γ12, 2γ13
    let mut p = SMatrix::<f64, 4, 2>::zeros();
    p[(2, 1)] = -1.0;
    p[(3, 0)] = 1.0;
    let q = ainv * p;
    let g = (q.transpose() * (cm - bm.transpose() * ainv * bm) * q).try_inverse()?;
    let g: Matrix2<f64> = (g + g.transpose()) * 0.5;
    let y = bm.transpose() * q * g;
    let x = a + y * g.try_inverse()? * y.transpose();
    // [[X, Y], [Yᵀ, G]] in (γ11, κ1, κ2, κ3, 2γ12, 2γ13) → VABS order
    let pos = [0usize, 3, 4, 5, 1, 2];
    let mut k = Matrix6::zeros();
    for i in 0..6 {
        for j in 0..6 {
            let v = match (i < 4, j < 4) {
                (true, true) => x[(i, j)],
                (true, false) => y[(i, j - 4)],
                (false, true) => y[(j, i - 4)],
                (false, false) => g[(i - 4, j - 4)],
            };
            k[(pos[i], pos[j])] = v;
        }
    }
    Some(k)
}

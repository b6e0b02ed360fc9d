//! The Giavotto/BECAS equilibrium route to the 6x6 compliance (`docs/theory/section-analysis.md` §2.5, as in GXBeam
//! `compliance_matrix`): two multi-right-hand-side solves of the pinned saddle system (`saddle`), then the
//! compliance as a quadratic form over the shared-pattern matrices.
use crate::assembly::{SectionMatrices, NPSI};
use crate::dense::dot_cols;
use crate::saddle::SaddleSystem;
use faer::Mat;
use nalgebra::Matrix6;
use shared::matrix::CLASSICAL;
use std::borrow::Cow;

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

/// The classical strains of the first §2.5 solve per unit force: `P = Ā⁻¹ T_r,cl` (4x6) and `dY`, the
/// 6x6 with `P` in its classical rows (`CLASSICAL`) and zero shear rows.
fn first_solve_strains(sys: &SaddleSystem) -> (nalgebra::SMatrix<f64, 4, 6>, Matrix6<f64>) {
    let tr = t_r();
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
    (p, dy)
}

/// The warping derivative `dx = dX = −zr P` (n×6) of the Giavotto solution (`P` of
/// [`first_solve_strains`]): what [`giavotto_with_products`] keeps with `keep_dx`, for a caller that
/// formed the rest without it.
pub(crate) fn warping_derivative(sys: &SaddleSystem) -> Mat<f64> {
    let (p, _) = first_solve_strains(sys);
    // `−Σ_i zr_i p_i,col` row by row, the four terms summed in the order of `Iterator::sum` (from
    // −0.0, left to right): column by column over slices, the same sums
    let mut dx = Mat::<f64>::from_fn(sys.n, NPSI, |_, _| -0.0);
    for col in 0..NPSI {
        let d = dx.col_as_slice_mut(col);
        for i in 0..4 {
            let c = p[(i, col)];
            for (d, z) in d.iter_mut().zip(sys.zr.col_as_slice(i)) {
                *d += z * c;
            }
        }
        for v in d.iter_mut() {
            *v = -*v;
        }
    }
    dx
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
    if let Some(products) = shared_pattern_products4_blocks(m, z) {
        return products;
    }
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

/// [`shared_pattern_products4_split`] when `z` has the block structure of a split section's
/// `zr = Ē⁻¹R_cl` (its torsion column, `CLASSICAL[1]`, exactly zero on the `(w2, w3)` dofs and the other
/// three exactly zero on the `w1` dofs, which holds because each block of `Ē` is solved only with the
/// columns that load it, `SaddleSystem::solve_pinned`); `None` for any other `z`. The products then
/// have the same structure, and each term left out is a product with one of those exact zeros: the
/// accumulators start at +0 and are never −0, so adding a ±0 leaves them unchanged and every sum is
/// the same bits as [`shared_pattern_products4_split`]'s.
fn shared_pattern_products4_blocks(m: &SectionMatrices, z: &Mat<f64>) -> Option<[Mat<f64>; 3]> {
    const T: usize = 1; // the torsion column
    const O: [usize; 3] = [0, 2, 3]; // the others
    let n = z.nrows();
    let zc: [&[f64]; 4] = std::array::from_fn(|q| z.col_as_slice(q));
    let structured = (0..n).all(|i| {
        if i % 3 == 0 {
            O.iter().all(|&q| zc[q][i] == 0.0)
        } else {
            zc[T][i] == 0.0
        }
    });
    if !structured {
        return None;
    }
    let cp = m.c.symbolic().col_ptr();
    let ri = m.c.symbolic().row_idx();
    let (cv, mv) = (m.c.val(), m.m.val());
    let zt = zc[T];
    let zo: Vec<[f64; 3]> = (0..n).map(|i| O.map(|q| zc[q][i])).collect();
    // torsion components live on (w2, w3) rows of `C z`, `Cᵀ z` and on w1 rows of `M z`; the other
    // three on w1 rows of `C z`, `Cᵀ z` and on (w2, w3) rows of `M z`
    let (mut cz_t, mut mz_t) = (vec![0.0; n], vec![0.0; n]);
    let (mut cz_o, mut mz_o) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    // `Cᵀ z` row `j` is column `j`'s sum, formed whole in column order: pushed, not zeroed first
    let (mut ctz_t, mut ctz_o) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for j in 0..n {
        let range = cp[j]..cp[j + 1];
        let triples = ri[range.clone()]
            .chunks_exact(3)
            .zip(cv[range.clone()].chunks_exact(3))
            .zip(mv[range].chunks_exact(3));
        if j % 3 == 0 {
            // a w1 column: row t = 0 of each node triple meets `M`, rows 1 and 2 meet `C`
            let zj = zt[j];
            let mut acc = [0.0; 3];
            for ((rows, cs), ms) in triples {
                mz_t[rows[0]] += ms[0] * zj;
                for t in 1..3 {
                    let (i, c) = (rows[t], cs[t]);
                    cz_t[i] += c * zj;
                    let zi = zo[i];
                    for q in 0..3 {
                        acc[q] += c * zi[q];
                    }
                }
            }
            ctz_t.push(0.0);
            ctz_o.push(acc);
        } else {
            // a (w2, w3) column: row t = 0 meets `C`, rows 1 and 2 meet `M`
            let zj = zo[j];
            let mut acc = 0.0;
            for ((rows, cs), ms) in triples {
                let (i, c) = (rows[0], cs[0]);
                let czi = &mut cz_o[i];
                for q in 0..3 {
                    czi[q] += c * zj[q];
                }
                acc += c * zt[i];
                for t in 1..3 {
                    let (mm, mzi) = (ms[t], &mut mz_o[rows[t]]);
                    for q in 0..3 {
                        mzi[q] += mm * zj[q];
                    }
                }
            }
            ctz_t.push(acc);
            ctz_o.push([0.0; 3]);
        }
    }
    let to_mat = |t: &[f64], o: &[[f64; 3]]| {
        let mut out = Mat::<f64>::zeros(n, 4);
        out.col_as_slice_mut(T).copy_from_slice(t);
        for (k, &q) in O.iter().enumerate() {
            for (d, v) in out.col_as_slice_mut(q).iter_mut().zip(o) {
                *d = v[k];
            }
        }
        out
    };
    Some([
        to_mat(&cz_t, &cz_o),
        to_mat(&ctz_t, &ctz_o),
        to_mat(&mz_t, &mz_o),
    ])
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
pub(crate) fn tr_mul(a: &Mat<f64>, b: &Mat<f64>) -> nalgebra::DMatrix<f64> {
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
    giavotto_and_czr(m, sys).0
}

/// [`giavotto`] and the product `C zr` (n×4, `zr = Ē⁻¹R_cl`) it forms on the way, for a caller that
/// needs `C` times a classical warping (the curved expansion, `curvature_shear`: the moment columns'
/// warping is `−zr ψ`). The same solution, bit for bit.
pub fn giavotto_and_czr(m: &SectionMatrices, sys: &SaddleSystem) -> (GiavottoSolution, Mat<f64>) {
    let [czr, ctzr, mzr] = shared_pattern_products4(m, &sys.zr);
    let zmz = tr_mul(&sys.zr, &mzr);
    drop(mzr);
    giavotto_with_products(
        sys,
        &m.r,
        Cow::Borrowed(&m.l),
        &m.a,
        [czr, ctzr],
        &zmz,
        true,
    )
}

/// [`giavotto`] on `R`, `L`, `A`, the products `[C zr, Cᵀ zr]` of `zr = Ē⁻¹R_cl` (`sys.zr`) and the
/// 4x4 `zmz = zrᵀ M zr`: the only way the steps use `C` and `M`, so an analysis that forms those
/// products element by element (`assembly::CouplingProducts`) needs neither assembled. Without
/// `keep_dx` the warping derivative `dx` is not formed (the solution's `dx` is `0×6`; `Lᵀ dx` is summed
/// row by row instead, equal to round-off): for a caller that wants the compliance alone (or forms
/// `dx` later, [`warping_derivative`]). `Cᵀ zr`, and `L` when handed over owned, are freed before the
/// solve. Returns the solution and the product `C zr` (`products[0]`), handed back after its last use.
pub(crate) fn giavotto_with_products(
    sys: &SaddleSystem,
    r: &Mat<f64>,
    l: Cow<'_, Mat<f64>>,
    a: &Matrix6<f64>,
    products: [Mat<f64>; 2],
    zmz: &nalgebra::DMatrix<f64>,
    keep_dx: bool,
) -> (GiavottoSolution, Mat<f64>) {
    let n = sys.n;
    let (p, dy) = first_solve_strains(sys);
    let zc: [&[f64]; 4] = std::array::from_fn(|i| sys.zr.col_as_slice(i));
    let dx_at = |row: usize, col: usize| -(0..4).map(|i| zc[i][row] * p[(i, col)]).sum::<f64>();
    let dx = if keep_dx {
        warping_derivative(sys)
    } else {
        Mat::<f64>::zeros(0, NPSI)
    };
    let [czr, ctzr] = products;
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
        add_block_times(&mut f2, j, &l, &dy, 1.0);
    }
    let ldx = if keep_dx {
        small_tr_mul(&l, &dx)
    } else {
        let mut s = Matrix6::zeros();
        for row in 0..n {
            let d: [f64; NPSI] = std::array::from_fn(|col| dx_at(row, col));
            for i in 0..NPSI {
                let li = l[(row, i)];
                for (j, dj) in d.iter().enumerate() {
                    s[(i, j)] += li * dj;
                }
            }
        }
        s
    };
    // `Cᵀ zr` served `f2` only, `L` (when the caller gave it up) `f2` and `Lᵀ dX`
    drop(ctzr);
    drop(l);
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
    let rx = small_tr_mul(r, &x);
    let xex = small_tr_mul(&x, &f2) - rx.transpose() * y;
    let xczr = tr_mul(&x, &czr); // 6x4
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
        + y.transpose() * (rx + ldx + a * y);
    let compliance = (f + f.transpose()) * 0.5;
    let sol = GiavottoSolution {
        x,
        dx,
        y,
        compliance,
    };
    (sol, czr)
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
    use crate::mesh_gen::test_support::split_and_coupled_rectangles;
    use crate::model::SectionModel;

    /// The matrices of an isotropic (split) 5x3 Q8 rectangle.
    fn split_matrices() -> SectionMatrices {
        let [mesh, _] = split_and_coupled_rectangles(5, 3);
        assemble(&SectionModel::build(&mesh).unwrap())
    }

    /// The split product skips only products with exact zeros of `C` and `M`: the same values as the
    /// full pass, bit for bit up to the sign of zero (an invariant of the implementation).
    #[test]
    fn the_split_products_equal_the_full_ones() {
        let m = split_matrices();
        assert!(m.split);
        let z = Mat::<f64>::from_fn(m.e.nrows(), 4, |i, q| ((7 * i + 3 * q) % 11) as f64 - 5.0);
        assert!(shared_pattern_products4_blocks(&m, &z).is_none());
        let split = shared_pattern_products4_split(&m, &z);
        let full = shared_pattern_products4_full(&m, &z);
        for (a, b) in split.iter().zip(&full) {
            for q in 0..4 {
                assert!(a.col_as_slice(q) == b.col_as_slice(q));
            }
        }
        // the section's own `zr` has the block structure: the block pass, the same bits as the
        // full one
        let sys = SaddleSystem::factor(&m).unwrap();
        let blocks = shared_pattern_products4_blocks(&m, &sys.zr).expect("block structure");
        let full = shared_pattern_products4_full(&m, &sys.zr);
        for (a, b) in blocks.iter().zip(&full) {
            for q in 0..4 {
                let (a, b) = (a.col_as_slice(q), b.col_as_slice(q));
                assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }

    /// `warping_derivative` on slices against its definition `dx = −zr P` summed by
    /// `Iterator::sum` (the expression it replaced), bit for bit.
    #[test]
    fn warping_derivative_is_minus_zr_p() {
        let m = split_matrices();
        let sys = SaddleSystem::factor(&m).unwrap();
        let (p, _) = first_solve_strains(&sys);
        let dx = warping_derivative(&sys);
        for col in 0..NPSI {
            for row in 0..sys.n {
                let old = -(0..4).map(|i| sys.zr[(row, i)] * p[(i, col)]).sum::<f64>();
                assert_eq!(dx[(row, col)].to_bits(), old.to_bits(), "({row}, {col})");
            }
        }
    }
}

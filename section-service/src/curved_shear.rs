//! The generalized Timoshenko 6x6 of an initially twisted and curved beam, exact in `k`
//! (`docs/theory/section-analysis.md` §2.13, "Shear rows"): the Giavotto central solution of §2.5 with
//! the curved beam's six operators and its equilibrium in the turning triad.
//!
//! With constant `k` the beam is invariant along `x1` in the turning triad, and so is the central
//! solution: warping `u = X θ`, rigid-section strains `ψ = Y θ` for the local resultants `θ`, which now
//! vary as `θ' = T θ` with `F' = −k × F`, `M' = −k × M − e1 × F` (no distributed load). The curved
//! strain `Γ = [B̃ u + Γ_ε ψ + Γ_l N u'] / √g`, `B̃ = √g Γ_h N + Γ_R N`, gives the six operators
//! `E_k = ∫ B̃ᵀDB̃/√g`, `C_k = ∫ B̃ᵀD(Γ_l N)/√g`, `M_k = ∫ (Γ_l N)ᵀD(Γ_l N)/√g`, `R_k = ∫ B̃ᵀDΓ_ε/√g`,
//! `L_k = ∫ (Γ_l N)ᵀDΓ_ε/√g`, `A_k = ∫ Γ_εᵀDΓ_ε/√g`, and the Euler–Lagrange equations of the warping and
//! the definition of `θ` as the conjugate of `ψ` read, with `u' = X T θ`, `u'' = X T² θ`, `ψ' = Y T θ`:
//!
//! `E_k X + R_k Y = (C_kᵀ − C_k) X T + M_k X T² + L_k Y T`,  `R_kᵀ X + A_k Y = I − L_kᵀ X T`.
//!
//! At `k = 0`, `T² = 0` and this is §2.5's pair of solves. For `k ≠ 0` it is a Sylvester-type system,
//! solved directly in the straight pinned gauge (§2.3: `D4ᵀX = 0`, the shear rows of `Y` zero and their
//! two equations dropped). `T` is block lower triangular in (forces, moments), so the three moment
//! columns are solved first and the force columns after them, their load carrying the moment columns
//! through the `−ẽ1` block of `T`. Within a block `T` is `K = −k̃`, with the eigenvalues `0, ±i|k|` and
//! the orthonormal eigenvectors `n̂ = k/|k|`, `a ± i b` ([`EigenBasis`]); in that basis, `Z = [X; Y]`
//! of the block as `z0 n̂ᵀ + Re(z₊) aᵀ + Im(z₊) bᵀ`, the system splits into one slice per eigenvalue,
//!
//! `[[E_k − λ(C_kᵀ − C_k) − λ²M_k, R_k − λL_k], [R_kᵀ + λL_kᵀ, A_k]] z_λ = b_λ`,
//!
//! real at `λ = 0` (the slice at `T = 0`, whose pinned operator the classical solve factors) and
//! Hermitian at `λ = i|k|` (the energy of a field `z e^{i|k|x1}`; `λ = −i|k|` is its conjugate). Both
//! are singular (their null vectors are the rigid motions of the curved beam with that exponent along
//! `x1`), so each is solved with the gauge as a border ([`ShiftedSlice`]): its pinned warping operator
//! factored (`λ = 0`: the classical solve's real factor; `λ = i|k|`: a Hermitian `L Lᴴ` on the same
//! symbolic analysis, [`shifted_factor`]), the pinned rows, the four constraints with multipliers and
//! the classical `ψ` in a 12x12 Schur complement. Four bordered solves in all, no iteration. At the
//! solution the equations the gauge leaves out (the pinned rows' multipliers, the shear rows of `ψ`)
//! hold by themselves, for the right `T`: their residual, the reactions, is checked (below 1e-10 of the
//! elastic forces on every test section, at any stiffness contrast), and a solution whose reactions
//! exceed [`REACTION_LIMIT`] is refused.
//!
//! The compliance is the energy per unit length of the central solution,
//! `F = [X; XT; Y]ᵀ [[E_k, C_k, R_k], [C_kᵀ, M_k, L_k], [R_kᵀ, L_kᵀ, A_k]] [X; XT; Y]`.
// Index loops over small fixed arrays (strain rows, columns, components) read as the equations do.
#![allow(clippy::needless_range_loop)]
use crate::assembly::{
    gamma_eps_rows, gamma_l_col, spmm_add, spmm_t_add, PatternMatrix, SectionMatrices,
    SharedPattern, GAMMA_EPS_VOIGT, NPSI,
};
use crate::curved::{classical_direct, factor_curved, point_operator, CurvedClassical};
use crate::dense::dot_cols;
use crate::element::MAX_NODES;
use crate::error::SectionError;
use crate::model::SectionModel;
use crate::saddle::SaddleSystem;
use crate::sparse::HermitianCholesky;
use faer::{c64, Mat};
use nalgebra::{Matrix4, Matrix6};
use shared::matrix::CLASSICAL;
use shared::InitialCurvature;

const MAX_DOFS: usize = 3 * MAX_NODES;

/// Largest reaction (the residual of the equations the pinned gauge does not impose, relative to the
/// elastic forces of its column) of a served solution: zero up to round-off for the exact solution
/// with the right `T` (every test section is below 1e-10, docs §2.13), of the order of the forces
/// with a wrong one.
const REACTION_LIMIT: f64 = 1e-5;

/// The 6x6 compliance of the curved beam's central solution and how it was solved. (The warping fields
/// are not kept: the section stores the straight beam's, and curved recovery solves its own.)
#[derive(Debug, Clone)]
// the solve's diagnostics are read by the unit tests only
#[cfg_attr(not(test), allow(dead_code))]
pub struct CurvedGiavotto {
    /// 6x6 compliance (VABS orders), the energy form.
    pub compliance: Matrix6<f64>,
    /// Largest reaction at the pinned dofs and in the shear rows of `ψ` at convergence, relative to the
    /// largest load of its column: zero up to round-off when the equilibrium `T` is the right one.
    pub reaction: f64,
}

/// `T` of the turning-triad equilibrium `θ' = T θ` (VABS order).
pub fn equilibrium(k: &InitialCurvature) -> Matrix6<f64> {
    let [k1, k2, k3] = k.as_array();
    let mut t = Matrix6::zeros();
    // −k × (·) on the forces and on the moments
    for o in [0, 3] {
        t[(o, o + 1)] = k3;
        t[(o, o + 2)] = -k2;
        t[(o + 1, o)] = -k3;
        t[(o + 1, o + 2)] = k1;
        t[(o + 2, o)] = k2;
        t[(o + 2, o + 1)] = -k1;
    }
    // −e1 × F
    t[(4, 2)] += 1.0;
    t[(5, 1)] -= 1.0;
    t
}

/// The six curved operators.
struct Operators {
    e: PatternMatrix,
    c: PatternMatrix,
    m: PatternMatrix,
    /// `C_kᵀ − C_k` (the first-derivative term, skew-symmetric).
    skew: PatternMatrix,
    r: Mat<f64>,
    l: Mat<f64>,
    a: Matrix6<f64>,
}

fn assemble(model: &SectionModel, sp: &SharedPattern, k: &InitialCurvature) -> Operators {
    let nnz = sp.symbolic().row_idx().len();
    let n = model.ndof;
    let (mut ev, mut cv, mut mv) = (vec![0.0; nnz], vec![0.0; nnz], vec![0.0; nnz]);
    let mut sv = vec![0.0; nnz];
    let mut r = Mat::<f64>::zeros(n, NPSI);
    let mut l = Mat::<f64>::zeros(n, NPSI);
    let mut a = Matrix6::<f64>::zeros();
    let mut ke = vec![0.0; MAX_DOFS * MAX_DOFS];
    let mut ce = vec![0.0; MAX_DOFS * MAX_DOFS];
    let mut me = vec![0.0; MAX_DOFS * MAX_DOFS];
    for (ie, el) in model.elements.iter().enumerate() {
        let d = &el.d;
        let nn = el.nodes.len();
        let nd = 3 * nn;
        ke[..nd * nd].fill(0.0);
        ce[..nd * nd].fill(0.0);
        me[..nd * nd].fill(0.0);
        let mut re = [[0.0; NPSI]; MAX_DOFS];
        let mut le = [[0.0; NPSI]; MAX_DOFS];
        for p in &el.points {
            let (g, b) = point_operator(p, nn, k);
            let s = p.weight / g;
            let mut ge = [[0.0; NPSI]; 6];
            for (row, v) in GAMMA_EPS_VOIGT.iter().zip(gamma_eps_rows(p.x2, p.x3)) {
                ge[*row] = v;
            }
            // Γ_l N: one (row, value) per dof
            let gl: Vec<(usize, f64)> = (0..nd).map(|j| gamma_l_col(p, j / 3, j % 3)).collect();
            let mut db = [[0.0; MAX_DOFS]; 6];
            let mut dge = [[0.0; NPSI]; 6];
            for i in 0..6 {
                for m in 0..6 {
                    let dim = d[(i, m)];
                    if dim == 0.0 {
                        continue;
                    }
                    for j in 0..nd {
                        db[i][j] += dim * b[m][j];
                    }
                    for q in 0..NPSI {
                        dge[i][q] += dim * ge[m][q];
                    }
                }
            }
            for j in 0..nd {
                let (rj, vj) = gl[j];
                for i in 0..nd {
                    let mut v = 0.0;
                    for m in 0..6 {
                        v += b[m][i] * db[m][j];
                    }
                    ke[j * nd + i] += s * v;
                    // (B̃ᵀ D Γ_l N)_ij = (D B̃)_{rj, i} v_j
                    ce[j * nd + i] += s * db[rj][i] * vj;
                    let (ri, vi) = gl[i];
                    me[j * nd + i] += s * vi * d[(ri, rj)] * vj;
                }
            }
            for i in 0..nd {
                let (ri, vi) = gl[i];
                for q in 0..NPSI {
                    let mut v = 0.0;
                    for m in 0..6 {
                        v += b[m][i] * dge[m][q];
                    }
                    re[i][q] += s * v;
                    le[i][q] += s * vi * dge[ri][q];
                }
            }
            for i in 0..NPSI {
                for q in 0..NPSI {
                    let mut v = 0.0;
                    for m in 0..6 {
                        v += ge[m][i] * dge[m][q];
                    }
                    a[(i, q)] += s * v;
                }
            }
        }
        for (lb, &nb) in el.nodes.iter().enumerate() {
            for la in 0..nn {
                for c in 0..3 {
                    for rr in 0..3 {
                        let (i, j) = (3 * la + rr, 3 * lb + c);
                        let at = sp.element_entry(ie, la, lb, nb, rr, c);
                        ev[at] += ke[j * nd + i];
                        cv[at] += ce[j * nd + i];
                        mv[at] += me[j * nd + i];
                        // (C_kᵀ − C_k)_ij = C_ji − C_ij
                        sv[at] += ce[i * nd + j] - ce[j * nd + i];
                    }
                }
            }
            for c in 0..3 {
                for q in 0..NPSI {
                    r[(3 * nb + c, q)] += re[3 * lb + c][q];
                    l[(3 * nb + c, q)] += le[3 * lb + c][q];
                }
            }
        }
    }
    let pat = sp.symbolic().clone();
    Operators {
        e: PatternMatrix::new(pat.clone(), ev),
        c: PatternMatrix::new(pat.clone(), cv),
        m: PatternMatrix::new(pat.clone(), mv),
        skew: PatternMatrix::new(pat, sv),
        r,
        l,
        a: (a + a.transpose()) * 0.5,
    }
}

/// `x · t` for an n×6 block and a 6x6.
fn times6(x: &Mat<f64>, t: &Matrix6<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(x.nrows(), NPSI);
    for j in 0..NPSI {
        for i in 0..NPSI {
            let c = t[(i, j)];
            if c == 0.0 {
                continue;
            }
            let src = x.col_as_slice(i).to_vec();
            for (o, v) in out.col_as_slice_mut(j).iter_mut().zip(&src) {
                *o += c * v;
            }
        }
    }
    out
}

/// `out += a · y` in the columns `cols` for an n×6 block and a 6x6 (`s` a sign).
fn add_times(out: &mut Mat<f64>, a: &Mat<f64>, y: &Matrix6<f64>, s: f64, cols: &[usize]) {
    for &j in cols {
        for i in 0..NPSI {
            let c = s * y[(i, j)];
            if c == 0.0 {
                continue;
            }
            for (o, v) in out.col_as_slice_mut(j).iter_mut().zip(a.col_as_slice(i)) {
                *o += c * v;
            }
        }
    }
}

/// The columns `cols` of an n×6 block.
fn pick(a: &Mat<f64>, cols: &[usize]) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), cols.len());
    for (q, &j) in cols.iter().enumerate() {
        out.col_as_slice_mut(q).copy_from_slice(a.col_as_slice(j));
    }
    out
}

fn tr6(a: &Mat<f64>, b: &Mat<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| dot_cols(a, i, b, j))
}

/// The residual of the two equations (module doc) at `(X, Y)`: warping rows (n×6, only the columns
/// `cols` formed, the others zero; the sparse products are the cost) and `ψ` rows, and `X T`.
fn residual(
    op: &Operators,
    t: &Matrix6<f64>,
    x: &Mat<f64>,
    y: &Matrix6<f64>,
    cols: &[usize],
) -> (Mat<f64>, Matrix6<f64>, Mat<f64>) {
    let n = x.nrows();
    let xt = times6(x, t);
    let xt2 = times6(&xt, t);
    let yt = y * t;
    let m = cols.len();
    let (xs, xts, xt2s) = (pick(x, cols), pick(&xt, cols), pick(&xt2, cols));
    let mut fs = Mat::<f64>::zeros(n, m);
    spmm_t_add(&op.c, &xts, &mut fs);
    let mut cxt = Mat::<f64>::zeros(n, m);
    spmm_add(&op.c, &xts, &mut cxt);
    let mut ex = Mat::<f64>::zeros(n, m);
    spmm_add(&op.e, &xs, &mut ex);
    spmm_add(&op.m, &xt2s, &mut fs);
    let mut f = Mat::<f64>::zeros(n, NPSI);
    for (q, &j) in cols.iter().enumerate() {
        for (((o, fi), ci), ei) in f
            .col_as_slice_mut(j)
            .iter_mut()
            .zip(fs.col_as_slice(q))
            .zip(cxt.col_as_slice(q))
            .zip(ex.col_as_slice(q))
        {
            *o = fi - ci - ei;
        }
    }
    add_times(&mut f, &op.l, &yt, 1.0, cols);
    add_times(&mut f, &op.r, y, -1.0, cols);
    let g = Matrix6::identity() - tr6(&op.l, &xt) - tr6(&op.r, x) - op.a * y;
    (f, g, xt)
}

/// Solve the curved central solution (module doc): `straight` are the straight beam's operators (their
/// six zero-energy modes and constraint columns), `sp` the pattern they were assembled on.
///
/// Errors: a bordered slice is singular, the shifted one not positive definite once pinned, or the
/// reactions exceed [`REACTION_LIMIT`] (none seen on admissible input, docs §2.13). (The analysis
/// solves the classical problem on the same factorization, [`curved_exact`].)
#[cfg(test)]
fn curved_giavotto(
    model: &SectionModel,
    straight: &SectionMatrices,
    sp: &SharedPattern,
    k: &InitialCurvature,
) -> Result<CurvedGiavotto, SectionError> {
    let op = assemble(model, sp, k);
    let sys = factor_curved(&op.e, &op.r, &op.a, straight)?;
    solve_giavotto(&op, straight, &sys, k)
}

/// The whole exact solve of a curved section (`curvature: exact`): the six curved operators assembled
/// once, the pinned curved operator factored once, the classical problem solved directly on it
/// (`curved::classical_direct`) and the central solution directly on it and on the shifted slice's
/// Hermitian factor ([`solve_giavotto`]).
pub(crate) fn curved_exact(
    model: &SectionModel,
    straight: &SectionMatrices,
    sp: &SharedPattern,
    k: &InitialCurvature,
) -> Result<(CurvedClassical, CurvedGiavotto), SectionError> {
    let op = assemble(model, sp, k);
    let sys = factor_curved(&op.e, &op.r, &op.a, straight)?;
    let n = model.ndof;
    let mut r4 = Mat::<f64>::zeros(n, 4);
    for (q, &cq) in CLASSICAL.iter().enumerate() {
        r4.col_as_slice_mut(q)
            .copy_from_slice(op.r.col_as_slice(cq));
    }
    let a4 = Matrix4::from_fn(|i, j| op.a[(CLASSICAL[i], CLASSICAL[j])]);
    let classical = classical_direct(&op.e, &r4, &a4, &sys, &straight.constraints, k)?;
    let shear = solve_giavotto(&op, straight, &sys, k)?;
    Ok((classical, shear))
}

/// The central solution on the assembled operators `op` with the factored pinned curved system `sys`
/// (module doc): per block, one bordered solve at `λ = 0` on `sys` and one at `λ = i|k|` on the
/// Hermitian factor of the shifted slice.
fn solve_giavotto(
    op: &Operators,
    straight: &SectionMatrices,
    sys: &SaddleSystem,
    k: &InitialCurvature,
) -> Result<CurvedGiavotto, SectionError> {
    solve_fields(op, straight, sys, k).map(|(g, _, _)| g)
}

/// [`solve_giavotto`] with the central solution's `X` (n×6) and `Y`.
fn solve_fields(
    op: &Operators,
    straight: &SectionMatrices,
    sys: &SaddleSystem,
    k: &InitialCurvature,
) -> Result<(CurvedGiavotto, Mat<f64>, Matrix6<f64>), SectionError> {
    let t = equilibrium(k);
    let n = op.r.nrows();
    let basis = EigenBasis::new(k);
    let d4 = &straight.constraints;
    let at_zero = ShiftedSlice::new(op, sys, d4, 0.0, None)?;
    let shifted = if basis.omega > 0.0 {
        Some(ShiftedSlice::new(
            op,
            sys,
            d4,
            basis.omega,
            Some(shifted_factor(op, sys, basis.omega)?),
        )?)
    } else {
        None
    };
    let at_omega = shifted.as_ref().unwrap_or(&at_zero);
    let mut x = Mat::<f64>::zeros(n, NPSI);
    let mut y = Matrix6::<f64>::zeros();
    // `T` is block lower triangular in (forces, moments): the moment columns first, alone; then the
    // force columns, whose load carries the moment columns through the `−ẽ1` block of `T`
    for cols in [[3, 4, 5], [0, 1, 2]] {
        // the block's load: the residual with the block's columns still zero
        let (f, g, _) = residual(op, &t, &x, &y, &cols);
        let load = |v: [c64; 3]| {
            let mut fv = Mat::<c64>::zeros(n, 1);
            for (q, &j) in cols.iter().enumerate() {
                for (o, s) in fv.col_as_slice_mut(0).iter_mut().zip(f.col_as_slice(j)) {
                    *o += v[q] * s;
                }
            }
            let gv: [c64; 4] =
                std::array::from_fn(|a| (0..3).map(|q| v[q] * g[(CLASSICAL[a], cols[q])]).sum());
            (fv, gv)
        };
        let (f0, g0) = load(basis.axis.map(c64::from));
        let (fp, gp) = load(std::array::from_fn(|q| c64::new(basis.a[q], basis.b[q])));
        let (u0, p0) = at_zero.solve(&f0, &g0)?;
        let (up, pp) = at_omega.solve(&fp, &gp)?;
        // Z = z0 n̂ᵀ + Re(z+) aᵀ + Im(z+) bᵀ (z− = conj z+)
        for (q, &j) in cols.iter().enumerate() {
            let (cn, ca, cb) = (basis.axis[q], basis.a[q], basis.b[q]);
            for ((o, z0), zp) in x
                .col_as_slice_mut(j)
                .iter_mut()
                .zip(u0.col_as_slice(0))
                .zip(up.col_as_slice(0))
            {
                *o = cn * z0.re + ca * zp.re + cb * zp.im;
            }
            for r in 0..NPSI {
                y[(r, j)] = cn * p0[r].re + ca * pp[r].re + cb * pp[r].im;
            }
        }
    }
    let g = finish(op, sys, &t, &x, &y)?;
    Ok((g, x, y))
}

/// The reactions and the compliance of the central solution `(x, y)` (module doc).
fn finish(
    op: &Operators,
    sys: &SaddleSystem,
    t: &Matrix6<f64>,
    x: &Mat<f64>,
    y: &Matrix6<f64>,
) -> Result<CurvedGiavotto, SectionError> {
    let n = x.nrows();
    let (f, g, xt) = residual(op, t, x, y, &[0, 1, 2, 3, 4, 5]);
    let mut ex = Mat::<f64>::zeros(n, NPSI);
    spmm_add(&op.e, x, &mut ex);
    let rx = tr6(&op.r, x);
    // the reactions: the residual where the pinned gauge does not solve (pinned dofs, shear rows of
    // ψ), relative to the elastic forces of the column (`E_k X`, `R_kᵀ X + A_k Y`)
    let psi_forces = rx + op.a * y;
    let mut reaction: f64 = 0.0;
    for j in 0..NPSI {
        let su = ex
            .col_as_slice(j)
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let sg = psi_forces.column(j).amax();
        for &p in &sys.pinned {
            reaction = reaction.max(f[(p, j)].abs() / su);
        }
        reaction = reaction.max(g[(1, j)].abs().max(g[(2, j)].abs()) / sg);
    }
    // (`f64::max` passes over a NaN: a non-finite field is caught by its `Y`, which every
    // column of the energy reads)
    if reaction > REACTION_LIMIT || !y.iter().all(|v| v.is_finite()) {
        return Err(SectionError::numerical(
            "curved_warping_not_converged",
            format!(
                "the central solution of the curved beam (the shear rows of curvature \"exact\") \
                 leaves the equations the pinned gauge does not impose off by {reaction:.1e} of the \
                 elastic forces (limit {REACTION_LIMIT:.0e}); curvature \"expansion\" analyses this \
                 section"
            ),
        ));
    }
    // F = Xᵀ E X + Xᵀ C XT + (XT)ᵀ Cᵀ X + (XT)ᵀ M XT + Xᵀ R Y + (XT)ᵀ L Y + Yᵀ (Rᵀ X + Lᵀ XT + A Y)
    let mut cxt = Mat::<f64>::zeros(n, NPSI);
    spmm_add(&op.c, &xt, &mut cxt);
    let mut mxt = Mat::<f64>::zeros(n, NPSI);
    spmm_add(&op.m, &xt, &mut mxt);
    let xcxt = tr6(x, &cxt);
    let lxt = tr6(&op.l, &xt);
    let fm = tr6(x, &ex)
        + xcxt
        + xcxt.transpose()
        + tr6(&xt, &mxt)
        + rx.transpose() * y
        + lxt.transpose() * y
        + y.transpose() * (rx + lxt + op.a * y);
    Ok(CurvedGiavotto {
        compliance: (fm + fm.transpose()) * 0.5,
        reaction,
    })
}

/// The eigenvectors of a block of `T`, `K = −k̃`: `K n̂ = 0`, `K (a + i b) = i|k| (a + i b)` with
/// `(n̂, a, b)` orthonormal and right-handed (`b = n̂ × a`); `n̂ = e1` at `k = 0` (then `K = 0`).
struct EigenBasis {
    omega: f64,
    axis: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
}

impl EigenBasis {
    fn new(k: &InitialCurvature) -> Self {
        let kv = nalgebra::Vector3::from(k.as_array());
        let omega = kv.norm();
        let axis = if omega > 0.0 {
            kv / omega
        } else {
            nalgebra::Vector3::x()
        };
        // the coordinate axis least aligned with n̂, made orthogonal to it
        let i = axis.iamin();
        let mut a = nalgebra::Vector3::zeros();
        a[i] = 1.0;
        let a = (a - axis * axis[i]).normalize();
        let b = axis.cross(&a);
        EigenBasis {
            omega,
            axis: axis.into(),
            a: a.into(),
            b: b.into(),
        }
    }
}

/// The pinned Hermitian operator `Ē(ω) = E_k − iω(C_kᵀ − C_k) + ω² M_k` of the slice at `λ = iω`
/// factored (sparse `L Lᴴ` on the symbolic analysis of the real pinned curved factor `sys`, whose
/// pattern it has, from its lower triangle): the energy of a warping `w e^{iωx1}`, positive definite once pinned.
fn shifted_factor(
    op: &Operators,
    sys: &SaddleSystem,
    omega: f64,
) -> Result<HermitianCholesky, SectionError> {
    let pat = op.e.symbolic();
    let (cp, ri) = (pat.col_ptr(), pat.row_idx());
    let (ev, mv, sv) = (op.e.val(), op.m.val(), op.skew.val());
    let fi = &sys.free_index;
    let nf = sys.n - 4;
    // the lower triangle in the free order, column `fi[j]` with the rows `fi[i] >= fi[j]`: the factor's
    // own side, which faer reads in place (the upper one it would copy into its workspace)
    let mut col_ptr = vec![0usize; nf + 1];
    for j in 0..sys.n {
        if fi[j] == usize::MAX {
            continue;
        }
        col_ptr[fi[j] + 1] += ri[cp[j]..cp[j + 1]]
            .iter()
            .filter(|&&i| fi[i] != usize::MAX && fi[i] >= fi[j])
            .count();
    }
    for c in 0..nf {
        col_ptr[c + 1] += col_ptr[c];
    }
    let mut row_idx = vec![0usize; col_ptr[nf]];
    let mut val = vec![c64::new(0.0, 0.0); col_ptr[nf]];
    let mut column: Vec<(usize, c64)> = Vec::new();
    for j in 0..sys.n {
        let fj = fi[j];
        if fj == usize::MAX {
            continue;
        }
        column.clear();
        for p in cp[j]..cp[j + 1] {
            let i = ri[p];
            if fi[i] != usize::MAX && fi[i] >= fj {
                // Ē(ω)_ij = E_ij + ω² M_ij − iω (C_kᵀ − C_k)_ij
                column.push((
                    fi[i],
                    c64::new(ev[p] + omega * omega * mv[p], -omega * sv[p]),
                ));
            }
        }
        column.sort_unstable_by_key(|e| e.0);
        for (q, &(r, v)) in column.iter().enumerate() {
            row_idx[col_ptr[fj] + q] = r;
            val[col_ptr[fj] + q] = v;
        }
    }
    let lower = faer::sparse::SymbolicSparseColMat::new_checked(nf, nf, col_ptr, None, row_idx);
    // the curved operator couples w1 to (w2, w3) (`curved::factor_curved` factors it coupled): one block
    let real = sys.llt.single().ok_or_else(|| {
        SectionError::numerical(
            "curved_warping_not_converged",
            "the pinned curved operator was factored in blocks; the shifted slice needs its one factor",
        )
    })?;
    HermitianCholesky::from_lower(
        real.symbolic().clone(),
        faer::sparse::SparseColMatRef::new(lower.as_ref(), &val),
    )
    .map_err(|e| {
        SectionError::numerical(
            "curved_warping_not_converged",
            format!(
                "the shifted curved slice of the shear rows (curvature \"exact\", λ = i|k|) is not \
                 positive definite once pinned: {e}; curvature \"expansion\" analyses this section"
            ),
        )
    })
}

/// Pinned solves `Ē(ω)⁻¹ f` of the free rows (zero at the pins): the real pinned curved factor at
/// `ω = 0`, the Hermitian one of [`shifted_factor`] otherwise.
enum SliceFactor<'a> {
    Real(&'a SaddleSystem),
    Shifted(&'a SaddleSystem, HermitianCholesky),
}

impl SliceFactor<'_> {
    fn solve(&self, f: &Mat<c64>) -> Mat<c64> {
        let (n, k) = (f.nrows(), f.ncols());
        match self {
            SliceFactor::Real(sys) => {
                // real and imaginary parts as separate columns (an all-zero column costs nothing)
                let parts = Mat::<f64>::from_fn(n, 2 * k, |i, j| {
                    let v = f[(i, j % k)];
                    if j < k {
                        v.re
                    } else {
                        v.im
                    }
                });
                let z = sys.solve_pinned(&parts);
                Mat::<c64>::from_fn(n, k, |i, j| c64::new(z[(i, j)], z[(i, j + k)]))
            }
            SliceFactor::Shifted(sys, llt) => {
                let fi = &sys.free_index;
                let mut rhs = Mat::<c64>::zeros(sys.n - 4, k);
                for j in 0..k {
                    let dst = rhs.col_as_slice_mut(j);
                    for (&p, &v) in fi.iter().zip(f.col_as_slice(j)) {
                        if p != usize::MAX {
                            dst[p] = v;
                        }
                    }
                }
                llt.solve_in_place(&mut rhs);
                let mut out = Mat::<c64>::zeros(n, k);
                for j in 0..k {
                    let src = rhs.col_as_slice(j);
                    for (&p, o) in fi.iter().zip(out.col_as_slice_mut(j)) {
                        if p != usize::MAX {
                            *o = src[p];
                        }
                    }
                }
                out
            }
        }
    }
}

/// Unknowns of the border: the four pinned warping values, the four classical `ψ`, the four
/// multipliers on `D4`.
const BORDER: usize = 12;

/// The slice at `λ = iω` with the gauge of the pinned solve as a border (module doc): all warping rows
/// and the four constraints `D4ᵀu = 0` as equations, `ψ_shear = 0` and its two rows dropped,
///
/// `[[Ē(ω), ρ, D4], [ρᴴ, A_cl, 0], [D4ᵀ, 0, 0]] (u, ψ_cl, μ) = (f, g_cl, 0)`, `ρ = R_cl − iω L_cl`,
///
/// Hermitian, solved through the pinned factor and the 12x12 Schur complement of the pinned values,
/// `ψ_cl` and `μ` (formed once from the responses to the twelve border columns `B`).
struct ShiftedSlice<'a> {
    factor: SliceFactor<'a>,
    pins: [usize; 4],
    /// `B = [Ē(ω) e_p, ρ, D4]` (n×12, all rows) and `H = Ē(ω)⁻¹ B` (zero at the pins).
    b: Mat<c64>,
    h: Mat<c64>,
    lu: nalgebra::FullPivLU<c64, nalgebra::Const<BORDER>, nalgebra::Const<BORDER>>,
    /// The symmetric equilibration of the Schur complement.
    scale: [f64; BORDER],
}

impl<'a> ShiftedSlice<'a> {
    fn new(
        op: &Operators,
        sys: &'a SaddleSystem,
        d4: &Mat<f64>,
        omega: f64,
        shifted: Option<HermitianCholesky>,
    ) -> Result<Self, SectionError> {
        let n = sys.n;
        let pins = sys.pinned;
        let mut unit = Mat::<f64>::zeros(n, 4);
        for (j, &p) in pins.iter().enumerate() {
            unit[(p, j)] = 1.0;
        }
        let (mut ep, mut mp, mut sp) = (
            Mat::<f64>::zeros(n, 4),
            Mat::<f64>::zeros(n, 4),
            Mat::<f64>::zeros(n, 4),
        );
        spmm_add(&op.e, &unit, &mut ep);
        spmm_add(&op.m, &unit, &mut mp);
        spmm_add(&op.skew, &unit, &mut sp);
        let w2 = omega * omega;
        let b = Mat::<c64>::from_fn(n, BORDER, |i, j| match j {
            0..4 => c64::new(ep[(i, j)] + w2 * mp[(i, j)], -omega * sp[(i, j)]),
            4..8 => c64::new(
                op.r[(i, CLASSICAL[j - 4])],
                -omega * op.l[(i, CLASSICAL[j - 4])],
            ),
            _ => c64::from(d4[(i, j - 8)]),
        });
        let factor = match shifted {
            Some(llt) => SliceFactor::Shifted(sys, llt),
            None => SliceFactor::Real(sys),
        };
        let h = factor.solve(&b);
        // the corner block (pinned rows and columns of the bordered matrix), minus Bᴴ H (`H`
        // vanishes at the pins, so the sums over all rows are those over the free rows)
        let mut s = nalgebra::SMatrix::<c64, BORDER, BORDER>::zeros();
        for i in 0..BORDER {
            for j in 0..BORDER {
                let corner = match (i, j) {
                    (0..4, _) => b[(pins[i], j)],
                    (_, 0..4) => b[(pins[j], i)].conj(),
                    (4..8, 4..8) => c64::from(op.a[(CLASSICAL[i - 4], CLASSICAL[j - 4])]),
                    _ => c64::new(0.0, 0.0),
                };
                let bh: c64 = b
                    .col_as_slice(i)
                    .iter()
                    .zip(h.col_as_slice(j))
                    .map(|(bi, hj)| bi.conj() * hj)
                    .sum();
                s[(i, j)] = corner - bh;
            }
        }
        let s = (s + s.adjoint()) * c64::new(0.5, 0.0);
        // the blocks differ in scale by the stiffness times areas (pinned rows against the
        // constraints): a symmetric equilibration by the rows' largest entries before the LU
        let scale: [f64; BORDER] = std::array::from_fn(|i| {
            let m = s.row(i).iter().fold(0.0_f64, |m, v| m.max(v.norm()));
            if m > 0.0 {
                1.0 / m.sqrt()
            } else {
                1.0
            }
        });
        let ss = nalgebra::SMatrix::<c64, BORDER, BORDER>::from_fn(|i, j| {
            s[(i, j)] * (scale[i] * scale[j])
        });
        if !ss.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
            return Err(singular_border());
        }
        let lu = ss.full_piv_lu();
        if !lu.is_invertible() {
            return Err(singular_border());
        }
        Ok(ShiftedSlice {
            factor,
            pins,
            b,
            h,
            lu,
            scale,
        })
    }

    /// `(u, ψ)` of the bordered slice for the load `(f, g_cl)` (one column; `ψ` in the six ψ rows,
    /// its shear rows zero).
    fn solve(&self, f: &Mat<c64>, g: &[c64; 4]) -> Result<(Mat<c64>, [c64; NPSI]), SectionError> {
        let mut u = self.factor.solve(f);
        let rhs = nalgebra::SVector::<c64, BORDER>::from_fn(|i, _| {
            let direct = match i {
                0..4 => f[(self.pins[i], 0)],
                4..8 => g[i - 4],
                _ => c64::new(0.0, 0.0),
            };
            let bh: c64 = self
                .b
                .col_as_slice(i)
                .iter()
                .zip(u.col_as_slice(0))
                .map(|(bi, hi)| bi.conj() * hi)
                .sum();
            (direct - bh) * self.scale[i]
        });
        let s = self
            .lu
            .solve(&rhs)
            .map(|s| nalgebra::SVector::<c64, BORDER>::from_fn(|i, _| s[i] * self.scale[i]))
            .ok_or_else(singular_border)?;
        let col = u.col_as_slice_mut(0);
        for j in 0..BORDER {
            let c = s[j];
            for (ui, hi) in col.iter_mut().zip(self.h.col_as_slice(j)) {
                *ui -= c * hi;
            }
        }
        for (j, &p) in self.pins.iter().enumerate() {
            col[p] += s[j];
        }
        let mut psi = [c64::new(0.0, 0.0); NPSI];
        for a in 0..4 {
            psi[CLASSICAL[a]] = s[4 + a];
        }
        Ok((u, psi))
    }
}

fn singular_border() -> SectionError {
    SectionError::numerical(
        "curved_warping_not_converged",
        "the bordered curved slice of the shear rows (curvature \"exact\") is singular; curvature \
         \"expansion\" analyses this section",
    )
}

/// The iterative solve of the shear rows the direct one replaced, kept as its oracle: restarted GMRES on
/// the moment and then the force columns, preconditioned by the pinned curved slice at `T = 0` with a
/// border (pinned rows and the four constraints as equations), the residual's components along the
/// straight slice's six zero-energy modes removed through the area-weighted directions.
#[cfg(test)]
mod gmres_oracle {
    use super::*;

    /// Stop of the iteration: the preconditioned residual (the step `K̄_0⁻¹ res`) below this fraction
    /// of its value at `S = 0`.
    pub(super) const RELATIVE_STEP: f64 = 1e-12;

    /// A residual within this factor of the target counts as converged once GMRES stalls there.
    const ROUND_OFF_FLOOR: f64 = 1e3;

    /// The central solution by restarted GMRES preconditioned by the bordered slice at `T = 0` (the solve
    /// before the direct one): the oracle of the direct solve where it converges.
    pub(super) fn solve_giavotto_gmres(
        op: &Operators,
        straight: &SectionMatrices,
        sys: &SaddleSystem,
        k: &InitialCurvature,
    ) -> Result<(CurvedGiavotto, GmresRun), SectionError> {
        let t = equilibrium(k);
        let n = op.r.nrows();
        // the straight slice's six zero-energy modes N0 (§2.3: the four null modes of E with ψ = 0, the
        // out-of-plane rotations w1 = x2, x3 with 2γ12, 2γ13 = −1) and smooth directions D = (HΨ, 0)
        let (modes, dcols) = (&straight.modes, &straight.constraints);
        let nd = Matrix6::from_fn(|i, j| dot_cols(modes, i, dcols, j));
        let nd_inv = nd.try_inverse().ok_or_else(not_converged)?;
        let border = Border::new(op, sys, dcols)?;
        // the preconditioned step G(S) = K̄0⁻¹ Π res(S). Π removes the residual's components along N0
        // through D: the pinned solve would put them on the four pinned dofs as point loads and answer
        // with a near-rigid motion about the pins, orders of magnitude larger than the field (1e6 seen on
        // a composite section). Those components are the slice's resultant equilibrium, which the
        // turning-triad `T` satisfies at the solution, so dropping them loses no equation.
        let raw_step = |x: &Mat<f64>, y: &Matrix6<f64>, cols: &[usize; 3]| {
            let (mut f, g, _) = residual(op, &t, x, y, cols);
            for &j in cols {
                let mut c = nalgebra::Vector6::from_fn(|i, _| dot_cols(modes, i, &f, j));
                c[4] -= g[(1, j)];
                c[5] -= g[(2, j)];
                let lambda = nd_inv * c;
                let col = f.col_as_slice_mut(j);
                for i in 0..NPSI {
                    for (fi, di) in col.iter_mut().zip(dcols.col_as_slice(i)) {
                        *fi -= lambda[i] * di;
                    }
                }
            }
            // only the block's columns are solved (the others are not read)
            let gm = Mat::<f64>::from_fn(NPSI, 3, |i, q| g[(i, cols[q])]);
            let (u3, p3) = border.solve(sys, &pick(&f, cols), &gm);
            let mut dx = Mat::<f64>::zeros(n, NPSI);
            let mut dy = Matrix6::<f64>::zeros();
            for (q, &j) in cols.iter().enumerate() {
                dx.col_as_slice_mut(j).copy_from_slice(u3.col_as_slice(q));
                for i in 0..NPSI {
                    dy[(i, j)] = p3[(i, q)];
                }
            }
            (dx, dy)
        };
        // `T` is block lower triangular in (forces, moments): the moment columns of `S T` involve only
        // the moment columns of `S`. So the moment columns are solved first, alone, then the force
        // columns with the moment columns as a load; within each block `T` is `−k̃`, O(k), and the
        // preconditioned operator is the identity plus O(k·r). (All six at once, the nilpotent `−ẽ1`
        // block between them makes a perturbed Jordan structure that GMRES handles badly.)
        let mut x = Mat::<f64>::zeros(n, NPSI);
        let mut y = Matrix6::<f64>::zeros();
        let (mut iterations, mut applications) = (0, 0);
        for cols in [[3, 4, 5], [0, 1, 2]] {
            let run = solve_block(cols, &mut x, &mut y, &raw_step)?;
            iterations += run.cycles;
            applications += run.applications;
        }
        let c = finish(op, sys, &t, &x, &y)?;
        Ok((
            c,
            GmresRun {
                applications,
                cycles: iterations,
            },
        ))
    }
    /// The pinned solve of the curved slice with its pinned rows and the four constraints `D4ᵀu = 0` as
    /// equations (`curved::classical_direct` does the same for the classical problem): the curved
    /// operator has no exact null space, so a pinned solve that ignores the pinned rows answers a load
    /// with point reactions at the pins, and on a section with a stiffness contrast those reactions
    /// excite the soft part far more than the field does. The border's unknowns are the four pinned
    /// values and four multipliers on `D4`; its 8x8 matrix is formed once from the responses to the
    /// eight unit loads, so each preconditioner application is one pinned solve plus small products.
    struct Border {
        pins: [usize; 4],
        /// `E_k` at the pins (columns), the first four constraint columns, and their pinned responses.
        ep: Mat<f64>,
        d4: Mat<f64>,
        r_pins: [[f64; NPSI]; 4],
        unit_u: Mat<f64>,
        unit_psi: Mat<f64>,
        /// LU of the border matrix equilibrated as `diag(row_scale) M diag(col_scale)`.
        lu: nalgebra::FullPivLU<f64, nalgebra::Const<8>, nalgebra::Const<8>>,
        row_scale: [f64; 8],
        col_scale: [f64; 8],
    }

    impl Border {
        fn new(
            op: &Operators,
            sys: &SaddleSystem,
            constraints: &Mat<f64>,
        ) -> Result<Self, SectionError> {
            let n = op.r.nrows();
            let pins = sys.pinned;
            let mut unit = Mat::<f64>::zeros(n, 4);
            for (j, &p) in pins.iter().enumerate() {
                unit[(p, j)] = 1.0;
            }
            let mut ep = Mat::<f64>::zeros(n, 4);
            spmm_add(&op.e, &unit, &mut ep);
            let d4 = Mat::<f64>::from_fn(n, 4, |i, j| constraints[(i, j)]);
            let mut load = Mat::<f64>::zeros(n, 8);
            for j in 0..4 {
                load.col_as_slice_mut(j).copy_from_slice(ep.col_as_slice(j));
                load.col_as_slice_mut(4 + j)
                    .copy_from_slice(d4.col_as_slice(j));
            }
            let (mut unit_u, unit_psi) = sys.solve_giavotto(&load, &Mat::<f64>::zeros(NPSI, 8));
            // the response to s: u = −U s + (s_p at the pins), ψ = −Ψ s, μ = s_μ
            for j in 0..8 {
                for v in unit_u.col_as_slice_mut(j) {
                    *v = -*v;
                }
            }
            for (j, &p) in pins.iter().enumerate() {
                unit_u[(p, j)] += 1.0;
            }
            let r_pins: [[f64; NPSI]; 4] =
                std::array::from_fn(|i| std::array::from_fn(|q| op.r[(pins[i], q)]));
            let mut b = Border {
                pins,
                ep,
                d4,
                r_pins,
                unit_u,
                unit_psi,
                lu: nalgebra::SMatrix::<f64, 8, 8>::zeros().full_piv_lu(),
                row_scale: [1.0; 8],
                col_scale: [1.0; 8],
            };
            let mut m = nalgebra::SMatrix::<f64, 8, 8>::zeros();
            for j in 0..8 {
                let psi: [f64; NPSI] = std::array::from_fn(|q| -b.unit_psi[(q, j)]);
                let mut mu = [0.0; 4];
                if j >= 4 {
                    mu[j - 4] = 1.0;
                }
                let e = b.equations(b.unit_u.col_as_slice(j), &psi, &mu);
                for i in 0..8 {
                    m[(i, j)] = e[i];
                }
            }
            if !m.iter().all(|v| v.is_finite()) {
                return Err(not_converged());
            }
            // the rows differ in scale by the stiffness times areas (pinned rows against constraints):
            // rows and then columns equilibrated by their largest entries before the LU
            for i in 0..8 {
                let r = m.row(i).amax();
                b.row_scale[i] = if r > 0.0 { 1.0 / r } else { 1.0 };
                for j in 0..8 {
                    m[(i, j)] *= b.row_scale[i];
                }
            }
            for j in 0..8 {
                let c = m.column(j).amax();
                b.col_scale[j] = if c > 0.0 { 1.0 / c } else { 1.0 };
                for i in 0..8 {
                    m[(i, j)] *= b.col_scale[j];
                }
            }
            b.lu = m.full_piv_lu();
            if !b.lu.is_invertible() {
                return Err(not_converged());
            }
            Ok(b)
        }

        /// The pinned rows `(E_k u + R_k ψ + D4 μ)_p` and the constraints `D4ᵀu` (without the load).
        fn equations(&self, u: &[f64], psi: &[f64; NPSI], mu: &[f64; 4]) -> [f64; 8] {
            let mut out = [0.0; 8];
            for i in 0..4 {
                let p = self.pins[i];
                let mut v = crate::dense::dot(self.ep.col_as_slice(i), u);
                for q in 0..NPSI {
                    v += self.r_pins[i][q] * psi[q];
                }
                for j in 0..4 {
                    v += self.d4[(p, j)] * mu[j];
                }
                out[i] = v;
                out[4 + i] = crate::dense::dot(self.d4.col_as_slice(i), u);
            }
            out
        }

        /// `(u, ψ)` of the bordered curved slice for the loads `(f, g)` (shear rows of `ψ` zero, as in
        /// the pinned gauge).
        fn solve(&self, sys: &SaddleSystem, f: &Mat<f64>, g: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
            let (mut u, mut y) = sys.solve_giavotto(f, g);
            for col in 0..f.ncols() {
                let p0: [f64; NPSI] = std::array::from_fn(|q| y[(q, col)]);
                let e = self.equations(u.col_as_slice(col), &p0, &[0.0; 4]);
                let rhs = nalgebra::SVector::<f64, 8>::from_fn(|i, _| {
                    -(e[i] - if i < 4 { f[(self.pins[i], col)] } else { 0.0 }) * self.row_scale[i]
                });
                let Some(s) = self.lu.solve(&rhs) else {
                    continue;
                };
                let s = nalgebra::SVector::<f64, 8>::from_fn(|j, _| s[j] * self.col_scale[j]);
                let uc = u.col_as_slice_mut(col);
                for j in 0..8 {
                    let c = s[j];
                    for (ui, vi) in uc.iter_mut().zip(self.unit_u.col_as_slice(j)) {
                        *ui += c * vi;
                    }
                    for q in 0..NPSI {
                        y[(q, col)] -= c * self.unit_psi[(q, j)];
                    }
                }
            }
            (u, y)
        }
    }

    /// Solve the columns `cols` of `S = (x, y)` with the other columns fixed: GMRES on the affine map
    /// `v ↦ G(S with v in cols)` restricted to `cols` (module doc), each column scaled by the size of its
    /// first step so that GMRES weighs them alike (their warping differs by orders of magnitude, a thin
    /// strip's torsion against its bending). Returns the number of steps evaluated.
    fn solve_block(
        cols: [usize; 3],
        x: &mut Mat<f64>,
        y: &mut Matrix6<f64>,
        raw_step: &impl Fn(&Mat<f64>, &Matrix6<f64>, &[usize; 3]) -> (Mat<f64>, Matrix6<f64>),
    ) -> Result<GmresRun, SectionError> {
        let n = x.nrows();
        let m = n + NPSI;
        for &j in &cols {
            x.col_as_slice_mut(j).fill(0.0);
            y.column_mut(j).fill(0.0);
        }
        let (dx0, dy0) = raw_step(x, y, &cols);
        let weight: [f64; 3] = std::array::from_fn(|q| {
            let j = cols[q];
            let s = dot_cols(&dx0, j, &dx0, j) + dy0.column(j).norm_squared();
            if s > 0.0 {
                1.0 / s.sqrt()
            } else {
                1.0
            }
        });
        let place = |v: &[f64], x: &mut Mat<f64>, y: &mut Matrix6<f64>| {
            for (q, &j) in cols.iter().enumerate() {
                let w = 1.0 / weight[q];
                for (d, s) in x.col_as_slice_mut(j).iter_mut().zip(&v[q * m..q * m + n]) {
                    *d = s * w;
                }
                for i in 0..NPSI {
                    y[(i, j)] = v[q * m + n + i] * w;
                }
            }
        };
        let step = |v: &[f64]| -> Vec<f64> {
            let (mut xs, mut ys) = (x.clone(), *y);
            place(v, &mut xs, &mut ys);
            let (dx, dy) = raw_step(&xs, &ys, &cols);
            let mut out = Vec::with_capacity(3 * m);
            for (q, &j) in cols.iter().enumerate() {
                out.extend(dx.col_as_slice(j).iter().map(|v| v * weight[q]));
                out.extend(dy.column(j).iter().map(|v| v * weight[q]));
            }
            out
        };
        let (v, run) = gmres(step, 3 * m, MAX_APPLICATIONS).map_err(|f| refused(cols, f))?;
        place(&v, x, y);
        Ok(run)
    }

    /// Krylov vectors kept before the first restart.
    const RESTART: usize = 60;

    /// Most Krylov vectors a cycle may keep, and the most basis entries (vectors times their length,
    /// 128 MiB of f64): the restart length doubles up to these when a cycle stalls.
    const MAX_RESTART: usize = 480;
    const MAX_BASIS_ENTRIES: usize = 1 << 24;

    /// A cycle that leaves the residual above this fraction of its start gained too little: the next
    /// cycle keeps twice as many vectors (restarted GMRES stalls where the preconditioned operator's
    /// spectrum is spread, a soft core near the metric limit; the full Krylov space does not).
    const GROW: f64 = 0.1;

    /// A cycle of the longest restart that leaves the residual above this fraction of its start, while
    /// still above the round-off floor, is stagnation: the solve is refused at once.
    const STAGNATION: f64 = 0.5;

    /// Preconditioner applications (evaluations of the step `G`) one block may use before the solve is
    /// refused: far above what every converging section needs (docs §2.13, "Stop"), so it only bounds the
    /// time of a case that cannot converge.
    pub(super) const MAX_APPLICATIONS: usize = 2000;

    /// What one block's GMRES did.
    #[derive(Debug, Clone, Copy)]
    pub(super) struct GmresRun {
        /// Evaluations of the preconditioned step `G` (one pinned curved solve each).
        pub(super) applications: usize,
        /// Restart cycles started.
        pub(super) cycles: usize,
    }

    /// Solve `G(0) − G(s) = G(0)` (that is `res(s) = 0`) for the affine preconditioned step `G` by
    /// restarted GMRES from `s = 0`; returns the solution and what it cost. Stops when the step `G(s)` is
    /// below [`RELATIVE_STEP`] of `G(0)` (at `k = 0` after the first cycle's third vector: the operator is
    /// the identity minus a nilpotent map). A cycle that gains less than `1/GROW` makes the next one
    /// twice as long (up to [`MAX_RESTART`] and [`MAX_BASIS_ENTRIES`]). Refused (`Err` with the residual
    /// reached) after [`MAX_APPLICATIONS`] evaluations, or at once when a cycle of the longest restart
    /// gains less than `1/STAGNATION`.
    pub(super) fn gmres(
        step: impl Fn(&[f64]) -> Vec<f64>,
        len: usize,
        budget: usize,
    ) -> Result<(Vec<f64>, GmresRun), GmresFailure> {
        let longest = (MAX_BASIS_ENTRIES / len.max(1)).clamp(RESTART, MAX_RESTART);
        let mut restart = RESTART;
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let zero = vec![0.0; len];
        let g0 = step(&zero);
        let start = norm(&g0);
        let target = RELATIVE_STEP * start;
        let mut s = zero;
        let mut r = g0.clone();
        let mut run = GmresRun {
            applications: 1,
            cycles: 0,
        };
        let mut previous = f64::INFINITY;
        loop {
            let beta = norm(&r);
            let failure = |why| GmresFailure {
                why,
                residual: beta / start,
                run,
            };
            if !beta.is_finite() {
                return Err(failure(Failure::NotFinite));
            }
            // done, or at the round-off floor: a restart cycle no longer gains a factor 10 while already
            // within ROUND_OFF_FLOOR of the target (ill-conditioned sections stall near 1e-11)
            if beta <= target || (beta <= ROUND_OFF_FLOOR * target && beta > 0.1 * previous) {
                return Ok((s, run));
            }
            if beta > GROW * previous {
                if restart == longest && beta > STAGNATION * previous {
                    return Err(failure(Failure::Stagnated));
                }
                restart = (2 * restart).min(longest);
            }
            if run.applications >= budget {
                return Err(failure(Failure::Budget));
            }
            previous = beta;
            run.cycles += 1;
            let mut basis: Vec<Vec<f64>> = vec![r.iter().map(|v| v / beta).collect()];
            let mut h: Vec<Vec<f64>> = Vec::new(); // columns of the Hessenberg matrix
            let (mut cs, mut sn) = (Vec::<f64>::new(), Vec::<f64>::new());
            let mut rhs = vec![beta];
            for j in 0..restart {
                // A v = G(0) − G(v)
                let gv = step(&basis[j]);
                run.applications += 1;
                let mut w: Vec<f64> = g0.iter().zip(&gv).map(|(a, b)| a - b).collect();
                let mut col = Vec::with_capacity(j + 2);
                for b in &basis {
                    let hij = crate::dense::dot(&w, b);
                    for (wi, bi) in w.iter_mut().zip(b) {
                        *wi -= hij * bi;
                    }
                    col.push(hij);
                }
                let hn = norm(&w);
                col.push(hn);
                for i in 0..j {
                    let (a, b) = (col[i], col[i + 1]);
                    col[i] = cs[i] * a + sn[i] * b;
                    col[i + 1] = -sn[i] * a + cs[i] * b;
                }
                let d = col[j].hypot(col[j + 1]);
                let (c, sg) = if d == 0.0 {
                    (1.0, 0.0)
                } else {
                    (col[j] / d, col[j + 1] / d)
                };
                col[j] = d;
                col[j + 1] = 0.0;
                cs.push(c);
                sn.push(sg);
                rhs.push(-sg * rhs[j]);
                rhs[j] *= c;
                h.push(col);
                let converged = rhs[j + 1].abs() <= target || hn == 0.0;
                if converged || j + 1 == restart || run.applications + 1 >= budget {
                    // back substitution, then the update of s
                    let m = j + 1;
                    let mut yv = vec![0.0; m];
                    for i in (0..m).rev() {
                        let mut v = rhs[i];
                        for l in i + 1..m {
                            v -= h[l][i] * yv[l];
                        }
                        yv[i] = v / h[i][i];
                    }
                    for (l, yl) in yv.iter().enumerate() {
                        for (si, bi) in s.iter_mut().zip(&basis[l]) {
                            *si += yl * bi;
                        }
                    }
                    break;
                }
                basis.push(w.iter().map(|v| v / hn).collect());
            }
            // the true preconditioned residual at the new iterate
            r = step(&s);
            run.applications += 1;
        }
    }

    /// Why a block's GMRES was refused.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub(super) enum Failure {
        NotFinite,
        Stagnated,
        Budget,
    }

    /// A refused GMRES: why, the preconditioned residual reached (relative to its start) and the cost.
    #[derive(Debug, Clone, Copy)]
    pub(super) struct GmresFailure {
        pub(super) why: Failure,
        pub(super) residual: f64,
        pub(super) run: GmresRun,
    }

    fn not_converged() -> SectionError {
        SectionError::numerical(
            "curved_warping_not_converged",
            "the central solution of the curved beam did not converge; the initial curvature is too \
             close to the metric limit for this section",
        )
    }

    /// The refusal of a block's GMRES, naming the block, why and the residual reached.
    fn refused(cols: [usize; 3], f: GmresFailure) -> SectionError {
        let block = if cols[0] == 0 { "force" } else { "moment" };
        let why = match f.why {
            Failure::NotFinite => "diverged".to_string(),
            Failure::Stagnated => {
                "stagnated (a restart cycle gained less than a factor 2)".to_string()
            }
            Failure::Budget => {
                format!("used its budget of {MAX_APPLICATIONS} preconditioner applications")
            }
        };
        SectionError::numerical(
            "curved_warping_not_converged",
            format!(
                "the central solution of the curved beam (the shear rows of curvature \"exact\") did not \
                 converge in its {block} columns: GMRES {why} at a preconditioned residual of {:.1e} of its \
                 start (target {RELATIVE_STEP:.0e}) after {} preconditioner applications in {} restart \
                 cycles; curvature \"expansion\" analyses this section",
                f.residual, f.run.applications, f.run.cycles
            ),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::assemble;
    use crate::giavotto::giavotto;
    use crate::mesh_gen::{self, ElementKind};
    use gmres_oracle::{gmres, Failure, MAX_APPLICATIONS};

    fn setup(material: shared::Material, ply: f64) -> (SectionModel, SharedPattern, SaddleSystem) {
        let mut mesh =
            mesh_gen::rectangle(0.1, 0.06, 8, 6, ElementKind::Quad8, "m", material).unwrap();
        for el in &mut mesh.elements {
            el.theta3_deg = ply;
        }
        let model = SectionModel::build(&mesh).unwrap();
        let m = assemble(&model);
        let sys = SaddleSystem::factor(&m).unwrap();
        let sp = SharedPattern::new(&model);
        (model, sp, sys)
    }

    fn max_rel6(x: &Matrix6<f64>, y: &Matrix6<f64>) -> f64 {
        let mut m: f64 = 0.0;
        for i in 0..6 {
            for j in 0..6 {
                m = m.max((x[(i, j)] - y[(i, j)]).abs() / (x[(i, i)] * x[(j, j)]).sqrt());
            }
        }
        m
    }

    /// At `k = 0` the direct solve is §2.5's two solves (`T = T_r` has only the eigenvalue 0): the
    /// compliance is the straight Giavotto one (reference: `giavotto`, an independent code path with
    /// its own operators), to round-off, on an isotropic and a coupled (30° ply) section.
    #[test]
    fn at_zero_curvature_the_direct_solve_is_the_straight_giavotto_solution() {
        let mats = [
            shared::Material::Isotropic {
                E: 70e9,
                nu: 0.3,
                rho: 2700.0,
            },
            crate::mesh_gen::test_support::cfrp(),
        ];
        for (i, mat) in mats.into_iter().enumerate() {
            let (model, sp, sys) = setup(mat, if i == 1 { 30.0 } else { 0.0 });
            let straight = giavotto(&assemble(&model), &sys).compliance;
            let k = InitialCurvature {
                k1: 0.0,
                k2: 0.0,
                k3: 0.0,
            };
            let c = curved_giavotto(&model, &assemble(&model), &sp, &k).unwrap();
            let d = max_rel6(&straight, &c.compliance);
            assert!(d < 1e-11, "material {i}: {d:e}");
            assert!(c.reaction < 1e-10, "{:e}", c.reaction);
        }
    }

    /// With curvature the pinned gauge solves the full system: the reactions at the pins and in the
    /// shear rows vanish at convergence, which holds only for the turning-triad equilibrium `T`
    /// (with the straight `T_r` instead they are of the order of `k·r`).
    #[test]
    fn the_turning_triad_equilibrium_makes_the_pinned_gauge_reaction_free() {
        let (model, sp, _) = setup(crate::mesh_gen::test_support::cfrp(), 30.0);
        let k = InitialCurvature {
            k1: 2.0,
            k2: -1.5,
            k3: 1.0,
        };
        let c = curved_giavotto(&model, &assemble(&model), &sp, &k).unwrap();
        eprintln!("reaction {:e}", c.reaction);
        assert!(c.reaction < 1e-10, "{:e}", c.reaction);
    }

    /// A stiff skin on a soft core (contrast `c`), one cell thick, 20x10 Q8, the skin a 30° CFRP ply.
    fn skin_core(c: f64) -> (SectionModel, SharedPattern) {
        let skin = crate::mesh_gen::test_support::cfrp();
        let mut mesh =
            mesh_gen::rectangle(0.2, 0.1, 20, 10, ElementKind::Quad8, "skin", skin).unwrap();
        mesh.materials.insert(
            "core".into(),
            shared::Material::Isotropic {
                E: 10e9 / c,
                nu: 0.3,
                rho: 100.0,
            },
        );
        for e in mesh.elements.iter_mut() {
            let (mut x, mut y) = (0.0, 0.0);
            for &a in &e.nodes[..4] {
                x += 0.25 * mesh.nodes[a][0];
                y += 0.25 * mesh.nodes[a][1];
            }
            e.theta3_deg = 30.0;
            if x.abs() < 0.09 && y.abs() < 0.04 {
                e.material = "core".into();
                e.theta3_deg = 0.0;
            }
        }
        let model = SectionModel::build(&mesh).unwrap();
        let sp = SharedPattern::new(&model);
        (model, sp)
    }

    /// `Σ|x k| = 0.91` of the metric limit on [`skin_core`].
    const NEAR_LIMIT: InitialCurvature = InitialCurvature {
        k1: 2.24,
        k2: 4.2,
        k3: -7.0,
    };

    /// The direct solve against the GMRES oracle (the iterative solve it replaced, an independent
    /// path: no eigenvectors of `T`, no shifted factor) where that converges: the 30° CFRP section of
    /// the other tests with a general `k`, and [`skin_core`] at [`NEAR_LIMIT`] with contrast 1, 1e2 and
    /// 1e4. Tolerance: GMRES stops at a preconditioned residual of 1e-12 of its start
    /// (`RELATIVE_STEP`), which bounds the forces' residual only up to the contrast: its reactions (the
    /// same measure of the equations it leaves unsolved) are 5e-11 to 9e-7 here, and the compliances
    /// must agree to the larger of 1e-10 and 10 times the oracle's reaction (measured 3e-12, 2e-11,
    /// 2.3e-8 and 1.0e-6, against reactions of 5e-11, 3e-11, 7e-9 and 9e-7).
    #[test]
    fn the_direct_solve_is_the_converged_gmres_solution() {
        let mut cases = vec![(
            setup(crate::mesh_gen::test_support::cfrp(), 30.0).0,
            InitialCurvature {
                k1: 2.0,
                k2: -1.5,
                k3: 1.0,
            },
        )];
        for c in [1.0, 1e2, 1e4] {
            cases.push((skin_core(c).0, NEAR_LIMIT));
        }
        for (i, (model, k)) in cases.into_iter().enumerate() {
            let sp = SharedPattern::new(&model);
            let straight = assemble(&model);
            let direct = curved_giavotto(&model, &straight, &sp, &k).unwrap();
            let op = super::assemble(&model, &sp, &k);
            let sys = factor_curved(&op.e, &op.r, &op.a, &straight).unwrap();
            let (oracle, run) =
                gmres_oracle::solve_giavotto_gmres(&op, &straight, &sys, &k).unwrap();
            let d = max_rel6(&oracle.compliance, &direct.compliance);
            eprintln!(
                "case {i}: |direct − GMRES| {d:e}, reactions direct {:e} GMRES {:e} ({} applications)",
                direct.reaction, oracle.reaction, run.applications
            );
            assert!(d < 1e-10_f64.max(10.0 * oracle.reaction), "case {i}: {d:e}");
            assert!(direct.reaction < 1e-10, "case {i}: {:e}", direct.reaction);
        }
    }

    /// Contrast 1e5 and 1e6 at [`NEAR_LIMIT`], where GMRES reached its stop with reactions of 1e-4
    /// (refused) and 1e8, where it stagnated: the direct solve leaves the equations the pinned gauge
    /// does not impose satisfied to round-off, at every contrast, and every other row of the two
    /// equations (module doc) too, each column relative to its largest elastic force. (Their 6x6 is
    /// checked against the section turned in its plane in
    /// `section-service/tests/linear_curved_contrast.rs`.)
    #[test]
    fn the_direct_solve_is_reaction_free_at_any_contrast() {
        for c in [1e5, 1e6, 1e8] {
            let (model, sp) = skin_core(c);
            let straight = assemble(&model);
            let op = super::assemble(&model, &sp, &NEAR_LIMIT);
            let sys = factor_curved(&op.e, &op.r, &op.a, &straight).unwrap();
            let (g, x, y) = solve_fields(&op, &straight, &sys, &NEAR_LIMIT).unwrap();
            let t = equilibrium(&NEAR_LIMIT);
            let (f, gr, _) = residual(&op, &t, &x, &y, &[0, 1, 2, 3, 4, 5]);
            let mut ex = Mat::<f64>::zeros(x.nrows(), NPSI);
            spmm_add(&op.e, &x, &mut ex);
            let psi_forces = tr6(&op.r, &x) + op.a * y;
            let mut whole: f64 = 0.0;
            for j in 0..NPSI {
                let amax = |v: &[f64]| v.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
                whole = whole.max(amax(f.col_as_slice(j)) / amax(ex.col_as_slice(j)));
                whole = whole.max(gr.column(j).amax() / psi_forces.column(j).amax());
            }
            eprintln!(
                "contrast {c:e}: reaction {:e}, whole residual {whole:e}",
                g.reaction
            );
            assert!(g.reaction < 1e-10, "contrast {c:e}: {:e}", g.reaction);
            assert!(whole < 1e-10, "contrast {c:e}: {whole:e}");
        }
    }

    /// The cyclic shift `P e_i = e_(i+1 mod n)` with the load `e_1`: GMRES makes no progress at all
    /// before step `n` (the Krylov space `e_1 … e_m` maps into `e_2 … e_(m+1)`, orthogonal to the
    /// load: the standard example of GMRES's complete stagnation, Nachtigal, Reddy and Trefethen,
    /// "How fast are nonsymmetric matrix iterations?", SIAM J. Matrix Anal. Appl. 13 (1992)). With
    /// `n` above the longest restart every cycle gains nothing: the restart grows 60, 120, 240, 480
    /// and the cycle of 480 is refused as stagnation, after 1 + 61 + 121 + 241 + 481 = 905
    /// applications, with the residual still its start. With a budget of 100 the refusal is the
    /// budget's, at exactly 100.
    /// The residual `G(v) = e_1 − P v` of the cyclic shift of size `n`.
    fn cyclic_shift_residual(n: usize) -> impl Fn(&[f64]) -> Vec<f64> + Copy {
        move |v: &[f64]| {
            let mut out = vec![0.0; n];
            out[0] = 1.0;
            for i in 0..n {
                out[(i + 1) % n] -= v[i];
            }
            out
        }
    }

    #[test]
    fn gmres_refuses_a_stagnating_operator_after_a_counted_number_of_applications() {
        let n = 1000;
        let step = cyclic_shift_residual(n);
        let f = gmres(step, n, MAX_APPLICATIONS).unwrap_err();
        assert_eq!(f.why, Failure::Stagnated);
        assert_eq!((f.run.applications, f.run.cycles), (905, 4));
        assert!((f.residual - 1.0).abs() < 1e-14, "{}", f.residual);
        let f = gmres(step, n, 100).unwrap_err();
        assert_eq!(f.why, Failure::Budget);
        assert_eq!(f.run.applications, 100);
        // and below the longest restart the full Krylov space solves it in n steps
        let small = 300;
        let (s, run) = gmres(cyclic_shift_residual(small), small, MAX_APPLICATIONS).unwrap();
        // P s = e_1: s = e_n
        assert!((s[small - 1] - 1.0).abs() < 1e-12 && s[0].abs() < 1e-12);
        eprintln!("cyclic shift of {small}: {run:?}");
    }
}

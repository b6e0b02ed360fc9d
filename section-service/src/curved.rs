//! The classical stiffness of an initially twisted and curved beam solved exactly in `k`
//! (`docs/theory/section-analysis.md` §2.13): the warping problem of the curved strain
//! `Γ = Γ_h w + (Γ_ε ε + Γ_R w)/√g` with the energy `∫ √g Γᵀ D Γ dA`, minimized over the warping under the
//! straight beam's four constraints (`∫w dA = 0`, `∫(x2 w3 − x3 w2) dA = 0`), so that the 1-D strains mean
//! what they mean for the straight beam.
//!
//! With `B̃ = √g Γ_h N + Γ_R N` the curved operators are `E_k = ∫ B̃ᵀ D B̃ / √g dA`,
//! `R_k = ∫ B̃ᵀ D Γ_ε / √g dA` and `A_k = ∫ Γ_εᵀ D Γ_ε / √g dA`, and the classical stiffness is the
//! minimum `A_k + 2 VᵀR_k + VᵀE_kV` at the constrained minimizer `V`.
//!
//! `E_k` has the straight beam's pattern but not its null space (a translation of the warping in the
//! turning triad strains the curved beam), so the straight beam's pinned factorization is no
//! factorization of it. It is, however, `E_k` at `k = 0`: the constrained problem is solved by conjugate
//! gradients in the constraint space with the straight beam's constrained solve
//! (`SaddleSystem::solve_classical`) as the preconditioner. The preconditioned operator is the identity
//! plus `O(k·r)`, so a few iterations reach round-off for moderate curvature, no second factorization is
//! made, and the iteration starts from the straight warping `V̂0`. The stiffness is evaluated in its
//! stationary form, whose error is quadratic in the warping's.
// Index loops over small fixed arrays (strain rows, columns, components) read as the equations do.
#![allow(clippy::needless_range_loop)]
use crate::assembly::{gamma_h_col, spmm_add, PatternMatrix, SharedPattern};
use crate::dense::dot;
use crate::element::MAX_NODES;
use crate::error::SectionError;
use crate::model::{ModelElement, QuadPoint, SectionModel};
use crate::saddle::SaddleSystem;
use faer::Mat;
use nalgebra::{Matrix4, Vector6};
use shared::InitialCurvature;

/// Largest number of element dofs (3 per node).
const MAX_DOFS: usize = 3 * MAX_NODES;

/// Conjugate-gradient stop: the preconditioned residual energy `rᵀz` of a column at most this fraction
/// of the column's energy scale `A_k[q][q]` (so the stiffness, quadratic in the warping error, is
/// right to far below round-off and the warping to about 1e-13).
const RELATIVE_RESIDUAL_ENERGY: f64 = 1e-26;

/// Conjugate-gradient iterations before the solve is declared not converged.
pub const MAX_ITERATIONS: usize = 300;

/// The exact classical problem of a curved beam: its stiffness and warping.
#[derive(Debug, Clone)]
pub struct CurvedClassical {
    /// The initial twist and curvatures the problem was solved for.
    pub k: InitialCurvature,
    /// Classical stiffness, order `[γ11, κ1, κ2, κ3]`, about the mesh origin.
    pub stiffness: Matrix4<f64>,
    /// The warping per unit classical strain (n×4, columns `[γ11, κ1, κ2, κ3]`), meeting the four
    /// straight constraints.
    pub warping: Mat<f64>,
    /// Conjugate-gradient iterations used (the most of the four columns).
    pub iterations: usize,
}

/// The curved strain operator at one point: `√g` and `B̃ = √g Γ_h N + Γ_R N` (Voigt rows
/// `[11, 22, 33, 23, 13, 12]`, columns the element dofs `3a + c`).
pub(crate) fn point_operator(
    p: &QuadPoint,
    nn: usize,
    k: &InitialCurvature,
) -> (f64, [[f64; MAX_DOFS]; 6]) {
    let [k1, k2, k3] = k.as_array();
    let (x2, x3) = (p.x2, p.x3);
    let g = 1.0 - x2 * k3 + x3 * k2;
    let mut b = [[0.0; MAX_DOFS]; 6];
    for a in 0..nn {
        let na = p.n[a];
        let [d2, d3] = p.dn[a];
        let rot = x3 * d2 - x2 * d3;
        for c in 0..3 {
            for (r, v) in gamma_h_col(p, a, c) {
                b[r][3 * a + c] += g * v;
            }
        }
        // Γ_R: k1 (x3 ∂2 − x2 ∂3) w + k × w in the rows of w1 (11), w2 (12) and w3 (13)
        let j = 3 * a;
        b[0][j] += k1 * rot;
        b[5][j] += k3 * na;
        b[4][j] -= k2 * na;
        b[0][j + 1] -= k3 * na;
        b[5][j + 1] += k1 * rot;
        b[4][j + 1] += k1 * na;
        b[0][j + 2] += k2 * na;
        b[5][j + 2] -= k1 * na;
        b[4][j + 2] += k1 * rot;
    }
    (g, b)
}

/// `Γ_ε` of the classical strains at `(x2, x3)`, Voigt rows, columns `[γ11, κ1, κ2, κ3]`.
fn gamma_eps(x2: f64, x3: f64) -> [[f64; 4]; 6] {
    let mut ge = [[0.0; 4]; 6];
    ge[0] = [1.0, 0.0, x3, -x2];
    ge[4][1] = x2;
    ge[5][1] = -x3;
    ge
}

/// The curved operators `E_k` (on the straight pattern), `R_k` (n×4) and `A_k` (module doc).
struct CurvedOperator {
    e: PatternMatrix,
    r: Mat<f64>,
    a: Matrix4<f64>,
}

fn assemble(model: &SectionModel, sp: &SharedPattern, k: &InitialCurvature) -> CurvedOperator {
    let nnz = sp.symbolic().row_idx().len();
    let mut ev = vec![0.0; nnz];
    let mut r = Mat::<f64>::zeros(model.ndof, 4);
    let mut a = [[0.0; 4]; 4];
    let mut ke = vec![0.0; MAX_DOFS * MAX_DOFS];
    for (ie, el) in model.elements.iter().enumerate() {
        let d = &el.d;
        let nn = el.nodes.len();
        let nd = 3 * nn;
        ke[..nd * nd].fill(0.0);
        let mut re = [[0.0; 4]; MAX_DOFS];
        for p in &el.points {
            let (g, b) = point_operator(p, nn, k);
            let s = p.weight / g;
            let ge = gamma_eps(p.x2, p.x3);
            let mut db = [[0.0; MAX_DOFS]; 6];
            let mut dge = [[0.0; 4]; 6];
            for i in 0..6 {
                for m in 0..6 {
                    let dim = d[(i, m)];
                    if dim == 0.0 {
                        continue;
                    }
                    for j in 0..nd {
                        db[i][j] += dim * b[m][j];
                    }
                    for q in 0..4 {
                        dge[i][q] += dim * ge[m][q];
                    }
                }
            }
            // upper triangle of the symmetric element matrix, column j, rows i ≤ j
            for j in 0..nd {
                for i in 0..=j {
                    let mut v = 0.0;
                    for m in 0..6 {
                        v += b[m][i] * db[m][j];
                    }
                    ke[j * nd + i] += s * v;
                }
            }
            for i in 0..nd {
                for q in 0..4 {
                    let mut v = 0.0;
                    for m in 0..6 {
                        v += b[m][i] * dge[m][q];
                    }
                    re[i][q] += s * v;
                }
            }
            for i in 0..4 {
                for q in 0..4 {
                    let mut v = 0.0;
                    for m in 0..6 {
                        v += ge[m][i] * dge[m][q];
                    }
                    a[i][q] += s * v;
                }
            }
        }
        for (lb, &nb) in el.nodes.iter().enumerate() {
            for la in 0..nn {
                for c in 0..3 {
                    for rr in 0..3 {
                        let (i, j) = (3 * la + rr, 3 * lb + c);
                        let v = if i <= j {
                            ke[j * nd + i]
                        } else {
                            ke[i * nd + j]
                        };
                        ev[sp.element_entry(ie, la, lb, nb, rr, c)] += v;
                    }
                }
            }
            for c in 0..3 {
                for q in 0..4 {
                    r[(3 * nb + c, q)] += re[3 * lb + c][q];
                }
            }
        }
    }
    let a = Matrix4::from_fn(|i, j| 0.5 * (a[i][j] + a[j][i]));
    CurvedOperator {
        e: PatternMatrix::new(sp.symbolic().clone(), ev),
        r,
        a,
    }
}

/// Solve the classical problem of the curved beam (module doc): `sys` is the straight beam's
/// factorization, `v0` its zeroth-order warping (the start), `sp` the pattern the straight operators
/// were assembled on.
///
/// Errors: the iteration does not converge in [`MAX_ITERATIONS`] (a curvature so close to the metric
/// limit that the curved problem is far from the straight one), or the energy stops being positive.
pub fn curved_classical(
    model: &SectionModel,
    sp: &SharedPattern,
    sys: &SaddleSystem,
    v0: &Mat<f64>,
    k: &InitialCurvature,
) -> Result<CurvedClassical, SectionError> {
    let op = assemble(model, sp, k);
    let n = model.ndof;
    let times_e = |x: &Mat<f64>| {
        let mut y = Mat::<f64>::zeros(n, x.ncols());
        spmm_add(&op.e, x, &mut y);
        y
    };
    // column-wise (faer's element indexing costs more than the arithmetic here)
    let cols = |m: &Mat<f64>| -> Vec<Vec<f64>> {
        (0..m.ncols()).map(|q| m.col_as_slice(q).to_vec()).collect()
    };
    let to_mat = |c: &[&Vec<f64>]| {
        let mut m = Mat::<f64>::zeros(n, c.len());
        for (j, v) in c.iter().enumerate() {
            m.col_as_slice_mut(j).copy_from_slice(v);
        }
        m
    };
    let mut x = cols(v0);
    let ex = times_e(v0);
    let mut res: Vec<Vec<f64>> = (0..4)
        .map(|q| {
            let (r, e) = (op.r.col_as_slice(q), ex.col_as_slice(q));
            r.iter().zip(e).map(|(r, e)| -r - e).collect()
        })
        .collect();
    let z = sys.solve_classical(&to_mat(&res.iter().collect::<Vec<_>>()));
    let mut p = cols(&z);
    let mut rz: [f64; 4] = std::array::from_fn(|q| dot(&res[q], &p[q]));
    let scale: [f64; 4] = std::array::from_fn(|q| op.a[(q, q)].abs());
    let mut active: Vec<usize> = (0..4)
        .filter(|&q| rz[q] > RELATIVE_RESIDUAL_ENERGY * scale[q])
        .collect();
    let mut iterations = 0;
    while !active.is_empty() {
        if iterations == MAX_ITERATIONS {
            return Err(SectionError::numerical(
                "curved_warping_not_converged",
                "the warping of the curved beam did not converge; the initial curvature is too close \
                 to the metric limit for this section",
            ));
        }
        iterations += 1;
        let ap = times_e(&to_mat(&active.iter().map(|&q| &p[q]).collect::<Vec<_>>()));
        for (j, &q) in active.iter().enumerate() {
            let apj = ap.col_as_slice(j);
            let pap = dot(&p[q], apj);
            if pap.is_nan() || pap <= 0.0 {
                return Err(SectionError::numerical(
                    "singular_stiffness",
                    "the warping energy of the curved beam is not positive",
                ));
            }
            let alpha = rz[q] / pap;
            for ((xi, ri), (pi, ai)) in x[q]
                .iter_mut()
                .zip(res[q].iter_mut())
                .zip(p[q].iter().zip(apj))
            {
                *xi += alpha * pi;
                *ri -= alpha * ai;
            }
        }
        let za = sys.solve_classical(&to_mat(
            &active.iter().map(|&q| &res[q]).collect::<Vec<_>>(),
        ));
        for (j, &q) in active.iter().enumerate() {
            let zj = za.col_as_slice(j);
            let rz_new = dot(&res[q], zj);
            let beta = rz_new / rz[q];
            rz[q] = rz_new;
            for (pi, zi) in p[q].iter_mut().zip(zj) {
                *pi = zi + beta * *pi;
            }
        }
        active.retain(|&q| rz[q] > RELATIVE_RESIDUAL_ENERGY * scale[q]);
    }
    let x = to_mat(&x.iter().collect::<Vec<_>>());
    // the stationary form A_k + VᵀR_k + R_kᵀV + VᵀE_kV
    let ex = times_e(&x);
    let s = Matrix4::from_fn(|i, j| {
        op.a[(i, j)]
            + dot(x.col_as_slice(i), op.r.col_as_slice(j))
            + dot(op.r.col_as_slice(i), x.col_as_slice(j))
            + dot(x.col_as_slice(i), ex.col_as_slice(j))
    });
    Ok(CurvedClassical {
        k: *k,
        stiffness: (s + s.transpose()) * 0.5,
        warping: x,
        iterations,
    })
}
/// The beam-frame engineering strain (Voigt) of the curved classical field at one point: the classical
/// strains `c` and the nodal warping `w` (n, dof `3a + c`), `Γ = Γ_h w + (Γ_ε c + Γ_R w)/√g`.
pub(crate) fn strain_at(
    el: &ModelElement,
    p: &QuadPoint,
    k: &InitialCurvature,
    w: &[f64],
    c: &[f64; 4],
) -> Vector6<f64> {
    let nn = el.nodes.len();
    let (g, b) = point_operator(p, nn, k);
    let ge = gamma_eps(p.x2, p.x3);
    let mut out = Vector6::zeros();
    for r in 0..6 {
        let mut v: f64 = (0..4).map(|q| ge[r][q] * c[q]).sum();
        for (a, &node) in el.nodes.iter().enumerate() {
            for cc in 0..3 {
                v += b[r][3 * a + cc] * w[3 * node + cc];
            }
        }
        out[r] = v / g;
    }
    out
}

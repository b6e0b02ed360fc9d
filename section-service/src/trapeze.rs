//! Building the `trapeze` law of a section (docs/theory/nonlinear-laws.md; the closed-form law and
//! all orderings are in [`vamflex_law::TrapezeLaw`]).
//!
//! 1. Eleven strain modes: the four classical ones (`γ11`: Γ11 = 1; `κ1`: 2Γ13 = x2, 2Γ12 = −x3; `κ2`: Γ11 = x3;
//!    `κ3`: Γ11 = −x2) and the seven axial pseudo-strain modes `½, ½r², ½x3², ½x2², x3, −x2, −x2x3`. Their
//!    warping responses are solved with the linear analysis' single factorization (11 extra right-hand sides).
//! 2. `Ŝ_ij = ∫ ε_iᵀ D ε_j dA` with `ε_j = Γ_j + Γ_h V_j` the full linear strain of mode `j` (symmetric by the
//!    optimality of `V_j`; `Ŝ[:4,:4]` is the classical 4x4).
//! 3. The exact cubic energy by the envelope theorem, `u₃(c) = ∫ σ_lin(c) : E₂(c, w_lin(c)) dA`, with `E₂` the
//!    quadratic part of the helical Green–Lagrange strain ([`crate::helical_strain::green_lagrange_parts`]),
//!    as the symmetric tensor `T_ijk` over all six strains (the uniform shears `g2, g3` are two more modes; their
//!    linear warping is the out-of-plane rotation that absorbs them); `dT = T − (cubic tensor of ½ε̂ᵀŜε̂)`.
//!    On an initially twisted or curved section `T` is that of the curved kinematics
//!    ([`crate::exact::ExactSolver::cubic_tensor`], `docs/theory/nonlinear-laws.md` §2.6), so the law's
//!    cubic energy is exact in `k`; `Ŝ` stays the straight one.
//!
//! The `error_estimate` of a state is the generic size of the first term the model does not reproduce exactly:
//! the model's cubic energy is exact (by construction of `dT`), its quartic energy is
//! only approximate, so the force error is estimated as the quartic force terms of the model plus the cubic force
//! terms times one more power of the dimensionless strain. `tests/nonlinear_exact.rs` checks it against `exact`.
use crate::analysis::Section;
use crate::error::SectionError;
use crate::helical_strain::{green_lagrange_parts, ZVec, Z_W, Z_W2, Z_W3};
use faer::Mat;
use nalgebra::{SMatrix, Vector6};
use vamflex_law::{LawError, TrapezeLaw, N_HAT};

type Mode = fn(f64, f64) -> [f64; 6];

/// Strain modes (Voigt `[11, 22, 33, 23, 13, 12]`, engineering shear) of `ε̂ = (c, ε_NL)`, then of the
/// uniform shears `g2` (2Γ12 = 1) and `g3` (2Γ13 = 1), needed for the cubic tensor over all six strains.
pub(crate) const MODES: [Mode; N_HAT + 2] = [
    |_, _| [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    |x2, x3| [0.0, 0.0, 0.0, 0.0, x2, -x3],
    |_, x3| [x3, 0.0, 0.0, 0.0, 0.0, 0.0],
    |x2, _| [-x2, 0.0, 0.0, 0.0, 0.0, 0.0],
    |_, _| [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
    |x2, x3| [0.5 * (x2 * x2 + x3 * x3), 0.0, 0.0, 0.0, 0.0, 0.0],
    |_, x3| [0.5 * x3 * x3, 0.0, 0.0, 0.0, 0.0, 0.0],
    |x2, _| [0.5 * x2 * x2, 0.0, 0.0, 0.0, 0.0, 0.0],
    |_, x3| [x3, 0.0, 0.0, 0.0, 0.0, 0.0],
    |x2, _| [-x2, 0.0, 0.0, 0.0, 0.0, 0.0],
    |x2, x3| [-x2 * x3, 0.0, 0.0, 0.0, 0.0, 0.0],
    |_, _| [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    |_, _| [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
];

/// Mode column of each strain of `e = [γ11, g2, g3, κ1, κ2, κ3]`.
const E_COLUMN: [usize; 6] = [0, N_HAT, N_HAT + 1, 1, 2, 3];

/// The warping responses `V_j` (n × 13, dof `3a + c`) of the [`MODES`]: the warping minimizing the energy of
/// each mode, from the linear analysis' factorization. The cached entry point is
/// [`crate::law::trapeze_mode_warping`] (the law builder and the `trapeze` recovery share it).
pub(crate) fn mode_warping(section: &Section) -> Mat<f64> {
    let modes: Vec<&dyn Fn(f64, f64) -> [f64; 6]> = MODES
        .iter()
        .map(|m| m as &dyn Fn(f64, f64) -> [f64; 6])
        .collect();
    let b = section.mode_load(&modes);
    let mut neg = Mat::<f64>::zeros(b.nrows(), b.ncols());
    for j in 0..b.ncols() {
        for i in 0..b.nrows() {
            neg[(i, j)] = -b[(i, j)];
        }
    }
    section.solve_classical(&neg)
}

/// Build the trapeze law of an analysed section (module doc); the cached entry point is
/// [`crate::law::trapeze_law`].
pub(crate) fn build_trapeze(section: &Section) -> Result<TrapezeLaw, SectionError> {
    let model = &section.model;
    let v = crate::law::trapeze_mode_warping(section);
    let v = &*v;
    let mut s_hat = SMatrix::<f64, N_HAT, N_HAT>::zeros();
    let mut tau = [[[0.0; 6]; 6]; 6];
    const NM: usize = N_HAT + 2;
    for el in &model.elements {
        for p in &el.points {
            // linear strain of every mode and the point variables z of each of the six strains
            let mut eps = [Vector6::zeros(); NM];
            let mut zm = [ZVec::zeros(); NM];
            for j in 0..NM {
                let z = &mut zm[j];
                for (ln, &node) in el.nodes.iter().enumerate() {
                    for c in 0..3 {
                        let wv = v[(3 * node + c, j)];
                        z[Z_W + c] += p.n[ln] * wv;
                        z[Z_W2 + c] += p.dn[ln][0] * wv;
                        z[Z_W3 + c] += p.dn[ln][1] * wv;
                    }
                }
                let (warp, _) = green_lagrange_parts(p.x2, p.x3, z);
                eps[j] = warp + Vector6::from_column_slice(&MODES[j](p.x2, p.x3));
            }
            let sig: [Vector6<f64>; NM] = std::array::from_fn(|j| el.d * eps[j]);
            for i in 0..N_HAT {
                for j in 0..N_HAT {
                    s_hat[(i, j)] += p.weight * eps[i].dot(&sig[j]);
                }
            }
            let ze: [ZVec; 6] = std::array::from_fn(|a| {
                let mut z = zm[E_COLUMN[a]];
                z[a] = 1.0;
                z
            });
            let se: [Vector6<f64>; 6] = std::array::from_fn(|a| sig[E_COLUMN[a]]);
            // bilinear quadratic-strain part B2(z_j, z_k)
            let e2 = |z: &ZVec| green_lagrange_parts(p.x2, p.x3, z).1;
            let e2s: [Vector6<f64>; 6] = std::array::from_fn(|j| e2(&ze[j]));
            for j in 0..6 {
                for k in j..6 {
                    let b2 = if j == k {
                        e2s[j]
                    } else {
                        (e2(&(ze[j] + ze[k])) - e2s[j] - e2s[k]) * 0.5
                    };
                    for (i, s) in se.iter().enumerate() {
                        let val = p.weight * s.dot(&b2);
                        tau[i][j][k] += val;
                        if k != j {
                            tau[i][k][j] += val;
                        }
                    }
                }
            }
        }
    }
    let s_hat = (s_hat + s_hat.transpose()) * 0.5;
    let mut exact_cubic = [[[0.0; 6]; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..6 {
                exact_cubic[i][j][k] = (tau[i][j][k] + tau[j][k][i] + tau[k][i][j]) / 3.0;
            }
        }
    }
    if section.initial_curvature().is_some() {
        // An initially twisted or curved section: the exact cubic energy of the curved kinematics
        // (docs/theory/nonlinear-laws.md §2.6), from the exact solver's uniform-strain linear warping.
        exact_cubic = crate::law::exact_solver(section)?.cubic_tensor();
    }
    let k6 = shared::matrix::mat6_to_na(&section.properties.timoshenko_stiffness);
    let radius = model
        .nodes
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt())
        .fold(0.0, f64::max);
    let law_err = |e: LawError| {
        SectionError::numerical(
            "trapeze_build_failed",
            format!("{}: {}", e.field, e.message),
        )
    };
    let plain = TrapezeLaw::new(k6, s_hat, [[[0.0; 6]; 6]; 6], radius).map_err(law_err)?;
    let m = plain.cubic_tensor();
    let mut d_t = [[[0.0; 6]; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..6 {
                d_t[i][j][k] = exact_cubic[i][j][k] - m[i][j][k];
            }
        }
    }
    TrapezeLaw::new(k6, s_hat, d_t, radius).map_err(law_err)
}

/// Estimated error of the trapeze forces at `e` against `exact` (module doc): `‖f₄(e)‖ + ‖f₃(e)‖·ε*`, with
/// `f₃, f₄` the parts of the model's nonlinear forces `f(e) − K6e` from its cubic and quartic energy (homogeneous
/// of degree 2 and 3, separated exactly from the values at `e` and `e/2`) and `ε* = max(|γ11|, |2γ12|, |2γ13|,
/// ρ|κ1|, ρ|κ2|, ρ|κ3|)` the dimensionless strain (ρ the section radius). Units: N and N·m, like the forces.
pub fn error_estimate(law: &TrapezeLaw, e: &Vector6<f64>) -> f64 {
    // a = f3 + f4 and h = f3/4 + f4/8, hence a − 4h = f4/2.
    let a = law.nonlinear_forces(e);
    let h = law.nonlinear_forces(&(e * 0.5));
    let f4 = (a - h * 4.0) * 2.0;
    let f3 = a - f4;
    let rho = law.radius();
    let strain = (0..6)
        .map(|i| e[i].abs() * if i >= 3 { rho } else { 1.0 })
        .fold(0.0, f64::max);
    f4.norm() + f3.norm() * strain
}

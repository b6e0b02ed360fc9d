//! Pointwise kinematics of the uniform-strain ("helical") deformation of a cross-section
//! (`docs/theory/nonlinear-laws.md` §2, model `exact`).
//!
//! The beam deforms as `X = r(x1) + Q(x1)·y(x2, x3)` with `r' = Q·((1 + γ11) e1 + g2 e2 + g3 e3)`, `Q' = Q·K̃`,
//! `K = (κ1, κ2, κ3)` constant in the section frame, and `y = (w1, x2 + w2, x3 + w3)` (warping `w`, independent
//! of x1). The deformation gradient is `Q·F` with the x1-independent
//!
//! ```text
//! F = [ a1 | y,2 | y,3 ],   a1 = (1 + γ11, g2, g3) + K × y,
//! ```
//!
//! and the Green–Lagrange strain `E = ½(FᵀF − I)` (Voigt `[11, 22, 33, 23, 13, 12]`, engineering shears
//! `2E23, 2E13, 2E12`). At first order this is `docs/theory/section-analysis.md` §2.1 (`Γ11 = γ11 + x3κ2 − x2κ3`,
//! `2Γ12 = g2 − x3κ1 + w1,2`, `2Γ13 = g3 + x2κ1 + w1,3`, in-plane strains from `w2, w3`).
//!
//! Point variables `z` (15, this order): `e = [γ11, g2, g3, κ1, κ2, κ3]` (0..6), `w = [w1, w2, w3]` (6..9),
//! `∂w/∂x2 = [w1,2, w2,2, w3,2]` (9..12), `∂w/∂x3 = [w1,3, w2,3, w3,3]` (12..15).
//!
//! Each variable moves exactly one column of `F` by a vector `v_a` (column 0 for `e` and `w`, column 1 for
//! `∂w/∂x2`, column 2 for `∂w/∂x3`), so `∂E/∂z_a = sym(e_col ⊗ Fᵀv_a)`; the only second derivatives of `F` are
//! the constant `∂²a1/∂κ_i∂w_j = e_i × e_j`.
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// Number of point variables `z`.
pub const NZ: usize = 15;
pub type ZVec = SVector<f64, NZ>;
pub type ZMat = SMatrix<f64, NZ, NZ>;
/// `∂E/∂z` (6x15), rows in Voigt order.
pub type StrainJacobian = SMatrix<f64, 6, NZ>;

/// Start of the warping value block in `z`.
pub const Z_W: usize = 6;
/// Start of the `∂w/∂x2` block in `z`.
pub const Z_W2: usize = 9;
/// Start of the `∂w/∂x3` block in `z`.
pub const Z_W3: usize = 12;

/// `y = (w1, x2 + w2, x3 + w3)`.
#[inline]
fn position(x2: f64, x3: f64, z: &ZVec) -> Vector3<f64> {
    Vector3::new(z[Z_W], x2 + z[Z_W + 1], x3 + z[Z_W + 2])
}

/// The reference geometry of one point of an initially twisted and curved section
/// (`docs/theory/nonlinear-laws.md` §2.6): the reference line's constant `k = (k1, k2, k3)`, the
/// reference gradient `G = [g1 | e2 | e3]` in convected coordinates (`g1 = e1 + k × (0, x2, x3)`,
/// `det G = √g = 1 − x2 k3 + x3 k2`), and what the energy needs of it.
///
/// With `F_c = [a1 | y,2 | y,3]` and `a1 = (1 + γ11, g2, g3) + (k + κ) × y` the convected deformation
/// gradient, the physical Green–Lagrange strain in the local triad is `E = G⁻ᵀ Ẽ G⁻¹` with
/// `Ẽ = ½(F_cᵀF_c − GᵀG)` (zero at `e = 0`, `w = 0`), and `√g ½EᵀDE = ½ẼᵀD̃Ẽ` with `D̃ = √g TᵀDT`,
/// `T` the Voigt form of `Ẽ ↦ G⁻ᵀẼG⁻¹`. So the straight kinematics serve unchanged in `z`, with
/// `Ẽ` in place of `E` and `D̃` in place of `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvedPoint {
    /// The initial curvature `k` (section frame, rad/m).
    pub k: Vector3<f64>,
    /// `√g`.
    pub sqrt_g: f64,
    /// `G⁻¹`.
    pub g_inv: Matrix3<f64>,
    /// Voigt `½(GᵀG − I)` (engineering shears), subtracted from `½(F_cᵀF_c − I)`.
    pub e0: Vector6<f64>,
    /// `T`: `E = T Ẽ` (Voigt, engineering shears).
    pub t: Matrix6<f64>,
    /// `D̃ = √g TᵀDT`.
    pub d: Matrix6<f64>,
}

impl CurvedPoint {
    /// The reference geometry at `(x2, x3)` for the curvature `k` and the beam-frame stiffness `d`.
    /// `None` where the metric is not positive (`√g ≤ 0`: the point lies beyond the centre of curvature).
    pub fn new(x2: f64, x3: f64, k: [f64; 3], d: &Matrix6<f64>) -> Option<Self> {
        let k = Vector3::from(k);
        let g1 = Vector3::x() + k.cross(&Vector3::new(0.0, x2, x3));
        let g = Matrix3::from_columns(&[g1, Vector3::y(), Vector3::z()]);
        let sqrt_g = g1[0];
        if sqrt_g <= 0.0 || !sqrt_g.is_finite() {
            return None;
        }
        let g_inv = g.try_inverse()?;
        let t = crate::material::strain_transform(&g_inv.transpose());
        Some(CurvedPoint {
            k,
            sqrt_g,
            g_inv,
            e0: voigt_green(&g),
            t,
            d: t.transpose() * d * t * sqrt_g,
        })
    }
}

/// `κ` of the deformed line: the strain's `κ` plus the initial `k` on a curved section.
#[inline]
fn kappa(z: &ZVec, cur: Option<&CurvedPoint>) -> Vector3<f64> {
    let k = Vector3::new(z[3], z[4], z[5]);
    match cur {
        Some(c) => c.k + k,
        None => k,
    }
}

/// The deformation gradient `F` (in the section frame) at `(x2, x3)`.
#[inline]
pub fn deformation_gradient(x2: f64, x3: f64, z: &ZVec) -> Matrix3<f64> {
    deformation_gradient_at(x2, x3, z, None)
}

/// The convected deformation gradient `F_c` of a curved section's point ([`CurvedPoint`]); with `None`,
/// [`deformation_gradient`].
#[inline]
pub fn deformation_gradient_at(
    x2: f64,
    x3: f64,
    z: &ZVec,
    cur: Option<&CurvedPoint>,
) -> Matrix3<f64> {
    let y = position(x2, x3, z);
    let k = kappa(z, cur);
    let a1 = Vector3::new(1.0 + z[0], z[1], z[2]) + k.cross(&y);
    let c2 = Vector3::new(z[Z_W2], 1.0 + z[Z_W2 + 1], z[Z_W2 + 2]);
    let c3 = Vector3::new(z[Z_W3], z[Z_W3 + 1], 1.0 + z[Z_W3 + 2]);
    Matrix3::from_columns(&[a1, c2, c3])
}

/// Voigt form (engineering shears) of the symmetric tensor `½(FᵀF − I)`.
#[inline]
fn voigt_green(f: &Matrix3<f64>) -> Vector6<f64> {
    let c = f.transpose() * f;
    Vector6::new(
        0.5 * (c[(0, 0)] - 1.0),
        0.5 * (c[(1, 1)] - 1.0),
        0.5 * (c[(2, 2)] - 1.0),
        c[(1, 2)],
        c[(0, 2)],
        c[(0, 1)],
    )
}

/// Green–Lagrange strain (Voigt, engineering shears): the exact recovery's strain, and the tests' reference
/// for the parts and the Jacobian.
pub fn green_lagrange(x2: f64, x3: f64, z: &ZVec) -> Vector6<f64> {
    voigt_green(&deformation_gradient(x2, x3, z))
}

/// `Ẽ = ½(F_cᵀF_c − GᵀG)` of a curved section's point (Voigt, engineering shears; the physical
/// strain is `cur.t · Ẽ`); with `None`, [`green_lagrange`].
#[inline]
pub fn convected_green(x2: f64, x3: f64, z: &ZVec, cur: Option<&CurvedPoint>) -> Vector6<f64> {
    let e = voigt_green(&deformation_gradient_at(x2, x3, z, cur));
    match cur {
        Some(c) => e - c.e0,
        None => e,
    }
}

/// The linear and quadratic parts in `z` of `Ẽ` on a curved section's point: with `H = F_c − G`,
/// `Ẽ = sym(GᵀH) + ½HᵀH`, `H = H1 + H2`, `H1 = [(γ11, g2, g3) + κ × x̂ + k × w | w,2 | w,3]`
/// (`x̂ = (0, x2, x3)`) and `H2 = [κ × w | 0 | 0]`: `Ẽ1 = sym(GᵀH1)`, `Ẽ2 = sym(GᵀH2) + ½H1ᵀH1`.
/// With `None`, [`green_lagrange_parts`].
pub fn convected_green_parts(
    x2: f64,
    x3: f64,
    z: &ZVec,
    cur: Option<&CurvedPoint>,
) -> (Vector6<f64>, Vector6<f64>) {
    let Some(c) = cur else {
        return green_lagrange_parts(x2, x3, z);
    };
    let k = Vector3::new(z[3], z[4], z[5]);
    let w = Vector3::new(z[Z_W], z[Z_W + 1], z[Z_W + 2]);
    let h1c0 = Vector3::new(z[0], z[1], z[2]) + k.cross(&Vector3::new(0.0, x2, x3)) + c.k.cross(&w);
    let h1 = Matrix3::from_columns(&[
        h1c0,
        Vector3::new(z[Z_W2], z[Z_W2 + 1], z[Z_W2 + 2]),
        Vector3::new(z[Z_W3], z[Z_W3 + 1], z[Z_W3 + 2]),
    ]);
    let h2 = Matrix3::from_columns(&[k.cross(&w), Vector3::zeros(), Vector3::zeros()]);
    let g = c.g_inv.try_inverse().unwrap_or_else(Matrix3::identity);
    let sym = |m: &Matrix3<f64>| {
        Vector6::new(
            m[(0, 0)],
            m[(1, 1)],
            m[(2, 2)],
            m[(1, 2)] + m[(2, 1)],
            m[(0, 2)] + m[(2, 0)],
            m[(0, 1)] + m[(1, 0)],
        )
    };
    let q = h1.transpose() * h1;
    let e1 = sym(&(g.transpose() * h1));
    let e2 = sym(&(g.transpose() * h2))
        + Vector6::new(
            0.5 * q[(0, 0)],
            0.5 * q[(1, 1)],
            0.5 * q[(2, 2)],
            q[(1, 2)],
            q[(0, 2)],
            q[(0, 1)],
        );
    (e1, e2)
}

/// The linear and quadratic parts of `E` in `z` (the Taylor terms of degree 1 and 2), used by the envelope
/// theorem for the exact cubic energy `u₃ = ∫ σ_lin : E₂(c, w_lin) dA`.
pub fn green_lagrange_parts(x2: f64, x3: f64, z: &ZVec) -> (Vector6<f64>, Vector6<f64>) {
    // F − I = H1 + H2 with H1 linear in z and H2 = the κ×w products (column 0 only).
    let k = Vector3::new(z[3], z[4], z[5]);
    let w = Vector3::new(z[Z_W], z[Z_W + 1], z[Z_W + 2]);
    let h1c0 = Vector3::new(z[0], z[1], z[2]) + k.cross(&Vector3::new(0.0, x2, x3));
    let h2c0 = k.cross(&w);
    let h1 = Matrix3::from_columns(&[
        h1c0,
        Vector3::new(z[Z_W2], z[Z_W2 + 1], z[Z_W2 + 2]),
        Vector3::new(z[Z_W3], z[Z_W3 + 1], z[Z_W3 + 2]),
    ]);
    let h2 = Matrix3::from_columns(&[h2c0, Vector3::zeros(), Vector3::zeros()]);
    let sym = |m: &Matrix3<f64>| {
        Vector6::new(
            m[(0, 0)],
            m[(1, 1)],
            m[(2, 2)],
            m[(1, 2)] + m[(2, 1)],
            m[(0, 2)] + m[(2, 0)],
            m[(0, 1)] + m[(1, 0)],
        )
    };
    let e1 = sym(&h1);
    let q = h1.transpose() * h1;
    let e2 = sym(&h2)
        + Vector6::new(
            0.5 * q[(0, 0)],
            0.5 * q[(1, 1)],
            0.5 * q[(2, 2)],
            q[(1, 2)],
            q[(0, 2)],
            q[(0, 1)],
        );
    (e1, e2)
}

/// Column of `F` moved by `z_a` and the vector `v_a = ∂F[:, col]/∂z_a`.
#[inline]
fn variation(a: usize, y: &Vector3<f64>, k: &Vector3<f64>) -> (usize, Vector3<f64>) {
    match a {
        0..=2 => (0, Vector3::ith(a, 1.0)),
        3..=5 => (0, Vector3::ith(a - 3, 1.0).cross(y)),
        6..=8 => (0, k.cross(&Vector3::ith(a - 6, 1.0))),
        9..=11 => (1, Vector3::ith(a - 9, 1.0)),
        _ => (2, Vector3::ith(a - 12, 1.0)),
    }
}

/// `E` and `∂E/∂z` (the tests check [`strain_jacobian`] through it).
#[cfg(test)]
pub fn strain_and_jacobian(x2: f64, x3: f64, z: &ZVec) -> (Vector6<f64>, StrainJacobian) {
    let f = deformation_gradient(x2, x3, z);
    let (cols, _) = columns_and_vectors(x2, x3, z);
    let b = strain_jacobian(&f, &cols);
    (voigt_green(&f), b)
}

/// `∂E/∂z` (Voigt `[11, 22, 33, 23, 13, 12]`, engineering shear): column `a` from `u = Fᵀ v`, with `v` the
/// variation of column `col` of `F` along `z_a`.
#[inline]
fn strain_jacobian(f: &Matrix3<f64>, cols: &[(usize, Vector3<f64>); NZ]) -> StrainJacobian {
    let mut b = StrainJacobian::zeros();
    for (a, (col, v)) in cols.iter().enumerate() {
        let u = f.transpose() * v;
        let dv = match col {
            0 => Vector6::new(u[0], 0.0, 0.0, 0.0, u[2], u[1]),
            1 => Vector6::new(0.0, u[1], 0.0, u[2], 0.0, u[0]),
            _ => Vector6::new(0.0, 0.0, u[2], u[1], u[0], 0.0),
        };
        b.set_column(a, &dv);
    }
    b
}

#[cfg(test)]
#[inline]
fn columns_and_vectors(x2: f64, x3: f64, z: &ZVec) -> ([(usize, Vector3<f64>); NZ], ()) {
    columns_and_vectors_at(x2, x3, z, None)
}

#[inline]
fn columns_and_vectors_at(
    x2: f64,
    x3: f64,
    z: &ZVec,
    cur: Option<&CurvedPoint>,
) -> ([(usize, Vector3<f64>); NZ], ()) {
    let y = position(x2, x3, z);
    let k = kappa(z, cur);
    (std::array::from_fn(|a| variation(a, &y, &k)), ())
}

/// Energy density `ψ = ½ EᵀDE` and its gradient `∇ψ = Bᵀσ` in `z`, without the Hessian: the same expressions
/// as [`energy_density`] (bit-identical values) at a fraction of its cost, for the iterations that need no matrix.
#[cfg(test)]
pub fn energy_gradient(x2: f64, x3: f64, z: &ZVec, d: &Matrix6<f64>) -> (f64, ZVec) {
    energy_gradient_at(x2, x3, z, d, None)
}

/// [`energy_gradient`] of a curved section's point: `ψ = ½ẼᵀD̃Ẽ` (per unit reference area of the
/// straight coordinates, `√g` included) with `d` = `cur.d`; with `None`, the straight density.
pub fn energy_gradient_at(
    x2: f64,
    x3: f64,
    z: &ZVec,
    d: &Matrix6<f64>,
    cur: Option<&CurvedPoint>,
) -> (f64, ZVec) {
    let f = deformation_gradient_at(x2, x3, z, cur);
    let (cols, _) = columns_and_vectors_at(x2, x3, z, cur);
    let b = strain_jacobian(&f, &cols);
    let e = match cur {
        Some(c) => voigt_green(&f) - c.e0,
        None => voigt_green(&f),
    };
    let sigma = d * e;
    (0.5 * e.dot(&sigma), b.transpose() * sigma)
}

/// Energy density `ψ = ½ EᵀDE` (St Venant–Kirchhoff, `d` the beam-frame 6x6), its gradient and Hessian in `z`:
/// `∇ψ = Bᵀσ`, `∇²ψ = BᵀDB + G` with `σ = DE`, `S` its tensor, `G_ab = S_{c_a c_b} v_a·v_b + S[:,0]ᵀFᵀ ∂²a1/∂z_a∂z_b`.
#[cfg(test)]
pub fn energy_density(x2: f64, x3: f64, z: &ZVec, d: &Matrix6<f64>) -> (f64, ZVec, ZMat) {
    energy_density_at(x2, x3, z, d, None)
}

/// [`energy_density`] of a curved section's point (see [`energy_gradient_at`]); the Hessian has the
/// same form, with `F_c` and the stress `D̃Ẽ`.
pub fn energy_density_at(
    x2: f64,
    x3: f64,
    z: &ZVec,
    d: &Matrix6<f64>,
    cur: Option<&CurvedPoint>,
) -> (f64, ZVec, ZMat) {
    let f = deformation_gradient_at(x2, x3, z, cur);
    let (cols, _) = columns_and_vectors_at(x2, x3, z, cur);
    let b = strain_jacobian(&f, &cols);
    let e = match cur {
        Some(c) => voigt_green(&f) - c.e0,
        None => voigt_green(&f),
    };
    let sigma = d * e;
    let psi = 0.5 * e.dot(&sigma);
    let grad = b.transpose() * sigma;
    let s = Matrix3::new(
        sigma[0], sigma[5], sigma[4], sigma[5], sigma[1], sigma[3], sigma[4], sigma[3], sigma[2],
    );
    let mut hess = b.transpose() * (d * b);
    for a in 0..NZ {
        let (ca, va) = cols[a];
        for bb in a..NZ {
            let (cb, vb) = cols[bb];
            let sab = s[(ca, cb)];
            if sab != 0.0 {
                let g = sab * va.dot(&vb);
                hess[(a, bb)] += g;
                if bb != a {
                    hess[(bb, a)] += g;
                }
            }
        }
    }
    // ∂²a1/∂κ_i∂w_j = e_i × e_j, contracted with (F S)[:, 0] (the first column of F·S).
    let fs0 = f * s.column(0);
    for i in 0..3 {
        for j in 0..3 {
            if i != j {
                let t = Vector3::ith(i, 1.0).cross(&Vector3::ith(j, 1.0));
                let g = t.dot(&fs0);
                hess[(3 + i, Z_W + j)] += g;
                hess[(Z_W + j, 3 + i)] += g;
            }
        }
    }
    (psi, grad, hess)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_z(s: f64) -> ZVec {
        ZVec::from_fn(|i, _| s * (0.37 * (i as f64 + 1.0)).sin())
    }

    fn iso_d(e: f64, nu: f64) -> Matrix6<f64> {
        crate::material::isotropic_stiffness(e, nu)
    }

    #[test]
    fn linear_part_is_the_section_analysis_strain() {
        // docs/theory/section-analysis.md §2.1 (rigid-section + warping strains), with g2, g3 added to 2Γ12, 2Γ13.
        let (x2, x3) = (0.3, -0.7);
        let z = sample_z(1.0);
        let (e1, _) = green_lagrange_parts(x2, x3, &z);
        let expect = Vector6::new(
            z[0] + x3 * z[4] - x2 * z[5],
            z[Z_W2 + 1],
            z[Z_W3 + 2],
            z[Z_W3 + 1] + z[Z_W2 + 2],
            z[2] + x2 * z[3] + z[Z_W3],
            z[1] - x3 * z[3] + z[Z_W2],
        );
        assert!((e1 - expect).amax() < 1e-15);
    }

    #[test]
    fn parts_sum_to_the_strain_up_to_cubic_terms() {
        // E(s z) − s E1 − s² E2 = O(s³): halving s divides the remainder by 8 (cubic and quartic terms only).
        let (x2, x3) = (0.4, 0.2);
        let z = sample_z(1.0);
        let rem = |s: f64| {
            let zs = z * s;
            let (e1, e2) = green_lagrange_parts(x2, x3, &zs);
            (green_lagrange(x2, x3, &zs) - e1 - e2).norm()
        };
        let r = rem(1e-2) / rem(5e-3);
        assert!((r - 8.0).abs() < 0.1, "ratio {r}");
    }

    #[test]
    fn rigid_rotation_of_the_section_frame_gives_no_strain() {
        // Pure in-plane rotation of the warping (w2 = −θx3, w3 = θx2 exactly: y = R(θ)x) plus the matching twist-free
        // state: F = R(θ) orthogonal, so E = 0 exactly (objectivity of the Green–Lagrange strain).
        let th: f64 = 0.3;
        let (x2, x3) = (0.5, -0.2);
        let mut z = ZVec::zeros();
        // y = (0, c x2 − s x3, s x2 + c x3): w2 = (c−1)x2 − s x3, w3 = s x2 + (c−1)x3; gradients constant.
        let (c, s) = (th.cos(), th.sin());
        z[Z_W + 1] = (c - 1.0) * x2 - s * x3;
        z[Z_W + 2] = s * x2 + (c - 1.0) * x3;
        z[Z_W2 + 1] = c - 1.0;
        z[Z_W2 + 2] = s;
        z[Z_W3 + 1] = -s;
        z[Z_W3 + 2] = c - 1.0;
        assert!(green_lagrange(x2, x3, &z).amax() < 1e-15);
    }

    #[test]
    fn jacobian_and_hessian_match_finite_differences() {
        // Reference: central differences (h = 1e-6, error O(h²) well below the 1e-7 relative tolerance).
        let d = iso_d(3.0, 0.3);
        let (x2, x3) = (0.3, -0.45);
        let z = sample_z(0.2);
        let (e, b) = strain_and_jacobian(x2, x3, &z);
        let (psi, g, h) = energy_density(x2, x3, &z, &d);
        assert_eq!(
            energy_gradient(x2, x3, &z, &d),
            (psi, g),
            "the Hessian-free path"
        );
        assert!((e - green_lagrange(x2, x3, &z)).amax() < 1e-15);
        assert!((psi - 0.5 * e.dot(&(d * e))).abs() < 1e-15);
        let hstep = 1e-6;
        for a in 0..NZ {
            let mut zp = z;
            let mut zm = z;
            zp[a] += hstep;
            zm[a] -= hstep;
            let de = (green_lagrange(x2, x3, &zp) - green_lagrange(x2, x3, &zm)) / (2.0 * hstep);
            assert!((de - b.column(a)).amax() < 1e-8, "dE/dz[{a}]");
            let (pp, gp, _) = energy_density(x2, x3, &zp, &d);
            let (pm, gm, _) = energy_density(x2, x3, &zm, &d);
            assert!(
                ((pp - pm) / (2.0 * hstep) - g[a]).abs() < 1e-7 * g.amax(),
                "dpsi[{a}]"
            );
            let dg = (gp - gm) / (2.0 * hstep);
            for bb in 0..NZ {
                assert!(
                    (dg[bb] - h[(bb, a)]).abs() < 1e-7 * h.amax(),
                    "H[{bb},{a}] fd {} an {}",
                    dg[bb],
                    h[(bb, a)]
                );
            }
        }
        assert!((h - h.transpose()).amax() < 1e-14 * h.amax());
    }

    fn curved_point(x2: f64, x3: f64) -> CurvedPoint {
        CurvedPoint::new(x2, x3, [0.4, -0.3, 0.5], &iso_d(3.0, 0.3)).unwrap()
    }

    #[test]
    fn curved_reference_is_stress_free_and_linearizes_to_the_curved_strain() {
        // e = 0, w = 0 is the reference: no strain. The linear part T·Ẽ1 is the curved strain of
        // docs/theory/section-analysis.md §2.13, written out row by row:
        // Γ11 = [γ11 + x3κ2 − x2κ3 + k1(x3 w1,2 − x2 w1,3) − k3 w2 + k2 w3]/√g, Γ22 = w2,2, Γ33 = w3,3,
        // 2Γ23 = w2,3 + w3,2, 2Γ12 = w1,2 + [g2 − x3κ1 + k1(x3 w2,2 − x2 w2,3) + k3 w1 − k1 w3]/√g,
        // 2Γ13 = w1,3 + [g3 + x2κ1 + k1(x3 w3,2 − x2 w3,3) − k2 w1 + k1 w2]/√g.
        let (x2, x3) = (0.3, -0.45);
        let c = curved_point(x2, x3);
        let (k1, k2, k3) = (c.k[0], c.k[1], c.k[2]);
        let sg = 1.0 - x2 * k3 + x3 * k2;
        assert!((c.sqrt_g - sg).abs() < 1e-15);
        assert!(convected_green(x2, x3, &ZVec::zeros(), Some(&c)).amax() < 1e-15);
        let z = sample_z(1.0);
        let (w, w2, w3) = (|i| z[Z_W + i], |i| z[Z_W2 + i], |i| z[Z_W3 + i]);
        let rot = |i| k1 * (x3 * w2(i) - x2 * w3(i));
        let expect = Vector6::new(
            (z[0] + x3 * z[4] - x2 * z[5] + rot(0) - k3 * w(1) + k2 * w(2)) / sg,
            w2(1),
            w3(2),
            w3(1) + w2(2),
            w3(0) + (z[2] + x2 * z[3] + rot(2) - k2 * w(0) + k1 * w(1)) / sg,
            w2(0) + (z[1] - x3 * z[3] + rot(1) + k3 * w(0) - k1 * w(2)) / sg,
        );
        let (e1, _) = convected_green_parts(x2, x3, &z, Some(&c));
        assert!((c.t * e1 - expect).amax() < 1e-14, "{}", c.t * e1 - expect);
        // and the parts sum to Ẽ up to cubic terms (remainder falls 8x per halving)
        let rem = |s: f64| {
            let zs = z * s;
            let (e1, e2) = convected_green_parts(x2, x3, &zs, Some(&c));
            (convected_green(x2, x3, &zs, Some(&c)) - e1 - e2).norm()
        };
        let r = rem(1e-2) / rem(5e-3);
        assert!((r - 8.0).abs() < 0.1, "ratio {r}");
    }

    #[test]
    fn curved_energy_is_the_physical_energy_and_its_derivatives_match_finite_differences() {
        // ½ẼᵀD̃Ẽ = √g·½EᵀDE with E = G⁻ᵀẼG⁻¹ formed as a tensor (independently of T); gradient and
        // Hessian against central differences (h = 1e-6) as for the straight density.
        let d = iso_d(3.0, 0.3);
        let (x2, x3) = (-0.2, 0.35);
        let c = curved_point(x2, x3);
        let z = sample_z(0.2);
        let et = convected_green(x2, x3, &z, Some(&c));
        let tensor = |v: &Vector6<f64>| {
            Matrix3::new(
                v[0],
                0.5 * v[5],
                0.5 * v[4],
                0.5 * v[5],
                v[1],
                0.5 * v[3],
                0.5 * v[4],
                0.5 * v[3],
                v[2],
            )
        };
        let em = c.g_inv.transpose() * tensor(&et) * c.g_inv;
        let ev = Vector6::new(
            em[(0, 0)],
            em[(1, 1)],
            em[(2, 2)],
            2.0 * em[(1, 2)],
            2.0 * em[(0, 2)],
            2.0 * em[(0, 1)],
        );
        assert!((c.t * et - ev).amax() < 1e-15);
        let (psi, g, h) = energy_density_at(x2, x3, &z, &c.d, Some(&c));
        assert!((psi - c.sqrt_g * 0.5 * ev.dot(&(d * ev))).abs() < 1e-14);
        assert_eq!(energy_gradient_at(x2, x3, &z, &c.d, Some(&c)), (psi, g));
        let hstep = 1e-6;
        for a in 0..NZ {
            let mut zp = z;
            let mut zm = z;
            zp[a] += hstep;
            zm[a] -= hstep;
            let (pp, gp, _) = energy_density_at(x2, x3, &zp, &c.d, Some(&c));
            let (pm, gm, _) = energy_density_at(x2, x3, &zm, &c.d, Some(&c));
            assert!(
                ((pp - pm) / (2.0 * hstep) - g[a]).abs() < 1e-7 * g.amax(),
                "dpsi[{a}]"
            );
            let dg = (gp - gm) / (2.0 * hstep);
            for bb in 0..NZ {
                assert!((dg[bb] - h[(bb, a)]).abs() < 1e-7 * h.amax(), "H[{bb},{a}]");
            }
        }
    }

    #[test]
    fn no_reference_geometry_beyond_the_centre_of_curvature() {
        // √g = 1 − x2·k3 ≤ 0 at x2 ≥ 1/k3
        assert!(CurvedPoint::new(2.0, 0.0, [0.0, 0.0, 0.5], &iso_d(1.0, 0.0)).is_none());
    }
}

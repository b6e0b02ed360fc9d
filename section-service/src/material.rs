//! Material stiffness in the beam frame (`docs/theory/section-analysis.md` §2.8).
//!
//! Voigt order everywhere in this module: `[11, 22, 33, 23, 13, 12]` with engineering shear strains
//! (docs/conventions.md). Material axes: 1 = fibre, 2 = in-plane transverse, 3 = ply normal.
//!
//! Orientation (VABS convention, `shared::mesh`): the layer-plane angle θ1 is a right-hand rotation about
//! x1 taking (x2, x3) to (y2, y3) (y2 ply tangent, y3 ply normal); the ply angle θ3 is a rotation about y3
//! taking y1 (= x1) toward y2, so that the fibre is `e1 = cos θ3 y1 + sin θ3 y2`, `e2 = −sin θ3 y1 + cos θ3 y2`,
//! `e3 = y3`. With `a_ij = e_i · x_j` the engineering strains transform as `γ_mat = T γ_beam` and the beam-frame
//! stiffness is `D = Tᵀ C T` (energy invariance).
use crate::error::SectionError;
use nalgebra::{Matrix3, Matrix6};
use shared::Material;

/// Voigt index → tensor index pair.
const VOIGT: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

/// Hooke's stiffness of an isotropic material (Lamé form, Voigt order, engineering shears), for
/// already validated `E` and `nu`; also the elasticity the kinematics tests integrate.
#[allow(non_snake_case)]
pub(crate) fn isotropic_stiffness(E: f64, nu: f64) -> Matrix6<f64> {
    let g = E / (2.0 * (1.0 + nu));
    let lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mut c = Matrix6::zeros();
    for i in 0..3 {
        for j in 0..3 {
            c[(i, j)] = lam;
        }
        c[(i, i)] = lam + 2.0 * g;
        c[(i + 3, i + 3)] = g;
    }
    c
}

/// Check a material and return its 6x6 stiffness in material axes (Voigt, engineering shear).
///
/// Errors name the field, e.g. `materials.steel.nu`: non-finite or non-positive moduli, isotropic ν
/// outside (−1, 0.5), negative density, an anisotropic `C` without 21 entries, and a stiffness that is not
/// positive definite (which for orthotropic input means Poisson ratios violating the stability bounds).
pub fn material_stiffness(name: &str, m: &Material) -> Result<Matrix6<f64>, SectionError> {
    let field = |f: &str| format!("materials.{name}.{f}");
    let rho = m.density();
    if !rho.is_finite() || rho < 0.0 {
        return Err(SectionError::input(
            "invalid_density",
            field("rho"),
            format!("density must be finite and non-negative, got {rho}"),
        ));
    }
    let positive = |v: f64, f: &str| -> Result<(), SectionError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SectionError::input(
                "invalid_modulus",
                field(f),
                format!("{f} must be finite and positive, got {v}"),
            ))
        }
    };
    let c = match *m {
        Material::Isotropic { E, nu, .. } => {
            positive(E, "E")?;
            if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
                return Err(SectionError::input(
                    "invalid_poisson_ratio",
                    field("nu"),
                    format!("isotropic Poisson ratio must lie in (-1, 0.5), got {nu}"),
                ));
            }
            isotropic_stiffness(E, nu)
        }
        Material::Orthotropic {
            E1,
            E2,
            E3,
            G12,
            G13,
            G23,
            nu12,
            nu13,
            nu23,
            ..
        } => {
            for (v, f) in [
                (E1, "E1"),
                (E2, "E2"),
                (E3, "E3"),
                (G12, "G12"),
                (G13, "G13"),
                (G23, "G23"),
            ] {
                positive(v, f)?;
            }
            for (v, f) in [(nu12, "nu12"), (nu13, "nu13"), (nu23, "nu23")] {
                if !v.is_finite() {
                    return Err(SectionError::input(
                        "invalid_poisson_ratio",
                        field(f),
                        format!("{f} must be finite, got {v}"),
                    ));
                }
            }
            // Compliance in material axes (§2.8), then invert.
            let mut s = Matrix6::zeros();
            s[(0, 0)] = 1.0 / E1;
            s[(1, 1)] = 1.0 / E2;
            s[(2, 2)] = 1.0 / E3;
            s[(3, 3)] = 1.0 / G23;
            s[(4, 4)] = 1.0 / G13;
            s[(5, 5)] = 1.0 / G12;
            s[(0, 1)] = -nu12 / E1;
            s[(1, 0)] = -nu12 / E1;
            s[(0, 2)] = -nu13 / E1;
            s[(2, 0)] = -nu13 / E1;
            s[(1, 2)] = -nu23 / E2;
            s[(2, 1)] = -nu23 / E2;
            if s.cholesky().is_none() {
                return Err(not_pd(name));
            }
            s.try_inverse().ok_or_else(|| not_pd(name))?
        }
        Material::Anisotropic { ref C, .. } => {
            if C.len() != 21 {
                return Err(SectionError::input(
                    "invalid_stiffness",
                    field("C"),
                    format!(
                        "anisotropic C needs the 21 upper-triangle entries, got {}",
                        C.len()
                    ),
                ));
            }
            if let Some(k) = C.iter().position(|v| !v.is_finite()) {
                return Err(SectionError::input(
                    "invalid_stiffness",
                    format!("materials.{name}.C[{k}]"),
                    "stiffness entries must be finite",
                ));
            }
            let mut c = Matrix6::zeros();
            let mut k = 0;
            for i in 0..6 {
                for j in i..6 {
                    c[(i, j)] = C[k];
                    c[(j, i)] = C[k];
                    k += 1;
                }
            }
            c
        }
    };
    if c.cholesky().is_none() {
        return Err(not_pd(name));
    }
    Ok(c)
}

fn not_pd(name: &str) -> SectionError {
    SectionError::input(
        "not_positive_definite",
        format!("materials.{name}"),
        "material stiffness matrix is not positive definite",
    )
}

/// Rows = material axes e1, e2, e3 in beam components (`a_ij = e_i · x_j`), from the VABS angles.
pub fn material_axes(theta1_deg: f64, theta3_deg: f64) -> Matrix3<f64> {
    let (s1, c1) = theta1_deg.to_radians().sin_cos();
    let (s3, c3) = theta3_deg.to_radians().sin_cos();
    let y1 = [1.0, 0.0, 0.0];
    let y2 = [0.0, c1, s1];
    let y3 = [0.0, -s1, c1];
    let mut a = Matrix3::zeros();
    for j in 0..3 {
        a[(0, j)] = c3 * y1[j] + s3 * y2[j];
        a[(1, j)] = -s3 * y1[j] + c3 * y2[j];
        a[(2, j)] = y3[j];
    }
    a
}

/// The engineering-strain transform `T` with `γ_mat = T γ_beam`, built by rotating unit strain tensors
/// (`ε_mat = a ε_beam aᵀ`), which avoids transcribing the 36 closed-form entries.
pub fn strain_transform(a: &Matrix3<f64>) -> Matrix6<f64> {
    let mut t = Matrix6::zeros();
    for (k, &(p, q)) in VOIGT.iter().enumerate() {
        let mut e = Matrix3::zeros();
        if p == q {
            e[(p, q)] = 1.0;
        } else {
            // unit engineering shear = tensor components of ½
            e[(p, q)] = 0.5;
            e[(q, p)] = 0.5;
        }
        let em = a * e * a.transpose();
        for (r, &(i, j)) in VOIGT.iter().enumerate() {
            t[(r, k)] = if i == j { em[(i, j)] } else { 2.0 * em[(i, j)] };
        }
    }
    t
}

/// Beam-frame stiffness `D = Tᵀ C T` of a material stiffness `c` (material axes) for the VABS angles.
pub fn beam_frame_stiffness(c: &Matrix6<f64>, theta1_deg: f64, theta3_deg: f64) -> Matrix6<f64> {
    if theta1_deg == 0.0 && theta3_deg == 0.0 {
        return *c;
    }
    let t = strain_transform(&material_axes(theta1_deg, theta3_deg));
    let d = t.transpose() * c * t;
    // exact symmetry keeps the assembled matrices symmetric to the last bit
    (d + d.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ortho() -> Material {
        crate::reference_materials::becas_s3_ply(1.0)
    }

    #[test]
    fn isotropic_stiffness_inverts_to_hooke_compliance() {
        // Reference: Hooke's law, 1/E on the normal diagonal, −ν/E off it, 1/G on shear.
        let c = material_stiffness(
            "m",
            &Material::Isotropic {
                E: 200.0,
                nu: 0.3,
                rho: 1.0,
            },
        )
        .unwrap();
        let s = c.try_inverse().unwrap();
        assert!((s[(0, 0)] - 1.0 / 200.0).abs() < 1e-15);
        assert!((s[(0, 1)] + 0.3 / 200.0).abs() < 1e-15);
        assert!((s[(3, 3)] - 2.6 / 200.0).abs() < 1e-15);
    }

    #[test]
    fn isotropic_is_rotation_invariant() {
        // An isotropic tensor is unchanged by any rotation (exact up to round-off).
        let m = Material::Isotropic {
            E: 7.0,
            nu: 0.25,
            rho: 1.0,
        };
        let c = material_stiffness("m", &m).unwrap();
        let d = beam_frame_stiffness(&c, 37.0, -71.0);
        assert!((d - c).abs().max() < 1e-13 * c.abs().max());
    }

    #[test]
    fn ply_angle_rotates_fibre_modulus() {
        // θ3 = 90° puts the fibre along x2: the beam-frame D11 becomes C22 and D22 becomes C11.
        let c = material_stiffness("m", &ortho()).unwrap();
        let d = beam_frame_stiffness(&c, 0.0, 90.0);
        assert!((d[(0, 0)] - c[(1, 1)]).abs() < 1e-12);
        assert!((d[(1, 1)] - c[(0, 0)]).abs() < 1e-12);
        // θ1 = 90° maps ply normal y3 to −x2 and the tangent y2 to x3: D33 = C22, D22 = C33.
        let d = beam_frame_stiffness(&c, 90.0, 0.0);
        assert!((d[(1, 1)] - c[(2, 2)]).abs() < 1e-12);
        assert!((d[(2, 2)] - c[(1, 1)]).abs() < 1e-12);
        // Effective axial modulus of an off-axis lamina, 1/Ex = cos⁴/E1 + (1/G12 − 2ν12/E1) sin²cos² + sin⁴/E2
        // (classical lamination theory) is the inverse of the compliance entry S'11.
        let th: f64 = 30f64.to_radians();
        let (s, co) = th.sin_cos();
        let inv_ex = co.powi(4) / 480.0
            + (1.0 / 60.0 - 2.0 * 0.19 / 480.0) * s * s * co * co
            + s.powi(4) / 120.0;
        let d = beam_frame_stiffness(&c, 0.0, 30.0);
        let sb = d.try_inverse().unwrap();
        assert!((sb[(0, 0)] - inv_ex).abs() < 1e-14);
    }

    #[test]
    fn rejects_bad_materials_with_field_names() {
        let e = material_stiffness(
            "steel",
            &Material::Isotropic {
                E: 1.0,
                nu: 0.5,
                rho: 1.0,
            },
        )
        .unwrap_err();
        assert_eq!(e.info().field.as_deref(), Some("materials.steel.nu"));
        let e = material_stiffness(
            "steel",
            &Material::Isotropic {
                E: 1.0,
                nu: -1.0,
                rho: 1.0,
            },
        )
        .unwrap_err();
        assert_eq!(e.info().code, "invalid_poisson_ratio");
        let e = material_stiffness(
            "s",
            &Material::Isotropic {
                E: f64::NAN,
                nu: 0.3,
                rho: 1.0,
            },
        )
        .unwrap_err();
        assert_eq!(e.info().field.as_deref(), Some("materials.s.E"));
        // Orthotropic with ν12² E2/E1 > 1: not positive definite.
        let bad = test_support::non_positive_definite_ply();
        let e = material_stiffness("ply", &bad).unwrap_err();
        assert_eq!(e.info().code, "not_positive_definite");
        assert_eq!(e.info().field.as_deref(), Some("materials.ply"));
        let mut cvals = vec![0.0; 21];
        cvals[0] = -1.0;
        let e = material_stiffness("a", &Material::Anisotropic { C: cvals, rho: 1.0 }).unwrap_err();
        assert_eq!(e.info().code, "not_positive_definite");
        let e = material_stiffness(
            "a",
            &Material::Anisotropic {
                C: vec![1.0; 5],
                rho: 1.0,
            },
        )
        .unwrap_err();
        assert_eq!(e.info().field.as_deref(), Some("materials.a.C"));
    }
}

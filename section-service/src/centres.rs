//! Tension, shear and mass centres and the principal bending angle (`docs/theory/section-analysis.md` §2.9).
//! Centres are `[x2, x3]` in m, in the mesh frame.
use nalgebra::{Matrix2, Matrix4, Matrix6, Vector2};

/// Tension (elastic) centre from the classical compliance `f4 = A⁻¹` (order `[γ11, κ1, κ2, κ3]`): the
/// point where an axial force causes no bending curvature, `f4_κ·1 + f4_κκ2 x3 − f4_κκ3 x2 = 0` for κ2, κ3.
pub fn tension_center(a4: &Matrix4<f64>) -> Option<[f64; 2]> {
    let f = a4.try_inverse()?;
    let m = Matrix2::new(-f[(2, 3)], f[(2, 2)], -f[(3, 3)], f[(3, 2)]);
    let x = m.try_inverse()? * Vector2::new(-f[(2, 0)], -f[(3, 0)]);
    Some([x[0], x[1]])
}

/// Shear (twist) centre from the 6x6 compliance `f6 = K6⁻¹` (order `[F1, F2, F3, M1, M2, M3]`): the point
/// where transverse forces cause no twist, `x3 = f6_{M1,F2}/f6_{M1,M1}`, `x2 = −f6_{M1,F3}/f6_{M1,M1}`.
pub fn shear_center(f6: &Matrix6<f64>) -> [f64; 2] {
    [-f6[(3, 2)] / f6[(3, 3)], f6[(3, 1)] / f6[(3, 3)]]
}

/// Moving the reference point by `d = (d2, d3)`: `[F; M]_P = T [F; M]_O`, `K_P = T K_O Tᵀ` with
/// `T = [[I, 0], [−d̃, I]]` in the axis frame `(x1, x2, x3)`, `d̃` the cross-product matrix of
/// `(0, d2, d3)` — here expressed on the VABS force order (§2.9). Applies to 6x6 stiffness.
pub fn transfer_matrix(d: [f64; 2]) -> Matrix6<f64> {
    let dv = [0.0, d[0], d[1]];
    // skew(d) with skew(d)·v = d × v
    let s = [
        [0.0, -dv[2], dv[1]],
        [dv[2], 0.0, -dv[0]],
        [-dv[1], dv[0], 0.0],
    ];
    let mut t = Matrix6::identity();
    for i in 0..3 {
        for j in 0..3 {
            t[(3 + i, j)] = -s[i][j];
        }
    }
    t
}

/// Angle (degrees, in (−90, 90]) from x2 to the first principal bending axis x2', as VABS defines it
/// (`docs/theory/section-analysis.md` §2.9): the axes in which bending is uncoupled when extension and
/// twist are free. Invert the classical compliance `S = A⁻¹` (any reference point: its bending block
/// does not depend on it), take its bending block `S_b` (rows/columns κ2, κ3) and the effective bending
/// stiffness `B = S_b⁻¹`; then `∫E x3² ↔ B_22`, `∫E x2² ↔ B_33`, `∫E x2x3 ↔ −B_23` and
/// `θ = ½ atan2(−2B_23, B_33 − B_22)`, the axis with the largest `B`-weighted spread `∫E x2'²`. Without
/// bending–twist coupling `B` is the bending block of `A` at the tension centre. `None` if `A` or `S_b`
/// is singular.
pub fn principal_bending_angle_deg(a4: &Matrix4<f64>) -> Option<f64> {
    let s = a4.try_inverse()?;
    let sb = Matrix2::new(s[(2, 2)], s[(2, 3)], s[(3, 2)], s[(3, 3)]);
    let b = sb.try_inverse()?;
    let p = -0.5 * (b[(0, 1)] + b[(1, 0)]);
    let q2 = b[(1, 1)];
    let q3 = b[(0, 0)];
    let scale = q2.abs().max(q3.abs());
    if (2.0 * p).abs() <= 1e-12 * scale && (q2 - q3).abs() <= 1e-12 * scale {
        return Some(0.0);
    }
    let th = 0.5 * (2.0 * p).atan2(q2 - q3).to_degrees();
    Some(if th <= -90.0 { th + 180.0 } else { th })
}

/// Classical 4x4 moved to the reference point `d`: `F1` unchanged, `M2_P = M2_O − d3 F1`,
/// `M3_P = M3_O + d2 F1` (the forces' transfer), so `A_P = T A_O Tᵀ`.
pub fn classical_at(a4: &Matrix4<f64>, d: [f64; 2]) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    t[(2, 0)] = -d[1];
    t[(3, 0)] = d[0];
    t * a4 * t.transpose()
}

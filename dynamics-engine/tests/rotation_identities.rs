//! Property tests of the rotation identities the schemes rely on (docs/theory/beams-and-joints.md §2 table).
//! Cayley vectors of size 1e-2 to 50 as in the prototype's `check_identities.py`.
use dynamics_engine::math::autodiff::G3;
use dynamics_engine::math::rotation::*;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn vec3(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, 0.01..scale)
        .prop_filter("nonzero", |(a, b, c, _)| a * a + b * b + c * c > 1e-4)
        .prop_map(|(a, b, c, s)| Vector3::new(a, b, c).normalize() * s)
}

fn rot() -> impl Strategy<Value = Matrix3<f64>> {
    vec3(3.0).prop_map(|v| exp_map(&v))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn cayley_is_orthogonal_and_equals_exp(r in vec3(50.0)) {
        let a = cay(&r);
        prop_assert!((a.transpose() * a - Matrix3::identity()).norm() < 1e-13);
        prop_assert!((a.determinant() - 1.0).abs() < 1e-13);
        // cay(r) = exp(2 atan(|r|/2) n)
        let n = r.normalize();
        let e = exp_map(&(n * (2.0 * (r.norm() / 2.0).atan())));
        prop_assert!((a - e).norm() < 1e-13);
        // A r = r
        prop_assert!((a * r - r).norm() < 1e-13 * r.norm().max(1.0));
    }

    #[test]
    fn cayley_half_sum_and_increment_identities(r in vec3(50.0), qi in rot()) {
        let a = cay(&r);
        let i = Matrix3::identity();
        // (I + A)/2 = (I − r~/2)^{-1}
        let inv = (i - skew(&r) * 0.5).try_inverse().unwrap();
        prop_assert!(((i + a) * 0.5 - inv).norm() < 1e-13);
        // det(I − r~/2) = 1 + r·r/4
        prop_assert!(((i - skew(&r) * 0.5).determinant() / (1.0 + r.dot(&r) / 4.0) - 1.0).abs() < 1e-13);
        // Q_f − Q_i = r~ Q_m;  Q_iᵀ r = Q_fᵀ r = Q_mᵀ r
        let qf = a * qi;
        let qm = (qi + qf) * 0.5;
        prop_assert!((qf - qi - skew(&r) * qm).norm() < 1e-12 * (1.0 + r.norm()));
        prop_assert!((qi.transpose() * r - qf.transpose() * r).norm() < 1e-12 * r.norm());
        prop_assert!((qi.transpose() * r - qm.transpose() * r).norm() < 1e-12 * r.norm());
    }

    #[test]
    fn inverse_cayley_roundtrip(r in vec3(50.0)) {
        let back = cay_inv(&cay(&r));
        prop_assert!((back - r).norm() < 1e-11 * r.norm().max(1.0) * (1.0 + r.norm()));
    }

    #[test]
    fn spatial_tangent_of_cayley(r in vec3(10.0), dr in vec3(1.0)) {
        // d cay(r) = (H(r) dr)~ cay(r), checked by central differences (prototype: 2.6e-10)
        let h = 1e-6;
        let fd = (cay(&(r + dr * h)) - cay(&(r - dr * h))) / (2.0 * h);
        let an = skew(&(cay_tangent(&r) * dr)) * cay(&r);
        prop_assert!((fd - an).norm() < 1e-7 * dr.norm());
    }

    #[test]
    fn curvature_update_identity(r in vec3(5.0), rp in vec3(5.0), qi in rot()) {
        // k*_f − k*_i = Q_mᵀ T(r) r' = Q_iᵀ (I − r~/2) r'/(1 + r·r/4) (docs/theory/beams-and-joints.md §2, both forms)
        let qf = cay(&r) * qi;
        let qm = (qi + qf) * 0.5;
        let t = curvature_operator_g(&G3::<f64>::from_f(&r)).re();
        let a = qm.transpose() * t * rp;
        let b = qi.transpose() * (Matrix3::identity() - skew(&r) * 0.5) * rp / (1.0 + r.dot(&r) / 4.0);
        prop_assert!((a - b).norm() < 1e-12 * (1.0 + rp.norm()));
        // and it equals axial(Aᵀ A') of the field A(s) = cay(r + s r') at s = 0 (differences in s)
        let h = 1e-5;
        let ap = (cay(&(r + rp * h)) - cay(&(r - rp * h))) / (2.0 * h);
        let k = qi.transpose() * axial(&(cay(&r).transpose() * ap));
        prop_assert!((k - a).norm() < 1e-6 * (1.0 + rp.norm()));
    }

    #[test]
    fn inertia_identity(w_i in vec3(5.0), w_f in vec3(5.0), qi in rot(), dt in 0.001..0.1f64) {
        // with Q_iᵀ r = dt w*_m: r·(Q_f J w*_f − Q_i J w*_i) = dt (T_f − T_i) for symmetric J
        let j = Matrix3::new(1.0, 0.1, -0.2, 0.1, 2.0, 0.3, -0.2, 0.3, 3.5);
        let wm = (w_i + w_f) * 0.5;
        let r = qi * wm * dt;
        let qf = cay(&r) * qi;
        let lhs = r.dot(&(qf * j * w_f - qi * j * w_i));
        let rhs = dt * 0.5 * (w_f.dot(&(j * w_f)) - w_i.dot(&(j * w_i)));
        prop_assert!((lhs - rhs).abs() < 1e-12 * (1.0 + rhs.abs()));
    }

    #[test]
    fn force_strain_identity(r in vec3(5.0), xp_i in vec3(2.0), dxp in vec3(1.0), qi in rot()) {
        // e*_f − e*_i = Q_mᵀ [(x'_f − x'_i) + x'_m~ r] (docs/theory/beams-and-joints.md §2), e* = Qᵀ x'
        let qf = cay(&r) * qi;
        let qm = (qi + qf) * 0.5;
        let xp_f = xp_i + dxp;
        let xpm = (xp_i + xp_f) * 0.5;
        let lhs = qf.transpose() * xp_f - qi.transpose() * xp_i;
        let rhs = qm.transpose() * (dxp + skew(&xpm) * r);
        prop_assert!((lhs - rhs).norm() < 1e-12 * (1.0 + r.norm()) * (1.0 + xp_f.norm()));
    }

    #[test]
    fn dot_product_discrete_gradient(ra in vec3(3.0), rb in vec3(3.0), qa in rot(), qb in rot(),
                                     pb in vec3(1.0), qbar in vec3(1.0)) {
        // Δ(p·q) = r_a·(p_m × q_m) + r_b·(q_m × p_m) (docs/theory/beams-and-joints.md §4, revolute DG)
        let (p0, q0) = (qa * pb, qb * qbar);
        let (p1, q1) = (cay(&ra) * qa * pb, cay(&rb) * qb * qbar);
        let (pm, qm) = ((p0 + p1) * 0.5, (q0 + q1) * 0.5);
        let lhs = p1.dot(&q1) - p0.dot(&q0);
        let rhs = ra.dot(&pm.cross(&qm)) + rb.dot(&qm.cross(&pm));
        prop_assert!((lhs - rhs).abs() < 1e-12 * (1.0 + pb.norm() * qbar.norm()));
    }
}

//! Invariances and symmetries of the linear analysis, and the VABS route (§2.6) against the Giavotto
//! route (§2.5) on the same meshes.
mod common;
use common::*;
use nalgebra::Matrix6;
use section_service::linear::transfer_matrix;
use section_service::{linear::vabs_timoshenko, Section};
use shared::Mesh;
use std::collections::BTreeMap;

use common::analyze_default as run;

/// The BECAS S3 ply at density 1.5.
fn ortho() -> shared::Material {
    becas_s3_ply(1.5)
}

/// An asymmetric two-material section with an off-axis ply: every coupling is nonzero, centres are
/// off the origin.
fn asymmetric(kind: Kind) -> Mesh {
    quadrant_section(0.2, 0.1, kind, iso(100.0, 0.3, 2.0), ortho(), (15.0, 30.0))
}

#[test]
fn translating_moves_centres_and_keeps_stiffness_at_the_tension_centre() {
    // Rigid translation of the mesh by d: every centre moves by d (exact kinematics); the 6x6 moved to the
    // tension centre with the §2.9 transfer is unchanged (round-off: 1e-9).
    let base = asymmetric(Kind::Q8);
    let d = [0.37, -0.21];
    let mut moved = base.clone();
    for p in &mut moved.nodes {
        p[0] += d[0];
        p[1] += d[1];
    }
    let (s0, s1) = (run(&base), run(&moved));
    let (p0, p1) = (&s0.properties, &s1.properties);
    for (c0, c1) in [
        (p0.tension_center, p1.tension_center),
        (p0.shear_center, p1.shear_center),
        (p0.mass_center, p1.mass_center),
    ] {
        assert!((c1[0] - c0[0] - d[0]).abs() < 1e-10 && (c1[1] - c0[1] - d[1]).abs() < 1e-10);
    }
    let at_tc = |s: &Section| {
        let t = transfer_matrix(s.properties.tension_center);
        t * k6(s) * t.transpose()
    };
    let diff = max_rel_diff(&at_tc(&s0), &at_tc(&s1));
    assert!(diff < 1e-9, "stiffness at tension centre changed: {diff:e}");
    // Mass matrix about the origin changes; about the mass centre it does not (same transfer).
    let mc = |s: &Section| {
        let t = transfer_matrix(s.properties.mass_center);
        let m = shared::matrix::mat6_to_na(&s.properties.mass_matrix);
        // momenta transform like forces: [p; h]_P = T [p; h]_O, velocities like strains
        t * m * t.transpose()
    };
    assert!(max_rel_diff(&mc(&s0), &mc(&s1)) < 1e-9);
    assert!((p0.principal_bending_angle_deg - p1.principal_bending_angle_deg).abs() < 1e-8);
}

#[test]
fn rotating_the_mesh_rotates_the_6x6() {
    // Rotating nodes by φ about x1 (and the layer plane with them, θ1 += φ) gives K' = Q K Qᵀ,
    // Q = diag(R, R), R the rotation of (x1, x2, x3) vectors; forces and moments are vectors. 1e-9.
    let phi: f64 = 35.0;
    let base = asymmetric(Kind::Q4);
    let (s, c) = phi.to_radians().sin_cos();
    let mut rot = base.clone();
    for p in &mut rot.nodes {
        *p = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
    }
    for e in &mut rot.elements {
        e.theta1_deg += phi;
    }
    let (k0, k1) = (k6(&run(&base)), k6(&run(&rot)));
    let mut q = Matrix6::zeros();
    for b in [0, 3] {
        q[(b, b)] = 1.0;
        q[(b + 1, b + 1)] = c;
        q[(b + 1, b + 2)] = -s;
        q[(b + 2, b + 1)] = s;
        q[(b + 2, b + 2)] = c;
    }
    let diff = max_rel_diff(&(q * k0 * q.transpose()), &k1);
    assert!(diff < 1e-9, "rotation: {diff:e}");
}

#[test]
fn renumbering_nodes_and_elements_changes_nothing() {
    // Same geometry, permuted node and element lists and cyclically shifted local numbering (corner k
    // first, mid-side nodes shifted alike): identical properties to round-off (1e-10).
    let base = asymmetric(Kind::Q8);
    let nn = base.nodes.len();
    let perm: Vec<usize> = (0..nn).map(|i| (i * 7 + 3) % nn).collect(); // nn = 153 is coprime to 7
    assert_eq!(
        perm.iter().collect::<std::collections::BTreeSet<_>>().len(),
        nn
    );
    let mut nodes = vec![[0.0; 2]; nn];
    for (old, &new) in perm.iter().enumerate() {
        nodes[new] = base.nodes[old];
    }
    let mut elements: Vec<_> = base
        .elements
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let mut e = e.clone();
            let shift = k % 4;
            let corners: Vec<usize> = (0..4).map(|i| e.nodes[(i + shift) % 4]).collect();
            let mids: Vec<usize> = (0..4).map(|i| e.nodes[4 + (i + shift) % 4]).collect();
            e.nodes = corners.into_iter().chain(mids).map(|a| perm[a]).collect();
            e
        })
        .collect();
    elements.reverse();
    let renum = Mesh {
        nodes,
        elements,
        materials: base.materials.clone(),
        initial_curvature: None,
    };
    let (p0, p1) = (run(&base).properties, run(&renum).properties);
    let diff = max_rel_diff(
        &shared::matrix::mat6_to_na(&p0.timoshenko_stiffness),
        &shared::matrix::mat6_to_na(&p1.timoshenko_stiffness),
    );
    assert!(diff < 1e-10, "{diff:e}");
    for (a, b) in [
        (p0.shear_center, p1.shear_center),
        (p0.tension_center, p1.tension_center),
    ] {
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    }
    assert!((p0.mass_per_length - p1.mass_per_length).abs() < 1e-14);
}

#[test]
fn mirror_symmetric_section_has_zero_couplings() {
    // Section symmetric under x3 → −x3 (two isotropic materials left/right, off-centre): F1, F2, M3 are
    // even and F3, M1, M2 odd under the mirror, so every even–odd coupling vanishes (round-off 1e-12).
    let mut mats = BTreeMap::new();
    mats.insert("a".to_string(), iso(100.0, 0.3, 1.0));
    mats.insert("b".to_string(), iso(7.0, 0.1, 1.0));
    let mesh = rect_with(0.3, 0.1, 12, 4, Kind::Q8, mats, &|x, _| {
        (if x < 0.05 { "a" } else { "b" }.to_string(), 0.0, 0.0)
    });
    let s = run(&mesh);
    let k = k6(&s);
    let even = [0, 1, 5];
    let odd = [2, 3, 4];
    for &i in &even {
        for &j in &odd {
            let scale = (k[(i, i)] * k[(j, j)]).sqrt();
            assert!(
                k[(i, j)].abs() < 1e-12 * scale,
                "K[{i}][{j}] = {:e}",
                k[(i, j)]
            );
        }
    }
    // the even–even couplings are genuinely present (the test can fail): extension–bending F1–M3
    assert!(k[(0, 5)].abs() > 1e-3 * (k[(0, 0)] * k[(5, 5)]).sqrt());
    assert!(
        s.properties.shear_center[1].abs() < 1e-12 && s.properties.tension_center[1].abs() < 1e-12
    );
}

#[test]
fn mirror_symmetric_off_axis_ply_section_has_zero_couplings() {
    // The same mirror x3 → −x3 with an orthotropic ply whose fibres are turned by θ3 = 30° in the
    // (x1, x2) plane: x3 stays a material axis, so the ply is its own mirror image and the section is
    // still symmetric. The even–odd couplings vanish (round-off 1e-12) while the ply's anisotropic
    // even–even couplings appear: extension–shear F1–F2 and shear–bending F2–M3.
    let mut mats = BTreeMap::new();
    mats.insert("ply".to_string(), ortho());
    mats.insert("b".to_string(), iso(7.0, 0.1, 1.0));
    let mesh = rect_with(0.3, 0.1, 12, 4, Kind::Q8, mats, &|x, _| {
        if x < 0.05 {
            ("ply".to_string(), 0.0, 30.0)
        } else {
            ("b".to_string(), 0.0, 0.0)
        }
    });
    let k = k6(&run(&mesh));
    for i in [0, 1, 5] {
        for j in [2, 3, 4] {
            let scale = (k[(i, i)] * k[(j, j)]).sqrt();
            assert!(
                k[(i, j)].abs() < 1e-12 * scale,
                "K[{i}][{j}] = {:e}",
                k[(i, j)]
            );
        }
    }
    for (i, j) in [(0, 1), (1, 5)] {
        assert!(
            k[(i, j)].abs() > 1e-3 * (k[(i, i)] * k[(j, j)]).sqrt(),
            "K[{i}][{j}] = {:e} should be present",
            k[(i, j)]
        );
    }
}

#[test]
fn flipping_every_ply_angle_flips_the_couplings() {
    // θ3 → −θ3 with θ1 = 0 on a section symmetric under x2 → −x2 is that mirror applied to the material;
    // parities [F1, F2, F3, M1, M2, M3] = [+, −, +, −, +, −], so K(−θ) = P K(θ) P (round-off 1e-12).
    let build = |t: f64| {
        let mut mats = BTreeMap::new();
        mats.insert("ply".to_string(), ortho());
        rect_with(0.1, 0.06, 8, 6, Kind::Q4, mats, &|_, _| {
            ("ply".to_string(), 0.0, t)
        })
    };
    let (kp, km) = (k6(&run(&build(22.5))), k6(&run(&build(-22.5))));
    let p = Matrix6::from_diagonal(&nalgebra::Vector6::new(1.0, -1.0, 1.0, -1.0, 1.0, -1.0));
    let diff = max_rel_diff(&(p * kp * p), &km);
    assert!(diff < 1e-12, "{diff:e}");
    // extension–shear (F1–F2) and twist–bending (M1–M2) couplings exist and flip
    assert!(kp[(0, 1)].abs() > 1e-2 * (kp[(0, 0)] * kp[(1, 1)]).sqrt());
    assert!((kp[(0, 1)] + km[(0, 1)]).abs() < 1e-12 * kp[(0, 1)].abs());
    assert!((kp[(3, 4)] + km[(3, 4)]).abs() < 1e-12 * kp[(3, 4)].abs());
}

fn vabs_vs_giavotto(mesh: &Mesh, what: &str) {
    // §2.6: the VABS route equals the Giavotto route on the same mesh (research: 1e-12; asserted 1e-9
    // relative to the diagonal scale).
    let s = run(mesh);
    let kv = vabs_timoshenko(&s.matrices, &s.system).unwrap();
    let diff = max_rel_diff(&k6(&s), &kv);
    println!("{what}: VABS vs Giavotto max rel diff {diff:.2e}");
    assert!(diff < 1e-9, "{what}: {diff:e}");
}

#[test]
fn vabs_route_equals_giavotto_route() {
    vabs_vs_giavotto(&asymmetric(Kind::Q4), "asymmetric Q4");
    vabs_vs_giavotto(&asymmetric(Kind::Q9), "asymmetric Q9");
    vabs_vs_giavotto(&asymmetric(Kind::T6), "asymmetric T6");
    vabs_vs_giavotto(&asymmetric(Kind::T3), "asymmetric T3");
    let mut off = rect(0.1, 0.1, 6, 6, Kind::Q8, iso(100.0, 0.2, 1.0));
    for p in &mut off.nodes {
        p[0] += 0.5;
        p[1] -= 0.2;
    }
    vabs_vs_giavotto(&off, "offset isotropic Q8");
}

/// Q9 cells for x < 0, pairs of T6 for x > 0, on the same node grid: a conforming mixed mesh.
fn mixed(left: Kind, right: Kind, mat: shared::Material) -> Mesh {
    let a = rect(0.2, 0.1, 8, 4, left, mat.clone());
    let b = rect(0.2, 0.1, 8, 4, right, mat);
    assert_eq!(a.nodes, b.nodes);
    let cx = |m: &Mesh, e: &shared::Element| {
        e.nodes.iter().map(|&i| m.nodes[i][0]).sum::<f64>() / e.nodes.len() as f64
    };
    let mut elements: Vec<_> = a
        .elements
        .iter()
        .filter(|e| cx(&a, e) < 0.0)
        .cloned()
        .collect();
    elements.extend(b.elements.iter().filter(|e| cx(&b, e) > 0.0).cloned());
    Mesh {
        nodes: a.nodes,
        elements,
        materials: a.materials,
        initial_curvature: None,
    }
}

#[test]
fn mixed_meshes_integrate_exactly_and_agree() {
    // EA, EI exact (1e-9): the exact warping of extension and bending is quadratic in-plane (Poisson
    // anticlastic terms), so quadratic elements reproduce it for any ν, linear ones only at ν = 0 (at
    // ν ≠ 0 Q4/T3 are stiffer, e.g. +0.06 % for BECAS S1). GJ and shear within the discretization
    // error of the worse of the two pure meshes; VABS = Giavotto.
    let e = 10.0;
    for (left, right, nu) in [(Kind::Q9, Kind::T6, 0.25), (Kind::Q4, Kind::T3, 0.0)] {
        let m = mixed(left, right, iso(e, nu, 1.0));
        let s = run(&m);
        let k = k6(&s);
        let types = &s.properties.mesh_stats.element_types;
        assert_eq!(types.len(), 2, "{types:?}");
        let (w, h) = (0.2, 0.1);
        assert!((k[(0, 0)] / (e * w * h) - 1.0).abs() < 1e-9);
        assert!((k[(4, 4)] / (e * w * h.powi(3) / 12.0) - 1.0).abs() < 1e-9);
        assert!((k[(5, 5)] / (e * h * w.powi(3) / 12.0) - 1.0).abs() < 1e-9);
        // References: shear factors of the §4.1 table (2 x 1: ν = 0.25 → 0.83304 / 0.79607; ν = 0 → 5/6
        // exactly) and the Saint-Venant series for GJ. A conforming mixed mesh must be no worse than the
        // worse of its two pure constituents on the same grid.
        let g = e / (2.0 * (1.0 + nu));
        let (k2, k3) = if nu == 0.0 {
            (5.0 / 6.0, 5.0 / 6.0)
        } else {
            (0.83304, 0.79607)
        };
        let refs = [k2 * g * w * h, k3 * g * w * h, g * saint_venant_j(w, h)];
        let kl = k6(&run(&rect(w, h, 8, 4, left, iso(e, nu, 1.0))));
        let kr = k6(&run(&rect(w, h, 8, 4, right, iso(e, nu, 1.0))));
        for (r, i) in refs.iter().zip([1, 2, 3]) {
            let err = |k: &Matrix6<f64>| (k[(i, i)] / r - 1.0).abs();
            println!("{left:?}+{right:?} K{i}{i}: errors mixed {:.2e}, {left:?} {:.2e}, {right:?} {:.2e}", err(&k), err(&kl), err(&kr));
            assert!(
                err(&k) <= err(&kl).max(err(&kr)) * 1.0001,
                "{left:?}/{right:?} K{i}{i}"
            );
        }
        vabs_vs_giavotto(&m, &format!("mixed {left:?}+{right:?}"));
    }
}

#[test]
fn classical_block_of_timoshenko_compliance_is_the_classical_compliance() {
    // §2.6 property: the classical block (γ11, κ1, κ2, κ3) of the Timoshenko compliance K6⁻¹ equals A⁻¹
    // of the Euler–Bernoulli 4x4 (shear forces zero ⇒ classical response). Also the Schur complement kept
    // by the solver equals the energy form D_εε + V̂0ᵀD_hε. Round-off: 1e-9 relative.
    for kind in [Kind::Q4, Kind::Q8, Kind::T6] {
        let s = run(&asymmetric(kind));
        let f6 = k6(&s).try_inverse().unwrap();
        let f4 = a4(&s).try_inverse().unwrap();
        let idx = [0usize, 3, 4, 5];
        for i in 0..4 {
            for j in 0..4 {
                let scale = (f4[(i, i)] * f4[(j, j)]).sqrt();
                assert!(
                    (f6[(idx[i], idx[j])] - f4[(i, j)]).abs() < 1e-9 * scale,
                    "{kind:?} ({i},{j})"
                );
                let sc = (s.system.a_cl[(i, i)] * s.system.a_cl[(j, j)]).sqrt();
                assert!((s.system.a_cl[(i, j)] - a4(&s)[(i, j)]).abs() < 1e-9 * sc);
            }
        }
    }
}

#[test]
fn principal_bending_axes_uncouple_bending_with_extension_and_twist_free() {
    // VABS's definition (docs/theory/section-analysis.md §2.9): in the principal axes a bending moment
    // about one axis causes no curvature about the other when no other load acts, i.e. the classical
    // compliance has no κ2–κ3 term. Rotating the asymmetric composite section by −θ (nodes and layer
    // planes) must bring that term to round-off and the reported angle to 0 (1e-8 degrees); the test does
    // not use the formula, only the analysis of the rotated mesh.
    let base = asymmetric(Kind::Q8);
    let theta = analyze_default(&base)
        .properties
        .principal_bending_angle_deg;
    let (s, c) = (-theta).to_radians().sin_cos();
    let mut rot = base.clone();
    for p in &mut rot.nodes {
        *p = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
    }
    for e in &mut rot.elements {
        e.theta1_deg -= theta;
    }
    let r = analyze_default(&rot);
    let comp = a4(&r).try_inverse().unwrap();
    let cross = comp[(2, 3)] / (comp[(2, 2)] * comp[(3, 3)]).sqrt();
    assert!(
        cross.abs() < 1e-9,
        "κ2–κ3 compliance in the principal axes: {cross:e}"
    );
    assert!(r.properties.principal_bending_angle_deg.abs() < 1e-8);
    // The bending block of the stiffness at the tension centre (twist held) gives another angle on this
    // coupled section: the two definitions are not interchangeable (measured difference below).
    let k = a4(&analyze_default(&base));
    let tc = analyze_default(&base).properties.tension_center;
    let mut t = nalgebra::Matrix4::identity();
    t[(2, 0)] = -tc[1];
    t[(3, 0)] = tc[0];
    let at_tc = t * k * t.transpose();
    let held = 0.5
        * (-2.0 * at_tc[(2, 3)])
            .atan2(at_tc[(3, 3)] - at_tc[(2, 2)])
            .to_degrees();
    println!("principal angle: free twist {theta:.4}°, twist held {held:.4}°");
    assert!((held - theta).abs() > 1e-3);
}

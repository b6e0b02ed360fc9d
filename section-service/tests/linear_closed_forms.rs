//! Converged-mesh references: torsion constants (§4.1 aspect-ratio table, Saint-Venant series), the
//! energy-consistent shear factors of §4.1, thin and thick tube closed forms (§4.3).
mod common;
use common::*;
use section_service::analyze;
use shared::api::SectionOptions;

fn run(mesh: &shared::Mesh) -> nalgebra::Matrix6<f64> {
    k6(&analyze(mesh, &SectionOptions::default()).unwrap())
}

#[test]
fn torsion_constants_of_the_aspect_ratio_table() {
    // §4.1: β with J = β a b³; the series is computed here (saint_venant_j) and must reproduce the table,
    // then the FE (Q8, Richardson extrapolation of h and h/2 with the measured Q8 order 4) within 1e-4.
    // Every row of the table, a/b = 1 to 100 (square cells: 6 across b up to a/b = 4, 4 across beyond).
    let table = [
        (1.0, 0.140577),
        (1.5, 0.195761),
        (2.0, 0.228682),
        (2.5, 0.249365),
        (3.0, 0.263317),
        (4.0, 0.280813),
        (5.0, 0.291317),
        (10.0, 0.312325),
        (20.0, 0.322829),
        (50.0, 0.329132),
        (100.0, 0.331233),
    ];
    let (e, nu) = (1.0, 0.3);
    let g = e / (2.0 * (1.0 + nu));
    for (ratio, beta) in table {
        let (a, b) = (ratio, 1.0);
        let j = saint_venant_j(a, b);
        assert!(
            (j / (a * b * b * b) - beta).abs() < 1e-6,
            "series β({ratio})"
        );
        let ny = if ratio <= 4.0 { 6usize } else { 4 };
        let nx = (ny as f64 * ratio).round() as usize;
        let j1 = run(&rect(a, b, nx, ny, Kind::Q8, iso(e, nu, 1.0)))[(3, 3)] / g;
        let j2 = run(&rect(a, b, 2 * nx, 2 * ny, Kind::Q8, iso(e, nu, 1.0)))[(3, 3)] / g;
        let jr = j2 + (j2 - j1) / 15.0;
        println!("a/b = {ratio}: J fine {j2:.8}, Richardson {jr:.8}, series {j:.8}");
        assert!(((jr - j) / j).abs() < 1e-4, "J({ratio}) {jr} vs {j}");
    }
}

#[test]
fn energy_consistent_shear_factors() {
    // §4.1 table (converged Q4 + Richardson in the research notes, matching Pilkey/sectionproperties):
    // k = K22/(GA) (shear along x2), K33/(GA) (shear along x3). Here: Q8, meshes h and h/2, Richardson with
    // order 4; tolerance 1e-4 relative on k (the table's 5-6 digits). The table's solid circle is
    // `solid_circle_shear_factor` below.
    let table = [
        (1.0, 1.0, 0.0, 0.833333, 0.833333),
        (1.0, 1.0, 0.2, 0.830656, 0.830656),
        (1.0, 1.0, 0.25, 0.82948, 0.82948),
        (1.0, 1.0, 0.3, 0.828216, 0.828216),
        (1.0, 1.0, 0.33, 0.827423, 0.827423),
        (2.0, 1.0, 0.25, 0.83304, 0.79607),
        (2.0, 1.0, 0.3, 0.832942, 0.784443),
        (4.0, 1.0, 0.3, 0.83331, 0.58370),
    ];
    for (w, h, nu, k2, k3) in table {
        let e = 1.0;
        let ga = e / (2.0 * (1.0 + nu)) * w * h;
        let ny = 6usize;
        let nx = (ny as f64 * w / h).round() as usize;
        let c = run(&rect(w, h, nx, ny, Kind::Q8, iso(e, nu, 1.0)));
        let f = run(&rect(w, h, 2 * nx, 2 * ny, Kind::Q8, iso(e, nu, 1.0)));
        let rich = |i: usize| (f[(i, i)] + (f[(i, i)] - c[(i, i)]) / 15.0) / ga;
        println!(
            "{w}x{h} ν={nu}: k2 = {:.6} ({k2}), k3 = {:.6} ({k3})",
            rich(1),
            rich(2)
        );
        assert!(
            ((rich(1) - k2) / k2).abs() < 1e-4,
            "k2 {w}x{h} ν={nu}: {}",
            rich(1)
        );
        assert!(
            ((rich(2) - k3) / k3).abs() < 1e-4,
            "k3 {w}x{h} ν={nu}: {}",
            rich(2)
        );
    }
}

/// Solid disk of radius `r`: a fan of `nt` 6-node triangles around the centre (corners on the circle of
/// radius r/nr) and `nr − 1` rings of `nt` Q8 outside it; every node on its circle, so the outer edge is
/// the isoparametric (quadratic) arc through three points of the circle.
fn disk(r: f64, nr: usize, nt: usize, mat: shared::Material) -> shared::Mesh {
    let (mr, mt) = (2 * nr, 2 * nt);
    // node 0 is the centre; ring i = 1..=mr has mt nodes at radius r·i/mr
    let id = |i: usize, j: usize| if i == 0 { 0 } else { 1 + (i - 1) * mt + j % mt };
    let mut nodes = vec![[0.0, 0.0]];
    for i in 1..=mr {
        for j in 0..mt {
            let (rad, t) = (
                r * i as f64 / mr as f64,
                std::f64::consts::TAU * j as f64 / mt as f64,
            );
            nodes.push([rad * t.cos(), rad * t.sin()]);
        }
    }
    let element = |nodes: Vec<usize>| shared::Element {
        nodes,
        material: "m".into(),
        theta1_deg: 0.0,
        theta3_deg: 0.0,
    };
    let mut elements = Vec::new();
    for cj in 0..nt {
        let (a, b) = (2 * cj, 2 * cj + 2);
        // counter-clockwise: centre, then the arc from angle a to b; midsides 0-1, 1-2, 2-0
        elements.push(element(vec![
            id(0, 0),
            id(2, a),
            id(2, b),
            id(1, a),
            id(2, a + 1),
            id(1, b),
        ]));
        for ci in 1..nr {
            let i0 = 2 * ci;
            elements.push(element(vec![
                id(i0, a),
                id(i0 + 2, a),
                id(i0 + 2, b),
                id(i0, b),
                id(i0 + 1, a),
                id(i0 + 2, a + 1),
                id(i0 + 1, b),
                id(i0, a + 1),
            ]));
        }
    }
    // the Q8 cell centres and ring 1's odd nodes belong to no element
    trimmed_mesh_of(nodes, elements, mat)
}

#[test]
fn solid_circle_shear_factor() {
    // §4.1 table, solid circle at ν = 0.3: 0.8507 (4 digits); the energy-consistent closed form of the
    // circle is k = 6(1+ν)²/(7+14ν+8ν²) = 0.8506711 (§4.1; not Cowper's 0.8497, a different
    // definition). Mixed T6 + Q8 disk, 8 rings x 32 sectors; tolerance 1e-4 relative on k against the
    // closed form (measured 1.4e-6; the outer arc's approximation moves A by 1e-7 here, so the exact
    // πR² is used).
    let (r, e, nu) = (1.0, 1.0, 0.3);
    let s = analyze_default(&disk(r, 8, 32, iso(e, nu, 1.0)));
    let k = k6(&s);
    let ga = e / (2.0 * (1.0 + nu)) * std::f64::consts::PI * r * r;
    let closed = 6.0 * (1.0 + nu).powi(2) / (7.0 + 14.0 * nu + 8.0 * nu * nu);
    for i in [1, 2] {
        let got = k[(i, i)] / ga;
        println!(
            "solid circle k{}: {got:.7} (closed form {closed:.7})",
            i + 1
        );
        assert!(((got - closed) / closed).abs() < 1e-4, "k{} = {got}", i + 1);
        assert_sig(got, 0.8507, 4, "solid circle k");
    }
    // and the disk's torsion has no warping: GJ = G·πR⁴/2
    let gj = e / (2.0 * (1.0 + nu)) * std::f64::consts::PI * r.powi(4) / 2.0;
    assert!(((k[(3, 3)] - gj) / gj).abs() < 1e-5, "GJ {}", k[(3, 3)]);
}

/// Ring `ri..ro` of `nr × nt` Q8 elements built from polar coordinates (nodes exactly on the circles).
fn tube(ri: f64, ro: f64, nr: usize, nt: usize, mat: shared::Material) -> shared::Mesh {
    arc(ri, ro, nr, nt, 0.0, 360.0, mat)
}

/// Annular sector from `t0` to `t1` degrees (a full ring when the span is 360°).
fn arc(
    ri: f64,
    ro: f64,
    nr: usize,
    nt: usize,
    t0: f64,
    t1: f64,
    mat: shared::Material,
) -> shared::Mesh {
    let (mr, mt) = (2 * nr, 2 * nt);
    let closed = (t1 - t0 - 360.0).abs() < 1e-12;
    let rows = if closed { mt } else { mt + 1 };
    let id = |i: usize, j: usize| (j % rows) * (mr + 1) + i;
    let mut nodes = Vec::new();
    for j in 0..rows {
        let t = (t0 + (t1 - t0) * j as f64 / mt as f64).to_radians();
        for i in 0..=mr {
            let r = ri + (ro - ri) * i as f64 / mr as f64;
            nodes.push([r * t.cos(), r * t.sin()]);
        }
    }
    let mut elements = Vec::new();
    for cj in 0..nt {
        for ci in 0..nr {
            let (i0, j0) = (2 * ci, 2 * cj);
            // counter-clockwise in (x2, x3): radial outward then angular
            elements.push(shared::Element {
                nodes: vec![
                    id(i0, j0),
                    id(i0 + 2, j0),
                    id(i0 + 2, j0 + 2),
                    id(i0, j0 + 2),
                    id(i0 + 1, j0),
                    id(i0 + 2, j0 + 1),
                    id(i0 + 1, j0 + 2),
                    id(i0, j0 + 1),
                ],
                material: "m".into(),
                theta1_deg: 0.0,
                theta3_deg: 0.0,
            });
        }
    }
    trimmed_mesh_of(nodes, elements, mat)
}

#[test]
fn thick_tube_closed_forms() {
    // §4.3 thick aluminium tube (`common::assert_thick_tube_references`): quadratic elements approximate
    // the circles, 1e-6 relative on 4 x 64 Q8.
    let (ri, ro, e, nu, rho) = THICK_TUBE;
    let s = analyze_default(&tube(ri, ro, 4, 64, iso(e, nu, rho)));
    assert_thick_tube_references(&s);
}

#[test]
fn thin_tube_closed_forms() {
    // §4.3 thin tube: EA = 2πRtE, EI = πR³tE, GJ = 2πR³tG with R the mean radius, relative
    // error O((t/R)²) = 2.5e-5 for t/R = 0.01... checked against the exact annulus forms, and the
    // energy-consistent shear factor k → 1/2 as t/R → 0 (shear flow V sinθ/(πR)).
    let (r, t, e, nu) = (1.0, 0.01, 1.0, 0.3);
    let s = analyze_default(&tube(r - t / 2.0, r + t / 2.0, 1, 128, iso(e, nu, 1.0)));
    let k = k6(&s);
    let pi = std::f64::consts::PI;
    let g = e / (2.0 * (1.0 + nu));
    // thin-wall forms, O((t/R)²) = 1e-4 model error
    assert!(rel(k[(0, 0)], 2.0 * pi * r * t * e) < 1e-4);
    assert!(rel(k[(4, 4)], pi * r.powi(3) * t * e) < 1e-4);
    assert!(
        rel(k[(3, 3)], 2.0 * pi * r.powi(3) * t * g) < 1e-4,
        "GJ {}",
        k[(3, 3)]
    );
    let kf = k[(1, 1)] / (g * 2.0 * pi * r * t);
    println!("thin tube t/R = {t}: k = {kf:.6}");
    assert!((kf - 0.5).abs() < 5e-3, "k = {kf}");
}

#[test]
fn half_tube_centres() {
    // BECAS C2 half cylinder (§4.3): R = 0.1, t = 0.01, θ from 90° to 270°, iso1 (E = 100, ν = 0.2).
    // Tension centre = area centroid of the half annulus, exact: x2 = −4(Ro³−Ri³)/(3π(Ro²−Ri²)) (1e-6 on
    // curved Q8). Shear centre of a thin semicircular arc: x2 = −4 r_m/π (thin-wall theory; its
    // thick-wall error is O((t/R)²) = 1 %, asserted within 1 %); published BECAS −1.206e-1 (their Q4 mesh)
    // printed for comparison. Mirror symmetry x3 → −x3: both centres on x3 = 0.
    let (ro, t) = (0.1, 0.01);
    let ri = ro - t;
    let s = analyze_default(&arc(ri, ro, 2, 60, 90.0, 270.0, iso(100.0, 0.2, 1.0)));
    let p = &s.properties;
    let pi = std::f64::consts::PI;
    let xc = -4.0 * (ro.powi(3) - ri.powi(3)) / (3.0 * pi * (ro * ro - ri * ri));
    println!(
        "tension centre {:?} (exact {xc:.6}), shear centre {:?} (thin wall {:.6}, BECAS -1.206e-1)",
        p.tension_center,
        p.shear_center,
        -4.0 * (ro - t / 2.0) / pi
    );
    assert!((p.tension_center[0] / xc - 1.0).abs() < 1e-6);
    assert!((p.mass_center[0] / xc - 1.0).abs() < 1e-6);
    let xs = -4.0 * (ro - t / 2.0) / pi;
    assert!((p.shear_center[0] / xs - 1.0).abs() < 1e-2);
    // BECAS's own mesh is straight-sided Q4 (4 x 60 nodes), ours curved Q8: compare 3 digits only.
    assert_sig(p.shear_center[0], -1.206e-1, 3, "C2 shear centre");
    assert_sig(p.tension_center[0], -6.051e-2, 3, "C2 tension centre");
    assert!(p.tension_center[1].abs() < 1e-12 && p.shear_center[1].abs() < 1e-12);
}

#[test]
fn principal_bending_angle_of_a_rotated_rectangle() {
    // A 2 x 1 rectangle rotated by φ about x1: its first principal axis (largest ∫E x2'², the long side)
    // is at φ (geometry); an unrotated one gives 0. Tolerance 1e-9 degrees (round-off).
    for phi in [0.0f64, 30.0, -50.0] {
        let mut m = rect(2.0, 1.0, 4, 2, Kind::Q8, iso(1.0, 0.3, 1.0));
        let (s, c) = phi.to_radians().sin_cos();
        for p in &mut m.nodes {
            *p = [c * p[0] - s * p[1] + 0.3, s * p[0] + c * p[1] - 0.7];
        }
        let a = analyze_default(&m).properties.principal_bending_angle_deg;
        assert!((a - phi).abs() < 1e-9, "φ = {phi}: {a}");
    }
}

#[test]
fn mass_matrix_of_a_rotated_offset_rectangle_is_the_kinetic_energy() {
    // §2.10: ½ Vᵀ M V = ½ ∫ρ |v + ω × ξ|² dA with V = [v1, v2, v3, ω1, ω2, ω3], ξ = (0, x2, x3). The
    // reference evaluates that integral on the exact rectangle (w × h, turned by φ, centred at d) with a
    // 3 x 3 Gauss rule in its own axes (exact for the quadratic integrand), and reads every entry of M
    // by polarization, M_ij = ¼[E(e_i + e_j) − E(e_i − e_j)] with E(V) = ∫ρ|v + ω × ξ|²: every coupling
    // (the static moments, i23 and its sign) is checked, none assumed. Tolerance 1e-12 of the diagonal
    // scale (round-off).
    use nalgebra::{Vector3, Vector6};
    let (w, h, phi, d, rho) = (0.3, 0.1, 25f64.to_radians(), [0.2, -0.15], 7.0);
    let mut mesh = rect(w, h, 4, 2, Kind::Q8, iso(1e9, 0.3, rho));
    let (c, s) = (phi.cos(), phi.sin());
    for p in &mut mesh.nodes {
        *p = [c * p[0] - s * p[1] + d[0], s * p[0] + c * p[1] + d[1]];
    }
    let got = shared::matrix::mat6_to_na(&analyze_default(&mesh).properties.mass_matrix);
    let (gx, gw) = (
        [-(0.6f64).sqrt(), 0.0, (0.6f64).sqrt()],
        [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0],
    );
    let energy = |v: &Vector6<f64>| {
        let (lin, ang) = (
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        );
        let mut sum = 0.0;
        for (a, wa) in gx.iter().zip(gw) {
            for (b, wb) in gx.iter().zip(gw) {
                let (u, t) = (a * w / 2.0, b * h / 2.0);
                let xi = Vector3::new(0.0, c * u - s * t + d[0], s * u + c * t + d[1]);
                sum += wa * wb * (w * h / 4.0) * rho * (lin + ang.cross(&xi)).norm_squared();
            }
        }
        sum
    };
    let unit = |i: usize| Vector6::from_fn(|k, _| if k == i { 1.0 } else { 0.0 });
    let want = nalgebra::Matrix6::from_fn(|i, j| {
        0.25 * (energy(&(unit(i) + unit(j))) - energy(&(unit(i) - unit(j))))
    });
    let diff = max_rel_diff(&want, &got);
    assert!(
        diff < 1e-12,
        "mass matrix off the kinetic energy by {diff:e}:\n{got:.6e}\n{want:.6e}"
    );
    // the offset and the turn make every coupling present: a test that cannot miss a sign
    for (i, j) in [(0, 4), (0, 5), (1, 3), (2, 3), (4, 5)] {
        assert!(want[(i, j)].abs() > 1e-3 * (want[(i, i)] * want[(j, j)]).sqrt());
    }
}

//! The in-plane warping of the classical solve without factoring its block, where the exact field is a
//! quadratic polynomial that the elements hold (`docs/theory/section-analysis.md` §2.5.1).
//!
//! On a split section (`w1` decoupled from `(w2, w3)`, `saddle`) the classical load `R_cl`'s extension and
//! bending columns load the `(w2, w3)` block of `Ē` alone. When every element has the same elastic
//! matrix up to a factor (one material, or isotropic materials of one Poisson's ratio, in any frame), the
//! exact response to a 1-D strain `(γ11, κ2, κ3)` is the field that leaves the section free of in-plane
//! stress: with `ε11 = γ11 + x3 κ2 − x2 κ3` and `D` split into in-plane (`p`: 22, 33, 23) and axial
//! parts, `ε_p = −D_pp⁻¹ D_p1 ε11` is linear in `(x2, x3)`, so compatible, and its displacement is quadratic
//! (isotropic: `u2 = −ν(γ11 x2 + κ2 x2 x3 − κ3 (x2² − x3²)/2)`, `u3 = −ν(γ11 x3 + κ2 (x3² − x2²)/2 − κ3 x2 x3)`,
//! up to a rigid in-plane motion). Elements whose shape functions span the quadratics in `(x2, x3)` (the
//! quadratic and cubic kinds on straight-sided, affinely mapped elements) hold that field exactly; in-plane
//! stress is then zero at every integration point, so the field's nodal values solve the block's equations
//! up to round-off.
//!
//! For each classical column that loads the block (extension `f = 1`, bending `f = x3`, `f = x2`, with
//! `ε11 = f`), the field is built from `ε_p = c f` ([`stress_free_strain`]), moved by the rigid in-plane
//! motion that brings it to zero at the pinned dofs (the gauge of `saddle`), and scaled by the one
//! number that makes it the Galerkin solution on its own span, `s = uᵀ r / uᵀ Ē u` (which also fixes
//! the sign convention of the load). It is accepted only if the residual `s Ē u − r` of every row is at
//! round-off of the size of its terms ([`RESIDUAL_TOL`]); otherwise the caller factors the block as
//! usual. Because the check is on the discrete equations, no assumption about materials, frames or
//! element kinds can make it accept a wrong field: the gate ([`may_hold`]) only spares the check where
//! it cannot succeed.
use faer::sparse::SymbolicSparseColMatRef;
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

/// Largest accepted residual, relative to the largest row bound `Σ_j |Ē_ij| · max |u| + |r_i|` of its
/// column: the quadratic field's residual on the meshes it solves is at 1e-16 of it (round-off), and
/// where the field is not in the elements' span (moved nodes) at 1e-6 (unit tests; docs §2.5.1).
pub(crate) const RESIDUAL_TOL: f64 = 1e-11;

/// The in-plane strains `c = [ε22, ε33, γ23]` per unit axial strain `ε11` that leave the in-plane stress
/// of the elastic matrix `d` (beam frame, Voigt `[11, 22, 33, 23, 13, 12]`) zero: `c = −D_pp⁻¹ D_p1`
/// with `p = (22, 33, 23)`. `None` if `D_pp` is singular.
fn stress_free_strain(d: &nalgebra::Matrix6<f64>) -> Option<[f64; 3]> {
    let dpp = Matrix3::from_fn(|i, j| d[(1 + i, 1 + j)]);
    let dp1 = Vector3::from_fn(|i, _| d[(1 + i, 0)]);
    let c = -(dpp.try_inverse()? * dp1);
    c.iter().all(|v| v.is_finite()).then(|| [c[0], c[1], c[2]])
}

/// The in-plane displacement `(u2, u3)` at `(x2, x3)` whose strains are `ε_p = c f` with the axial
/// strain `f = f0 + f2 x2 + f3 x3` (one rigid rotation chosen: the constant shear is split evenly):
/// `u2 = c22 (f0 x2 + f2 x2²/2 + f3 x2 x3) + (c23 f3 − c33 f2) x3²/2 + c23 f0 x3 / 2`,
/// `u3 = c33 (f0 x3 + f3 x3²/2 + f2 x2 x3) + (c23 f2 − c22 f3) x2²/2 + c23 f0 x2 / 2`.
fn stress_free_field(c: [f64; 3], f: [f64; 3], x: f64, y: f64) -> [f64; 2] {
    let [c22, c33, c23] = c;
    let [f0, f2, f3] = f;
    [
        c22 * (f0 * x + 0.5 * f2 * x * x + f3 * x * y)
            + 0.5 * (c23 * f3 - c33 * f2) * y * y
            + 0.5 * c23 * f0 * y,
        c33 * (f0 * y + 0.5 * f3 * y * y + f2 * x * y)
            + 0.5 * (c23 * f2 - c22 * f3) * x * x
            + 0.5 * c23 * f0 * x,
    ]
}

/// The response `u` (block rows × columns of `load`) of the diagonal block of `Ē` whose UPPER triangle is
/// `upper` with values `values` to `load`'s columns, by the stress-free field of in-plane strain `strain`
/// per unit axial strain (module doc), if it solves them to round-off; `None` otherwise.
///
/// `dofs`: the warping dof (`3·node + c`, `c` 1 or 2) of each block row; `pinned`: the four pinned dofs
/// (three of them in-plane); `nodes`: node coordinates `[x2, x3]`; `load`: the block's rows of the load
/// and, for each of its columns, which classical column of `R_cl` (order `[γ11, κ1, κ2, κ3]`) it is.
pub(crate) fn quadratic_response(
    upper: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    dofs: &[usize],
    pinned: &[usize; 4],
    nodes: &[[f64; 2]],
    (load, columns): (&Mat<f64>, &[usize]),
    strain: [f64; 3],
) -> Option<Mat<f64>> {
    let m = dofs.len();
    let k = columns.len();
    debug_assert_eq!(upper.ncols(), m);
    debug_assert_eq!((load.nrows(), load.ncols()), (m, k));
    if dofs.iter().any(|&j| j % 3 == 0) || k == 0 || k > 3 {
        return None;
    }
    // the axial strain of each column: γ11 → 1, κ2 → x3, κ3 → x2 (its sign is the scale's)
    let mut shape = [[0.0; 3]; 3];
    for (q, &col) in columns.iter().enumerate() {
        shape[q] = match col {
            0 => [1.0, 0.0, 0.0],
            2 => [0.0, 0.0, 1.0],
            3 => [0.0, 1.0, 0.0],
            _ => return None,
        };
    }
    let value = |dof: usize, q: usize| {
        let p = nodes[dof / 3];
        stress_free_field(strain, shape[q], p[0], p[1])[dof % 3 - 1]
    };
    // the rigid in-plane motions (translations along x2, x3; rotation (−x3, x2)) at a dof
    let rigid = |dof: usize| -> Vector3<f64> {
        let p = nodes[dof / 3];
        if dof % 3 == 1 {
            Vector3::new(1.0, 0.0, -p[1])
        } else {
            Vector3::new(0.0, 1.0, p[0])
        }
    };
    let pins: Vec<usize> = pinned.iter().copied().filter(|j| j % 3 != 0).collect();
    if pins.len() != 3 {
        return None;
    }
    let rm_inv = Matrix3::from_fn(|i, l| rigid(pins[i])[l]).try_inverse()?;
    let alpha: Vec<Vector3<f64>> = (0..k)
        .map(|q| rm_inv * Vector3::from_fn(|i, _| value(pins[i], q)))
        .collect();
    // the fields row by row (unused columns zero), then W = Ē u and the rows' absolute sums of Ē from
    // the upper triangle
    let mut u: Vec<[f64; 3]> = dofs
        .iter()
        .map(|&dof| {
            let r = rigid(dof);
            std::array::from_fn(|q| {
                if q < k {
                    value(dof, q) - r.dot(&alpha[q])
                } else {
                    0.0
                }
            })
        })
        .collect();
    let (cp, ri) = (upper.col_ptr(), upper.row_idx());
    let mut w = vec![[0.0f64; 3]; m];
    let mut row_abs = vec![0.0; m];
    for j in 0..m {
        let uj = u[j];
        let (mut wj, mut aj) = ([0.0f64; 3], 0.0);
        for p in cp[j]..cp[j + 1] {
            let (i, e) = (ri[p], values[p]);
            let ui = u[i];
            let wi = &mut w[i];
            wi[0] += e * uj[0];
            wi[1] += e * uj[1];
            wi[2] += e * uj[2];
            row_abs[i] += e.abs();
            if i != j {
                wj[0] += e * ui[0];
                wj[1] += e * ui[1];
                wj[2] += e * ui[2];
                aj += e.abs();
            }
        }
        for q in 0..3 {
            w[j][q] += wj[q];
        }
        row_abs[j] += aj;
    }
    for q in 0..k {
        let r = load.col_as_slice(q);
        let (mut ur, mut ueu) = (0.0, 0.0);
        for i in 0..m {
            ur += u[i][q] * r[i];
            ueu += u[i][q] * w[i][q];
        }
        if ueu.is_nan() || ueu <= 0.0 {
            return None;
        }
        let scale = ur / ueu;
        let u_max = u.iter().fold(0.0f64, |a, x| a.max(x[q].abs())) * scale.abs();
        let (mut worst, mut bound) = (0.0f64, 0.0f64);
        for i in 0..m {
            let res = scale * w[i][q] - r[i];
            worst = worst.max(res.abs());
            bound = bound.max(row_abs[i] * u_max + r[i].abs());
        }
        if worst.is_nan() || worst > RESIDUAL_TOL * bound {
            return None;
        }
        for ui in &mut u {
            ui[q] *= scale;
        }
    }
    let mut out = Mat::<f64>::zeros(m, k);
    for q in 0..k {
        for (d, ui) in out.col_as_slice_mut(q).iter_mut().zip(&u) {
            *d = ui[q];
        }
    }
    Some(out)
}

/// Whether [`quadratic_response`] can succeed on `mesh` (element kinds `kinds`, elastic matrices `d` in the
/// beam frame): every element of a kind that spans the quadratics, straight-sided and affinely mapped where
/// that is cheap to see (six-node triangles, eight- and nine-node quadrilaterals), one elastic matrix up to
/// a factor, and elements joined through shared edges (a mesh joined at single nodes is a mechanism in
/// the plane, whose in-plane block a deferred factorization could not factor). Returns the in-plane
/// strain per unit axial strain of that elastic matrix ([`stress_free_strain`]); a `None` spares the
/// residual check, a `Some` is no promise (the check decides).
pub(crate) fn may_hold(
    mesh: &shared::mesh::Mesh,
    kinds: &[crate::element::ElementKind],
    d: &[nalgebra::Matrix6<f64>],
) -> Option<[f64; 3]> {
    use crate::element::ElementKind as K;
    let d0 = d.first()?;
    if d0[(0, 0)] <= 0.0 {
        return None;
    }
    let proportional = d.iter().all(|de| {
        let c = de[(0, 0)] / d0[(0, 0)];
        (de - d0 * c).amax() <= 1e-12 * de.amax()
    });
    if !proportional {
        return None;
    }
    let x = |a: usize| mesh.nodes[a];
    let mid_ok = |a: usize, b: usize, m: usize, size: f64| {
        let (pa, pb, pm) = (x(a), x(b), x(m));
        (0..2).all(|c| (pm[c] - 0.5 * (pa[c] + pb[c])).abs() <= 1e-9 * size)
    };
    let affine = mesh.elements.iter().zip(kinds).all(|(el, kind)| {
        let n = &el.nodes;
        let size = {
            let (p, q) = (x(n[0]), x(n[1]));
            (p[0] - q[0]).abs() + (p[1] - q[1]).abs()
        };
        match kind {
            K::Tri3 | K::Quad4 => false,
            K::Tri6 => (0..3).all(|k| mid_ok(n[k], n[(k + 1) % 3], n[3 + k], size)),
            K::Quad8 | K::Quad9 => {
                let (c0, c1, c2, c3) = (x(n[0]), x(n[1]), x(n[2]), x(n[3]));
                let parallelogram =
                    (0..2).all(|c| (c0[c] + c2[c] - c1[c] - c3[c]).abs() <= 1e-9 * size);
                let centre = *kind == K::Quad8
                    || (0..2).all(|c| {
                        (x(n[8])[c] - 0.25 * (c0[c] + c1[c] + c2[c] + c3[c])).abs() <= 1e-9 * size
                    });
                parallelogram
                    && centre
                    && (0..4).all(|k| mid_ok(n[k], n[(k + 1) % 4], n[4 + k], size))
            }
            K::Tri10 | K::Quad16 => true,
        }
    });
    if affine && edge_connected(mesh, kinds) {
        stress_free_strain(d0)
    } else {
        None
    }
}

/// Whether every element is joined to every other through a chain of shared edges. Every kind the gate
/// admits has nodes inside its edges (one for the quadratic kinds, two for the cubic ones, listed after
/// the corners, `element` module order), and two elements of a conforming mesh share an edge exactly
/// when they share its inner nodes, so the edges are found through those nodes, without sorting.
fn edge_connected(mesh: &shared::mesh::Mesh, kinds: &[crate::element::ElementKind]) -> bool {
    use crate::element::ElementKind as K;
    let ne = mesh.elements.len();
    let mut parent: Vec<usize> = (0..ne).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut owner = vec![usize::MAX; mesh.nodes.len()];
    for (e, (el, kind)) in mesh.elements.iter().zip(kinds).enumerate() {
        let (corners, per_edge) = match kind {
            K::Tri6 => (3, 1),
            K::Tri10 => (3, 2),
            K::Quad8 | K::Quad9 => (4, 1),
            K::Quad16 => (4, 2),
            K::Tri3 | K::Quad4 => return false,
        };
        for &m in &el.nodes[corners..corners + per_edge * corners] {
            match owner[m] {
                usize::MAX => owner[m] = e,
                other => {
                    let (ra, rb) = (root(&mut parent, other), root(&mut parent, e));
                    parent[ra] = rb;
                }
            }
        }
    }
    let r0 = root(&mut parent, 0);
    (1..ne).all(|e| root(&mut parent, e) == r0)
}

#[cfg(test)]
mod tests {
    use crate::analysis::{analyze, Section};
    use crate::element::ElementKind;
    use crate::giavotto::giavotto;
    use crate::mesh_gen::{rectangle, test_support::cfrp};
    use crate::saddle::SaddleSystem;
    use faer::Mat;
    use shared::api::SectionOptions;
    use shared::{Material, Mesh};

    fn steel(nu: f64, e: f64) -> Material {
        Material::Isotropic {
            E: e,
            nu,
            rho: 7850.0,
        }
    }

    /// `max |a − b| / max |b|`.
    fn rel(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let (mut d, mut s) = (0.0f64, 0.0f64);
        for j in 0..b.ncols() {
            for (x, y) in a.col_as_slice(j).iter().zip(b.col_as_slice(j)) {
                d = d.max((x - y).abs());
                s = s.max(y.abs());
            }
        }
        d / s
    }

    fn inplane_factored(s: &Section) -> bool {
        let blocks = s.system.llt.blocks();
        assert_eq!(blocks.len(), 2, "a split section");
        blocks[1].is_factored()
    }

    /// The analysis's system against the same operator factored whole (`SaddleSystem::factor`, which
    /// never tries the quadratic fields): `Ē⁻¹R_cl`, the classical stiffness and the Giavotto
    /// compliance. The tolerance is the factorization's own round-off on these small meshes (a
    /// Cholesky solve and the quadratic fields agree to ~1e-15 of the largest entry).
    fn assert_matches_factored(s: &Section, what: &str) {
        let mats = s.matrices.arc().clone();
        let reference = SaddleSystem::factor(&mats).unwrap();
        assert!(rel(&s.system.zr, &reference.zr) < 1e-11, "{what}: zr");
        let a = (s.system.a_cl - reference.a_cl).amax() / reference.a_cl.amax();
        assert!(a < 1e-12, "{what}: classical stiffness {a:e}");
        let (c, c_ref) = (giavotto(&mats, &s.system), giavotto(&mats, &reference));
        let f = (c.compliance - c_ref.compliance).amax() / c_ref.compliance.amax();
        assert!(f < 1e-12, "{what}: compliance {f:e}");
    }

    fn rect(kind: ElementKind, m: Material, nx: usize, ny: usize) -> Mesh {
        rectangle(0.12, 0.05, nx, ny, kind, "m", m).unwrap()
    }

    /// Every element kind that spans the quadratics, on straight-sided rectangles of one isotropic
    /// material: the `(w2, w3)` block is never factored by the analysis, and the result is the
    /// factored one.
    #[test]
    fn the_quadratic_fields_are_the_factored_response() {
        for kind in [
            ElementKind::Tri6,
            ElementKind::Tri10,
            ElementKind::Quad8,
            ElementKind::Quad9,
            ElementKind::Quad16,
        ] {
            let s = analyze(
                &rect(kind, steel(0.3, 2.1e11), 6, 3),
                &SectionOptions::default(),
            )
            .unwrap();
            assert!(
                !inplane_factored(&s),
                "{kind:?}: the quadratic fields were not used"
            );
            assert_matches_factored(&s, &format!("{kind:?}"));
        }
    }

    /// The same on sections that are not one isotropic material: two isotropic materials of one
    /// Poisson's ratio (the field does not depend on `E`), an orthotropic ply with its axes along the
    /// beam and turned in the section plane (`theta1`: still split, and its in-plane field is still
    /// quadratic, module doc), and the seed's negative Poisson's ratio.
    #[test]
    fn one_poisson_field_for_proportional_materials() {
        let mut layered = rect(ElementKind::Quad8, steel(0.3, 2.1e11), 6, 4);
        layered.materials.insert("soft".into(), steel(0.3, 7.0e10));
        for (e, el) in layered.elements.iter_mut().enumerate() {
            if e % 2 == 0 {
                el.material = "soft".into();
            }
        }
        let mut turned = rect(ElementKind::Quad8, cfrp(), 5, 3);
        for el in &mut turned.elements {
            el.theta1_deg = 35.0;
        }
        let seed = rect(ElementKind::Quad8, steel(-0.28, 5.5555556e8), 4, 4);
        for (mesh, what) in [
            (layered, "two E, one nu"),
            (rect(ElementKind::Quad8, cfrp(), 5, 3), "orthotropic"),
            (turned, "orthotropic, theta1 = 35"),
            (seed, "nu = -0.28"),
        ] {
            let s = analyze(&mesh, &SectionOptions::default()).unwrap();
            assert!(
                !inplane_factored(&s),
                "{what}: the quadratic fields were not used"
            );
            assert_matches_factored(&s, what);
        }
    }

    /// Where the field is not the discrete answer, the block is factored and the analysis is the one
    /// without this path, bit for bit: two Poisson's ratios (rejected before any check), and elements
    /// whose shape no longer spans the quadratics — interior nodes moved, on Q8 (rejected by the
    /// geometric gate) and on Q16 (which the gate lets through, so the residual check rejects it).
    #[test]
    fn elsewhere_the_block_is_factored() {
        let mut two_nu = rect(ElementKind::Quad8, steel(0.3, 2.1e11), 6, 4);
        two_nu.materials.insert("other".into(), steel(0.2, 2.1e11));
        two_nu.elements[3].material = "other".into();
        let moved = |kind| {
            let mut m = rect(kind, steel(0.3, 2.1e11), 6, 3);
            for p in &mut m.nodes {
                let (x, y) = (p[0], p[1]);
                // zero on the boundary, so the outline stays the rectangle
                let bump = (x * std::f64::consts::PI / 0.12).sin()
                    * (y * std::f64::consts::PI / 0.05).sin();
                p[0] += 2e-3 * bump;
                p[1] += 1e-3 * bump;
            }
            m
        };
        for (mesh, what) in [
            (two_nu, "two nu"),
            (moved(ElementKind::Quad8), "moved Q8"),
            (moved(ElementKind::Quad16), "moved Q16"),
        ] {
            let s = analyze(&mesh, &SectionOptions::default()).unwrap();
            assert!(
                inplane_factored(&s),
                "{what}: the quadratic fields were used"
            );
            let mats = s.matrices.arc().clone();
            let reference = SaddleSystem::factor(&mats).unwrap();
            assert_eq!(rel(&s.system.zr, &reference.zr), 0.0, "{what}");
        }
    }

    /// A deferred block is factored by the first later solve that loads it, with the factored
    /// system's answer (a classical solve for loads on every dof).
    #[test]
    fn a_later_solve_factors_the_deferred_block() {
        let s = analyze(
            &rect(ElementKind::Quad8, steel(0.3, 2.1e11), 6, 3),
            &SectionOptions::default(),
        )
        .unwrap();
        assert!(!inplane_factored(&s));
        let n = s.system.n;
        let load = Mat::<f64>::from_fn(n, 2, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let reference = SaddleSystem::factor(&s.matrices.arc().clone()).unwrap();
        let (got, want) = (s.solve_classical(&load), reference.solve_classical(&load));
        assert!(inplane_factored(&s));
        assert!(rel(&got, &want) < 1e-12);
    }

    /// Elements joined at a single node are a mechanism in the plane: the gate leaves the block to the
    /// factorization (whatever that makes of it, as before this path existed), so that no deferred
    /// factorization can meet it later.
    #[test]
    fn a_hinge_is_left_to_the_factorization() {
        // two unit Q8 squares, the second's first corner the first's third
        let square = |x: f64, y: f64| {
            [
                [x, y],
                [x + 1.0, y],
                [x + 1.0, y + 1.0],
                [x, y + 1.0],
                [x + 0.5, y],
                [x + 1.0, y + 0.5],
                [x + 0.5, y + 1.0],
                [x, y + 0.5],
            ]
        };
        let mut nodes: Vec<[f64; 2]> = square(0.0, 0.0).to_vec();
        nodes.extend_from_slice(&square(1.0, 1.0)[1..]);
        let element = |nodes: Vec<usize>| shared::mesh::Element {
            nodes,
            material: "m".into(),
            theta1_deg: 0.0,
            theta3_deg: 0.0,
        };
        let mesh = Mesh {
            nodes,
            elements: vec![
                element((0..8).collect()),
                element(vec![2, 8, 9, 10, 11, 12, 13, 14]),
            ],
            materials: [("m".to_string(), steel(0.3, 2.1e11))].into(),
            initial_curvature: None,
        };
        let valid = crate::validate::validate(&mesh).unwrap();
        let d = crate::model::element_stiffness(&mesh, &valid);
        assert!(super::may_hold(&mesh, &valid.kinds, &d).is_none());
        // the same squares side by side, sharing an edge, pass the gate
        let mut side = square(0.0, 0.0).to_vec();
        side.extend_from_slice(&[[2.0, 0.0], [2.0, 1.0], [1.5, 0.0], [2.0, 0.5], [1.5, 1.0]]);
        let joined = Mesh {
            nodes: side,
            elements: vec![
                element((0..8).collect()),
                element(vec![1, 8, 9, 2, 10, 11, 12, 5]),
            ],
            ..mesh
        };
        let valid = crate::validate::validate(&joined).unwrap();
        let d = crate::model::element_stiffness(&joined, &valid);
        assert!(super::may_hold(&joined, &valid.kinds, &d).is_some());
    }
}

//! A node's inertial force written in a frame that turns steadily about a fixed axis
//! (docs/theory/linearization.md §2): the inertia rows of the linearized equations of motion and the
//! centrifugal load of a steadily rotating state.
//!
//! The node's configuration is given as the increment `q = [Δx, r]` from its stored state (the unknowns
//! of the static problem: `x = x₀ + Δx`, `Q = cay(r) Q₀`), its velocity and acceleration relative to the
//! turning frame as `q̇`, `q̈` (`ṙ`: the relative spatial angular velocity to first order, since
//! `H(0) = I`). At the instant written (`t = 0`) the turning frame coincides with the inertial one, so the
//! force is in global components and pairs with the rows of the static residual.
use super::inertia::{gyro, mass_mul};
use crate::math::rotation::cay;
use crate::math::{V3, V6};
use crate::state::Node;

/// A steady rotation of the whole frame: angular velocity `omega` (rad/s, global) about the axis through
/// `point` (m, global). `omega = 0` is the inertial frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rotation {
    pub omega: V3,
    pub point: V3,
}

fn v(a: &[f64], o: usize) -> V3 {
    V3::new(a[o], a[o + 1], a[o + 2])
}

/// The inertial force `[Q (M ν̇ − g(ν))]` (spatial force and moment, the sign of an internal force: the
/// equation of motion is `f_in + R_static = 0`) of `node` at the relative state `(q, q̇, q̈)` in the frame
/// turning with `rot`. The relative terms enter exactly up to first order in `q̇` and `q̈`, which is all
/// the linearization and the steady state (`q̇ = q̈ = 0`) use.
pub(crate) fn inertial_force(
    node: &Node,
    rot: &Rotation,
    q: &[f64; 6],
    qd: &[f64; 6],
    qdd: &[f64; 6],
) -> [f64; 6] {
    let w = rot.omega;
    let qq = cay(&v(q, 3)) * node.q;
    let arm = node.x + v(q, 0) - rot.point;
    let (vr, wr) = (v(qd, 0), v(qd, 3));
    let xd = w.cross(&arm) + vr;
    let om = w + wr;
    let xdd = w.cross(&w.cross(&arm)) + w.cross(&vr) * 2.0 + v(qdd, 0);
    let omd = w.cross(&wr) + v(qdd, 3);
    let qt = qq.transpose();
    let vs = qt * xd;
    let ws = qt * om;
    let vds = qt * xdd - ws.cross(&vs);
    let wds = qt * omd;
    let nu = [vs.x, vs.y, vs.z, ws.x, ws.y, ws.z];
    let nud = [vds.x, vds.y, vds.z, wds.x, wds.y, wds.z];
    let p = mass_mul(&node.mass, &nud);
    let g = gyro(&node.mass, &nu);
    let fm = V6::from_fn(|k, _| p[k] - g[k]);
    let fx = qq * fm.fixed_rows::<3>(0);
    let fr = qq * fm.fixed_rows::<3>(3);
    [fx.x, fx.y, fx.z, fr.x, fr.y, fr.z]
}

/// Step of the central differences of [`inertial_force`]. The force is linear in `Δx` and `q̈` and
/// quadratic in `q̇`, where central differences are exact to rounding; in `r` (through the Cayley map)
/// their error is `O(h²)` ≈ 1e-9 relative.
const H: f64 = 1e-4;

/// The 6x6 derivative blocks of [`inertial_force`] at the relative state `(q, 0, 0)`: `(∂f/∂q, ∂f/∂q̇,
/// ∂f/∂q̈)` (row-major `[row][column]`), and the force itself.
pub(crate) type Block = [[f64; 6]; 6];

/// See [`Block`]: returns `(f, K_c, G, M)`.
pub(crate) fn inertial_blocks(
    node: &Node,
    rot: &Rotation,
    q: &[f64; 6],
) -> ([f64; 6], Block, Block, Block) {
    inertial_blocks_moving(node, rot, q, &[0.0; 6])
}

/// [`inertial_blocks`] about the relative state `(q, q̇₀, 0)`: a node moving relative to the turning
/// frame with `q̇₀ = [ẋ_r, ω_r]` (global; the relative angular velocity, which equals `ṙ` at `r = 0`).
/// The derivatives with respect to `q` and `q̇` are taken at that velocity, so `K_c` and `G` carry the
/// terms of the relative motion (the gyroscopic force of a node's own spin included). A rotation
/// increment `δθ` of a triad that turns at `ω_r` changes its angular velocity by `δθ × ω_r` (from
/// `(exp(δθ~) Q)˙ (exp(δθ~) Q)ᵀ`), which the `r` columns of `K_c` hold as well.
pub(crate) fn inertial_blocks_moving(
    node: &Node,
    rot: &Rotation,
    q: &[f64; 6],
    qd: &[f64; 6],
) -> ([f64; 6], Block, Block, Block) {
    let z = [0.0; 6];
    let f0 = inertial_force(node, rot, q, qd, &z);
    let mut kc = [[0.0; 6]; 6];
    let mut g = [[0.0; 6]; 6];
    let mut m = [[0.0; 6]; 6];
    for c in 0..6 {
        let mut e = [0.0; 6];
        e[c] = H;
        let mut qp = *q;
        let mut qm = *q;
        qp[c] += H;
        qm[c] -= H;
        let neg: [f64; 6] = std::array::from_fn(|k| -e[k]);
        let (mut qdp, mut qdm) = (*qd, *qd);
        qdp[c] += H;
        qdm[c] -= H;
        let (mut qd_rp, mut qd_rm) = (*qd, *qd);
        if c >= 3 {
            let turn = V3::from_fn(|k, _| e[k + 3]).cross(&v(qd, 3));
            for k in 0..3 {
                qd_rp[3 + k] += turn[k];
                qd_rm[3 + k] -= turn[k];
            }
        }
        let dk = (
            inertial_force(node, rot, &qp, &qd_rp, &z),
            inertial_force(node, rot, &qm, &qd_rm, &z),
        );
        let dg = (
            inertial_force(node, rot, q, &qdp, &z),
            inertial_force(node, rot, q, &qdm, &z),
        );
        let dm = (
            inertial_force(node, rot, q, qd, &e),
            inertial_force(node, rot, q, qd, &neg),
        );
        for r in 0..6 {
            kc[r][c] = (dk.0[r] - dk.1[r]) / (2.0 * H);
            g[r][c] = (dg.0[r] - dg.1[r]) / (2.0 * H);
            m[r][c] = (dm.0[r] - dm.1[r]) / (2.0 * H);
        }
    }
    (f0, kc, g, m)
}

#[cfg(test)]
mod tests {
    //! The blocks against the closed forms of a point mass and of a rigid rotor (Goldstein's rotating-frame
    //! forms: `m Ω~Ω~` centrifugal stiffness, `2m Ω~` Coriolis).
    use super::*;
    use crate::math::rotation::skew;
    use crate::math::{M3, M6};

    fn node(mass: M6, x: V3) -> Node {
        Node {
            name: "n".into(),
            x,
            q: M3::identity(),
            nu: V6::zeros(),
            acc: V6::zeros(),
            mass,
        }
    }

    #[test]
    fn point_mass_in_a_turning_frame() {
        let m = 2.5;
        let mut mm = M6::zeros();
        for k in 0..3 {
            mm[(k, k)] = m;
        }
        let x = V3::new(1.2, -0.3, 0.4);
        let rot = Rotation {
            omega: V3::new(0.0, 0.0, 3.0),
            point: V3::new(0.1, 0.0, 0.0),
        };
        let (f0, kc, g, mb) = inertial_blocks(&node(mm, x), &rot, &[0.0; 6]);
        let w = skew(&rot.omega);
        let cf = w * w * (x - rot.point) * m;
        let kref = w * w * m;
        let gref = w * (2.0 * m);
        for r in 0..3 {
            assert!((f0[r] - cf[r]).abs() < 1e-12, "{f0:?}");
            for c in 0..3 {
                assert!((kc[r][c] - kref[(r, c)]).abs() < 1e-9);
                assert!((g[r][c] - gref[(r, c)]).abs() < 1e-9);
                let id = if r == c { m } else { 0.0 };
                assert!((mb[r][c] - id).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn rotor_about_its_axis() {
        // A symmetric rotor spinning about its axis: no steady moment, gyroscopic block Ω(J_a − 2J_t)...
        // checked here against the general closed form G = −(J Ω)~ + J Ω~ + Ω~ J, K = Ω~(J Ω~ − (J Ω)~)
        // (docs/theory/linearization.md §2).
        let mut mm = M6::zeros();
        let j = M3::new(0.3, 0.0, 0.0, 0.0, 0.5, 0.02, 0.0, 0.02, 0.7);
        mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
        for k in 0..3 {
            mm[(k, k)] = 1.0;
        }
        let om = V3::new(0.4, -1.0, 2.0);
        let rot = Rotation {
            omega: om,
            point: V3::zeros(),
        };
        let (_, kc, g, _) = inertial_blocks(&node(mm, V3::zeros()), &rot, &[0.0; 6]);
        let w = skew(&om);
        let jw = skew(&(j * om));
        let gref = -jw + j * w + w * j;
        let kref = w * (j * w - jw);
        for r in 0..3 {
            for c in 0..3 {
                assert!((g[3 + r][3 + c] - gref[(r, c)]).abs() < 1e-8, "G {r}{c}");
                assert!((kc[3 + r][3 + c] - kref[(r, c)]).abs() < 1e-7, "K {r}{c}");
            }
        }
    }

    /// A rigid body spinning at `ω₀` in the inertial frame, as a relative velocity: Euler's equations
    /// `J ω̇ + ω × J ω` linearized about the spin give `G = ω₀~ J − (J ω₀)~` and, the spin turning with a
    /// rotation increment (`δω = δθ × ω₀`), `K = ((J ω₀) × ω₀)~`, zero about a principal axis.
    #[test]
    fn a_spinning_rigid_body_as_a_relative_velocity() {
        let j = M3::new(3.0, 0.2, -0.1, 0.2, 2.0, 0.3, -0.1, 0.3, 1.5);
        let mut mm = M6::zeros();
        mm.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(M3::identity() * 4.0));
        mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
        let w0 = V3::new(0.3, -1.1, 2.0);
        let qd = [0.0, 0.0, 0.0, w0.x, w0.y, w0.z];
        let (_, kc, g, _) =
            inertial_blocks_moving(&node(mm, V3::zeros()), &Rotation::default(), &[0.0; 6], &qd);
        let g_ref = skew(&w0) * j - skew(&(j * w0));
        let k_ref = skew(&(j * w0).cross(&w0));
        for r in 0..3 {
            for c in 0..3 {
                assert!((g[3 + r][3 + c] - g_ref[(r, c)]).abs() < 1e-8, "G {r}{c}");
                assert!((kc[3 + r][3 + c] - k_ref[(r, c)]).abs() < 1e-7, "K {r}{c}");
            }
        }
    }
}

//! What the user gives the builder (nodes, beam geometry and sections, joints, loads) and what the
//! model reports back (beam handles, sectional states, energies). Conventions: see the `model` module.
use std::sync::Arc;

use vamflex_law::ConstitutiveLaw;

use super::ids::{BeamId, NodeId};
use crate::math::{M3, M6, V3, V6};

/// A free node (rigid mass point or attachment point), not part of a beam.
#[derive(Debug, Clone)]
pub struct NodeSpec {
    pub name: String,
    pub position: V3,
    /// Rotation matrix, columns = body axes in the inertial frame.
    pub triad: M3,
    /// Lumped 6x6 material mass pairing `[v*; w*]` (kg, kg·m, kg·m²). May be zero for a massless
    /// attachment point only if the node is fully constrained or carries stiffness.
    pub mass: M6,
}

/// Reference (stress-free) geometry of a beam. The section triad at arclength s has e1 = tangent.
#[derive(Clone)]
pub enum BeamGeometry {
    /// Straight beam from `start` to `end`; `e2` is a hint for section axis 2 (made orthogonal to the
    /// axis; must not be parallel to it).
    Straight { start: V3, end: V3, e2: V3 },
    /// Circular arc starting at `start` with unit tangent `tangent`, bending toward `toward_center`
    /// (orthogonalized against the tangent), radius `radius`, subtended angle `angle` (rad). Section
    /// axes at the start: e1 = tangent, e2 = toward the centre, e3 = e1 x e2.
    CircularArc {
        start: V3,
        tangent: V3,
        toward_center: V3,
        radius: f64,
        angle: f64,
    },
    /// General curve by arclength s in [0, length]: returns (position, triad with e1 = tangent). Use for
    /// pretwisted or arbitrarily curved beams; the reference strains are those of the interpolated
    /// reference configuration, so the beam is stress free there.
    Curve {
        length: f64,
        frame: Arc<dyn Fn(f64) -> (V3, M3) + Send + Sync>,
    },
}

impl std::fmt::Debug for BeamGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BeamGeometry::Straight { start, end, .. } => {
                write!(f, "Straight({start:?} -> {end:?})")
            }
            BeamGeometry::CircularArc { radius, angle, .. } => {
                write!(f, "CircularArc(R={radius}, angle={angle})")
            }
            BeamGeometry::Curve { length, .. } => write!(f, "Curve(length={length})"),
        }
    }
}

/// Lagrange element order. Reduced Gauss integration with (nodes − 1) points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementOrder {
    /// 2 nodes, 1 Gauss point (the prototype element of docs/benchmark-problems.md §3).
    Linear,
    /// 3 nodes, 2 Gauss points.
    Quadratic,
    /// 4 nodes, 3 Gauss points.
    Cubic,
}

impl ElementOrder {
    pub fn nodes_per_element(self) -> usize {
        match self {
            ElementOrder::Linear => 2,
            ElementOrder::Quadratic => 3,
            ElementOrder::Cubic => 4,
        }
    }
}

/// A beam made of `n_elements` equal-length elements along its reference curve.
#[derive(Clone)]
pub struct BeamSpec {
    pub name: String,
    pub geometry: BeamGeometry,
    pub n_elements: usize,
    pub order: ElementOrder,
    /// Sectional law (strains and forces in section axes, see module docs).
    pub law: Arc<dyn ConstitutiveLaw>,
    /// 6x6 sectional mass per unit length pairing `[v*; w*]` (kg/m, kg, kg·m).
    pub mass: M6,
}

/// What [`Model::add_beam`](super::Model::add_beam) returns.
#[derive(Debug, Clone)]
pub struct BeamHandle {
    pub id: BeamId,
    /// All nodes along the beam, ordered by arclength (end nodes are shared between elements).
    pub nodes: Vec<NodeId>,
    /// Reference arclength of each node (m).
    pub node_s: Vec<f64>,
    pub start: NodeId,
    pub end: NodeId,
    pub length: f64,
}

/// Joint types (docs/theory/beams-and-joints.md §4; seed eqs. (13)–(17)).
// The 6x6 of `Flexible` makes the enum large; it is built once per joint, so boxing buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
pub enum JointKind {
    /// `b` fixed rigidly to the ground (a must be None) or to node `a` (coincident points): 3 position
    /// + 3 rotation constraints.
    Clamp,
    /// Revolute about `axis` (global, reference configuration): 3 position + 2 orientation constraints.
    Revolute { axis: V3 },
    /// Revolute with prescribed relative rotation φ(t) (rad): the revolute constraints plus
    /// `g11 sin φ + g12 cos φ = 0` (docs/theory/beams-and-joints.md §4). The driver work is reported in the energies.
    DrivenRevolute {
        axis: V3,
        phi: Arc<dyn Fn(f64) -> f64 + Send + Sync>,
    },
    /// Coincident points: 3 position constraints.
    Spherical,
    /// Rigid connection of `b` to `a` (points may be apart: the offset is frozen in a's body frame).
    Rigid,
    /// Flexible joint (seed eqs. (13)–(14)): 6x6 stiffness (symmetric positive semi-definite) on
    /// `[relative displacement; relative rotation]` of b with respect to a, in the joint frame (a's body
    /// frame, rotated with the mean rotation of a and b; see elements/joints/flexible.rs). The points
    /// need not coincide: the initial offset is stress free. Its energy is part of `Energies::strain`;
    /// its load is `Model::flexible_joint_force`.
    Flexible { k6: M6 },
    /// Prismatic: the joint points stay on a's joint axis e3 (2 translation rows) and the relative
    /// rotation is locked (3 rows): one relative translation `s` along `axis` is free (a spring-damper
    /// on it: `Model::set_joint_spring`).
    Prismatic { axis: V3 },
    /// Prismatic with the prescribed slide `s(t)` (m) of b along a's axis: the prismatic rows plus
    /// `e_a3·(p_a − p_b) + s(t) = 0`; its work is in `Energies::driver_work`.
    DrivenPrismatic {
        axis: V3,
        s: Arc<dyn Fn(f64) -> f64 + Send + Sync>,
    },
    /// Cylindrical: 2 translation rows normal to a's axis e3 and `e_a3 ∥ e_b3` (2 rows): slide along
    /// and rotation about the axis are free.
    Cylindrical { axis: V3 },
    /// Universal (Cardan): coincident points and `e_a1·e_b2 = 0`, the two pins of the cross (e1 of a's
    /// joint frame, e2 of b's) staying perpendicular; e3 of each frame is its shaft.
    Universal { axis: V3 },
    /// Planar: the gap along a's axis e3 stays zero and `e_a3 ∥ e_b3`: b moves in the plane normal to
    /// the axis and turns about it.
    Planar { axis: V3 },
}

/// A linear spring-damper on the free coordinate of a revolute (the angle φ, rad) or prismatic (the
/// slide s, m) joint, unstretched at the reference: force (moment) `stiffness·q + damping·q̇`. Its
/// energy is part of `Energies::strain`, its damper's work is `Energies::damper_work`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringDamper {
    /// Stiffness (N/m, or N·m/rad on an angle), ≥ 0.
    pub stiffness: f64,
    /// Damping coefficient (N·s/m, or N·m·s/rad), ≥ 0.
    pub damping: f64,
}

/// Where a joint sits on one side and how its frame is turned there (a rigid arm). Default: the node
/// itself, with the frame given by the joint's axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointFrame {
    /// Offset of the joint point from the node, in the node's body frame at the reference (m). On the
    /// ground side it must be zero (the ground point is the other side's joint point).
    pub offset: V3,
    /// Columns: the joint frame's axes e1, e2, e3 in the node's body frame (ground: global frame).
    /// Orthonormal and right-handed (to 1e-9). When given it replaces `axis` on this side; a side
    /// without one takes the global joint frame of the other side (or the one built from `axis`).
    pub orientation: Option<M3>,
}

impl std::fmt::Debug for JointKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            JointKind::Clamp => "Clamp",
            JointKind::Revolute { .. } => "Revolute",
            JointKind::DrivenRevolute { .. } => "DrivenRevolute",
            JointKind::Spherical => "Spherical",
            JointKind::Rigid => "Rigid",
            JointKind::Flexible { .. } => "Flexible",
            JointKind::Prismatic { .. } => "Prismatic",
            JointKind::DrivenPrismatic { .. } => "DrivenPrismatic",
            JointKind::Cylindrical { .. } => "Cylindrical",
            JointKind::Universal { .. } => "Universal",
            JointKind::Planar { .. } => "Planar",
        };
        f.write_str(s)
    }
}

/// A joint between side `a` (a node, or the ground when None) and node `b`.
#[derive(Clone, Debug)]
pub struct JointSpec {
    pub name: String,
    pub kind: JointKind,
    pub a: Option<NodeId>,
    pub b: NodeId,
}

/// A point load on a node. Dead force and moment are global; the follower force and moment are in the
/// node's body axes (they turn with the node). All are multiplied by `scale(t)` (default 1); in statics
/// by the load factor instead.
#[derive(Clone)]
pub struct LoadSpec {
    pub node: NodeId,
    pub force: V3,
    pub moment: V3,
    pub follower_moment: V3,
    /// Follower force (N, node body axes); `V3::zeros()` for none.
    pub follower_force: V3,
    pub scale: Option<Arc<dyn Fn(f64) -> f64 + Send + Sync>>,
}

impl std::fmt::Debug for LoadSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "LoadSpec(node {:?}, F {:?}, M {:?}, Mf {:?}, Ff {:?})",
            self.node, self.force, self.moment, self.follower_moment, self.follower_force
        )
    }
}

/// Sectional state at a Gauss point (or interpolated to a station) of a beam.
#[derive(Debug, Clone, Copy)]
pub struct SectionState {
    /// Reference arclength (m).
    pub s: f64,
    /// Strains `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` relative to the reference configuration.
    pub strain: V6,
    /// Sectional forces `[F1, F2, F3, M1, M2, M3]` in section axes = law.forces(strain).
    pub force: V6,
}

/// Energies of the current state (J).
#[derive(Debug, Clone, Copy, Default)]
pub struct Energies {
    pub kinetic: f64,
    pub strain: f64,
    /// Potential of gravity, `−Σ m g·x`.
    pub gravity: f64,
    /// Work done by the driven joints since t = 0 (docs/theory/beams-and-joints.md §4: E_f − E_i = λ·E_t).
    pub driver_work: f64,
    /// Work of the joint dampers since t = 0 (≤ 0; `−Σ c (Δs)²/Δt`, exact for the schemes).
    pub damper_work: f64,
    /// Work of the point and line loads (dead and follower) since t = 0, in the pairing of the
    /// scheme's energy identity (`E − E₀ = W_ext + W_driver (+ W_damper)` to the Newton tolerance under
    /// EPS, `≤` under EDS).
    pub external_work: f64,
}

impl Energies {
    /// Mechanical energy `T + V_strain + V_gravity`.
    pub fn total(&self) -> f64 {
        self.kinetic + self.strain + self.gravity
    }
}

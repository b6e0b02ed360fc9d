//! Public API of the numerical core: build a [`Model`] of beams, nodes, joints and loads, then run
//! [`simulate`] (EPS or EDS time integration, `../shared/docs/dynamics-schemes.md` §5–§8) or
//! [`solve_static`] (load stepping).
//!
//! Conventions (carried by every type below):
//! - SI units; all vectors given to the builder are in the inertial (global) frame unless named
//!   `*_material`.
//! - A node carries a position `x` and a triad `Q` (3x3 rotation matrix whose columns are the section /
//!   body axes e1, e2, e3 in the inertial frame; for beam nodes e1 is the beam tangent).
//! - Velocities are stored in material form `nu = [v*; w*]`, `v* = Qᵀ ẋ`, `w* = axial(Qᵀ Q̇)`;
//!   accessors return inertial (global) vectors.
//! - 6x6 sectional matrices: strains `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, forces `[F1, F2, F3, M1, M2,
//!   M3]` in section axes (the `vamflex_law::ConstitutiveLaw` contract). The sectional mass per unit length is
//!   the 6x6 matrix pairing `[v*; w*]` of the reference line (kinetic energy ½ nuᵀ M nu per unit length),
//!   so a mass-centre offset appears as the off-diagonal blocks `m η̃ᵀ`, `m η̃`.
//! - Joint relative rotation φ: rotation of node `b` relative to side `a` (or ground) about the joint
//!   axis, right-handed, zero in the reference configuration.
//!
//! What the observer can read after every accepted step (`StepView::model`): `position`, `triad`,
//! `velocity`, `angular_velocity` of any node; `beam_sections` (Gauss points) and `section_at`
//! (strains/forces interpolated from the element's Gauss points, e.g. `s = 0` for a root force);
//! `joint_rotation` (unwrapped φ of revolute-type joints), `joint_multipliers` (physical multipliers
//! in row order: 3 position rows = force in N, then orientation/drive rows in N·m), and
//! `flexible_joint_force`; `energies()` (kinetic, strain, gravity, driver work), `linear_momentum`,
//! `angular_momentum`, `constraint_violation`. `StepView` also carries t, Δt, Newton iterations and
//! the rejected attempts before the step.
//!
//! Solver settings that matter: `Integrator::newton_tol` bounds the estimated error of the Newton
//! iterate on the increments (translations relative to the model size, rotations in rad); energy and
//! momentum statements hold to that level (velocity errors scale as 2·tol/Δt). The first step under
//! step control is accepted with `dt0` (no error history yet), so choose `dt0` small.
//!
//! Typical use:
//! ```ignore
//! let mut m = Model::new();
//! let bar = m.add_beam(BeamSpec { name: "bar1".into(), geometry: BeamGeometry::Straight {
//!     start: v(0.,0.,0.), end: v(0.,0.12,0.), e2: v(-1.,0.,0.) }, n_elements: 2,
//!     order: ElementOrder::Quadratic, law, mass })?;
//! let a = m.add_joint(JointSpec { name: "A".into(), kind: JointKind::DrivenRevolute {
//!     axis: v(0.,0.,1.), phi: Arc::new(|t| 20.0 * t) }, a: None, b: bar.start })?;
//! let stats = simulate(&mut m, &Integrator::eds(0.5, 1e-4).with_tolerance(1e-6), &mut |view| {
//!     let z = view.model.position(bar.end).z; Ok(()) })?;
//! ```
use std::sync::Arc;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use vamflex_law::ConstitutiveLaw;

pub use crate::statics::{solve_static, StaticOptions, StaticReport};
pub use crate::step_control::{simulate, Integrator, NewtonFailure, Scheme, SimStats};

pub type V3 = Vector3<f64>;
pub type M3 = Matrix3<f64>;
pub type M6 = Matrix6<f64>;
pub type V6 = Vector6<f64>;

/// Errors of model building and solving. `item` names the offending beam / node / joint / field.
#[derive(Debug, thiserror::Error)]
pub enum DynError {
    #[error("{item}: {why}")]
    InvalidInput { item: String, why: String },
    #[error("Newton did not converge at t = {t}: {why}")]
    NewtonFailed { t: f64, why: String },
    #[error("step size collapsed to {dt:e} s at t = {t}")]
    StepCollapse { t: f64, dt: f64 },
    #[error("observer stopped the run: {0}")]
    Observer(String),
}

impl DynError {
    pub(crate) fn input(item: impl Into<String>, why: impl Into<String>) -> Self {
        DynError::InvalidInput {
            item: item.into(),
            why: why.into(),
        }
    }
}

/// Handle of a node (index into the model's node list).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NodeId(pub usize);
/// Handle of a beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BeamId(pub usize);
/// Handle of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct JointId(pub usize);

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
    /// 2 nodes, 1 Gauss point (the prototype element of dynamics-schemes.md §9).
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

/// What [`Model::add_beam`] returns.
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

/// Joint types (dynamics-schemes.md §4; seed eqs. (13)–(17)).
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
    /// `g11 sin φ + g12 cos φ = 0` (schemes §4). The driver work is reported in the energies.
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
    /// frame, rotated with the mean rotation of a and b; see joint/flexible_joint.rs). The points need
    /// not coincide: the initial offset is stress free. Its energy is part of `Energies::strain`; its
    /// load is `Model::flexible_joint_force`.
    Flexible { k6: M6 },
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

/// A point load on a node. Dead force and moment are global; the follower moment is in the node's
/// body axes. All are multiplied by `scale(t)` (default 1); in statics by the load factor instead.
#[derive(Clone)]
pub struct LoadSpec {
    pub node: NodeId,
    pub force: V3,
    pub moment: V3,
    pub follower_moment: V3,
    pub scale: Option<Arc<dyn Fn(f64) -> f64 + Send + Sync>>,
}

impl std::fmt::Debug for LoadSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "LoadSpec(node {:?}, F {:?}, M {:?}, Mf {:?})",
            self.node, self.force, self.moment, self.follower_moment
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
    /// Work done by the driven joints since t = 0 (schemes §4: E_f − E_i = λ·E_t).
    pub driver_work: f64,
    /// Work of external loads since t = 0, approximated by the trapezoid rule (not energy consistent
    /// for follower loads).
    pub external_work: f64,
}

impl Energies {
    /// Mechanical energy `T + V_strain + V_gravity`.
    pub fn total(&self) -> f64 {
        self.kinetic + self.strain + self.gravity
    }
}

/// One node's state (internal).
#[derive(Debug, Clone)]
pub(crate) struct Node {
    pub name: String,
    pub x: V3,
    pub q: M3,
    /// Material velocities `[v*; w*]`.
    pub nu: V6,
    /// Mean spatial acceleration `[a; α]` of the last step (predictor only).
    pub acc: V6,
    pub mass: M6,
}

/// One beam (internal): its law, elements and nodes.
#[derive(Clone)]
pub(crate) struct Beam {
    pub name: String,
    pub law: Arc<dyn ConstitutiveLaw>,
    pub elements: Vec<usize>,
    pub length: f64,
}

/// The multibody model and its current state (time, configuration, velocities, multipliers).
#[derive(Clone, Default)]
pub struct Model {
    pub(crate) nodes: Vec<Node>,
    pub(crate) beams: Vec<Beam>,
    pub(crate) elements: Vec<crate::beam_element::Element>,
    pub(crate) joints: Vec<crate::joint::Joint>,
    pub(crate) loads: Vec<LoadSpec>,
    pub(crate) gravity: V3,
    pub(crate) t: f64,
    pub(crate) driver_work: f64,
    pub(crate) external_work: f64,
    /// Time at which time-dependent laws are evaluated (see [`LawClock`]), if any law needs it.
    pub(crate) law_clock: Option<Arc<LawClock>>,
}

/// The evaluation time of time-dependent sectional laws (coupling mode `outer`: a law frozen per point and
/// time). While the assembly evaluates the element forces of a step `t_i → t_f` it is the mid-step time
/// `(t_i + t_f)/2` (the EPS stress and the EDS j→f stress are AVF averages over the step: a law interpolated
/// linearly in time pairs with them to second order), except inside the EDS i→j "end" stress, whose state j
/// lies at `t_i` (dynamics-schemes.md §6.2): there it reads `t_i` ([`in_jump_stage`]); reading the mid time
/// there made the frozen law first-order wrong by `½ (S(t_f) − S(t_i)) e_j` and put the outer iteration's
/// fixed point 5e-4 away from the `inline` solution on the four-bar. When the converged state is recorded
/// it is `t_f`.
#[derive(Debug, Default)]
pub struct LawClock {
    main: std::sync::atomic::AtomicU64,
    jump: std::sync::atomic::AtomicU64,
}

thread_local! {
    static JUMP_STAGE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with the law clock reading the jump time (`on`: the EDS i→j "end" stress; see [`LawClock`]).
pub(crate) fn in_jump_stage<R>(on: bool, f: impl FnOnce() -> R) -> R {
    if !on {
        return f();
    }
    let prev = JUMP_STAGE.with(|c| c.replace(true));
    let r = f();
    JUMP_STAGE.with(|c| c.set(prev));
    r
}

impl LawClock {
    pub fn get(&self) -> f64 {
        let a = if JUMP_STAGE.with(|c| c.get()) {
            &self.jump
        } else {
            &self.main
        };
        f64::from_bits(a.load(std::sync::atomic::Ordering::Relaxed))
    }
    /// One time for every stage.
    pub fn set(&self, t: f64) {
        self.set_step(t, t);
    }
    /// The EDS jump-stage time `t_jump` and the time of every other stage `t_main`.
    pub fn set_step(&self, t_jump: f64, t_main: f64) {
        use std::sync::atomic::Ordering::Relaxed;
        self.main.store(t_main.to_bits(), Relaxed);
        self.jump.store(t_jump.to_bits(), Relaxed);
    }
}

fn finite3(v: &V3) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Model {
    pub fn new() -> Self {
        Self::default()
    }

    /// Uniform gravity acceleration (m/s², global), e.g. `(0, -9.81, 0)`.
    pub fn set_gravity(&mut self, g: V3) -> Result<(), DynError> {
        if !finite3(&g) {
            return Err(DynError::input("gravity", "not finite"));
        }
        self.gravity = g;
        Ok(())
    }

    /// Adds a free node. Errors on non-finite data, a non-orthonormal triad or a mass matrix that is not
    /// symmetric positive semi-definite.
    pub fn add_node(&mut self, spec: NodeSpec) -> Result<NodeId, DynError> {
        let item = format!("node '{}'", spec.name);
        if !finite3(&spec.position) || spec.triad.iter().any(|x| !x.is_finite()) {
            return Err(DynError::input(item, "position or triad not finite"));
        }
        if (spec.triad.transpose() * spec.triad - M3::identity()).norm() > 1e-9
            || spec.triad.determinant() < 0.0
        {
            return Err(DynError::input(item, "triad is not a rotation matrix"));
        }
        check_mass(&spec.mass, &item)?;
        self.nodes.push(Node {
            name: spec.name,
            x: spec.position,
            q: spec.triad,
            nu: V6::zeros(),
            acc: V6::zeros(),
            mass: spec.mass,
        });
        Ok(NodeId(self.nodes.len() - 1))
    }

    /// Adds a beam with its own nodes; see [`BeamSpec`]. Errors name the beam and the field.
    pub fn add_beam(&mut self, spec: BeamSpec) -> Result<BeamHandle, DynError> {
        crate::beam_element::add_beam(self, spec)
    }

    /// Adds a joint; the two points must coincide (within 1e-9 of the model size) except for `Rigid`.
    pub fn add_joint(&mut self, spec: JointSpec) -> Result<JointId, DynError> {
        crate::joint::add_joint(self, spec)
    }

    /// Adds a point load.
    pub fn add_load(&mut self, load: LoadSpec) -> Result<(), DynError> {
        let item = format!("load on node {}", load.node.0);
        if load.node.0 >= self.nodes.len() {
            return Err(DynError::input(item, "unknown node"));
        }
        if !finite3(&load.force) || !finite3(&load.moment) || !finite3(&load.follower_moment) {
            return Err(DynError::input(item, "not finite"));
        }
        self.loads.push(load);
        Ok(())
    }

    /// Sets the velocity of one node: `v` (m/s) and `w` (rad/s) in the inertial frame.
    pub fn set_velocity(&mut self, node: NodeId, v: V3, w: V3) -> Result<(), DynError> {
        let n = self
            .nodes
            .get_mut(node.0)
            .ok_or_else(|| DynError::input(format!("node {}", node.0), "unknown node"))?;
        if !finite3(&v) || !finite3(&w) {
            return Err(DynError::input(
                format!("node '{}'", n.name),
                "velocity not finite",
            ));
        }
        let vm = n.q.transpose() * v;
        let wm = n.q.transpose() * w;
        n.nu = V6::new(vm.x, vm.y, vm.z, wm.x, wm.y, wm.z);
        Ok(())
    }

    /// Rigid-body velocity field on the given nodes (all nodes if empty):
    /// `v = v0 + ω × (x − origin)`, angular velocity `ω` (global).
    pub fn set_rigid_velocity(
        &mut self,
        nodes: &[NodeId],
        origin: V3,
        v0: V3,
        omega: V3,
    ) -> Result<(), DynError> {
        let ids: Vec<NodeId> = if nodes.is_empty() {
            (0..self.nodes.len()).map(NodeId).collect()
        } else {
            nodes.to_vec()
        };
        for id in ids {
            let x = self
                .nodes
                .get(id.0)
                .ok_or_else(|| DynError::input(format!("node {}", id.0), "unknown node"))?
                .x;
            self.set_velocity(id, v0 + omega.cross(&(x - origin)), omega)?;
        }
        Ok(())
    }

    /// Installs the clock that time-dependent laws read (see [`LawClock`]).
    pub fn set_law_clock(&mut self, clock: Option<Arc<LawClock>>) {
        self.law_clock = clock;
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }
    /// Current position of a node (global, m). Panics only on a handle from another model.
    pub fn position(&self, n: NodeId) -> V3 {
        self.nodes[n.0].x
    }
    /// Current triad (columns = body axes, global).
    pub fn triad(&self, n: NodeId) -> M3 {
        self.nodes[n.0].q
    }
    /// Velocity (global, m/s).
    pub fn velocity(&self, n: NodeId) -> V3 {
        let nd = &self.nodes[n.0];
        nd.q * nd.nu.fixed_rows::<3>(0)
    }
    /// Angular velocity (global, rad/s).
    pub fn angular_velocity(&self, n: NodeId) -> V3 {
        let nd = &self.nodes[n.0];
        nd.q * nd.nu.fixed_rows::<3>(3)
    }
    /// Name of a node.
    pub fn node_name(&self, n: NodeId) -> &str {
        &self.nodes[n.0].name
    }
    /// Total linear momentum (global) of the lumped masses.
    pub fn linear_momentum(&self) -> V3 {
        self.nodes
            .iter()
            .map(|n| n.q * (n.mass * n.nu).fixed_rows::<3>(0))
            .sum()
    }
    /// Total angular momentum about the global origin.
    pub fn angular_momentum(&self) -> V3 {
        self.nodes
            .iter()
            .map(|n| {
                let pm = n.mass * n.nu;
                let p = n.q * pm.fixed_rows::<3>(0);
                let h = n.q * pm.fixed_rows::<3>(3);
                n.x.cross(&p) + h
            })
            .sum()
    }
}

pub(crate) fn check_mass(m: &M6, item: &str) -> Result<(), DynError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(DynError::input(item, "mass matrix not finite"));
    }
    if (m - m.transpose()).norm() > 1e-9 * m.norm().max(1e-300) {
        return Err(DynError::input(item, "mass matrix not symmetric"));
    }
    let ev = m.symmetric_eigenvalues();
    if ev.iter().any(|&e| e < -1e-12 * m.norm()) {
        return Err(DynError::input(
            item,
            "mass matrix not positive semi-definite",
        ));
    }
    Ok(())
}

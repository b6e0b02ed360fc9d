//! Scene files: the JSON description of a multibody run (docs/scene-format.md).
//!
//! Conventions carried by these types (docs/conventions.md):
//! - SI units; angles in the file are degrees and named `*_deg`; drive angles `phi(t)` are in rad.
//! - Points and directions are in the global frame `[x, y, z]`.
//! - Section matrices are 6x6, row-major (`m[i][j]` = row i, column j), in VABS order:
//!   stiffness rows `[F1, F2, F3, M1, M2, M3]`, columns `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`;
//!   mass rows/columns `[v1, v2, v3, ω1, ω2, ω3]` (sectional velocities in the section frame).
//! - The beam axis is x1 (from the first to the last reference point); `e2` fixes the section axis x2
//!   (projected normal to x1), x3 = x1 × x2.
//!
//! Parsing reports the path of the offending field (`bodies[1].section: ...`), so every failure
//! fits on one line. Semantic checks (units, geometry, definiteness) live in `validate.rs`.
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use shared::matrix::Mat6;

pub type Vec3 = [f64; 3];

/// The name a joint uses for the fixed frame.
pub const GROUND: &str = "ground";

/// A whole scene. Unknown fields are errors (a typo must not silently change a run).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default)]
    pub name: Option<String>,
    /// Free text: where the data come from and which choices were made (initial conditions, ...).
    #[serde(default)]
    pub description: Option<String>,
    pub bodies: Vec<Body>,
    #[serde(default)]
    pub joints: Vec<Joint>,
    #[serde(default)]
    pub loads: Vec<Load>,
    #[serde(default)]
    pub initial_conditions: InitialConditions,
    pub integrator: IntegratorSpec,
    #[serde(default)]
    pub coupling: Coupling,
    #[serde(default)]
    pub sensors: Vec<Sensor>,
    /// 3-D recovery requests (`crate::run::recovery`): bodies with a mesh or `section_id` section.
    #[serde(default)]
    pub recovery: Vec<RecoveryRequest>,
}

/// A flexible body. Only beams exist.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Body {
    pub name: String,
    #[serde(rename = "type", default)]
    pub kind: BodyKind,
    /// Reference line. Two points: a straight beam from `points[0]` to `points[1]`.
    /// With `arc`, `points[0]` is the start of the arc and must be the only point. Empty (left out) for
    /// a body given by `key_points`.
    #[serde(default)]
    pub points: Vec<Vec3>,
    /// Blade body: the key points of a curved reference line (a cubic spline through them, see
    /// `key_curve`), m; instead of `points`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub key_points: Option<Vec<Vec3>>,
    /// Initial twist at each key point, degrees (right-hand about the tangent, as BeamDyn's
    /// `initial_twist`); default zero.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist_deg: Option<Vec<f64>>,
    /// Circular reference line (initially curved beams, e.g. the Bathe–Bolourchi bend).
    #[serde(default)]
    pub arc: Option<Arc>,
    /// Number of elements along the reference line (equal lengths).
    pub elements: usize,
    /// Polynomial order of the elements: 1 (2 nodes), 2 (3 nodes, quadratic) or 3 (4 nodes, cubic).
    #[serde(default = "default_order")]
    pub order: usize,
    /// Approximate direction of section axis x2 in the reference configuration; it is made
    /// orthogonal to the beam axis. Default: the global axis least aligned with x1, projected.
    #[serde(default)]
    pub e2: Option<Vec3>,
    /// The cross-section (one for the whole body); left out when `stations` or `beamdyn_blade` give it.
    #[serde(default, skip_serializing_if = "Section::is_empty")]
    pub section: Section,
    /// Sections at stations along the arclength, interpolated linearly between them at every Gauss
    /// point (instead of `section`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stations: Option<Vec<Station>>,
    /// A BeamDyn blade input file (relative to the scene file) whose stations are the body's sections
    /// (instead of `section`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beamdyn_blade: Option<String>,
    /// The stations read from `beamdyn_blade` (inline sections in our frame) when the scene was read
    /// ([`Scene::from_json_in`]).
    #[serde(skip)]
    pub beamdyn_stations: Option<Vec<Station>>,
    /// Rigid bodies or point masses carried by nodes of the beam (added to the nodes' lumped masses).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub point_masses: Vec<PointMass>,
}

/// A section at a station of a body: `eta` is the fraction of the arclength (0 at the first point).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Station {
    pub eta: f64,
    pub section: Section,
}

/// A rigid body at a node of a beam: its mass, the position of its centre relative to the node and its
/// inertia about that centre, in the global frame at the reference configuration (the engine freezes
/// them in the node's body frame).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointMass {
    /// The node (a point of the body's reference line), m.
    pub point: Vec3,
    /// kg, ≥ 0.
    pub mass: f64,
    /// Centre of mass minus node point, m. Default zero.
    #[serde(default)]
    pub offset: Vec3,
    /// Inertia tensor about the centre of mass (row-major 3x3, kg·m²), symmetric positive
    /// semi-definite. Default zero (a point mass).
    #[serde(default)]
    pub inertia: [Vec3; 3],
}

fn default_order() -> usize {
    2
}

#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    #[default]
    Beam,
}

/// Arc of a circle starting at `points[0]`: centre, rotation axis (right-hand rule gives the
/// direction of travel) and swept angle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Arc {
    pub center: Vec3,
    pub axis: Vec3,
    pub angle_deg: f64,
}

/// Cross-section of a beam: exactly one of inline matrices, a mesh, or a service `section_id`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Section {
    /// Timoshenko 6x6 stiffness about the reference line, VABS order, row-major.
    #[serde(default)]
    pub stiffness: Option<Mat6>,
    /// 6x6 sectional mass matrix per unit length, order `[v1, v2, v3, ω1, ω2, ω3]`.
    #[serde(default)]
    pub mass: Option<Mat6>,
    /// A cross-section mesh (docs/http-api.md Mesh JSON), analysed by the section service.
    #[serde(default)]
    pub mesh: Option<serde_json::Value>,
    /// A section already known to the section service.
    #[serde(default)]
    pub section_id: Option<String>,
    /// Where the numbers come from (free text, e.g. closed forms used for shear and rotary inertia).
    #[serde(default)]
    pub source: Option<String>,
}

impl Section {
    /// No form given (a body whose sections come from `stations` or `beamdyn_blade`).
    pub fn is_empty(&self) -> bool {
        *self == Section::default()
    }
}

/// A joint between two bodies (or a body and `"ground"`), located at a node of each body.
///
/// `point` (or `points`, one per body, which must coincide) locates the joint; the engine
/// attaches it to the node of each body that sits there.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Joint {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// `[body]` for a clamp, else `[body_a, body_b]`; either may be `"ground"`.
    pub bodies: Vec<String>,
    #[serde(default)]
    pub point: Option<Vec3>,
    #[serde(default)]
    pub points: Option<Vec<Vec3>>,
    /// Joint axis e3 (revolute: rotation axis; prismatic: slide direction; cylindrical: both;
    /// universal: the first shaft; planar: the plane's normal), global frame, reference configuration
    /// (normalised). Not with a `frames[k].orientation`.
    #[serde(default)]
    pub axis: Option<Vec3>,
    /// One joint frame per body (same order as `bodies`): where the joint sits relative to the node
    /// (a rigid arm) and how its frame is turned. Default: at the node, the frame from `axis`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<Vec<JointFrame>>,
    /// Linear spring-damper on the slide of a prismatic joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring: Option<JointSpring>,
    /// Prescribed slide (m) of a driven prismatic joint: the second body along the first's axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slide: Option<TimeFunction>,
    /// Prescribed relative rotation of a driven revolute joint.
    #[serde(default)]
    pub phi: Option<TimeFunction>,
    /// Flexible joint: 6x6 stiffness (row-major) of the relative displacement and rotation
    /// `[u1, u2, u3, θ1, θ2, θ3]` of the second body with respect to the first, in the joint frame
    /// (the first body's node frame, rotated with the mean rotation of both; ground: global axes),
    /// the seed's eqs. (13)–(14); see `model::JointKind::Flexible`.
    #[serde(default)]
    pub stiffness: Option<Mat6>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    Clamp,
    Revolute,
    DrivenRevolute,
    Spherical,
    Rigid,
    Flexible,
    Prismatic,
    DrivenPrismatic,
    Cylindrical,
    Universal,
    Planar,
}

impl JointKind {
    /// Kinds whose frame is built from `axis` (or given by an orientation).
    pub fn has_axis(self) -> bool {
        !matches!(
            self,
            JointKind::Clamp | JointKind::Spherical | JointKind::Rigid | JointKind::Flexible
        )
    }

    /// Orientation rows `e_a(ka)·e_b(kb) = 0` of the kind (the joint frame columns, 0-based).
    pub fn dot_rows(self) -> &'static [(usize, usize)] {
        match self {
            JointKind::Clamp | JointKind::Prismatic | JointKind::DrivenPrismatic => {
                &[(1, 2), (2, 0), (0, 1)]
            }
            JointKind::Revolute
            | JointKind::DrivenRevolute
            | JointKind::Cylindrical
            | JointKind::Planar => &[(2, 0), (2, 1)],
            JointKind::Universal => &[(0, 1)],
            JointKind::Spherical | JointKind::Rigid | JointKind::Flexible => &[],
        }
    }
}

/// A joint's frame on one body: offset of the joint point from the body's node and the frame's axes,
/// both in the global frame at the reference configuration (like every point and direction of a
/// scene); the engine freezes them in the node's body frame (a rigid arm).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointFrame {
    /// Joint point minus node point (m). Default zero. Zero on the ground side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<Vec3>,
    /// The joint frame's axes `[e1, e2, e3]` (unit vectors, pairwise orthogonal, right-handed to 1e-9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[Vec3; 3]>,
}

/// A linear spring-damper on a joint coordinate.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointSpring {
    /// N/m, ≥ 0 (unstretched at the reference).
    #[serde(default)]
    pub stiffness: f64,
    /// N·s/m, ≥ 0.
    #[serde(default)]
    pub damping: f64,
}

/// External loads.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Load {
    /// Uniform gravity acceleration (m/s²) on every body.
    Gravity { g: Vec3 },
    /// A dead (fixed-direction, global frame) force and/or moment at a node of a body,
    /// scaled by `time(t)` (or by the load factor in statics).
    NodalLoad {
        body: String,
        point: Vec3,
        #[serde(default)]
        force: Vec3,
        #[serde(default)]
        moment: Vec3,
        /// Moment/force kept fixed in the body's section frame instead of the global frame.
        #[serde(default)]
        follower: bool,
        #[serde(default)]
        time: TimeFunction,
    },
    /// A distributed force along a whole body, N per m of reference arc length: `force` (global, at the
    /// reference) times `distribution(η)` (1 when absent; η = s/L from the body's first point) times
    /// `time(t)` (or the load factor in statics). `follower`: the force keeps its components in the
    /// section frame of the reference (it turns with the sections) instead of its global direction.
    /// Applied as consistent nodal forces `F_a = ∫ q(s) h_a(s) ds` of the element shape functions.
    LineLoad {
        body: String,
        force: Vec3,
        #[serde(default)]
        distribution: Option<LineDistribution>,
        #[serde(default)]
        follower: bool,
        #[serde(default)]
        time: TimeFunction,
    },
}

/// A factor tabulated along a body: straight lines between `(eta[k], factor[k])`; `eta` runs from 0 to 1
/// (s/L, strictly increasing).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LineDistribution {
    pub eta: Vec<f64>,
    pub factor: Vec<f64>,
}

impl LineDistribution {
    /// The factor at `eta` (linear between knots; valid distributions cover [0, 1]).
    pub fn at(&self, eta: f64) -> f64 {
        let (e, f) = (&self.eta, &self.factor);
        let k = e.partition_point(|&x| x <= eta).clamp(1, e.len() - 1);
        let t = (eta - e[k - 1]) / (e[k] - e[k - 1]);
        f[k - 1] + (f[k] - f[k - 1]) * t
    }
}

pub use crate::math::time_function::{Interpolation, Segment, TimeFunction};

/// The kinds of [`TimeFunction`] a scene may name in `kind`.
pub const TIME_FUNCTION_KINDS: [&str; 10] = [
    "constant",
    "ramp",
    "triangle",
    "constant_rate",
    "smooth_ramp",
    "table",
    "harmonic",
    "cosine_ramp",
    "piecewise",
    "delay",
];

/// The fields of a time function of kind `kind` (besides `kind`).
fn time_function_fields(kind: &str) -> &'static [&'static str] {
    match kind {
        "constant" => &["value"],
        "ramp" => &["t_rise"],
        "triangle" => &["t_peak", "t_end"],
        "constant_rate" => &["rate", "phi0"],
        "smooth_ramp" => &["rate", "ramp_time"],
        "table" => &["times", "values", "derivatives", "interpolation"],
        "harmonic" => &["amplitude", "frequency", "phase", "offset"],
        "cosine_ramp" => &["target", "duration", "initial"],
        "piecewise" => &["segments"],
        "delay" => &["delay", "function"],
        _ => &[],
    }
}

/// The fields of an object at `path`, read one by one so that an error names the field.
struct Fields<'a> {
    map: &'a serde_json::Map<String, serde_json::Value>,
    path: &'a str,
}

impl Fields<'_> {
    fn field(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }
    fn get<T: DeserializeOwned>(&self, key: &str) -> Result<Option<T>, SceneError> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => at(v.clone(), &self.field(key)).map(Some),
        }
    }
    fn need<T: DeserializeOwned>(&self, key: &str, what: &str) -> Result<T, SceneError> {
        self.get(key)?
            .ok_or_else(|| SceneError::new(self.field(key), format!("missing ({what})")))
    }
    fn number(&self, key: &str, what: &str) -> Result<f64, SceneError> {
        self.need(key, what)
    }
    fn number_or(&self, key: &str, default: f64) -> Result<f64, SceneError> {
        Ok(self.get(key)?.unwrap_or(default))
    }
    fn numbers(&self, key: &str, what: &str) -> Result<Vec<f64>, SceneError> {
        match self.map.get(key) {
            None => Err(SceneError::new(
                self.field(key),
                format!("missing ({what})"),
            )),
            Some(v) => list_at(v.clone(), &self.field(key)),
        }
    }
}

/// Parse a time function from its JSON form; every error names its path under `path`
/// (`joints[3].phi.kind`, `loads[0].time.segments[1].function.rate`).
pub fn time_function_at(v: &serde_json::Value, path: &str) -> Result<TimeFunction, SceneError> {
    let here = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    let root = if path.is_empty() {
        "time function"
    } else {
        path
    };
    let Some(map) = v.as_object() else {
        return Err(SceneError::new(
            root,
            format!(
                "expected an object with a 'kind' (one of {})",
                TIME_FUNCTION_KINDS.join(", ")
            ),
        ));
    };
    let kind = match map.get("kind") {
        None => {
            return Err(SceneError::new(
                here("kind"),
                format!("missing (one of {})", TIME_FUNCTION_KINDS.join(", ")),
            ))
        }
        Some(serde_json::Value::String(k)) if TIME_FUNCTION_KINDS.contains(&k.as_str()) => {
            k.as_str()
        }
        Some(other) => {
            let name = match other {
                serde_json::Value::String(k) => format!("'{k}'"),
                v => v.to_string(),
            };
            return Err(SceneError::new(
                here("kind"),
                format!(
                    "unknown kind {name} (expected one of {})",
                    TIME_FUNCTION_KINDS.join(", ")
                ),
            ));
        }
    };
    let allowed = time_function_fields(kind);
    if let Some(key) = map
        .keys()
        .find(|k| *k != "kind" && !allowed.contains(&k.as_str()))
    {
        return Err(SceneError::new(
            here(key),
            format!(
                "unknown field for kind '{kind}' (expected {})",
                allowed.join(", ")
            ),
        ));
    }
    let f = Fields { map, path };
    Ok(match kind {
        "constant" => TimeFunction::Constant {
            value: f.number_or("value", 1.0)?,
        },
        "ramp" => TimeFunction::Ramp {
            t_rise: f.number("t_rise", "rise time, s")?,
        },
        "triangle" => TimeFunction::Triangle {
            t_peak: f.number("t_peak", "time of the peak, s")?,
            t_end: f.number("t_end", "end of the pulse, s")?,
        },
        "constant_rate" => TimeFunction::ConstantRate {
            rate: f.number("rate", "rate per s")?,
            phi0: f.number_or("phi0", 0.0)?,
        },
        "smooth_ramp" => TimeFunction::SmoothRamp {
            rate: f.number("rate", "final rate per s")?,
            ramp_time: f.number("ramp_time", "duration of the ramp, s")?,
        },
        "table" => TimeFunction::Table {
            times: f.numbers("times", "knot times, s")?,
            values: f.numbers("values", "one value per time")?,
            derivatives: match map.get("derivatives") {
                None => None,
                Some(_) => Some(f.numbers("derivatives", "one slope per time")?),
            },
            interpolation: match f.get::<String>("interpolation")?.as_deref() {
                None | Some("cubic_hermite") => Interpolation::CubicHermite,
                Some("linear") => Interpolation::Linear,
                Some(other) => {
                    return Err(SceneError::new(
                        here("interpolation"),
                        format!("unknown interpolation '{other}' (expected cubic_hermite, linear)"),
                    ))
                }
            },
        },
        "harmonic" => TimeFunction::Harmonic {
            amplitude: f.number("amplitude", "amplitude")?,
            frequency: f.number("frequency", "frequency, Hz")?,
            phase: f.number_or("phase", 0.0)?,
            offset: f.number_or("offset", 0.0)?,
        },
        "cosine_ramp" => TimeFunction::CosineRamp {
            target: f.number("target", "value held after the ramp")?,
            duration: f.number("duration", "duration of the ramp, s")?,
            initial: f.number_or("initial", 0.0)?,
        },
        "piecewise" => {
            let list = match map.get("segments") {
                Some(serde_json::Value::Array(a)) => a,
                Some(_) => {
                    return Err(SceneError::new(
                        here("segments"),
                        "expected a list of {start, function}",
                    ))
                }
                None => {
                    return Err(SceneError::new(
                        here("segments"),
                        "missing (a list of {start, function})",
                    ))
                }
            };
            let mut segments = Vec::with_capacity(list.len());
            for (k, item) in list.iter().enumerate() {
                let sp = format!("{}[{k}]", here("segments"));
                let Some(m) = item.as_object() else {
                    return Err(SceneError::new(sp, "expected an object {start, function}"));
                };
                if let Some(key) = m.keys().find(|k| *k != "start" && *k != "function") {
                    return Err(SceneError::new(
                        format!("{sp}.{key}"),
                        "unknown field (expected start, function)",
                    ));
                }
                let sf = Fields { map: m, path: &sp };
                let start = sf.number("start", "time at which the segment takes over, s")?;
                let function = match m.get("function") {
                    Some(v) => time_function_at(v, &format!("{sp}.function"))?,
                    None => {
                        return Err(SceneError::new(
                            format!("{sp}.function"),
                            "missing (the segment's time function)",
                        ))
                    }
                };
                segments.push(Segment { start, function });
            }
            TimeFunction::Piecewise { segments }
        }
        "delay" => TimeFunction::Delay {
            delay: f.number("delay", "start delay, s")?,
            function: Box::new(match map.get("function") {
                Some(v) => time_function_at(v, &here("function"))?,
                None => {
                    return Err(SceneError::new(
                        here("function"),
                        "missing (the delayed time function)",
                    ))
                }
            }),
        },
        _ => unreachable!("kinds are checked above"),
    })
}

/// Scene files deserialize time functions through [`time_function_at`] (paths relative to the function);
/// [`Scene::from_json`] calls it first with the full path, so its errors name the whole path.
impl<'de> Deserialize<'de> for TimeFunction {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = serde_json::Value::deserialize(d)?;
        time_function_at(&v, "").map_err(serde::de::Error::custom)
    }
}

/// Parse the time function under `key` of every object in the list `v` named `list` (`joints`), so that its
/// errors carry the full path (`joints[3].phi.kind`).
fn check_time_functions(v: &serde_json::Value, list: &str, key: &str) -> Result<(), SceneError> {
    if let serde_json::Value::Array(items) = v {
        for (i, item) in items.iter().enumerate() {
            if let Some(tf) = item.get(key).filter(|x| !x.is_null()) {
                time_function_at(tf, &format!("{list}[{i}].{key}"))?;
            }
        }
    }
    Ok(())
}

/// Initial conditions. Default: every body at rest in its reference configuration.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialConditions {
    /// Rigid-body velocity fields per body: `v(x) = velocity + angular_velocity × (x − about)`,
    /// angular velocity `angular_velocity` everywhere on the body (global frame).
    #[serde(default)]
    pub bodies: Vec<BodyVelocity>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodyVelocity {
    pub body: String,
    #[serde(default)]
    pub velocity: Vec3,
    #[serde(default)]
    pub angular_velocity: Vec3,
    #[serde(default)]
    pub about: Vec3,
}

/// Time integration (docs/scene-format.md) or a static solve (`scheme: "static"`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    pub scheme: Scheme,
    /// End time, s (for statics: the load factor runs 0 → 1; `t_end` is ignored and may be omitted).
    #[serde(default)]
    pub t_end: Option<f64>,
    /// Fixed step size when `tolerance` is absent, initial step size otherwise (s).
    #[serde(default)]
    pub dt: Option<f64>,
    /// Target local error of the step-size controller (docs/theory/step-control.md §8).
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Newton tolerance on the largest correction (translations relative to the model size,
    /// rotation increments as they are); default: the core's (1e-10 dynamics, 1e-11 statics).
    /// The energy statements of EPS/EDS hold to this tolerance.
    #[serde(default)]
    pub newton_tolerance: Option<f64>,
    /// Statics: number of load steps (default 10).
    #[serde(default)]
    pub load_steps: Option<usize>,
    /// Output sampling interval for `timeseries.csv` (s); default: every accepted step.
    #[serde(default)]
    pub output_interval: Option<f64>,
}

/// The scheme of a scene's integrator (`"eds"`, `"eps"`, `"static"`): the core's own enum.
pub use crate::state::Scheme;

/// Coupling to the section service (docs/scene-format.md, docs/theory/coupling.md). Only `linear` runs in this build.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    #[serde(default)]
    pub mode: CouplingMode,
    #[serde(default = "default_coupling_tol")]
    pub tolerance: f64,
    #[serde(default = "default_coupling_iters")]
    pub max_iterations: usize,
}

fn default_coupling_tol() -> f64 {
    1e-4
}
fn default_coupling_iters() -> usize {
    10
}

impl Default for Coupling {
    fn default() -> Self {
        Coupling {
            mode: CouplingMode::Linear,
            tolerance: default_coupling_tol(),
            max_iterations: default_coupling_iters(),
        }
    }
}

#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CouplingMode {
    #[default]
    Linear,
    Outer,
    Inline,
}

/// A sensor: one or more scalar columns of `timeseries.csv`.
///
/// Column naming: a sensor with one component is called `name`; otherwise `name_<component>`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    pub name: String,
    #[serde(rename = "type")]
    pub kind: SensorKind,
    #[serde(default)]
    pub body: Option<String>,
    #[serde(default)]
    pub joint: Option<String>,
    /// Material point (reference configuration) of point sensors; must be a node of `body`.
    #[serde(default)]
    pub point: Option<Vec3>,
    /// Station along the body as a fraction of its length, 0 (first point) .. 1 (last point).
    #[serde(default)]
    pub station: Option<f64>,
    /// Subset of components; default all (see [`SensorKind::components`]).
    #[serde(default)]
    pub components: Option<Vec<String>>,
    /// Moving frame the point sensors report in (docs/scene-format.md, "Sensors in a moving frame");
    /// default the global frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<SensorFrame>,
}

/// A moving frame for point sensors: a body node's current frame (`body` and `point`, a node of it), or the
/// frame of a joint's node on its second body (`joint`; its only body when the other side is ground).
/// The frame's origin is the node's current position, its axes the node's current section triad.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorFrame {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<String>,
    /// Reference-configuration point of `body` (must be a node of it), global frame, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<Vec3>,
    /// Name of a joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
}

/// The body and reference point of the node that carries a sensor frame (`frame.body`/`frame.point`, or the
/// joint's node on its second body); `None` when a name does not resolve (validation reports it).
pub fn frame_node(scene: &Scene, frame: &SensorFrame) -> Option<(usize, Vec3)> {
    if let Some(jn) = &frame.joint {
        let j = scene
            .joints
            .iter()
            .find(|j| j.name.as_deref() == Some(jn))?;
        let k = j.bodies.iter().rposition(|b| b != GROUND)?;
        let p = j
            .point
            .or_else(|| j.points.as_ref().and_then(|ps| ps.get(k).copied()))?;
        return Some((scene.body_index(&j.bodies[k])?, p));
    }
    Some((scene.body_index(frame.body.as_deref()?)?, frame.point?))
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Displacement `x − X` of a point, global frame, m. Components `x, y, z`.
    PointDisplacement,
    /// Rotation of the section triad at a point, as the rotation vector of `R·R0ᵀ`, global frame,
    /// rad. Components `r1, r2, r3`.
    PointRotation,
    /// Relative rotation φ of a revolute joint about its axis, rad (unwrapped). One component `phi`.
    JointRotation,
    /// Slide of a prismatic, driven prismatic or cylindrical joint: the translation of the second body's
    /// joint point relative to the first's along the first's joint axis, `(Q_a ē_3)·(p_b − p_a)`, m (zero in
    /// the reference configuration). One component `s`.
    JointSlide,
    /// Sectional forces in the local (deformed section) axes, N and N·m. Components `F1..M3`.
    SectionalForces,
    /// Generalized strains, VABS order. Components `e11, e12, e13, k1, k2, k3`
    /// (`γ11, 2γ12, 2γ13, κ1, κ2, κ3`).
    Strains,
    /// Energies of the whole model, J. Components `kinetic, strain, total`.
    Energy,
}

impl SensorKind {
    pub fn components(self) -> &'static [&'static str] {
        match self {
            SensorKind::PointDisplacement => &["x", "y", "z"],
            SensorKind::PointRotation => &["r1", "r2", "r3"],
            SensorKind::JointRotation => &["phi"],
            SensorKind::JointSlide => &["s"],
            SensorKind::SectionalForces => &["F1", "F2", "F3", "M1", "M2", "M3"],
            SensorKind::Strains => &["e11", "e12", "e13", "k1", "k2", "k3"],
            SensorKind::Energy => &["kinetic", "strain", "total"],
        }
    }
}

impl Sensor {
    /// Indices into [`SensorKind::components`] selected by `components` (all by default).
    /// Unknown component names are reported by validation; here they are skipped.
    pub fn selected(&self) -> Vec<usize> {
        let all = self.kind.components();
        match &self.components {
            None => (0..all.len()).collect(),
            Some(list) => list
                .iter()
                .filter_map(|c| all.iter().position(|a| a == c))
                .collect(),
        }
    }

    /// Column names in `timeseries.csv`.
    pub fn columns(&self) -> Vec<String> {
        let all = self.kind.components();
        let sel = self.selected();
        if sel.len() == 1 && (self.components.is_some() || all.len() == 1) {
            vec![self.name.clone()]
        } else {
            sel.iter()
                .map(|&i| format!("{}_{}", self.name, all[i]))
                .collect()
        }
    }
}

/// Components a request may plot (`recovery[].plot`): beam-frame stresses, beam-frame strains, von Mises.
pub const RECOVERY_COMPONENTS: [&str; 13] = [
    "sigma11",
    "sigma22",
    "sigma33",
    "sigma23",
    "sigma13",
    "sigma12",
    "eps11",
    "eps22",
    "eps33",
    "gamma23",
    "gamma13",
    "gamma12",
    "von_mises",
];

/// A 3-D recovery request (docs/scene-format.md; run by `crate::run::recovery`): the 3-D strain and stress over
/// the section of `body` at `station` (fraction of the length in [0, 1]) at each of `times` (s, within
/// `[0, t_end]` of a dynamic run) and, with `peak`, at the step of the largest `eᵀf` there, written as CSV, and a contour plot of `plot` over the section
/// ([`RECOVERY_COMPONENTS`]: `sigma11` … `sigma12`, `eps11` … `gamma12` in beam axes, `von_mises`;
/// default `sigma11`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecoveryRequest {
    pub body: String,
    pub station: f64,
    /// Requested times (may be empty when `peak` is set).
    #[serde(default)]
    pub times: Vec<f64>,
    /// Also recover at the accepted step where the station works hardest: the largest `eᵀf` of its strains
    /// and the engine's forces (twice the strain energy per unit length for a linear law), initial state
    /// included (docs/scene-format.md `recovery`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub peak: bool,
    /// The section model of the recovered field (`docs/theory/recovery.md`): `linear` (default), `exact` or
    /// `trapeze`.
    #[serde(
        default,
        skip_serializing_if = "shared::recovery::RecoveryModel::is_linear"
    )]
    pub model: shared::recovery::RecoveryModel,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plot: Option<String>,
}

/// A scene input error: the JSON path of the field and what is wrong with it.
/// Displayed as one line, `field: message`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SceneError {
    pub field: String,
    pub message: String,
}

impl SceneError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        SceneError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Deserialize `v` as `T`, naming `path` in the error.
fn at<T: DeserializeOwned>(v: serde_json::Value, path: &str) -> Result<T, SceneError> {
    serde_json::from_value(v).map_err(|e| SceneError::new(path, e.to_string()))
}

/// Deserialize a JSON array element by element so an error names the index.
fn list_at<T: DeserializeOwned>(v: serde_json::Value, path: &str) -> Result<Vec<T>, SceneError> {
    match v {
        serde_json::Value::Array(items) => items
            .into_iter()
            .enumerate()
            .map(|(i, item)| at(item, &format!("{path}[{i}]")))
            .collect(),
        other => at(other, path),
    }
}

const NON_FINITE_MARKER: &str = "__vamflex_non_finite_number__";

/// Replace bare `NaN`, `Infinity`, `-Infinity` tokens outside strings by a marker string.
fn mark_non_finite(text: &str) -> (std::borrow::Cow<'_, str>, bool) {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return (std::borrow::Cow::Borrowed(text), false);
    }
    let mut out = String::with_capacity(text.len());
    let (mut in_str, mut esc, mut marked) = (false, false, false);
    let mut i = 0;
    'scan: while i < text.len() {
        let ch = text[i..].chars().next().expect("in bounds");
        if in_str {
            if esc {
                esc = false;
            } else if ch == '\\' {
                esc = true;
            } else if ch == '"' {
                in_str = false;
            }
        } else if ch == '"' {
            in_str = true;
        } else {
            for tok in ["-Infinity", "Infinity", "NaN"] {
                if text[i..].starts_with(tok) {
                    out.push('"');
                    out.push_str(NON_FINITE_MARKER);
                    out.push('"');
                    i += tok.len();
                    marked = true;
                    continue 'scan;
                }
            }
        }
        out.push(ch);
        i += ch.len_utf8();
    }
    (std::borrow::Cow::Owned(out), marked)
}

/// JSON path (`bodies[0].section.stiffness[1][1]`) of the first marker string in `v`.
fn find_marker(v: &serde_json::Value, path: String) -> Option<String> {
    match v {
        serde_json::Value::String(s) if s == NON_FINITE_MARKER => Some(if path.is_empty() {
            "scene".into()
        } else {
            path
        }),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| find_marker(x, format!("{path}[{i}]"))),
        serde_json::Value::Object(m) => m.iter().find_map(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            find_marker(x, p)
        }),
        _ => None,
    }
}

impl Scene {
    /// Parse a scene from JSON text. Errors name the offending field (`joints[2]: unknown variant ...`).
    /// Numbers that JSON cannot carry (NaN) are caught by `validate`. A body's `beamdyn_blade` is read
    /// relative to the working directory ([`Scene::from_json_in`]).
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        Scene::from_json_in(text, std::path::Path::new(""))
    }

    /// [`Scene::from_json`] with the files a scene refers to (`bodies[i].beamdyn_blade`) read relative
    /// to `base`. An unreadable or malformed file is an error at `bodies[i].beamdyn_blade` naming the
    /// file and, for a malformed one, its line and column.
    pub fn from_json_in(text: &str, base: &std::path::Path) -> Result<Scene, SceneError> {
        let mut scene = Scene::parse_json(text)?;
        for (i, b) in scene.bodies.iter_mut().enumerate() {
            if let Some(file) = &b.beamdyn_blade {
                b.beamdyn_stations = Some(read_beamdyn(
                    &format!("bodies[{i}].beamdyn_blade"),
                    base,
                    file,
                )?);
            }
        }
        Ok(scene)
    }

    fn parse_json(text: &str) -> Result<Scene, SceneError> {
        // JSON has no NaN/Infinity; a scene written by a careless tool may still contain them.
        // They are swapped for a marker string first so the error can name the field.
        let (text, marked) = mark_non_finite(text);
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| SceneError::new("scene", format!("not valid JSON: {e}")))?;
        // the shape of the whole first: a marker inside a non-object would get a path rooted nowhere
        if !v.is_object() {
            return Err(SceneError::new("scene", "expected a JSON object"));
        }
        if marked {
            if let Some(path) = find_marker(&v, String::new()) {
                return Err(SceneError::new(
                    path,
                    "not a finite number (NaN/Infinity; scene values must be finite)",
                ));
            }
        }
        let serde_json::Value::Object(mut map) = v else {
            return Err(SceneError::new("scene", "expected a JSON object"));
        };
        // Element-wise parsing of the lists gives precise paths; the rest is parsed as a whole.
        let mut lists = serde_json::Map::new();
        for key in ["bodies", "joints", "loads", "sensors", "recovery"] {
            if let Some(val) = map.remove(key) {
                lists.insert(key.to_string(), val);
            }
        }
        let bodies: Vec<Body> = match lists.remove("bodies") {
            Some(v) => list_at(v, "bodies")?,
            None => return Err(SceneError::new("bodies", "missing (a scene needs bodies)")),
        };
        for (list, key) in [("joints", "phi"), ("joints", "slide"), ("loads", "time")] {
            if let Some(v) = lists.get(list) {
                check_time_functions(v, list, key)?;
            }
        }
        let joints: Vec<Joint> = lists
            .remove("joints")
            .map(|v| list_at(v, "joints"))
            .transpose()?
            .unwrap_or_default();
        let loads: Vec<Load> = lists
            .remove("loads")
            .map(|v| list_at(v, "loads"))
            .transpose()?
            .unwrap_or_default();
        let sensors: Vec<Sensor> = lists
            .remove("sensors")
            .map(|v| list_at(v, "sensors"))
            .transpose()?
            .unwrap_or_default();
        let recovery: Vec<RecoveryRequest> = lists
            .remove("recovery")
            .map(|v| list_at(v, "recovery"))
            .transpose()?
            .unwrap_or_default();
        let integrator: IntegratorSpec = match map.remove("integrator") {
            Some(v) => at(v, "integrator")?,
            None => return Err(SceneError::new("integrator", "missing")),
        };
        let coupling: Coupling = map
            .remove("coupling")
            .map(|v| at(v, "coupling"))
            .transpose()?
            .unwrap_or_default();
        let initial_conditions: InitialConditions = map
            .remove("initial_conditions")
            .map(|v| at(v, "initial_conditions"))
            .transpose()?
            .unwrap_or_default();
        let name: Option<String> = map.remove("name").map(|v| at(v, "name")).transpose()?;
        let description: Option<String> = map
            .remove("description")
            .map(|v| at(v, "description"))
            .transpose()?;
        if let Some(key) = map.keys().next() {
            return Err(SceneError::new(
                key.clone(),
                "unknown field (expected name, description, bodies, joints, loads, \
                 initial_conditions, integrator, coupling, sensors, recovery)",
            ));
        }
        Ok(Scene {
            name,
            description,
            bodies,
            joints,
            loads,
            initial_conditions,
            integrator,
            coupling,
            sensors,
            recovery,
        })
    }

    /// Read and parse a scene file.
    pub fn from_file(path: &std::path::Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SceneError::new("scene", format!("cannot read {}: {e}", path.display()))
        })?;
        Scene::from_json_in(&text, path.parent().unwrap_or(std::path::Path::new("")))
    }

    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// All CSV columns after `t`, in sensor order.
    pub fn columns(&self) -> Vec<String> {
        self.sensors.iter().flat_map(|s| s.columns()).collect()
    }
}

/// Reference-line geometry of a beam body (reference configuration).
impl Body {
    /// Number of nodes: `elements·order + 1` (elements share their end nodes).
    pub fn node_count(&self) -> usize {
        self.elements * self.order + 1
    }

    /// The key-point reference line of a blade body (`None` for other bodies, or key points that make
    /// no curve: `validate` names why).
    pub fn key_curve(&self) -> Option<super::key_curve::KeyCurve> {
        let kp = self.key_points.as_ref()?;
        let e2 = match self.e2 {
            Some(e) => nalgebra::Vector3::new(e[0], e[1], e[2]),
            None => {
                let (a, b) = (kp.first()?, kp.last()?);
                super::key_curve::default_e2(nalgebra::Vector3::new(
                    b[0] - a[0],
                    b[1] - a[1],
                    b[2] - a[2],
                ))
            }
        };
        super::key_curve::KeyCurve::new(kp, self.twist_deg.as_deref(), e2).ok()
    }

    /// The body's stations: `stations`, or those read from `beamdyn_blade`; `None` for a body with one
    /// `section`.
    pub fn station_list(&self) -> Option<&[Station]> {
        self.stations
            .as_deref()
            .or(self.beamdyn_stations.as_deref())
    }

    /// Length of the reference line, m.
    pub fn length(&self) -> f64 {
        if self.key_points.is_some() {
            return self.key_curve().map_or(f64::NAN, |c| c.length());
        }
        match &self.arc {
            Some(arc) => {
                let (r, _, _) = arc_frame(arc, self.points[0]);
                r * arc.angle_deg.to_radians().abs()
            }
            None => norm(sub(self.points[1], self.points[0])),
        }
    }

    /// Position and unit tangent at the fraction `s ∈ [0, 1]` of the length.
    pub fn point_at(&self, s: f64) -> (Vec3, Vec3) {
        if let Some(c) = self.key_curve() {
            let (x, q) = c.frame(s * c.length());
            return ([x.x, x.y, x.z], [q[(0, 0)], q[(1, 0)], q[(2, 0)]]);
        }
        match &self.arc {
            Some(arc) => {
                let (r, u, w) = arc_frame(arc, self.points[0]);
                let th = s * arc.angle_deg.to_radians();
                let (sn, cs) = th.sin_cos();
                // p = c + r(u cos θ + w sin θ); w = n × u so the arc turns right-handed about n.
                let p = add(arc.center, scale(add(scale(u, cs), scale(w, sn)), r));
                let sign = arc.angle_deg.signum();
                let t = scale(add(scale(u, -sn), scale(w, cs)), sign);
                (p, t)
            }
            None => {
                let d = sub(self.points[1], self.points[0]);
                (add(self.points[0], scale(d, s)), scale(d, 1.0 / norm(d)))
            }
        }
    }

    /// The initial twist rate and curvatures of the reference line in the section frame, as the section
    /// analysis takes them (`initial_curvature`, docs/theory/section-analysis.md §2.13: `b_i' = k × b_i`,
    /// rad/m). An arc's section axis x2 points toward the centre (`BeamGeometry::CircularArc`), so
    /// `x1' = x2 / R`: `k = (0, 0, 1/R)`. A straight body has none.
    pub fn initial_curvature(&self) -> Option<shared::InitialCurvature> {
        self.arc.as_ref().map(|arc| {
            let (r, _, _) = arc_frame(arc, self.points[0]);
            shared::InitialCurvature {
                k1: 0.0,
                k2: 0.0,
                k3: 1.0 / r,
            }
        })
    }

    /// The initial twist rate and curvatures at the arclength fraction `eta`, as
    /// [`initial_curvature`](Self::initial_curvature) gives them: an arc's everywhere; on a key-point
    /// line, its triad's rate of turn there in the section axes (`KeyCurve::curvature`), `None` where it
    /// is exactly zero (a straight untwisted stretch is the straight body's section); a straight body
    /// none.
    pub fn initial_curvature_at(&self, eta: f64) -> Option<shared::InitialCurvature> {
        if self.key_points.is_none() {
            return self.initial_curvature();
        }
        let c = self.key_curve()?;
        let [k1, k2, k3] = c.curvature(eta * c.length());
        (k1 != 0.0 || k2 != 0.0 || k3 != 0.0).then_some(shared::InitialCurvature { k1, k2, k3 })
    }

    /// The mesh of the `mesh` station section `s` at `eta` as the engine analyses it, with the line's
    /// [`initial_curvature_at`](Self::initial_curvature_at) that station.
    pub fn station_mesh(
        &self,
        s: &Section,
        eta: f64,
    ) -> Option<Result<shared::Mesh, serde_json::Error>> {
        let m = s.mesh.as_ref()?;
        Some(
            serde_json::from_value::<shared::Mesh>(m.clone()).map(|mut mesh| {
                if let Some(k) = self.initial_curvature_at(eta) {
                    mesh.initial_curvature = Some(k);
                }
                mesh
            }),
        )
    }

    /// The mesh of a `mesh` section as the engine analyses it: the scene's Mesh JSON with the body's
    /// [`initial_curvature`](Self::initial_curvature). `None` for other sections.
    pub fn section_mesh(&self) -> Option<Result<shared::Mesh, serde_json::Error>> {
        self.mesh_of(&self.section)
    }

    /// The mesh of the `mesh` section `s` of this body (its `section` or a station's) as the engine
    /// analyses it, with the body's [`initial_curvature`](Self::initial_curvature).
    pub fn mesh_of(&self, s: &Section) -> Option<Result<shared::Mesh, serde_json::Error>> {
        let m = s.mesh.as_ref()?;
        Some(
            serde_json::from_value::<shared::Mesh>(m.clone()).map(|mut mesh| {
                if let Some(k) = self.initial_curvature() {
                    mesh.initial_curvature = Some(k);
                }
                mesh
            }),
        )
    }

    /// Nodes at equal arc-length spacing, first to last.
    pub fn node_positions(&self) -> Vec<Vec3> {
        let n = self.node_count();
        if let Some(c) = self.key_curve() {
            let l = c.length();
            return (0..n)
                .map(|k| {
                    let x = c.frame(l * k as f64 / (n - 1) as f64).0;
                    [x.x, x.y, x.z]
                })
                .collect();
        }
        (0..n)
            .map(|k| self.point_at(k as f64 / (n - 1) as f64).0)
            .collect()
    }

    /// Index of the node at `p` (within `1e-9·L`), or the distance to the nearest node.
    pub fn node_at(&self, p: Vec3) -> Result<usize, f64> {
        let tol = 1e-9 * self.length().max(1e-300) + 1e-12;
        let mut best = (usize::MAX, f64::INFINITY);
        for (k, q) in self.node_positions().into_iter().enumerate() {
            let d = norm(sub(p, q));
            if d < best.1 {
                best = (k, d);
            }
        }
        if best.1 <= tol {
            Ok(best.0)
        } else {
            Err(best.1)
        }
    }
}

/// The stations of the BeamDyn blade file `file` (relative to `base`) as inline sections in our frame
/// (`section_service::files::parse_beamdyn_blade`); its damping is not read into the scene.
fn read_beamdyn(
    field: &str,
    base: &std::path::Path,
    file: &str,
) -> Result<Vec<Station>, SceneError> {
    let path = base.join(file);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| SceneError::new(field, format!("cannot read {}: {e}", path.display())))?;
    let blade = section_service::files::parse_beamdyn_blade(&text)
        .map_err(|e| SceneError::new(field, format!("{}: {e}", path.display())))?;
    Ok(blade
        .stations
        .iter()
        .enumerate()
        .map(|(k, st)| Station {
            eta: st.eta,
            section: Section {
                stiffness: Some(st.timoshenko_stiffness),
                mass: Some(st.mass_matrix),
                source: Some(format!("{file}, station {}", k + 1)),
                ..Section::default()
            },
        })
        .collect())
}

/// Radius and in-plane orthonormal pair `(u, w)` of an arc starting at `p0`:
/// `u` points from the centre to `p0`, `w = n × u` (projected normal to the axis `n`).
pub(crate) fn arc_frame(arc: &Arc, p0: Vec3) -> (f64, Vec3, Vec3) {
    let n = scale(arc.axis, 1.0 / norm(arc.axis));
    let d = sub(p0, arc.center);
    let d = sub(d, scale(n, dot(d, n)));
    let r = norm(d);
    let u = scale(d, 1.0 / r);
    (r, u, cross(n, u))
}

pub(crate) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}
pub(crate) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_follow_the_contract() {
        let s = Sensor {
            name: "root1".into(),
            kind: SensorKind::SectionalForces,
            body: Some("bar1".into()),
            joint: None,
            point: None,
            station: Some(0.0),
            components: None,
            frame: None,
        };
        assert_eq!(
            s.columns(),
            ["root1_F1", "root1_F2", "root1_F3", "root1_M1", "root1_M2", "root1_M3"]
        );
        let z = Sensor {
            name: "z_C".into(),
            kind: SensorKind::PointDisplacement,
            components: Some(vec!["z".into()]),
            ..s.clone()
        };
        assert_eq!(z.columns(), ["z_C"]);
        let phi = Sensor {
            name: "phi_A".into(),
            kind: SensorKind::JointRotation,
            components: None,
            ..s
        };
        assert_eq!(phi.columns(), ["phi_A"]);
    }
}

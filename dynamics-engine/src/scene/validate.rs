//! Semantic checks of a parsed scene, and the [`ValidScene`] they certify. The first problem found is
//! returned as a [`SceneError`] whose `field` is the JSON path (`joints[2].bodies`) and whose message says
//! what is wrong, so the CLI can print one line and exit 2. Building and running take a [`ValidScene`]
//! only: what is checked here is what they rely on.
//!
//! What is checked and why:
//! - every number is finite (JSON cannot carry NaN, but a NaN would poison the Newton solve);
//! - beams have positive length, 1..=3 element order, ≥ 1 element, a section axis `e2` that is
//!   not parallel to the beam axis;
//! - inline sections are symmetric and positive definite (stiffness: a non-PD matrix has a
//!   zero- or negative-energy strain mode, the static/dynamic problem is then ill-posed; mass: the
//!   kinetic energy must be positive for every sectional velocity);
//! - mesh sections are checked by the section library's validation (field paths under `.mesh.`); they
//!   and `section_id` sections are resolved by the coupling (`run::coupling`);
//! - joints name known bodies, have the axis/drive/stiffness their kind needs, and their points
//!   coincide and sit at nodes of the bodies they join (joints act on nodes);
//! - the integrator has a positive end time and a step size or a tolerance;
//! - coupling modes `linear`, `outer` and `inline` (`run::coupling`);
//! - sensor names and CSV columns are unique, and each sensor refers to something that exists.
use super::parse::*;
use nalgebra::Matrix6;
use shared::matrix::{mat6_to_na, Mat6};
use std::collections::HashSet;

type R = Result<(), SceneError>;

fn err(field: impl Into<String>, msg: impl Into<String>) -> R {
    Err(SceneError::new(field, msg))
}

fn finite3(field: &str, v: &Vec3) -> R {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        err(field, format!("not a finite vector: {v:?}"))
    }
}

fn finite(field: &str, x: f64) -> R {
    if x.is_finite() {
        Ok(())
    } else {
        err(field, format!("not a finite number: {x}"))
    }
}

fn positive(field: &str, x: f64) -> R {
    finite(field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        err(field, format!("must be positive, got {x}"))
    }
}

/// Symmetric (to 1e-9 of the largest entry) and positive definite (Cholesky succeeds and the
/// smallest eigenvalue is above 1e-12 of the largest, so round-off-level pivots are rejected too).
pub fn check_spd(field: &str, m: &Mat6, what: &str) -> R {
    for (i, row) in m.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            if !x.is_finite() {
                return err(
                    format!("{field}[{i}][{j}]"),
                    format!("not a finite number: {x}"),
                );
            }
        }
    }
    let a: Matrix6<f64> = mat6_to_na(m);
    let scale = a.amax();
    if scale == 0.0 {
        return err(field, format!("{what} matrix is zero"));
    }
    for i in 0..6 {
        for j in 0..i {
            if (a[(i, j)] - a[(j, i)]).abs() > 1e-9 * scale {
                return err(
                    format!("{field}[{i}][{j}]"),
                    format!(
                        "{what} matrix is not symmetric ({} vs {} at [{j}][{i}])",
                        a[(i, j)],
                        a[(j, i)]
                    ),
                );
            }
        }
    }
    let sym = (a + a.transpose()) * 0.5;
    let eig = sym.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo <= 1e-12 * hi.abs() || sym.cholesky().is_none() {
        return err(
            field,
            format!("{what} matrix is not positive definite (eigenvalues {lo:.4e} .. {hi:.4e})"),
        );
    }
    Ok(())
}

/// A scene that passed [`validate`]: every number finite, every name resolved, every joint at nodes of
/// the bodies it joins, the integrator and coupling complete. Read it as a [`Scene`] (`Deref`); change it
/// through [`ValidScene::into_scene`] and validate again.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidScene(Scene);

impl ValidScene {
    /// Validate `scene`.
    pub fn new(scene: Scene) -> Result<ValidScene, SceneError> {
        validate(&scene)?;
        Ok(ValidScene(scene))
    }

    /// Parse and validate JSON text ([`Scene::from_json`], then [`validate`]).
    pub fn from_json(text: &str) -> Result<ValidScene, SceneError> {
        ValidScene::new(Scene::from_json(text)?)
    }

    /// [`ValidScene::from_json`] with the files the scene refers to read relative to `base`
    /// ([`Scene::from_json_in`]).
    pub fn from_json_in(text: &str, base: &std::path::Path) -> Result<ValidScene, SceneError> {
        ValidScene::new(Scene::from_json_in(text, base)?)
    }

    /// Read, parse and validate a scene file.
    pub fn from_file(path: &std::path::Path) -> Result<ValidScene, SceneError> {
        ValidScene::new(Scene::from_file(path)?)
    }

    /// The scene, to be changed (and validated again).
    /// `scene`, a valid scene's copy whose mesh and `section_id` stations were resolved into inline
    /// sections by the coupling: validated without its recovery requests (a request reads the station's
    /// mesh, which the copy no longer names), which the original's validation checked.
    pub(crate) fn resolved_copy(mut scene: Scene) -> Result<ValidScene, SceneError> {
        let recovery = std::mem::take(&mut scene.recovery);
        validate(&scene)?;
        scene.recovery = recovery;
        Ok(ValidScene(scene))
    }

    pub fn into_scene(self) -> Scene {
        self.0
    }
}

impl std::ops::Deref for ValidScene {
    type Target = Scene;
    fn deref(&self) -> &Scene {
        &self.0
    }
}

/// Validate a scene; `Ok` means it can be built and run by this build ([`ValidScene::new`] keeps the proof).
pub fn validate(scene: &Scene) -> R {
    let mut names = HashSet::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        let f = format!("bodies[{i}]");
        body(&f, b)?;
        for (k, pm) in b.point_masses.iter().enumerate() {
            point_mass(&format!("{f}.point_masses[{k}]"), b, pm)?;
        }
        if b.name == GROUND {
            return err(
                format!("{f}.name"),
                "'ground' is reserved for the fixed frame",
            );
        }
        if !names.insert(b.name.as_str()) {
            return err(
                format!("{f}.name"),
                format!("duplicate body name '{}'", b.name),
            );
        }
    }
    if scene.bodies.is_empty() {
        return err("bodies", "a scene needs at least one body");
    }
    let mut joint_names = HashSet::new();
    for (i, j) in scene.joints.iter().enumerate() {
        let f = format!("joints[{i}]");
        joint(scene, &f, j)?;
        if let Some(n) = &j.name {
            if !joint_names.insert(n.as_str()) {
                return err(format!("{f}.name"), format!("duplicate joint name '{n}'"));
            }
        }
    }
    for (i, l) in scene.loads.iter().enumerate() {
        load(scene, &format!("loads[{i}]"), l)?;
    }
    for (i, v) in scene.initial_conditions.bodies.iter().enumerate() {
        let f = format!("initial_conditions.bodies[{i}]");
        if scene.body_index(&v.body).is_none() {
            return err(format!("{f}.body"), format!("unknown body '{}'", v.body));
        }
        finite3(&format!("{f}.velocity"), &v.velocity)?;
        finite3(&format!("{f}.angular_velocity"), &v.angular_velocity)?;
        finite3(&format!("{f}.about"), &v.about)?;
    }
    integrator(&scene.integrator)?;
    coupling(&scene.coupling)?;
    let mut sensor_names = HashSet::new();
    let mut columns = HashSet::new();
    for (i, s) in scene.sensors.iter().enumerate() {
        let f = format!("sensors[{i}]");
        sensor(scene, &f, s)?;
        if !sensor_names.insert(s.name.as_str()) {
            return err(
                format!("{f}.name"),
                format!("duplicate sensor name '{}'", s.name),
            );
        }
        for c in s.columns() {
            if c == "t" || !columns.insert(c.clone()) {
                return err(
                    format!("{f}.name"),
                    format!("column '{c}' clashes with another column"),
                );
            }
        }
    }
    for (i, r) in scene.recovery.iter().enumerate() {
        let f = format!("recovery[{i}]");
        let Some(b) = scene.body_index(&r.body) else {
            return err(format!("{f}.body"), format!("unknown body '{}'", r.body));
        };
        let body = &scene.bodies[b];
        let sec = &body.section;
        // a body with stations recovers on its nearest station's section (`recover_all`): at least one
        // must have a mesh or section id; which one is checked against the station when it is known
        let has_section = match body.station_list() {
            Some(list) => list
                .iter()
                .any(|s| s.section.mesh.is_some() || s.section.section_id.is_some()),
            None => sec.mesh.is_some() || sec.section_id.is_some(),
        };
        if !has_section {
            return err(
                format!("{f}.body"),
                format!(
                    "body '{}' has an inline 6x6 section; 3-D recovery needs its 'mesh' or 'section_id'",
                    r.body
                ),
            );
        }
        station(&format!("{f}.station"), r.station)?;
        if let Some(list) = body.station_list() {
            let etas: Vec<f64> = list.iter().map(|s| s.eta).collect();
            let k = crate::model::nearest_station(&etas, r.station);
            let s = &list[k].section;
            if s.mesh.is_none() && s.section_id.is_none() {
                return err(
                    format!("{f}.station"),
                    format!(
                        "the station nearest to {} is body '{}''s stations[{k}] (eta {}), an inline \
                         6x6; 3-D recovery reads the nearest station's mesh or section_id",
                        r.station, r.body, list[k].eta
                    ),
                );
            }
        }
        if scene.integrator.scheme == Scheme::Static {
            return err(
                format!("{f}.times"),
                "3-D recovery is available for dynamic runs (eds/eps) only",
            );
        }
        if r.times.is_empty() && !r.peak {
            return err(
                format!("{f}.times"),
                "empty (give at least one time, or \"peak\": true)",
            );
        }
        let t_end = scene.integrator.t_end.unwrap_or(0.0);
        for (k, t) in r.times.iter().enumerate() {
            finite(&format!("{f}.times[{k}]"), *t)?;
            if !(0.0..=t_end).contains(t) {
                return err(
                    format!("{f}.times[{k}]"),
                    format!("time {t} outside the run [0, {t_end}] s"),
                );
            }
        }
        if let Some(p) = &r.plot {
            if !RECOVERY_COMPONENTS.contains(&p.as_str()) {
                return err(
                    format!("{f}.plot"),
                    format!(
                        "unknown component '{p}' (expected one of {})",
                        RECOVERY_COMPONENTS.join(", ")
                    ),
                );
            }
        }
    }
    Ok(())
}

fn station(field: &str, s: f64) -> R {
    finite(field, s)?;
    if (0.0..=1.0).contains(&s) {
        Ok(())
    } else {
        err(
            field,
            format!("station is a fraction of the length in [0, 1], got {s}"),
        )
    }
}

/// A rigid body at a node: finite numbers, mass ≥ 0, inertia symmetric positive semi-definite (to
/// 1e-12 of its largest entry), at a node of the body.
fn point_mass(f: &str, b: &Body, pm: &PointMass) -> R {
    finite3(&format!("{f}.point"), &pm.point)?;
    finite(&format!("{f}.mass"), pm.mass)?;
    if pm.mass < 0.0 {
        return err(format!("{f}.mass"), format!("must be ≥ 0, got {}", pm.mass));
    }
    finite3(&format!("{f}.offset"), &pm.offset)?;
    for (i, row) in pm.inertia.iter().enumerate() {
        finite3(&format!("{f}.inertia[{i}]"), row)?;
    }
    let j = nalgebra::Matrix3::from_fn(|r, c| pm.inertia[r][c]);
    let scale = j.amax();
    for r in 0..3 {
        for c in 0..r {
            if (j[(r, c)] - j[(c, r)]).abs() > 1e-9 * scale {
                return err(
                    format!("{f}.inertia[{r}][{c}]"),
                    format!(
                        "not symmetric ({} vs {} at [{c}][{r}])",
                        j[(r, c)],
                        j[(c, r)]
                    ),
                );
            }
        }
    }
    let lo = j.symmetric_eigenvalues().min();
    if lo < -1e-12 * scale {
        return err(
            format!("{f}.inertia"),
            format!("not positive semi-definite (smallest eigenvalue {lo:.4e})"),
        );
    }
    if let Err(d) = b.node_at(pm.point) {
        return err(
            format!("{f}.point"),
            format!(
                "not at a node of body '{}' (nearest node {d:.3e} m away)",
                b.name
            ),
        );
    }
    Ok(())
}

/// A blade body's key points and twist (docs/scene-format.md, "Blade bodies").
fn key_points(f: &str, b: &Body, kp: &[Vec3]) -> R {
    if !b.points.is_empty() {
        return err(
            format!("{f}.points"),
            "give 'points' or 'key_points', not both",
        );
    }
    if b.arc.is_some() {
        return err(
            format!("{f}.arc"),
            "a body given by key_points takes no arc (put key points on the circle)",
        );
    }
    if kp.len() < 2 {
        return err(
            format!("{f}.key_points"),
            format!("needs at least 2 key points, got {}", kp.len()),
        );
    }
    for (k, p) in kp.iter().enumerate() {
        finite3(&format!("{f}.key_points[{k}]"), p)?;
    }
    if let Some(tw) = &b.twist_deg {
        if tw.len() != kp.len() {
            return err(
                format!("{f}.twist_deg"),
                format!("{} values for {} key points", tw.len(), kp.len()),
            );
        }
        for (k, t) in tw.iter().enumerate() {
            finite(&format!("{f}.twist_deg[{k}]"), *t)?;
        }
    }
    if let Some(e2) = b.e2 {
        finite3(&format!("{f}.e2"), &e2)?;
        if norm(e2) == 0.0 {
            return err(format!("{f}.e2"), "zero vector");
        }
    }
    let e2 = match b.e2 {
        Some(e) => nalgebra::Vector3::new(e[0], e[1], e[2]),
        None => {
            let (a, c) = (kp[0], kp[kp.len() - 1]);
            let d = sub(c, a);
            if norm(d) == 0.0 {
                return err(
                    format!("{f}.key_points[{}]", kp.len() - 1),
                    "coincides with the first key point (a closed line needs 'e2')",
                );
            }
            super::key_curve::default_e2(nalgebra::Vector3::new(d[0], d[1], d[2]))
        }
    };
    use super::key_curve::{KeyCurve, KeyCurveError};
    match KeyCurve::new(kp, b.twist_deg.as_deref(), e2) {
        Ok(_) => Ok(()),
        Err(KeyCurveError::TooFew(n)) => err(
            format!("{f}.key_points"),
            format!("needs at least 2 key points, got {n}"),
        ),
        Err(KeyCurveError::Coincident(k)) => err(
            format!("{f}.key_points[{k}]"),
            format!("coincides with key point {} (the line needs distinct consecutive points)", k - 1),
        ),
        Err(KeyCurveError::HintParallel(eta)) => err(
            format!("{f}.e2"),
            format!("parallel to the reference line's tangent at eta = {eta:.4} (cannot define the section axis x2)"),
        ),
    }
}

/// A body's sections at stations (`stations`, or the stations read from `beamdyn_blade`): at least
/// two, `eta` from 0 to 1 strictly increasing, each a section of any form (a mesh not on a key-point
/// body, whose curvature and twist the analysis would need).
fn stations(f: &str, b: &Body, list: &[Station]) -> R {
    if list.len() < 2 {
        return err(
            f,
            format!(
                "needs at least 2 stations (eta = 0 and eta = 1), got {}",
                list.len()
            ),
        );
    }
    let last = list.len() - 1;
    for (k, st) in list.iter().enumerate() {
        let fe = format!("{f}[{k}].eta");
        finite(&fe, st.eta)?;
        if !(0.0..=1.0).contains(&st.eta) {
            return err(fe, format!("outside [0, 1]: {}", st.eta));
        }
        if k == 0 && st.eta != 0.0 {
            return err(
                fe,
                format!("the first station must be at 0, got {}", st.eta),
            );
        }
        if k > 0 && st.eta <= list[k - 1].eta {
            return err(
                fe,
                format!(
                    "not after the previous one ({} after {}): stations must be strictly increasing",
                    st.eta,
                    list[k - 1].eta
                ),
            );
        }
        if k == last && st.eta != 1.0 {
            return err(fe, format!("the last station must be at 1, got {}", st.eta));
        }
        let fs = format!("{f}[{k}].section");
        let s = &st.section;
        section_in(&fs, s, b.station_mesh(s, st.eta))?;
    }
    Ok(())
}

fn body(f: &str, b: &Body) -> R {
    if b.name.is_empty() {
        return err(format!("{f}.name"), "empty name");
    }
    for (k, p) in b.points.iter().enumerate() {
        finite3(&format!("{f}.points[{k}]"), p)?;
    }
    if let Some(kp) = &b.key_points {
        key_points(f, b, kp)?;
    } else if b.twist_deg.is_some() {
        return err(
            format!("{f}.twist_deg"),
            "only for a body given by 'key_points'",
        );
    }
    match &b.arc {
        None if b.key_points.is_some() => {}
        None => {
            if b.points.len() != 2 {
                return err(
                    format!("{f}.points"),
                    format!(
                        "a straight beam needs exactly 2 points (start, end), got {}",
                        b.points.len()
                    ),
                );
            }
        }
        Some(arc) => {
            if b.points.len() != 1 {
                return err(
                    format!("{f}.points"),
                    "an arc beam takes exactly 1 point (the start of the arc)",
                );
            }
            finite3(&format!("{f}.arc.center"), &arc.center)?;
            finite3(&format!("{f}.arc.axis"), &arc.axis)?;
            finite(&format!("{f}.arc.angle_deg"), arc.angle_deg)?;
            if norm(arc.axis) == 0.0 {
                return err(format!("{f}.arc.axis"), "zero vector");
            }
            let d = sub(b.points[0], arc.center);
            let n = scale(arc.axis, 1.0 / norm(arc.axis));
            let r = norm(sub(d, scale(n, dot(d, n))));
            if r <= 1e-12 * norm(d).max(1.0) {
                return err(format!("{f}.arc"), "zero radius (start point on the axis)");
            }
            if dot(d, n).abs() > 1e-9 * r {
                return err(
                    format!("{f}.arc.center"),
                    "the start point is not in the plane through the centre normal to the axis",
                );
            }
        }
    }
    let len = b.length();
    let size = b.points.iter().map(|p| norm(*p)).fold(1e-300, f64::max);
    if !len.is_finite() || len <= 1e-12 * size {
        return err(
            format!("{f}.points"),
            format!("zero-length beam (length {len:e} m)"),
        );
    }
    if b.elements == 0 {
        return err(format!("{f}.elements"), "at least one element is needed");
    }
    if !(1..=3).contains(&b.order) {
        return err(
            format!("{f}.order"),
            format!(
                "element order must be 1, 2 or 3 (2, 3 or 4 nodes), got {}",
                b.order
            ),
        );
    }
    if b.arc.is_some() && b.e2.is_some() {
        return err(
            format!("{f}.e2"),
            "not used by arc beams (their section axis x2 points toward the centre)",
        );
    }
    if let Some(e2) = b.e2 {
        finite3(&format!("{f}.e2"), &e2)?;
        for s in [0.0, 0.5, 1.0] {
            let (_, t) = b.point_at(s);
            let c = norm(cross(t, e2));
            if c <= 1e-6 * norm(e2) {
                return err(
                    format!("{f}.e2"),
                    "parallel to the beam axis (cannot define the section axis x2)",
                );
            }
        }
    }
    let given = [
        !b.section.is_empty(),
        b.stations.is_some(),
        b.beamdyn_blade.is_some(),
    ];
    if given.iter().filter(|&&g| g).count() != 1 {
        return err(
            format!("{f}.section"),
            "give exactly one of 'section', 'stations' or 'beamdyn_blade'",
        );
    }
    if let Some(list) = &b.stations {
        return stations(&format!("{f}.stations"), b, list);
    }
    if b.beamdyn_blade.is_some() {
        let Some(list) = &b.beamdyn_stations else {
            return err(
                format!("{f}.beamdyn_blade"),
                "the file was not read (read the scene with Scene::from_file or from_json_in)",
            );
        };
        return stations(&format!("{f}.beamdyn_blade.stations"), b, list);
    }
    if b.key_points.is_some() && b.section.mesh.is_some() {
        return err(
            format!("{f}.section.mesh"),
            "a body given by key_points takes an inline or section_id section (its mesh would need \
             the line's curvature and twist)",
        );
    }
    section(&format!("{f}.section"), b)
}

fn section(f: &str, b: &Body) -> R {
    section_in(f, &b.section, b.section_mesh())
}

/// Section `s` at path `f`; `mesh` is its mesh as the engine analyses it (`Body::mesh_of`).
fn section_in(f: &str, s: &Section, mesh: Option<Result<shared::Mesh, serde_json::Error>>) -> R {
    let inline = s.stiffness.is_some() || s.mass.is_some();
    let forms = inline as usize + s.mesh.is_some() as usize + s.section_id.is_some() as usize;
    if forms != 1 {
        return err(
            f,
            "give exactly one of: inline 'stiffness' + 'mass', 'mesh', or 'section_id'",
        );
    }
    // mesh and section_id sections are analysed (or fetched) by the coupling (`crate::run::coupling`); the mesh
    // must at least be Mesh JSON here, its geometry is checked by the section library with field paths
    if let Some(parsed) = mesh {
        let mesh = match parsed {
            Ok(mesh) => mesh,
            Err(e) => return err(format!("{f}.mesh"), format!("not a mesh: {e}")),
        };
        // the engine's reference line (straight or an arc) fixes the section's initial curvature; a mesh
        // of its own curvature or twist would describe a beam the engine does not model
        let given = s.mesh.as_ref().and_then(|m| m.get("initial_curvature"));
        if given.is_some_and(|k| !k.is_null()) {
            return err(
                format!("{f}.mesh.initial_curvature"),
                "set by the body's reference line (an arc of radius R gives k3 = 1/R, a straight body none); \
                 leave it out",
            );
        }
        // the section library's own checks (cheap: no assembly), with its field paths
        if let Err(e) = section_service::mesh::validate(&mesh) {
            let info = e.info();
            return match &info.field {
                Some(x) => err(format!("{f}.mesh.{x}"), info.message.clone()),
                None => err(format!("{f}.mesh"), info.message.clone()),
            };
        }
        return Ok(());
    }
    if let Some(id) = &s.section_id {
        if id.is_empty() || !id.bytes().all(|b| b.is_ascii_hexdigit()) {
            return err(format!("{f}.section_id"), "expected a hex section id");
        }
        return Ok(());
    }
    inline_section(f, s)
}

/// An inline section: both 6x6s present, symmetric positive definite.
fn inline_section(f: &str, s: &Section) -> R {
    let Some(k) = &s.stiffness else {
        return err(
            format!("{f}.stiffness"),
            "missing (inline sections need 'stiffness' and 'mass')",
        );
    };
    let Some(m) = &s.mass else {
        return err(
            format!("{f}.mass"),
            "missing (inline sections need 'stiffness' and 'mass')",
        );
    };
    check_spd(&format!("{f}.stiffness"), k, "stiffness")?;
    check_spd(&format!("{f}.mass"), m, "mass")
}

/// The node point of each body of the joint (`point` for all, or `points[k]`), after checking that the
/// joint points — node point plus `frames[k].offset` — coincide.
pub fn joint_points(scene: &Scene, f: &str, j: &Joint) -> Result<Vec<Vec3>, SceneError> {
    let nodes = match (&j.point, &j.points) {
        (Some(p), None) => {
            finite3(&format!("{f}.point"), p)?;
            vec![*p; j.bodies.len()]
        }
        (None, Some(ps)) => {
            if ps.len() != j.bodies.len() {
                return Err(SceneError::new(
                    format!("{f}.points"),
                    format!(
                        "one point per body expected ({}), got {}",
                        j.bodies.len(),
                        ps.len()
                    ),
                ));
            }
            for (k, p) in ps.iter().enumerate() {
                finite3(&format!("{f}.points[{k}]"), p)?;
            }
            ps.clone()
        }
        (Some(_), Some(_)) => {
            return Err(SceneError::new(f, "give 'point' or 'points', not both"));
        }
        (None, None) => {
            return Err(SceneError::new(
                format!("{f}.point"),
                "missing (where is the joint?)",
            ));
        }
    };
    let offsets = joint_offsets(f, j)?;
    let len = j
        .bodies
        .iter()
        .filter_map(|b| scene.body_index(b))
        .map(|i| scene.bodies[i].length())
        .fold(0.0, f64::max)
        .max(1e-300);
    let at = |k: usize| add(nodes[k], offsets[k]);
    for k in 1..nodes.len() {
        let d = norm(sub(at(k), at(0)));
        if d > 1e-9 * len + 1e-12 {
            let field = if j.point.is_some() {
                format!("{f}.point")
            } else {
                format!("{f}.points[{k}]")
            };
            return Err(SceneError::new(
                field,
                format!(
                    "joint points do not coincide ({d:.3e} m apart); to put the joint off a node give it an offset, frames[{k}].offset"
                ),
            ));
        }
    }
    Ok(nodes)
}

/// `frames[k].offset` of each body (zero without `frames`), checked finite.
fn joint_offsets(f: &str, j: &Joint) -> Result<Vec<Vec3>, SceneError> {
    let n = j.bodies.len();
    let Some(frames) = &j.frames else {
        return Ok(vec![[0.0; 3]; n]);
    };
    if frames.len() != n {
        return Err(SceneError::new(
            format!("{f}.frames"),
            format!("one frame per body expected ({n}), got {}", frames.len()),
        ));
    }
    let mut out = Vec::with_capacity(n);
    for (k, fr) in frames.iter().enumerate() {
        let o = fr.offset.unwrap_or([0.0; 3]);
        finite3(&format!("{f}.frames[{k}].offset"), &o)?;
        out.push(o);
    }
    Ok(out)
}

/// A joint frame's axes `[e1, e2, e3]`: finite, unit, pairwise orthogonal and right-handed to 1e-9.
fn orientation(field: &str, e: &[Vec3; 3]) -> R {
    for (i, v) in e.iter().enumerate() {
        finite3(&format!("{field}[{i}]"), v)?;
    }
    for i in 0..3 {
        for k in i..3 {
            let want = if i == k { 1.0 } else { 0.0 };
            let got = dot(e[i], e[k]);
            if (got - want).abs() > 1e-9 {
                let what = if i == k {
                    format!("axis e{} has length {:.9}, not 1", i + 1, got.sqrt())
                } else {
                    format!("e{}·e{} = {got:.3e}, not 0", i + 1, k + 1)
                };
                return err(
                    format!("{field}[{}]", k),
                    format!("not orthonormal: {what}"),
                );
            }
        }
    }
    if dot(cross(e[0], e[1]), e[2]) < 0.0 {
        return err(field, "left-handed (e1 × e2 = −e3)");
    }
    Ok(())
}

/// Frames, spring and slide of a joint: which kinds take them, and their numbers.
fn joint_frames(f: &str, j: &Joint) -> R {
    let Some(frames) = &j.frames else {
        return Ok(());
    };
    if matches!(j.kind, JointKind::Rigid | JointKind::Flexible) {
        return err(
            format!("{f}.frames"),
            format!(
                "not used by a {:?} joint (its points may be apart anyway)",
                j.kind
            ),
        );
    }
    joint_offsets(f, j)?;
    for (k, fr) in frames.iter().enumerate() {
        if j.bodies[k] == GROUND && fr.offset.is_some_and(|o| o != [0.0; 3]) {
            return err(
                format!("{f}.frames[{k}].offset"),
                "the ground takes no offset (its point is the other body's joint point)",
            );
        }
        if let Some(e) = &fr.orientation {
            if !j.kind.has_axis() {
                return err(
                    format!("{f}.frames[{k}].orientation"),
                    format!("not used by a {:?} joint (it has no axes)", j.kind),
                );
            }
            orientation(&format!("{f}.frames[{k}].orientation"), e)?;
        }
    }
    if let [Some(ea), Some(eb)] = [0, 1].map(|k| frames.get(k).and_then(|fr| fr.orientation)) {
        for &(ka, kb) in j.kind.dot_rows() {
            let v = dot(ea[ka], eb[kb]);
            if v.abs() > 1e-9 {
                return err(
                    format!("{f}.frames[1].orientation"),
                    format!(
                        "the two frames violate the {:?} joint at the start: e{}·e{} = {v:.3e} (first body's e{}, second's e{}), must be 0",
                        j.kind,
                        ka + 1,
                        kb + 1,
                        ka + 1,
                        kb + 1
                    ),
                );
            }
        }
    }
    Ok(())
}

/// The first orientation among a joint's frames, if any.
pub(crate) fn joint_orientation(j: &Joint) -> Option<[Vec3; 3]> {
    j.frames
        .as_ref()
        .and_then(|fs| fs.iter().find_map(|fr| fr.orientation))
}

fn joint(scene: &Scene, f: &str, j: &Joint) -> R {
    let want = if j.kind == JointKind::Clamp {
        1..=2
    } else {
        2..=2
    };
    if !want.contains(&j.bodies.len()) {
        return err(
            format!("{f}.bodies"),
            format!(
                "a {:?} joint connects {} bodies, got {}",
                j.kind,
                if j.kind == JointKind::Clamp {
                    "1 (or [ground, body])"
                } else {
                    "2"
                },
                j.bodies.len()
            ),
        );
    }
    for b in &j.bodies {
        if b != GROUND && scene.body_index(b).is_none() {
            return err(format!("{f}.bodies"), format!("unknown body '{b}'"));
        }
    }
    if j.bodies.iter().all(|b| b == GROUND) {
        return err(
            format!("{f}.bodies"),
            "a joint needs at least one body that is not ground",
        );
    }
    if j.bodies.len() == 2 && j.bodies[0] == j.bodies[1] {
        return err(
            format!("{f}.bodies"),
            format!("joins body '{}' to itself", j.bodies[0]),
        );
    }
    joint_frames(f, j)?;
    let ps = joint_points(scene, f, j)?;
    for (k, b) in j.bodies.iter().enumerate() {
        if b == GROUND {
            continue;
        }
        let body = &scene.bodies[scene.body_index(b).expect("checked")];
        if let Err(d) = body.node_at(ps[k]) {
            let field = if j.point.is_some() {
                "point".to_string()
            } else {
                format!("points[{k}]")
            };
            return err(
                format!("{f}.{field}"),
                format!("not at a node of body '{b}' (nearest node {d:.3e} m away)"),
            );
        }
    }
    let new_kind =
        j.kind.has_axis() && !matches!(j.kind, JointKind::Revolute | JointKind::DrivenRevolute);
    if new_kind && j.bodies.len() == 2 && j.bodies[1] == GROUND {
        return err(
            format!("{f}.bodies"),
            format!(
                "put \"ground\" first for a {:?} joint (the first body carries the axis)",
                j.kind
            ),
        );
    }
    let oriented = joint_orientation(j).is_some();
    if oriented && j.axis.is_some() {
        return err(
            format!("{f}.axis"),
            "give 'axis' or frames[k].orientation, not both (the orientation's e3 is the axis)",
        );
    }
    kind_field(
        f,
        "axis",
        j.axis.as_ref(),
        j.kind.has_axis() && !oriented,
        "missing (this joint needs an axis, or frames[k].orientation)",
        j.kind,
        |field, a| {
            finite3(field, a)?;
            if norm(*a) == 0.0 {
                return err(field, "zero vector");
            }
            Ok(())
        },
    )?;
    kind_field(
        f,
        "phi",
        j.phi.as_ref(),
        j.kind == JointKind::DrivenRevolute,
        "missing (a driven revolute needs phi(t))",
        j.kind,
        time_function,
    )?;
    kind_field(
        f,
        "slide",
        j.slide.as_ref(),
        j.kind == JointKind::DrivenPrismatic,
        "missing (a driven prismatic needs slide(t))",
        j.kind,
        time_function,
    )?;
    if let Some(sp) = &j.spring {
        if !matches!(j.kind, JointKind::Prismatic | JointKind::Revolute) {
            return err(
                format!("{f}.spring"),
                format!(
                    "not used by a {:?} joint (only revolute and prismatic)",
                    j.kind
                ),
            );
        }
        for (name, v) in [("stiffness", sp.stiffness), ("damping", sp.damping)] {
            finite(&format!("{f}.spring.{name}"), v)?;
            if v < 0.0 {
                return err(
                    format!("{f}.spring.{name}"),
                    format!("must be ≥ 0, got {v}"),
                );
            }
        }
    }
    kind_field(
        f,
        "stiffness",
        j.stiffness.as_ref(),
        j.kind == JointKind::Flexible,
        "missing (a flexible joint needs a 6x6 stiffness)",
        j.kind,
        |field, k| check_spd(field, k, "joint stiffness"),
    )?;
    Ok(())
}

/// A joint field `f.name` that some joint kinds need and the others must not have: `check`ed when given
/// and `needed`, `missing` when needed and absent.
fn kind_field<T>(
    f: &str,
    name: &str,
    value: Option<&T>,
    needed: bool,
    missing: &str,
    kind: JointKind,
    check: impl FnOnce(&str, &T) -> R,
) -> R {
    let field = format!("{f}.{name}");
    match (value, needed) {
        (Some(v), true) => check(&field, v),
        (None, true) => err(field, missing),
        (Some(_), false) => err(field, format!("not used by a {kind:?} joint")),
        (None, false) => Ok(()),
    }
}

fn load(scene: &Scene, f: &str, l: &Load) -> R {
    match l {
        Load::Gravity { g } => finite3(&format!("{f}.g"), g),
        Load::NodalLoad {
            body,
            point,
            force,
            moment,
            time,
            ..
        } => {
            let Some(bi) = scene.body_index(body) else {
                return err(format!("{f}.body"), format!("unknown body '{body}'"));
            };
            finite3(&format!("{f}.point"), point)?;
            finite3(&format!("{f}.force"), force)?;
            finite3(&format!("{f}.moment"), moment)?;
            if let Err(d) = scene.bodies[bi].node_at(*point) {
                return err(
                    format!("{f}.point"),
                    format!("not at a node of body '{body}' (nearest node {d:.3e} m away)"),
                );
            }
            time_function(&format!("{f}.time"), time)
        }
        Load::LineLoad {
            body,
            force,
            distribution,
            time,
            ..
        } => {
            if scene.body_index(body).is_none() {
                return err(format!("{f}.body"), format!("unknown body '{body}'"));
            }
            finite3(&format!("{f}.force"), force)?;
            if let Some(d) = distribution {
                let g = format!("{f}.distribution");
                if d.eta.len() < 2 {
                    return err(format!("{g}.eta"), "needs at least 2 values (0 and 1)");
                }
                if d.factor.len() != d.eta.len() {
                    return err(
                        format!("{g}.factor"),
                        format!("{} values for {} eta values", d.factor.len(), d.eta.len()),
                    );
                }
                for (k, (&e, &v)) in d.eta.iter().zip(&d.factor).enumerate() {
                    finite(&format!("{g}.eta[{k}]"), e)?;
                    finite(&format!("{g}.factor[{k}]"), v)?;
                    if k > 0 && e <= d.eta[k - 1] {
                        return err(
                            format!("{g}.eta[{k}]"),
                            format!("not after the previous one ({e} <= {})", d.eta[k - 1]),
                        );
                    }
                }
                if d.eta[0] != 0.0 {
                    return err(format!("{g}.eta[0]"), "must be 0 (the body's first point)");
                }
                let last = d.eta.len() - 1;
                if d.eta[last] != 1.0 {
                    return err(
                        format!("{g}.eta[{last}]"),
                        "must be 1 (the body's last point)",
                    );
                }
            }
            time_function(&format!("{f}.time"), time)
        }
    }
}

/// A time function's numbers are finite, its durations positive, its knots and segment starts strictly
/// increasing (each failure names the field under `f`: `joints[3].phi.times[4]`).
pub fn time_function(f: &str, tf: &TimeFunction) -> R {
    let increasing = |field: &str, xs: &[f64]| -> R {
        for (k, x) in xs.iter().enumerate() {
            finite(&format!("{field}[{k}]"), *x)?;
            if k > 0 && *x <= xs[k - 1] {
                return err(
                    format!("{field}[{k}]"),
                    format!(
                        "not after the previous one ({x} <= {}); times must increase strictly",
                        xs[k - 1]
                    ),
                );
            }
        }
        Ok(())
    };
    match tf {
        TimeFunction::Constant { value } => finite(&format!("{f}.value"), *value),
        TimeFunction::Ramp { t_rise } => positive(&format!("{f}.t_rise"), *t_rise),
        TimeFunction::Triangle { t_peak, t_end } => {
            positive(&format!("{f}.t_peak"), *t_peak)?;
            positive(&format!("{f}.t_end"), *t_end)?;
            if t_end <= t_peak {
                return err(format!("{f}.t_end"), "must be after t_peak");
            }
            Ok(())
        }
        TimeFunction::ConstantRate { rate, phi0 } => {
            finite(&format!("{f}.rate"), *rate)?;
            finite(&format!("{f}.phi0"), *phi0)
        }
        TimeFunction::SmoothRamp { rate, ramp_time } => {
            finite(&format!("{f}.rate"), *rate)?;
            positive(&format!("{f}.ramp_time"), *ramp_time)
        }
        TimeFunction::Table {
            times,
            values,
            derivatives,
            interpolation,
        } => {
            if times.len() < 2 {
                return err(
                    format!("{f}.times"),
                    format!("at least two knots are needed, got {}", times.len()),
                );
            }
            increasing(&format!("{f}.times"), times)?;
            let same_length = |name: &str, xs: &[f64]| -> R {
                if xs.len() != times.len() {
                    return err(
                        format!("{f}.{name}"),
                        format!(
                            "{} entries for {} times (one per time expected)",
                            xs.len(),
                            times.len()
                        ),
                    );
                }
                for (k, x) in xs.iter().enumerate() {
                    finite(&format!("{f}.{name}[{k}]"), *x)?;
                }
                Ok(())
            };
            same_length("values", values)?;
            if let Some(d) = derivatives {
                if *interpolation == Interpolation::Linear {
                    return err(
                        format!("{f}.derivatives"),
                        "not used by 'linear' interpolation (slopes are for cubic_hermite)",
                    );
                }
                same_length("derivatives", d)?;
            }
            Ok(())
        }
        TimeFunction::Harmonic {
            amplitude,
            frequency,
            phase,
            offset,
        } => {
            finite(&format!("{f}.amplitude"), *amplitude)?;
            finite(&format!("{f}.frequency"), *frequency)?;
            if *frequency < 0.0 {
                return err(
                    format!("{f}.frequency"),
                    format!("must not be negative, got {frequency} Hz"),
                );
            }
            finite(&format!("{f}.phase"), *phase)?;
            finite(&format!("{f}.offset"), *offset)
        }
        TimeFunction::CosineRamp {
            target,
            duration,
            initial,
        } => {
            finite(&format!("{f}.target"), *target)?;
            positive(&format!("{f}.duration"), *duration)?;
            finite(&format!("{f}.initial"), *initial)
        }
        TimeFunction::Piecewise { segments } => {
            if segments.is_empty() {
                return err(format!("{f}.segments"), "empty (give at least one segment)");
            }
            for (k, s) in segments.iter().enumerate() {
                let sf = format!("{f}.segments[{k}]");
                finite(&format!("{sf}.start"), s.start)?;
                if k > 0 && s.start <= segments[k - 1].start {
                    return err(
                        format!("{sf}.start"),
                        format!(
                            "not after the previous segment's start ({} <= {}); starts must increase strictly",
                            s.start,
                            segments[k - 1].start
                        ),
                    );
                }
                time_function(&format!("{sf}.function"), &s.function)?;
            }
            Ok(())
        }
        TimeFunction::Delay { delay, function } => {
            finite(&format!("{f}.delay"), *delay)?;
            if *delay < 0.0 {
                return err(
                    format!("{f}.delay"),
                    format!("must not be negative, got {delay} s"),
                );
            }
            time_function(&format!("{f}.function"), function)
        }
    }
}

fn integrator(i: &IntegratorSpec) -> R {
    let f = "integrator";
    if let Some(tol) = i.tolerance {
        positive(&format!("{f}.tolerance"), tol)?;
        if tol >= 1.0 {
            return err(
                format!("{f}.tolerance"),
                format!("a relative error target below 1 is expected, got {tol}"),
            );
        }
    }
    if let Some(dt) = i.dt {
        positive(&format!("{f}.dt"), dt)?;
    }
    if let Some(nt) = i.newton_tolerance {
        positive(&format!("{f}.newton_tolerance"), nt)?;
    }
    if let Some(o) = i.output_interval {
        positive(&format!("{f}.output_interval"), o)?;
    }
    if i.scheme == Scheme::Static {
        if let Some(n) = i.load_steps {
            if n == 0 {
                return err(
                    format!("{f}.load_steps"),
                    "at least one load step is needed",
                );
            }
        }
        return Ok(());
    }
    if i.load_steps.is_some() {
        return err(format!("{f}.load_steps"), "only used by scheme 'static'");
    }
    let Some(t_end) = i.t_end else {
        return err(
            format!("{f}.t_end"),
            "missing (dynamic runs need an end time)",
        );
    };
    positive(&format!("{f}.t_end"), t_end)?;
    match (i.dt, i.tolerance) {
        (None, None) => err(
            format!("{f}.dt"),
            "give a fixed 'dt' or a step-control 'tolerance' (with an optional initial 'dt')",
        ),
        (Some(dt), _) if dt > t_end => err(
            format!("{f}.dt"),
            format!("larger than t_end ({dt} > {t_end})"),
        ),
        _ => Ok(()),
    }
}

fn coupling(c: &Coupling) -> R {
    positive("coupling.tolerance", c.tolerance)?;
    if c.max_iterations == 0 {
        return err("coupling.max_iterations", "at least one pass is needed");
    }
    match c.mode {
        CouplingMode::Linear | CouplingMode::Outer | CouplingMode::Inline => Ok(()),
    }
}

fn sensor(scene: &Scene, f: &str, s: &Sensor) -> R {
    if s.name.is_empty() {
        return err(format!("{f}.name"), "empty name");
    }
    if let Some(list) = &s.components {
        let all = s.kind.components();
        if list.is_empty() {
            return err(format!("{f}.components"), "empty list");
        }
        for (k, c) in list.iter().enumerate() {
            if !all.contains(&c.as_str()) {
                return err(
                    format!("{f}.components[{k}]"),
                    format!(
                        "unknown component '{c}' (expected one of {})",
                        all.join(", ")
                    ),
                );
            }
        }
    }
    let need_body = matches!(
        s.kind,
        SensorKind::PointDisplacement
            | SensorKind::PointRotation
            | SensorKind::SectionalForces
            | SensorKind::Strains
    );
    let body = match (&s.body, need_body) {
        (Some(b), true) => match scene.body_index(b) {
            Some(i) => Some(&scene.bodies[i]),
            None => return err(format!("{f}.body"), format!("unknown body '{b}'")),
        },
        (None, true) => {
            return err(
                format!("{f}.body"),
                format!("missing (a {:?} sensor needs a body)", s.kind),
            )
        }
        (Some(_), false) => {
            return err(
                format!("{f}.body"),
                format!("not used by a {:?} sensor", s.kind),
            )
        }
        (None, false) => None,
    };
    match s.kind {
        SensorKind::PointDisplacement | SensorKind::PointRotation => {
            let Some(p) = &s.point else {
                return err(format!("{f}.point"), "missing (point sensors need a point)");
            };
            finite3(&format!("{f}.point"), p)?;
            let b = body.expect("checked");
            if let Err(d) = b.node_at(*p) {
                return err(
                    format!("{f}.point"),
                    format!(
                        "not at a node of body '{}' (nearest node {d:.3e} m away)",
                        b.name
                    ),
                );
            }
            if s.station.is_some() {
                return err(
                    format!("{f}.station"),
                    "point sensors take a 'point', not a station",
                );
            }
        }
        SensorKind::SectionalForces | SensorKind::Strains => {
            let Some(st) = s.station else {
                return err(
                    format!("{f}.station"),
                    "missing (fraction of the body length, 0..1)",
                );
            };
            station(&format!("{f}.station"), st)?;
            if s.point.is_some() {
                return err(
                    format!("{f}.point"),
                    "sectional sensors take a 'station', not a point",
                );
            }
        }
        SensorKind::JointRotation => joint_of_kind(
            scene,
            f,
            s,
            |k| {
                matches!(
                    k,
                    JointKind::Revolute
                        | JointKind::DrivenRevolute
                        | JointKind::Cylindrical
                        | JointKind::Planar
                )
            },
            "a revolute joint",
            "relative rotation",
        )?,
        SensorKind::JointSlide => joint_of_kind(
            scene,
            f,
            s,
            |k| {
                matches!(
                    k,
                    JointKind::Prismatic | JointKind::DrivenPrismatic | JointKind::Cylindrical
                )
            },
            "a prismatic or cylindrical joint",
            "a slide",
        )?,
        SensorKind::Energy => {}
    }
    if let Some(fr) = &s.frame {
        sensor_frame(scene, &format!("{f}.frame"), s.kind, fr)?;
    }
    if s.joint.is_some() && !matches!(s.kind, SensorKind::JointRotation | SensorKind::JointSlide) {
        return err(
            format!("{f}.joint"),
            format!("not used by a {:?} sensor", s.kind),
        );
    }
    Ok(())
}

/// A joint sensor's `joint`: present, a joint of the scene, and of a kind `allowed` accepts (`needs` names them,
/// `what` is the quantity the sensor reads).
fn joint_of_kind(
    scene: &Scene,
    f: &str,
    s: &Sensor,
    allowed: impl Fn(JointKind) -> bool,
    needs: &str,
    what: &str,
) -> R {
    let Some(jn) = &s.joint else {
        return err(format!("{f}.joint"), format!("missing (name of {needs})"));
    };
    match scene.joints.iter().find(|j| j.name.as_deref() == Some(jn)) {
        None => err(format!("{f}.joint"), format!("unknown joint '{jn}'")),
        Some(j) if !allowed(j.kind) => err(
            format!("{f}.joint"),
            format!("joint '{jn}' is {:?}; {what} needs {needs}", j.kind),
        ),
        Some(_) => Ok(()),
    }
}

/// A point sensor's moving frame: `joint` alone, or `body` with `point` at a node of it.
fn sensor_frame(scene: &Scene, f: &str, kind: SensorKind, fr: &SensorFrame) -> R {
    if !matches!(
        kind,
        SensorKind::PointDisplacement | SensorKind::PointRotation
    ) {
        return err(
            f,
            format!("not used by a {kind:?} sensor (frames are for point sensors)"),
        );
    }
    match (&fr.joint, &fr.body) {
        (Some(jn), None) => {
            if fr.point.is_some() {
                return err(
                    format!("{f}.point"),
                    "not used with 'joint' (the joint fixes the point)",
                );
            }
            let Some(j) = scene.joints.iter().find(|j| j.name.as_deref() == Some(jn)) else {
                return err(format!("{f}.joint"), format!("unknown joint '{jn}'"));
            };
            if frame_node(scene, fr).is_none() {
                return err(
                    format!("{f}.joint"),
                    format!("joint '{jn}' has no body besides ground ({:?})", j.bodies),
                );
            }
            Ok(())
        }
        (None, Some(b)) => {
            let Some(bi) = scene.body_index(b) else {
                return err(format!("{f}.body"), format!("unknown body '{b}'"));
            };
            let Some(p) = &fr.point else {
                return err(
                    format!("{f}.point"),
                    "missing (the node of the body that carries the frame)",
                );
            };
            finite3(&format!("{f}.point"), p)?;
            if let Err(d) = scene.bodies[bi].node_at(*p) {
                return err(
                    format!("{f}.point"),
                    format!("not at a node of body '{b}' (nearest node {d:.3e} m away)"),
                );
            }
            Ok(())
        }
        (Some(_), Some(_)) => err(f, "give 'joint', or 'body' with 'point', not both"),
        (None, None) => err(f, "give 'joint', or 'body' with 'point'"),
    }
}

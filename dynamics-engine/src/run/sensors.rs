//! Sensors: sample the model state into the scene's CSV columns (docs/scene-format.md, docs/cli.md).
//!
//! - point displacement: `x(t) − X` of the node at the sensor point, global frame, m;
//! - point rotation: rotation vector of `Q(t)·Q0ᵀ` (global frame, rad, |r| ≤ π);
//! - joint rotation: the core's unwrapped relative rotation φ of a revolute joint (rad), with the
//!   sign fixed by `build.rs` so that it is "second body relative to first" as in the scene;
//! - sectional forces / strains: `Model::section_at` at `station·L`, i.e. the Gauss-point values
//!   of the element containing the station, Lagrange-interpolated (extrapolated to the ends);
//!   forces in the local deformed section axes `[F1, F2, F3, M1, M2, M3]`, strains
//!   `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`;
//! - energy: kinetic, strain and total mechanical energy (kinetic + strain + gravity), J.
use crate::model::{BeamId, Energies, JointId, Model, NodeId, M3, V3};
use crate::scene::{Built, Scene, SceneError, SensorKind};
use nalgebra::Rotation3;

enum Probe {
    Displacement { node: NodeId, x0: V3 },
    Rotation { node: NodeId, q0: M3 },
    Joint { id: JointId, sign: f64 },
    Section { beam: BeamId, s: f64, strains: bool },
    Energy,
}

struct Item {
    probe: Probe,
    /// Selected component indices (see `SensorKind::components`).
    sel: Vec<usize>,
}

/// All sensors of a scene, ready to sample a model.
pub struct SensorSet {
    items: Vec<Item>,
    pub columns: Vec<String>,
}

impl SensorSet {
    /// Resolve every sensor of a validated scene against the built model (reference state).
    pub fn new(scene: &Scene, built: &Built) -> Result<SensorSet, SceneError> {
        let mut items = Vec::new();
        for (i, s) in scene.sensors.iter().enumerate() {
            let f = format!("sensors[{i}]");
            let body = |field: &str| -> Result<usize, SceneError> {
                let name = s.body.as_deref().unwrap_or("");
                scene.body_index(name).ok_or_else(|| {
                    SceneError::new(format!("{f}.{field}"), format!("unknown body '{name}'"))
                })
            };
            let probe = match s.kind {
                SensorKind::PointDisplacement | SensorKind::PointRotation => {
                    let bi = body("body")?;
                    let p = s
                        .point
                        .ok_or_else(|| SceneError::new(format!("{f}.point"), "missing"))?;
                    let node = built.node(scene, bi, p)?;
                    if s.kind == SensorKind::PointDisplacement {
                        Probe::Displacement {
                            node,
                            x0: built.model.position(node),
                        }
                    } else {
                        Probe::Rotation {
                            node,
                            q0: built.model.triad(node),
                        }
                    }
                }
                SensorKind::SectionalForces | SensorKind::Strains => {
                    let bi = body("body")?;
                    let st = s
                        .station
                        .ok_or_else(|| SceneError::new(format!("{f}.station"), "missing"))?;
                    let h = &built.beams[bi];
                    Probe::Section {
                        beam: h.id,
                        s: (st * h.length).clamp(0.0, h.length),
                        strains: s.kind == SensorKind::Strains,
                    }
                }
                SensorKind::JointRotation => {
                    let jn = s.joint.as_deref().unwrap_or("");
                    let ji = scene
                        .joints
                        .iter()
                        .position(|j| j.name.as_deref() == Some(jn))
                        .ok_or_else(|| {
                            SceneError::new(format!("{f}.joint"), format!("unknown joint '{jn}'"))
                        })?;
                    let (id, sign) = built.joints[ji];
                    Probe::Joint { id, sign }
                }
                SensorKind::Energy => Probe::Energy,
            };
            items.push(Item {
                probe,
                sel: s.selected(),
            });
        }
        Ok(SensorSet {
            items,
            columns: scene.columns(),
        })
    }

    /// Sample every column into `out` (cleared first). Errors name the sensor that failed.
    pub fn sample(
        &self,
        model: &Model,
        energies: &Energies,
        out: &mut Vec<f64>,
    ) -> Result<(), String> {
        out.clear();
        for it in &self.items {
            let full: [f64; 6] = match &it.probe {
                Probe::Displacement { node, x0 } => {
                    let d = model.position(*node) - x0;
                    [d.x, d.y, d.z, 0.0, 0.0, 0.0]
                }
                Probe::Rotation { node, q0 } => {
                    let r = Rotation3::from_matrix_unchecked(model.triad(*node) * q0.transpose());
                    let v = r.scaled_axis();
                    [v.x, v.y, v.z, 0.0, 0.0, 0.0]
                }
                Probe::Joint { id, sign } => {
                    let phi = model.joint_rotation(*id).ok_or_else(|| {
                        format!("joint '{}' has no relative rotation", model.joint_name(*id))
                    })?;
                    [sign * phi, 0.0, 0.0, 0.0, 0.0, 0.0]
                }
                Probe::Section { beam, s, strains } => {
                    let st = model.section_at(*beam, *s).map_err(|e| e.to_string())?;
                    let v = if *strains { st.strain } else { st.force };
                    [v[0], v[1], v[2], v[3], v[4], v[5]]
                }
                Probe::Energy => [
                    energies.kinetic,
                    energies.strain,
                    energies.total(),
                    0.0,
                    0.0,
                    0.0,
                ],
            };
            out.extend(it.sel.iter().map(|&k| full[k]));
        }
        Ok(())
    }
}

//! What the model reports about its current state: node kinematics, momenta, energies, sectional
//! states of the beams, joint angles, multipliers and loads, constraint violations.
use super::{BeamId, DynError, Energies, JointId, Model, NodeId, SectionState};
use crate::elements::inertia::offset_of;
use crate::math::{M3, V3, V6};

impl Model {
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

    /// Energies of the current state (J).
    pub fn energies(&self) -> Energies {
        let kinetic = self
            .nodes
            .iter()
            .map(|n| 0.5 * n.nu.dot(&(n.mass * n.nu)))
            .sum();
        let gravity = self
            .nodes
            .iter()
            .map(|n| {
                let (m, eta) = offset_of(&n.mass);
                -m * self.gravity.dot(&(n.x + n.q * eta))
            })
            .sum();
        Energies {
            kinetic,
            strain: self.strain_energy(),
            gravity,
            driver_work: self.driver_work,
            damper_work: self.damper_work,
            external_work: self.external_work,
        }
    }

    /// Sectional states at the Gauss points of a beam, ordered by arclength.
    pub fn beam_sections(&self, beam: BeamId) -> Vec<SectionState> {
        let Some(b) = self.beams.get(beam.0) else {
            return Vec::new();
        };
        b.elements
            .iter()
            .flat_map(|&e| self.elements[e].gauss.iter())
            .map(|g| SectionState {
                s: g.s,
                strain: g.strain,
                force: g.force,
            })
            .collect()
    }

    /// Sectional state at reference arclength `s` of a beam: Lagrange interpolation (or extrapolation,
    /// e.g. to the root) of the Gauss-point values of the element containing `s`. With reduced
    /// integration the Gauss values are the accurate ones; a linear element gives its constant value.
    pub fn section_at(&self, beam: BeamId, s: f64) -> Result<SectionState, DynError> {
        let b = self
            .beams
            .get(beam.0)
            .ok_or_else(|| DynError::input(format!("beam {}", beam.0), "unknown beam"))?;
        if !(s.is_finite() && s >= -1e-12 && s <= b.length * (1.0 + 1e-12)) {
            return Err(DynError::input(
                format!("beam '{}' station", b.name),
                format!("s = {s} outside [0, {}]", b.length),
            ));
        }
        let ne = b.elements.len();
        let le = b.length / ne as f64;
        let ie = ((s / le).floor() as usize).min(ne - 1);
        let el = &self.elements[b.elements[ie]];
        let mut strain = V6::zeros();
        let mut force = V6::zeros();
        for (i, gi) in el.gauss.iter().enumerate() {
            let mut l = 1.0;
            for (j, gj) in el.gauss.iter().enumerate() {
                if i != j {
                    l *= (s - gj.s) / (gi.s - gj.s);
                }
            }
            strain += gi.strain * l;
            force += gi.force * l;
        }
        Ok(SectionState { s, strain, force })
    }

    /// Strain energy of the beams, flexible joints and joint springs (J).
    pub fn strain_energy(&self) -> f64 {
        let beams: f64 = self
            .elements
            .iter()
            .map(|e| e.strain_energy(self.beams[e.beam].law.as_ref(), self.t))
            .sum();
        let springs = self.joints.iter().filter(|j| j.spring.is_some());
        if springs.clone().next().is_none() {
            return beams;
        }
        beams
            + springs
                .map(|j| j.spring_energy(j.a.map(|a| &self.nodes[a]), &self.nodes[j.b]))
                .sum::<f64>()
    }

    /// Slide of a prismatic-type joint (m, b relative to a along the axis, zero at the reference);
    /// None for other joints.
    pub fn joint_slide(&self, j: JointId) -> Option<f64> {
        let jt = self.joints.get(j.0)?;
        use crate::elements::joints::Row;
        (jt.rows.contains(&Row::Trans(0)) && jt.rows.contains(&Row::Trans(1)))
            .then(|| jt.slide_now(jt.a.map(|a| &self.nodes[a]), &self.nodes[jt.b]))
    }

    /// Relative rotation φ of a revolute-type joint (rad, unwrapped over the run, b relative to a about
    /// the axis); None for other joints.
    pub fn joint_rotation(&self, j: JointId) -> Option<f64> {
        self.joints.get(j.0).and_then(|j| j.phi)
    }
    /// Physical multipliers of a joint in row order (position rows: global force on b... as
    /// `B^T λ`; see module docs), last converged step.
    pub fn joint_multipliers(&self, j: JointId) -> &[f64] {
        self.joints
            .get(j.0)
            .map(|j| j.lambda.as_slice())
            .unwrap_or(&[])
    }
    /// Joint load of a flexible joint: `C s` in a's reference body frame, ordered
    /// `[F1, F2, F3, M1, M2, M3]` (force and moment on b), last converged state; None otherwise.
    pub fn flexible_joint_force(&self, j: JointId) -> Option<V6> {
        let e = self.joints.get(j.0)?.flex_element?;
        Some(self.elements[e].gauss[0].force)
    }
    /// Name of a joint.
    pub fn joint_name(&self, j: JointId) -> &str {
        self.joints.get(j.0).map(|j| j.name.as_str()).unwrap_or("")
    }
    /// Largest constraint violation over all joints: (position in m, orientation rows dimensionless).
    pub fn constraint_violation(&self) -> (f64, f64) {
        let mut out = (0.0f64, 0.0f64);
        for j in &self.joints {
            let na = j.a.map(|a| &self.nodes[a]);
            let (p, a) = j.violation(na, &self.nodes[j.b], self.t);
            out.0 = out.0.max(p);
            out.1 = out.1.max(a);
        }
        out
    }
}

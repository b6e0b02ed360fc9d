//! Energies of the current state: kinetic `½ Σ nuᵀ M nu` (lumped nodal masses), strain `Σ_g w_g u(ε_g)`,
//! gravity `−Σ m g·(x + Q η)`, plus the accumulated driver and external work (schemes §4–§6).
use crate::inertia::offset_of;
use crate::model::{Energies, Model};

impl Model {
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
            external_work: self.external_work,
        }
    }
}

//! Small models for the unit tests of the layers above.
use std::sync::Arc;

use nalgebra::{Matrix6, Vector6};

use super::{BeamGeometry, BeamHandle, BeamSpec, ElementOrder, Model};
use crate::math::V3;

/// A straight beam from the origin to (1, 0, 0), section axis 2 along y, two quadratic elements,
/// with the diagonal stiffness `k6` and sectional mass `mass` (both `[v*; w*]`-ordered diagonals).
pub(crate) fn unit_beam(k6: Vector6<f64>, mass: Vector6<f64>) -> (Model, BeamHandle) {
    let mut m = Model::new();
    let b = m
        .add_beam(BeamSpec {
            name: "b".into(),
            geometry: BeamGeometry::Straight {
                start: V3::zeros(),
                end: V3::x(),
                e2: V3::y(),
            },
            n_elements: 2,
            order: ElementOrder::Quadratic,
            law: Arc::new(vamflex_law::LinearLaw {
                k6: Matrix6::from_diagonal(&k6),
            }),
            mass: Matrix6::from_diagonal(&mass),
        })
        .unwrap();
    (m, b)
}

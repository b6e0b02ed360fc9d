//! Planar joint: the gap between the joint points along a's axis e3 stays zero, `(Q_a ē_3)·(p_a − p_b) = 0`,
//! and `e_a3 ∥ e_b3`: b slides in the plane normal to the axis and turns about it (3 rows).
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    vec![Row::Trans(2), Row::Dot(2, 0), Row::Dot(2, 1)]
}

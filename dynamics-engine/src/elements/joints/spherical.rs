//! Spherical joint: coincident points, 3 position rows.
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    vec![Row::Pos(0), Row::Pos(1), Row::Pos(2)]
}

//! Universal (Cardan) joint: coincident points and `e_a1·e_b2 = 0`. The cross's pins are e1 of a's
//! joint frame and e2 of b's; keeping them perpendicular leaves the two rotations about the pins and
//! transmits the rotation about the shafts (e3 of each frame).
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    vec![Row::Pos(0), Row::Pos(1), Row::Pos(2), Row::Dot(0, 1)]
}

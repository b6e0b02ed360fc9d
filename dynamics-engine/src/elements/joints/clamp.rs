//! Clamp: node b fixed to the ground (or to node a at a coincident point): 3 position rows and 3
//! orientation rows `e_a2·e_b3 = e_a3·e_b1 = e_a1·e_b2 = 0` (the three off-diagonal relative-rotation
//! components; unique near the reference orientation).
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    vec![
        Row::Pos(0),
        Row::Pos(1),
        Row::Pos(2),
        Row::Dot(1, 2),
        Row::Dot(2, 0),
        Row::Dot(0, 1),
    ]
}

//! Revolute joint (seed eqs. (15)–(17)): coincident points and `e_a3·e_b1 = e_a3·e_b2 = 0`, which keeps
//! b's axis e_b3 parallel to a's e_a3. The relative rotation φ (b relative to a about e3) is the joint
//! coordinate: `e_a1·e_b1 = cos φ`, `e_a1·e_b2 = −sin φ`.
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    vec![
        Row::Pos(0),
        Row::Pos(1),
        Row::Pos(2),
        Row::Dot(2, 0),
        Row::Dot(2, 1),
    ]
}

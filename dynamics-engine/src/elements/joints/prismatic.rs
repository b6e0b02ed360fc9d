//! Prismatic, driven prismatic and cylindrical joints. The translation rows `(Q_a ē_k)·(p_a − p_b)`,
//! k = 1, 2, keep b's joint point on a's axis e3; the prismatic locks the relative rotation with the
//! clamp's orientation rows, the cylindrical keeps only `e_a3 ∥ e_b3` (the revolute's rows). The
//! slide `s = e_a3·(p_b − p_a)` is the joint coordinate (zero at the reference).
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    vec![
        Row::Trans(0),
        Row::Trans(1),
        Row::Dot(1, 2),
        Row::Dot(2, 0),
        Row::Dot(0, 1),
    ]
}

/// The prismatic rows plus `e_a3·(p_a − p_b) + s(t) = 0`; its E_t is `s(t1) − s(t0)`, so the driver
/// work is `λ (s(t1) − s(t0))`.
pub(crate) fn driven_rows() -> Vec<Row> {
    let mut r = rows();
    r.push(Row::Slide);
    r
}

pub(crate) fn cylindrical_rows() -> Vec<Row> {
    vec![Row::Trans(0), Row::Trans(1), Row::Dot(2, 0), Row::Dot(2, 1)]
}

//! Driven revolute: the revolute rows plus `g11 sin φ(t) + g12 cos φ(t) = 0` (docs/theory/beams-and-joints.md §4). Its explicit
//! time part E_t gives the exact driver work `W = λ E_t`, and the EPS energy balance E_f − E_i = W.
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    let mut r = super::revolute::rows();
    r.push(Row::Drive);
    r
}

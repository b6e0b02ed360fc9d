//! Rigid connection: the clamp rows with the offset of b frozen in a's body frame.
use super::Row;

pub(crate) fn rows() -> Vec<Row> {
    super::clamp::rows()
}

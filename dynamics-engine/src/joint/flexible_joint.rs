//! Flexible joint (seed eqs. (13)–(14)). Not implemented yet: `add_joint` returns an error naming the
//! joint, so a scene using it fails clearly instead of running with a wrong model.
use crate::model::{DynError, JointId, M6};

pub(crate) fn unsupported(item: &str, _k6: &M6) -> Result<JointId, DynError> {
    Err(DynError::input(
        item,
        "the flexible joint is not implemented in this version",
    ))
}

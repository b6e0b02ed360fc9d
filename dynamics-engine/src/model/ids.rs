//! Handles of the model's items: indices into its node, beam and joint lists, valid for the model that
//! returned them.
/// Handle of a node (index into the model's node list).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NodeId(pub usize);
/// Handle of a beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BeamId(pub usize);
/// Handle of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct JointId(pub usize);

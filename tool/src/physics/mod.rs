//! Physics the core's model leaves out: the effect catalogue shared by the simulator (which applies
//! it) and the diagnosis (which fits it).
pub mod effects;

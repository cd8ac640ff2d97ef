//! Physics the core's model leaves out, and the one plant built on the core's: the effect
//! catalogue, the validated vehicle for any number of rotors, the motor lag of eq. (7) behind a
//! transport delay, and the plant evaluation shared by the simulator (which integrates it) and the
//! diagnosis (which fits it).
pub mod effects;
pub mod motors;
pub mod plant;
pub mod vehicle;

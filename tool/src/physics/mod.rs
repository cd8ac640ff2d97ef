//! Physics the core's model leaves out: the effect catalogue shared by the simulator (which applies
//! it) and the diagnosis (which fits it). [`registry`] says what each effect is (id, parameters,
//! bounds, tolerances, hook); [`effects`] holds the parameterized effects and their hooks.
//!
//! `physics` depends on no other module of the tool: the vehicle model, the simulator, the
//! diagnosis, the blind generator and the scorer build on it.
pub mod effects;
pub mod registry;

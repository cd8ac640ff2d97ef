//! Physics the core's model leaves out, and the one plant built on the core's: the effect catalogue
//! shared by the simulator (which applies it) and the diagnosis (which fits it), the validated
//! vehicle for any number of rotors, the motor lag of eq. (7) behind a transport delay, and the plant
//! evaluation the simulator integrates and the diagnosis fits. [`registry`] says what each effect is
//! (id, parameters, bounds, tolerances, hook); [`effects`] holds the parameterized effects and their
//! hooks; [`features`] the residual channels and the feature vocabulary of discovered terms (physics outside the catalogue); [`vehicle`], [`motors`] and [`plant`] the plant.
//!
//! `physics` depends on no other module of the tool: the vehicle model (which builds the
//! [`vehicle::Vehicle`] and [`plant::Plant`] of a model file), the simulator, the diagnosis, the
//! blind generator and the scorer build on it.
pub mod effects;
pub mod features;
pub mod motors;
pub mod plant;
pub mod registry;
pub mod vehicle;

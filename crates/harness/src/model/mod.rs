//! Layer 2: what a system is: its state layout, its map onto the engine, its stages and their
//! forms, its events and printed quantities. Declarations only: nothing here steps a model.

pub mod bind;
pub mod derivation;
pub mod edit;
pub mod engine_map;
pub mod events;
pub mod forms;
pub mod layout;
pub mod quantity;
pub mod sym;
pub mod system;
pub mod terms;

//! spreadscope: a discrete-element simulator of roller spreading of PA12 / short carbon
//! fibre powder in selective laser sintering (see SPEC.md for the model).
//!
//! The library holds the engine, scenes, metrics and the offscreen renderer; the binary in
//! `ui/` holds the command line and the interactive explorer.

#![recursion_limit = "256"]

pub mod bodies;
pub mod contact;
pub mod error;
pub mod material;
pub mod metrics;
pub mod neighbours;
pub mod particles;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod spread;
pub mod study;
pub mod table;
pub mod verify;
pub mod walls;

pub use error::SimError;
pub use sim::{SimConfig, Simulation};

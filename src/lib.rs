//! locspace-gpu: the localization space of a landmark-based robot
//! (Pradalier & Sekhavat, "Localization Space"), on a voxel grid over
//! (x, y, theta), computed with WGSL compute shaders or on the CPU.
//!
//! Data flow, one module per stage:
//! [`scene`] -> [`grid`] -> [`visibility`] -> [`layers`] -> [`measures`] ->
//! [`output`]; [`engine`] drives the stages on a backend ([`gpu`] or the
//! CPU reference); [`pose`] is the independent judge used by tests.
//! docs/DESIGN.md is the contract; ARCHITECTURE.md says how the code keeps it.

#[macro_use]
mod wide;

pub mod engine;
pub mod error;
pub mod fmt;
pub mod geometry;
pub mod gpu;
pub mod graph;
pub mod grid;
pub mod layers;
pub mod live;
pub mod map;
pub mod measures;
pub mod memory;
mod named;
pub mod optimize;
pub mod output;
pub mod planner;
pub mod pose;
pub mod render;
pub mod robot;
pub mod route;
pub mod scene;
pub mod text;
pub mod visibility;

pub use engine::{BackendChoice, Build, Engine};
pub use error::{Error, FolderProblem, Result};
pub use scene::{Scene, SceneOverrides};

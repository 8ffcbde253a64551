//! The `marrow` application crate: the egui shell ([`app`]) and the 3D brush ([`brush`]);
//! the binary (`main.rs`) adds the command line.

pub mod app;
pub mod autosave;
pub mod brush;
pub mod files;
pub mod history;

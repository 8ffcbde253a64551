//! The `marrow` application crate: the egui shell ([`app`], which composes the rooms below)
//! and the 3D brush ([`brush`]); the binary (`main.rs`, `cli/`) adds the command line.

pub mod app;
pub mod autosave;
pub mod background;
pub mod browser;
pub mod brush;
pub mod character;
pub mod commands;
pub mod dialogs;
pub mod document;
pub mod files;
pub mod gpu;
pub mod history;
pub mod jobs;
pub mod paint_space;
pub mod panels;
pub mod playback;
pub mod prefs;
pub mod preview;
pub mod tools;
pub mod view;

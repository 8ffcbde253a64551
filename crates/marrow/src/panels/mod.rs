//! The window's panels. Each lays out its part of the window from the rooms it reads, edits
//! the view and tool state it owns directly, and asks for everything else (a change of the
//! document, the history, a job) with a [`Request`], which the app applies after the panels,
//! in order. None of them touches the GPU but to ask for a target's texture.

use std::path::PathBuf;

use marrow_lattice::Settings;
use marrow_viewer::Field;

use crate::commands::Command;
use crate::document::Document;
use crate::files::{Purpose, Recent};
use crate::gpu::GpuBridge;
use crate::history::{History, Stroke};
use crate::jobs::Jobs;
use crate::tools::Tools;
use crate::view::ViewState;

pub mod map_view;
pub mod menu;
pub mod side;
pub mod simulation;
pub mod slices;
pub mod status;
pub mod timeline;
pub mod viewport;

/// What the channel form's buttons do with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelEditKind {
    /// Change the selected channel to it.
    Apply,
    /// Add a channel with an unpainted map.
    Add,
    /// Add a channel painted from the mesh's COLOR_0 vertex colours.
    AddFromColours,
}

/// What a panel asks the app to do.
#[derive(Debug)]
pub enum Request {
    /// A command (menus and shortcuts).
    Run(Command),
    /// Open a file of the recent list.
    OpenRecent(PathBuf),
    /// Forget the recent files.
    ClearRecent,
    /// Show and paint this channel.
    SelectChannel(usize),
    /// Remove this channel (undoable).
    RemoveChannel(usize),
    /// Apply the channel form to the selected channel, or add a channel with it.
    ApplyChannelEdit(ChannelEditKind),
    /// Paint in a texture atlas generated for the skin instead of its own (overlapping)
    /// texture coordinates (undoable).
    PaintInAtlas,
    /// Fill the map with the brush value.
    FloodFill,
    /// Show another field.
    SetField(Field),
    /// Another colormap.
    SetDiverging(bool),
    /// Rebake with these settings (undoable).
    Rebake(Settings),
    /// Stop the rebake under way.
    CancelRebake,
    /// Change d_max (undoable; `merge`: into the last d_max step, while a slider drags).
    SetDMax {
        /// The new setting.
        d_max: Option<u32>,
        /// Merge into the history's last d_max step.
        merge: bool,
    },
    /// Dabs on the skin (world points) at a pressure.
    DabsOnSkin(Vec<[f64; 3]>, f64),
    /// Dabs on the map (texel coordinates).
    DabsOnMap(Vec<[f64; 2]>),
    /// A stroke ended by starting one on the other surface: into the history.
    CommitStroke(Stroke),
    /// The stroke under way ends.
    EndStroke,
    /// A file was chosen in a dialog for this purpose.
    FileChosen(Purpose, PathBuf),
    /// Open this file now (the unsaved changes are dropped).
    OpenNow(PathBuf),
    /// Open this file as File > Open does (asking first where there are unsaved changes).
    Open(PathBuf),
    /// Save where the project was saved last, then open this file.
    SaveThenOpen(PathBuf),
    /// Open the work offered for recovery.
    Recover,
    /// Delete the work offered for recovery.
    DiscardRecovery,
    /// Quit, dropping the unsaved changes.
    QuitWithoutSaving,
    /// Restart the motion at this time on the timeline (seconds).
    Seek(f64),
    /// New simulation settings.
    SimSettings(marrow_sim::SimSettings),
    /// Pin the simulation's resolution (Some), or let the preview's rule choose (None).
    PinResolution(Option<u32>),
    /// Stop the motion export.
    CancelMotion,
    /// Add an attach channel painted from the skeleton and read it (undoable).
    AttachFromSkeleton,
    /// Play another clip.
    SetClip(Option<usize>),
    /// The grab tool took the skin at this vertex and point (mesh units), to drag it in the
    /// plane of this normal.
    GrabStart {
        /// The skin vertex nearest the pick.
        vertex: usize,
        /// The point as drawn.
        at: [f64; 3],
        /// The plane's normal (the camera's viewing direction).
        normal: [f64; 3],
    },
    /// The grab's pointer ray (origin, direction).
    GrabMove([f64; 3], [f64; 3]),
    /// The grab lets go.
    GrabEnd,
}

/// What the panels of one frame read and edit.
pub struct Rooms<'a> {
    /// The document (read).
    pub doc: &'a Document,
    /// The history (read: the Edit menu's labels).
    pub history: &'a History,
    /// The jobs (read: progress).
    pub jobs: &'a Jobs,
    /// The view state.
    pub view: &'a mut ViewState,
    /// The brush and its state.
    pub tools: &'a mut Tools,
    /// The GPU side, where there is one.
    pub gpu: Option<&'a mut GpuBridge>,
    /// The timeline (play, speed and what is shown are edited directly).
    pub playback: &'a mut crate::playback::Playback,
    /// The panels' own state.
    pub state: &'a mut PanelState,
    /// What the panels ask for.
    pub requests: &'a mut Vec<Request>,
}

/// The state the panels keep between frames.
pub struct PanelState {
    /// Lattice settings being edited (applied by a rebake).
    pub pending_settings: Settings,
    /// The channel form.
    pub channel_edit: side::ChannelEdit,
    /// The channel form's last error.
    pub channel_error: Option<String>,
    /// The last rebake's error, shown until the next one.
    pub rebake_error: Option<String>,
    /// The d_max slider is being dragged: its changes merge into one undo step.
    pub dmax_dragging: bool,
    /// Milliseconds of the last lattice update (status bar).
    pub last_update_ms: f64,
    /// The last autosave error (status bar).
    pub autosave_error: Option<String>,
    /// Recently opened and saved files.
    pub recent: Recent,
    /// Use the platform's file dialog (else the built-in browser).
    pub native_dialogs: bool,
    /// Zip the leaves of `.vdb` exports (else unpacked: three times the bytes, written about
    /// twice as fast).
    pub vdb_zip: bool,
    /// What the last motion export wrote.
    pub motion_note: Option<String>,
}

/// A rectangle's size in pixels.
pub fn pixels(ui: &egui::Ui, rect: egui::Rect) -> [u32; 2] {
    let ppp = ui.ctx().pixels_per_point();
    [
        (rect.width() * ppp).max(1.0) as u32,
        (rect.height() * ppp).max(1.0) as u32,
    ]
}

//! The painting application: the egui (eframe, wgpu) shell. This file only composes the
//! rooms (the document, its history, the tools, the view, the jobs, the GPU side, the
//! panels' and dialogs' state), polls the jobs, autosaves and applies what the panels asked
//! for. Beside it: `app/layout.rs` lays the panels out each frame (and reads what lies
//! under the pointer), `app/files.rs` opens, saves, recovers and exports, `app/play.rs`
//! glues the timeline, `app/rebake.rs` rebakes on new lattice settings, `app/probe.rs` is
//! `marrow --screenshot`. Where a thing lives:
//!
//! - `document.rs`: the lattice and its file; opening, saving, exports, the lattice update.
//! - `history.rs`: undo and redo, transactions for changes whose effect comes later.
//! - `tools.rs`: the brush, its stroke state and the dab path.
//! - `view.rs`: camera, cross-section, field, slices, layout, what lies under the pointer.
//! - `jobs.rs`, `background.rs`: work on threads (open, rebake, autosave, exports).
//! - `gpu.rs`: renderers and offscreen targets.
//! - `commands.rs`: the commands, their shortcuts and help; `panels/`: the panels;
//!   `dialogs.rs`: the windows over the main one; `files.rs`: file dialogs and recent files.

use std::time::Instant;

use marrow_lattice::{Channel, Scale};
use marrow_viewer::Field;

use crate::autosave::Autosave;
use crate::commands::Command;
use crate::dialogs::Dialogs;
use crate::document::{Document, DocumentError, Effect, Upload};
use crate::files::{Purpose, Recent};
use crate::gpu::GpuBridge;
use crate::history::{Action, History};
use crate::jobs::Jobs;
use crate::panels::{ChannelEditKind, PanelState, Request};
use crate::playback::Playback;
use crate::tools::{Dab, Tools};
use crate::view::ViewState;

mod files;
mod layout;
mod paint_space;
mod play;
mod probe;
mod rebake;

pub use crate::document::{default_document, default_lattice};
pub use crate::panels::side::ChannelEdit;
pub use crate::view::Layout;

/// The application.
pub struct MarrowApp {
    /// The document.
    pub doc: Document,
    /// Start playing once the file opening in the background is the document (`marrow FILE
    /// --play`).
    pub play_on_open: bool,
    /// Its history.
    pub history: History,
    /// The brush and its state.
    pub tools: Tools,
    /// What the window shows.
    pub view: ViewState,
    /// Background jobs.
    pub jobs: Jobs,
    /// The GPU side (none without a wgpu render state).
    gpu: Option<GpuBridge>,
    /// The panels' state.
    pub panels: PanelState,
    /// The dialogs' state.
    pub dialogs: Dialogs,
    /// The folder a file was last chosen in.
    last_dir: Option<std::path::PathBuf>,
    /// The window title last set.
    title: String,
    /// The timeline and its simulation.
    pub playback: Playback,
    /// A window size to take on the next frame (`--window-size`), points.
    pub resize_to: Option<[f32; 2]>,
    /// When the timeline's clock last ticked.
    last_tick: Option<Instant>,
    /// The playback generation whose skin the GPU has.
    drawn_pose: u64,
    /// Paint the panels' colour under them. The window clears to it (`clear_color`) and
    /// leaves this off; egui_kittest clears to transparent, so the tests turn it on to look
    /// like the window.
    pub paint_background: bool,
    /// A screenshot to take (`marrow --screenshot`).
    probe: Option<probe::Probe>,
}

impl MarrowApp {
    /// A new app on `lattice`; uploads it to the GPU when a wgpu render state exists.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        lattice: marrow_lattice::Lattice,
        name: String,
    ) -> MarrowApp {
        MarrowApp::with_document(cc, Document::new(lattice, name))
    }

    /// A new app on the built-in character (its rig, its jog and its default paint).
    pub fn default_character(cc: &eframe::CreationContext<'_>) -> MarrowApp {
        MarrowApp::with_document(cc, default_document())
    }

    /// A new app on `doc`.
    pub fn with_document(cc: &eframe::CreationContext<'_>, doc: Document) -> MarrowApp {
        let lattice = &doc.lattice;
        let view = ViewState::new(lattice);
        let tools = Tools {
            brush: crate::brush::Brush {
                radius: 0.04 * lattice.geometry.skin.diagonal,
                ..Default::default()
            },
            ..Default::default()
        };
        let gpu = cc
            .wgpu_render_state
            .as_ref()
            .map(|rs| GpuBridge::new(rs, lattice, view.channel, view.field));
        MarrowApp {
            panels: PanelState {
                pending_settings: lattice.geometry.settings,
                channel_edit: ChannelEdit::of(&lattice.channels()[0].channel),
                channel_error: None,
                rebake_error: None,
                dmax_dragging: false,
                last_update_ms: 0.0,
                autosave_error: None,
                recent: Recent::user(),
                native_dialogs: crate::files::native_available(),
                vdb_zip: true,
                motion_note: None,
            },
            playback: {
                // the simulation steps on a thread of its own, while the frame is drawn
                let mut p = Playback::new(&doc);
                p.set_background(true);
                p
            },
            resize_to: None,
            last_tick: None,
            drawn_pose: 0,
            paint_background: false,
            probe: None,
            play_on_open: false,
            doc,
            history: History::new(),
            tools,
            view,
            jobs: Jobs {
                opening: None,
                rebake: None,
                autosave: Autosave::new(crate::autosave::folder()),
                motion: None,
                export: None,
            },
            gpu,
            dialogs: Dialogs::default(),
            last_dir: None,
            title: String::new(),
        }
    }

    /// Uploads the whole lattice anew (after it was replaced).
    fn new_scene(&mut self) {
        if let Some(g) = &mut self.gpu {
            g.new_scene(&self.doc.lattice, self.view.channel, self.view.field);
        }
        // a new lattice: the simulation is built again from it, at the same time
        self.playback.invalidate();
        self.drawn_pose = u64::MAX;
    }

    // ---- painting ----

    /// Where the texture view was drawn in the last frame (screen points), if it was.
    pub fn texture_view_rect(&self) -> Option<egui::Rect> {
        self.view.tex_rect
    }

    /// How many times the 3D view and the three slices were rendered (none without a GPU).
    pub fn render_counts(&self) -> [u64; 4] {
        self.gpu.as_ref().map_or([0; 4], |g| g.renders)
    }

    /// Carries changed texels into the lattice and uploads what changed; a failed update is
    /// shown, never dropped.
    fn apply_change(&mut self, channel: usize, texels: Vec<u32>, rect: Option<[u32; 4]>) {
        if texels.is_empty() {
            return;
        }
        let t = Instant::now();
        let up: Upload = match self.doc.paint(channel, texels, rect) {
            Ok(up) => up,
            Err(e) => {
                self.dialogs.error = Some(format!("the lattice could not be updated: {e}"));
                return;
            }
        };
        self.playback.painted(&self.doc, &up.changed);
        self.panels.last_update_ms = t.elapsed().as_secs_f64() * 1e3;
        if let Some(g) = &mut self.gpu {
            g.upload(&self.doc.lattice, &up, self.view.channel);
        }
        if let (Some(tex), Some(r), true) = (
            &mut self.view.map_texture,
            up.rect,
            channel == self.view.channel,
        ) {
            if let Some(map) = self.doc.map(channel) {
                // the texture's pixels whose map texels lie in the changed rectangle
                let k = self.view.map_step;
                if let Some(d) = marrow_viewer::drawn_rect(map, r, k) {
                    tex.set_partial(
                        [d[0] as usize, d[1] as usize],
                        crate::panels::map_view::map_image(map, d, self.view.diverging, k),
                        egui::TextureOptions::NEAREST,
                    );
                }
            }
        }
    }

    /// Adds a dab's changes to the stroke under way and carries them into the lattice.
    fn record_dab(&mut self, dab: Dab) {
        if dab.is_empty() {
            return;
        }
        if let crate::tools::ToolState::Painting(p) = &mut self.tools.state {
            if p.record.as_ref().is_some_and(|s| s.channel != dab.channel) {
                if let Some(s) = p.record.take().filter(|s| !s.is_empty()) {
                    self.history.push(Action::Paint(s));
                }
            }
            if let Some(map) = self.doc.map(dab.channel) {
                p.record
                    .get_or_insert_with(|| crate::history::Stroke::new(dab.channel))
                    .record(map, &dab.before);
            }
        } else if let Some(map) = self.doc.map(dab.channel) {
            // a change outside a stroke (a fill, an import) is a stroke of its own
            let mut s = crate::history::Stroke::new(dab.channel);
            s.record(map, &dab.before);
            self.history.push(Action::Paint(s));
        }
        self.apply_change(dab.channel, dab.before.into_keys().collect(), dab.rect);
    }

    /// One dab at a point on the skin (as part of the stroke under way, if any).
    pub fn dab_at(&mut self, centre: [f64; 3], pressure: f64) {
        let brush = self.tools.effective_brush();
        let dab = crate::tools::dab_skin(
            self.doc.lattice_mut(),
            &self.view.picker,
            self.view.channel,
            &brush,
            centre,
            pressure,
        );
        self.record_dab(dab);
    }

    /// One texture-space dab at texel coordinates `c`.
    pub fn dab_texture_at(&mut self, c: [f64; 2]) {
        let brush = self.tools.effective_brush();
        let radius = self
            .tools
            .texture_radius(&self.doc.lattice, self.doc.map(self.view.channel));
        let dab =
            crate::tools::dab_map(self.doc.lattice_mut(), self.view.channel, &brush, c, radius);
        self.record_dab(dab);
    }

    /// Ends the stroke under way: into the history.
    fn end_stroke(&mut self) {
        if let Some(s) = self.tools.end_stroke() {
            self.history.push(Action::Paint(s));
        }
    }

    /// Fills the whole map of the current channel with the brush value (one undoable stroke).
    pub fn flood_fill(&mut self) {
        self.end_stroke();
        let value = self.tools.brush.value as f32;
        let dab = crate::tools::fill(self.doc.lattice_mut(), self.view.channel, |_| value);
        self.record_dab(dab);
    }

    // ---- the history ----

    /// Whether the document differs from what was last saved or opened: a stroke under way,
    /// or a history that does not end where it did then.
    pub fn is_modified(&self) -> bool {
        self.tools.has_unsaved_stroke() || self.history.is_modified()
    }

    /// What undo would take back, if anything.
    pub fn undo_name(&self) -> Option<&'static str> {
        self.history.undo_name()
    }

    /// What redo would bring back, if anything.
    pub fn redo_name(&self) -> Option<&'static str> {
        self.history.redo_name()
    }

    /// Undoes the last change (a stroke, a settings or channel change).
    pub fn undo(&mut self) {
        self.end_stroke();
        if let Some((id, a)) = self.history.take_undo() {
            if let Some(inverse) = self.apply_action(a) {
                self.history.undone(id, inverse);
            }
        }
    }

    /// Redoes the last undone change.
    pub fn redo(&mut self) {
        if let Some((id, a)) = self.history.take_redo() {
            if let Some(inverse) = self.apply_action(a) {
                self.history.redone(id, inverse);
            }
        }
    }

    /// Applies a change from the history; returns the change that takes it back.
    fn apply_action(&mut self, a: Action) -> Option<Action> {
        let (inverse, effect) = self.doc.apply(a, self.document_settings())?;
        self.refresh(effect);
        Some(inverse)
    }

    /// Brings the window up to date after a change of the document.
    fn refresh(&mut self, effect: Effect) {
        match effect {
            Effect::Texels { channel, texels } => self.apply_change(channel, texels, None),
            Effect::Field => self.set_field(self.view.field),
            Effect::Channel(i) => {
                self.forget_missing_channels();
                self.playback.invalidate();
                self.select_channel(i);
            }
            Effect::Rebake(settings) => self.request_rebake(settings),
            Effect::Scene => {
                self.view.uv_overlay = None;
                self.new_scene();
            }
        }
    }

    // ---- channels and display ----

    fn set_field(&mut self, field: Field) {
        self.view.field = field;
        if let Some(g) = &mut self.gpu {
            g.set_field(&self.doc.lattice, field);
        }
    }

    /// Shows and paints channel `i`.
    pub fn select_channel(&mut self, i: usize) {
        if i >= self.doc.lattice.channels().len() {
            return;
        }
        self.view.channel = i;
        self.panels.channel_edit = ChannelEdit::of(&self.doc.lattice.channels()[i].channel);
        self.panels.channel_error = None;
        self.view.map_texture = None;
        self.view.field = match self.view.field {
            Field::Value(_) => Field::Value(i),
            Field::Propagated(_) => Field::Propagated(i),
            f => f,
        };
        if let Some(g) = &mut self.gpu {
            g.set_channel(&self.doc.lattice, self.doc.map(i), self.view.field);
        }
    }

    /// Removes channel `index` (undoable); the last channel stays.
    pub fn remove_channel(&mut self, index: usize) {
        self.end_stroke();
        if let Some(inverse) = self.apply_action(Action::Remove { index }) {
            self.history.push(inverse);
        }
    }

    fn apply_channel_edit(&mut self, kind: ChannelEditKind) {
        self.end_stroke();
        let e = &self.panels.channel_edit;
        let scale = if e.log { Scale::Log } else { Scale::Linear };
        let result = Channel::new(e.name.trim(), e.unit.trim(), e.default, e.min, e.max, scale)
            .map_err(DocumentError::from)
            .and_then(|c| match kind {
                ChannelEditKind::Apply => self.doc.edit_channel(self.view.channel, c, false),
                ChannelEditKind::Add => self.doc.edit_channel(self.view.channel, c, true),
                ChannelEditKind::AddFromColours => self.doc.add_colour_channel(c),
            });
        match result {
            Ok((inverse, shown)) => {
                self.history.push(inverse);
                self.playback.invalidate();
                self.select_channel(shown);
            }
            Err(err) => self.panels.channel_error = Some(err.to_string()),
        }
    }

    fn set_d_max(&mut self, d_max: Option<u32>, merge: bool) {
        let before = self.doc.lattice.d_max_setting();
        if !(merge && self.history.last_is(|a| matches!(a, Action::DMax(_)))) {
            self.history.push(Action::DMax(before));
        }
        if let Err(e) = self.doc.lattice_mut().set_d_max(d_max) {
            self.panels.rebake_error = Some(e.to_string());
        }
        self.set_field(self.view.field);
    }

    // ---- commands and requests ----

    /// Runs a command of the menus or the keyboard.
    pub fn run(&mut self, c: Command) {
        match c {
            Command::Open => self.choose_file(Purpose::Open),
            Command::Save => self.save_or_ask(),
            Command::SaveAs => self.choose_file(Purpose::SaveAs),
            Command::ImportMap => self.choose_file(Purpose::ImportMap),
            Command::ExportMap => self.choose_file(Purpose::ExportMap),
            Command::ExportLattice => self.choose_file(Purpose::ExportLattice),
            Command::ExportMotion => self.choose_file(Purpose::ExportMotion),
            Command::Undo => self.undo(),
            Command::Redo => self.redo(),
            Command::PlayPause => self.play_pause(),
            Command::StepForward => self.playback.step_forward(&self.doc),
            Command::StepBack => self.playback.step_back(),
            Command::Restart => self.playback.home(),
            Command::GrabTool => self.tools.grab = !self.tools.grab,
            Command::FrameAll => {
                let s = &self.doc.lattice.geometry.skin;
                self.view.camera.frame(s.lo, s.hi);
            }
            Command::GrowBrush => self.tools.brush.radius *= 1.15,
            Command::ShrinkBrush => self.tools.brush.radius /= 1.15,
            Command::SampleValue => {
                // as Blender's sample colour
                if let Some(t) = self.map_value_under_pointer() {
                    self.tools.brush.value = t.clamp(0.0, 1.0);
                }
            }
            Command::ToggleHelp => self.dialogs.show_help = !self.dialogs.show_help,
        }
    }

    /// Applies what a panel, a dialog or a shortcut asked for; while a lattice export reads
    /// the lattice, the request waits for it to end ([`MarrowApp::poll_export`] applies
    /// the waiting ones then, in order).
    fn apply(&mut self, r: Request, ctx: &egui::Context) {
        if let Some(e) = &mut self.jobs.export {
            e.waiting.push(r);
            return;
        }
        match r {
            Request::Run(c) => self.run(c),
            Request::OpenRecent(p) => self.open_recent(&p),
            Request::ClearRecent => self.panels.recent.clear(),
            Request::SelectChannel(i) => self.select_channel(i),
            Request::RemoveChannel(i) => self.remove_channel(i),
            Request::ApplyChannelEdit(kind) => self.apply_channel_edit(kind),
            Request::PaintInAtlas => self.paint_in_atlas(),
            Request::FloodFill => self.flood_fill(),
            Request::SetField(f) => self.set_field(f),
            Request::SetDiverging(d) => {
                self.view.diverging = d;
                // the map view's texture is drawn through the colormap on the CPU
                self.view.map_texture = None;
            }
            Request::Rebake(s) => self.change_settings(s),
            Request::CancelRebake => self.cancel_rebake(),
            Request::SetDMax { d_max, merge } => self.set_d_max(d_max, merge),
            Request::DabsOnSkin(points, pressure) => {
                for p in points {
                    self.dab_at(p, pressure);
                }
            }
            Request::DabsOnMap(points) => {
                for c in points {
                    self.dab_texture_at(c);
                }
            }
            Request::CommitStroke(s) => self.history.push(Action::Paint(s)),
            Request::EndStroke => self.end_stroke(),
            Request::FileChosen(purpose, p) => {
                if let Err(e) = self.use_file(purpose, &p) {
                    self.dialogs.error = Some(e.to_string());
                }
            }
            Request::OpenNow(p) => self.open_in_background(&p),
            Request::Open(p) => self.request_open(&p),
            Request::SaveThenOpen(p) => {
                let saved = match self.doc.project_path.clone() {
                    Some(at) => self.save_to(&at),
                    None => Ok(()),
                };
                match saved {
                    Ok(()) => self.open_in_background(&p),
                    Err(e) => self.dialogs.error = Some(e.to_string()),
                }
            }
            Request::Seek(t) => self.playback.seek(t),
            Request::SimSettings(s) => self.set_sim_settings(s),
            Request::PinResolution(r) => self.playback.pin_resolution(r),
            Request::CancelMotion => self.cancel_motion(),
            Request::AttachFromSkeleton => self.attach_from_skeleton(),
            Request::SetClip(c) => self.set_clip(c),
            Request::GrabStart { vertex, at, normal } => {
                let (at, normal) = (glam::DVec3::from(at), glam::DVec3::from(normal));
                if self.playback.grab_start(&self.doc, vertex, at, normal) {
                    self.last_tick = Some(Instant::now());
                }
            }
            Request::GrabMove(o, d) => self.playback.grab_ray(o.into(), d.into()),
            Request::GrabEnd => self.playback.grab_end(),
            Request::Recover => self.recover(),
            Request::DiscardRecovery => {
                if let Some((path, _)) = self.dialogs.recovery.take() {
                    crate::autosave::remove_lock_of(&path);
                    if let Err(e) = std::fs::remove_file(&path) {
                        if e.kind() != std::io::ErrorKind::NotFound {
                            self.dialogs.error =
                                Some(format!("{} could not be deleted: {e}", path.display()));
                        }
                    }
                }
            }
            Request::QuitWithoutSaving => {
                self.dialogs.allow_close = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }

    /// What runs every frame before the panels: the jobs, the autosave, dropped files, the
    /// close request, the shortcuts and the title.
    fn logic(&mut self, ctx: &egui::Context) {
        if let Some([w, h]) = self.resize_to.take() {
            ctx.send_viewport_cmd(egui::ViewportCommand::InnerSize(egui::vec2(w, h)));
        }
        self.poll_export(ctx);
        self.poll_rebake();
        self.poll_opening(ctx);
        self.tick_playback(ctx);
        self.poll_motion(ctx);
        self.run_probe(ctx);
        if let Some(e) = self.jobs.autosave.poll() {
            self.panels.autosave_error = Some(e);
        }
        let modified = self.is_modified();
        if self
            .jobs
            .autosave
            .due(modified && !self.rebaking() && !self.opening())
        {
            self.panels.autosave_error = None;
            let project = self.project();
            self.jobs.autosave.start(project);
        }
        // come back for the next copy even when nothing else happens
        if modified {
            ctx.request_repaint_after(
                self.jobs
                    .autosave
                    .interval
                    .max(std::time::Duration::from_secs(1)),
            );
        }
        if self.rebaking() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        self.tools.modifiers = ctx.input(|i| i.modifiers);
        // dropped files open like File > Open
        let dropped = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .find(|p| !p.as_os_str().is_empty())
        });
        if let Some(path) = dropped {
            self.apply(Request::Open(path), ctx);
        }
        // quitting while a lattice export writes waits for it (its file would be left
        // half made), then asks again
        if let Some(e) = &mut self.jobs.export {
            if ctx.input(|i| i.viewport().close_requested()) {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                e.close_after = true;
            }
        }
        // quitting with unsaved changes asks first
        if ctx.input(|i| i.viewport().close_requested())
            && self.is_modified()
            && !self.dialogs.allow_close
        {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.dialogs.confirm_close = true;
        }
        for c in Command::pressed_now(ctx) {
            self.apply(Request::Run(c), ctx);
        }
        // F held: horizontal mouse motion changes the radius (as Blender's F)
        if !ctx.egui_wants_keyboard_input() {
            let (f_down, dx) = ctx.input(|i| (i.key_down(egui::Key::F), i.pointer.delta().x));
            if f_down && dx != 0.0 {
                let r = &mut self.tools.brush.radius;
                *r = (*r * (1.0 + 0.01 * dx as f64)).max(1e-6);
            }
        }
        let title = format!(
            "{}{} - Marrow",
            if self.is_modified() { "* " } else { "" },
            self.doc.name
        );
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
    }
}

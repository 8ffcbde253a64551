//! The painting application: the egui (eframe, wgpu) shell around the lattice and the viewer.

use std::collections::HashMap;
use std::time::Instant;

use egui::{PointerButton, Sense};
use marrow_lattice::{Channel, Dirty, Geometry, Lattice, MapImage, MapSource, Scale, Settings};
use marrow_viewer::{
    Camera, Cursor, Cut, Field, Gpu, Pick, Picker, SceneRenderer, SliceRenderer, View, ViewPreset,
};

use crate::autosave::Autosave;
use crate::brush::{self, Brush, Falloff, Mode};
use crate::files::{Browser, Choice, NativeDialog, Purpose, Recent};
use crate::history::{Action, Stroke};

/// The whole map, in texture coordinates.
const FULL_UV: egui::Rect = egui::Rect {
    min: egui::pos2(0.0, 0.0),
    max: egui::pos2(1.0, 1.0),
};

/// A square window on the map kept inside it.
fn clamp_uv_view(v: egui::Rect) -> egui::Rect {
    let size = v.width().clamp(1.0 / 64.0, 1.0);
    let min = egui::pos2(
        v.min.x.clamp(0.0, 1.0 - size),
        v.min.y.clamp(0.0, 1.0 - size),
    );
    egui::Rect::from_min_size(min, egui::vec2(size, size))
}

/// How many changes undo keeps.
pub const UNDO_DEPTH: usize = 200;

/// Distance between the dabs of a stroke, as a share of the brush radius.
pub const STROKE_SPACING: f64 = 0.25;

/// The screen step, in points, at which a stroke's path is followed.
const STROKE_STEP_PX: f32 = 1.5;

/// At most this many screen steps are followed in one frame.
const MAX_STROKE_STEPS: usize = 2048;

/// The dabs of a stroke between two pointer positions (screen points): the path from `p0` to
/// `p1` is followed in steps of [`STROKE_STEP_PX`] (its start too when the stroke begins
/// there), and a dab goes at each point `at` finds on the canvas that lies `spacing` or more
/// from the last dab (Blender's "space" stroke): fast strokes leave no gaps, a resting pointer
/// adds nothing, and a path leaving the canvas paints up to its edge.
fn stroke_dabs<P: Copy>(
    p0: egui::Pos2,
    p1: egui::Pos2,
    first: bool,
    mut at: impl FnMut(egui::Pos2) -> Option<P>,
    dist: impl Fn(P, P) -> f64,
    spacing: f64,
    mut last: Option<P>,
) -> Vec<P> {
    let n = (((p1 - p0).length() / STROKE_STEP_PX).ceil() as usize).min(MAX_STROKE_STEPS);
    let mut dabs = Vec::new();
    for i in (if first { 0 } else { 1 })..=n {
        let t = if n == 0 { 1.0 } else { i as f32 / n as f32 };
        let Some(q) = at(p0 + (p1 - p0) * t) else {
            continue;
        };
        if last.is_none_or(|l| dist(l, q) >= spacing) {
            dabs.push(q);
            last = Some(q);
        }
    }
    dabs
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The GPU side: the renderers and the targets egui shows as textures (the 3D view and the
/// three slices are rendered offscreen each frame and composited by egui, which keeps the
/// passes independent of egui's own pass: its format, depth buffer and sample count).
pub struct GpuScene {
    scene: SceneRenderer,
    slices: [SliceRenderer; 3],
    /// 3D view and slice targets with their egui texture ids.
    targets: [Option<(marrow_viewer::Offscreen, egui::TextureId)>; 4],
    renderer: std::sync::Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    /// Bumped whenever the scene's data change (a dab, a field, a new lattice).
    generation: u64,
    /// What each target shows now: a target is rendered again only when this changes.
    drawn: [Option<DrawKey>; 4],
    /// How many times each target was rendered (the tests check that idle frames render
    /// nothing).
    pub renders: [u64; 4],
}

/// What a target's image depends on: the view (the 3D view) or the slice index and colormap
/// (a slice), and the scene's data.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DrawKey {
    View(View, u64),
    Slice(usize, [u32; 2], bool, u64),
}

impl GpuScene {
    /// The target `slot` at `size`, (re)created and registered with egui as needed.
    fn target(
        &mut self,
        gpu: &Gpu,
        slot: usize,
        size: [u32; 2],
    ) -> (wgpu::TextureView, wgpu::TextureView, egui::TextureId) {
        let stale = self.targets[slot]
            .as_ref()
            .is_none_or(|(t, _)| t.size != size);
        if stale {
            let t = marrow_viewer::Offscreen::new(gpu, size);
            let mut r = self.renderer.write();
            let id = match &self.targets[slot] {
                Some((_, id)) => {
                    r.update_egui_texture_from_wgpu_texture(
                        &gpu.device,
                        &t.color_view,
                        wgpu::FilterMode::Nearest,
                        *id,
                    );
                    *id
                }
                None => {
                    r.register_native_texture(&gpu.device, &t.color_view, wgpu::FilterMode::Nearest)
                }
            };
            self.targets[slot] = Some((t, id));
            self.drawn[slot] = None;
        }
        let (t, id) = self.targets[slot].as_ref().expect("created above");
        (t.color_view.clone(), t.depth_view.clone(), *id)
    }

    /// Whether target `slot` must be rendered again to show `key` (and notes that it will).
    fn needs_render(&mut self, slot: usize, key: DrawKey) -> bool {
        if self.drawn[slot] == Some(key) {
            return false;
        }
        self.drawn[slot] = Some(key);
        self.renders[slot] += 1;
        true
    }
}

/// The channel form of the side panel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEdit {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Minimum (map value 0).
    pub min: f64,
    /// Maximum (map value 1).
    pub max: f64,
    /// Default.
    pub default: f64,
    /// Logarithmic scale.
    pub log: bool,
}

impl ChannelEdit {
    fn of(c: &Channel) -> ChannelEdit {
        ChannelEdit {
            name: c.name.clone(),
            unit: c.unit.clone(),
            min: c.min,
            max: c.max,
            default: c.default,
            log: c.scale == Scale::Log,
        }
    }
}

/// The UV layout image for a view window and pixel size.
type UvOverlay = ((egui::Rect, [usize; 2]), egui::TextureHandle);

/// A file opened on a thread: its path, where its lattice arrives, when it started.
type OpeningFile = (
    std::path::PathBuf,
    std::sync::mpsc::Receiver<Result<Lattice, String>>,
    Instant,
);

/// What a rebake's thread sends: the step it starts, then the geometry.
enum RebakeMsg {
    Step(String),
    Done(Box<Result<Geometry, String>>),
}

/// A rebake in the background: its settings, where its messages arrive, when it started, and
/// the step it is in.
struct Rebake {
    settings: Settings,
    rx: std::sync::mpsc::Receiver<RebakeMsg>,
    started: Instant,
    step: String,
}

impl Rebake {
    /// The share of the bake done (by steps; the channels' propagation after them is short).
    fn fraction(&self) -> f32 {
        let steps = marrow_lattice::BUILD_STEPS;
        let i = steps.iter().position(|s| *s == self.step).unwrap_or(0);
        (i as f32 + 0.5) / steps.len() as f32
    }
}

/// The application state.
pub struct MarrowApp {
    /// The lattice and its channels (the document).
    pub lattice: Lattice,
    /// The channel painted and shown.
    pub channel: usize,
    picker: Picker,
    /// The 3D view's camera.
    pub camera: Camera,
    /// Cross-section on.
    pub cut_on: bool,
    /// The diverging colormap instead of viridis.
    pub diverging: bool,
    /// Triangle edges over the skin.
    pub wireframe: bool,
    cut_axis: usize,
    cut_fraction: f32,
    field: Field,
    /// Brush settings.
    pub brush: Brush,
    slice: [usize; 3],
    /// The history, each change with the id of the document state it leads to.
    undo: Vec<(u64, Action)>,
    redo: Vec<(u64, Action)>,
    /// The id the next change gets.
    next_id: u64,
    /// The id of the state last saved or opened (0: the state with no change).
    saved_id: u64,
    stroke: Option<Stroke>,
    /// The d_max slider is being dragged: its changes merge into one undo step.
    dmax_dragging: bool,
    /// The last dab of the stroke in the 3D view (world).
    last_dab: Option<[f64; 3]>,
    /// Where the stroke's path in the 3D view was last followed to (screen).
    stroke_screen: Option<egui::Pos2>,
    /// The last dab of the stroke in the texture view, in texels.
    last_texture_dab: Option<[f64; 2]>,
    /// Where the stroke's path in the texture view was last followed to (screen).
    texture_stroke: Option<egui::Pos2>,
    /// The part of the map the texture view shows (texture coordinates).
    pub tex_view: egui::Rect,
    /// Where the texture view was drawn last (screen points).
    tex_rect: Option<egui::Rect>,
    /// The UV layout drawn for a view window and pixel size.
    uv_overlay: Option<UvOverlay>,
    /// What the middle of the window shows.
    pub layout: Layout,
    /// The modifier keys held this frame.
    modifiers: egui::Modifiers,
    /// The texture coordinates under the pointer in the texture view.
    texture_hover: Option<[f64; 2]>,
    /// What lies under the pointer in a slice view: (axis, site).
    slice_hover: Option<(usize, [usize; 3])>,
    gpu: Option<Gpu>,
    gpu_scene: Option<GpuScene>,
    title: String,
    hover: Option<Pick>,
    /// Milliseconds of the last lattice update (status bar).
    pub last_update_ms: f64,
    map_texture: Option<egui::TextureHandle>,
    show_help: bool,
    name: String,
    /// Lattice settings being edited (applied by a rebake).
    pub pending_settings: Settings,
    /// A rebake running in the background: its settings and where its result arrives.
    rebake: Option<Rebake>,
    /// The last rebake's error, shown until the next one.
    pub error: Option<String>,
    /// The channel form.
    pub channel_edit: ChannelEdit,
    channel_error: Option<String>,
    /// Where the document was last saved or opened as a project.
    pub project_path: Option<std::path::PathBuf>,
    /// The file dialog open, if any.
    dialog: Option<Dialog>,
    /// Use the platform's file dialog (else the built-in browser).
    pub native_dialogs: bool,
    /// The folder a file was last chosen in.
    last_dir: Option<std::path::PathBuf>,
    /// Recently opened and saved files.
    pub recent: Recent,
    /// The last file error, shown until dismissed.
    pub file_error: Option<String>,
    /// The pen's last pressure in this stroke (1 without a pen).
    pressure: f64,
    /// A close was requested with unsaved changes: asking.
    confirm_close: bool,
    /// A file being opened on a thread: its path, where the lattice arrives, when it started.
    opening: Option<OpeningFile>,
    /// Copies of unsaved work, for recovery after a crash.
    pub autosave: Autosave,
    /// The last autosave error (shown in the status bar).
    autosave_error: Option<String>,
    /// Unsaved work a Marrow that did not end normally left: offered at start.
    pub recovery: Option<(std::path::PathBuf, std::time::SystemTime)>,
    /// The copy being recovered (opened in the background).
    recovering: Option<std::path::PathBuf>,
    /// A file to open once the user has said what becomes of the unsaved changes.
    pub pending_open: Option<std::path::PathBuf>,
    /// The user chose to quit without saving.
    allow_close: bool,
}

/// What the middle of the window shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The 3D view (the map is in the side panel).
    Model,
    /// The 3D view and a large map side by side.
    Split,
    /// A large map.
    Map,
}

/// A file dialog: the platform's (on its own thread) or the built-in browser.
enum Dialog {
    Native(NativeDialog),
    Browser(Browser),
}

fn is_project_path(path: &std::path::Path) -> bool {
    path.extension().and_then(|e| e.to_str()) == Some("marrow")
}

/// Reads a project (.marrow) or a mesh and bakes its lattice (a mesh at N = 64 with an
/// unpainted stiffness channel, a 1024 x 1024 map where it has texture coordinates).
pub fn load_document(path: &std::path::Path) -> Result<Lattice, String> {
    if is_project_path(path) {
        let p = marrow_io::open_project(path).map_err(|e| e.to_string())?;
        let mut lat = Lattice::bake(p.mesh, p.settings).map_err(|e| e.to_string())?;
        lat.set_d_max(p.d_max).map_err(|e| e.to_string())?;
        for (c, src) in p.channels {
            lat.add_channel(c, src).map_err(|e| e.to_string())?;
        }
        if lat.channels().is_empty() {
            return Err(format!("{}: the project has no channel", path.display()));
        }
        Ok(lat)
    } else {
        let (mesh, _) = marrow_io::load_mesh(path).map_err(|e| e.to_string())?;
        let source = if mesh.texcoords.is_some() {
            MapSource::Image(MapImage::filled(1024, 1024, 0.5))
        } else {
            MapSource::None
        };
        let mut lat = Lattice::bake(
            mesh,
            Settings {
                resolution: 64,
                ..Default::default()
            },
        )
        .map_err(|e| e.to_string())?;
        lat.add_channel(
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).expect("valid"),
            source,
        )
        .map_err(|e| e.to_string())?;
        Ok(lat)
    }
}

/// The built-in default character: the generated humanoid at N = 64 with an unpainted
/// stiffness channel (map 512 x 512, t = 0.5).
pub fn default_lattice() -> Lattice {
    let mut lat = Lattice::bake(
        marrow_lattice::shapes::humanoid(),
        Settings {
            resolution: 64,
            ..Default::default()
        },
    )
    .expect("the default character bakes");
    lat.add_channel(
        Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).expect("valid channel"),
        MapSource::Image(MapImage::filled(512, 512, 0.5)),
    )
    .expect("the default channel");
    lat
}

impl MarrowApp {
    /// A new app on `lattice`; uploads it to the GPU when a wgpu render state exists.
    pub fn new(cc: &eframe::CreationContext<'_>, lattice: Lattice, name: String) -> MarrowApp {
        let skin = &lattice.geometry.skin;
        let picker = Picker::new(skin);
        let camera = Camera::framing(skin.lo, skin.hi, ViewPreset::Front);
        let diag = skin.diagonal;
        let dims = lattice.geometry.grid.dims;
        let mut app = MarrowApp {
            channel: 0,
            picker,
            camera,
            cut_on: false,
            diverging: false,
            wireframe: false,
            cut_axis: 2,
            cut_fraction: 0.5,
            field: Field::Value(0),
            brush: Brush {
                radius: 0.04 * diag,
                ..Default::default()
            },
            slice: [dims[0] / 2, dims[1] / 2, dims[2] / 2],
            undo: Vec::new(),
            redo: Vec::new(),
            stroke: None,
            dmax_dragging: false,
            last_dab: None,
            stroke_screen: None,
            last_texture_dab: None,
            texture_stroke: None,
            tex_view: FULL_UV,
            tex_rect: None,
            uv_overlay: None,
            layout: Layout::Model,
            texture_hover: None,
            slice_hover: None,
            modifiers: egui::Modifiers::NONE,
            gpu: None,
            gpu_scene: None,
            title: String::new(),
            hover: None,
            last_update_ms: 0.0,
            map_texture: None,
            show_help: false,
            name,
            next_id: 1,
            saved_id: 0,
            pending_settings: Settings::default(),
            rebake: None,
            error: None,
            channel_edit: ChannelEdit::of(&lattice.channels()[0].channel),
            channel_error: None,
            project_path: None,
            dialog: None,
            native_dialogs: crate::files::native_available(),
            last_dir: None,
            recent: Recent::user(),
            file_error: None,
            confirm_close: false,
            pending_open: None,
            opening: None,
            autosave: Autosave::new(crate::autosave::folder()),
            autosave_error: None,
            recovery: None,
            recovering: None,
            pressure: 1.0,
            allow_close: false,
            lattice,
        };
        app.pending_settings = app.lattice.geometry.settings;
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            let gpu = Gpu {
                device: rs.device.clone(),
                queue: rs.queue.clone(),
                adapter_info: rs.adapter.get_info(),
            };
            let format = marrow_viewer::OFFSCREEN_FORMAT;
            let scene =
                SceneRenderer::new(&gpu, format, &app.lattice, Some(app.channel), app.field);
            let slices = [0, 1, 2].map(|_| SliceRenderer::new(&gpu, format));
            app.gpu_scene = Some(GpuScene {
                scene,
                slices,
                targets: [None, None, None, None],
                renderer: rs.renderer.clone(),
                generation: 0,
                drawn: [None; 4],
                renders: [0; 4],
            });
            app.gpu = Some(gpu);
        }
        app
    }

    /// The document as a project.
    pub fn project(&self) -> marrow_io::Project {
        marrow_io::Project {
            mesh: self.lattice.geometry.skin.mesh.clone(),
            settings: self.lattice.geometry.settings,
            d_max: self.lattice.d_max_setting(),
            channels: self
                .lattice
                .channels()
                .iter()
                .map(|c| (c.channel.clone(), c.source().clone()))
                .collect(),
        }
    }

    /// Saves the document as a project (atomically).
    pub fn save_to(&mut self, path: &std::path::Path) -> Result<(), String> {
        self.end_stroke();
        marrow_io::save_project(path, &self.project()).map_err(|e| e.to_string())?;
        self.saved_id = self.state_id();
        self.autosave.discard();
        self.recent.add(path);
        self.project_path = Some(path.to_owned());
        self.name = path
            .file_name()
            .map_or("project".into(), |n| n.to_string_lossy().to_string());
        Ok(())
    }

    /// Opens a project (.marrow) or a mesh; on failure the open document is left untouched.
    pub fn open_path(&mut self, path: &std::path::Path) -> Result<(), String> {
        let lattice = load_document(path)?;
        self.install_document(path, lattice);
        Ok(())
    }

    /// Opens `path` on a thread (the window keeps drawing, with the old document shown and a
    /// note that blocks editing until the new one is in); an error is shown when it arrives.
    pub fn open_in_background(&mut self, path: &std::path::Path) {
        let (tx, rx) = std::sync::mpsc::channel();
        let p = path.to_owned();
        std::thread::spawn(move || {
            let _ = tx.send(load_document(&p));
        });
        self.opening = Some((path.to_owned(), rx, Instant::now()));
    }

    /// Whether a file is being opened in the background.
    pub fn opening(&self) -> bool {
        self.opening.is_some()
    }

    /// Takes the document being opened when it is ready (called every frame), and shows
    /// that it is under way meanwhile.
    fn poll_opening(&mut self, ctx: &egui::Context) {
        let Some((path, rx, started)) = &self.opening else {
            return;
        };
        match rx.try_recv() {
            Err(std::sync::mpsc::TryRecvError::Empty) => {
                let name = path.file_name().map_or(path.display().to_string(), |n| {
                    n.to_string_lossy().to_string()
                });
                let secs = started.elapsed().as_secs_f64();
                egui::Modal::new(egui::Id::unique("opening")).show(ctx, |ui| {
                    ui.horizontal(|ui| {
                        ui.spinner();
                        ui.label(format!("Opening {name} ({secs:.1} s)"));
                    });
                });
                ctx.request_repaint_after(std::time::Duration::from_millis(50));
            }
            result => {
                let path = path.clone();
                self.opening = None;
                match result.unwrap_or_else(|_| Err("the file could not be opened".into())) {
                    Ok(lattice) => {
                        self.install_document(&path, lattice);
                        if self.recovering.as_ref() == Some(&path) {
                            // recovered work is unsaved work: it has no file of its own yet
                            self.project_path = None;
                            self.name = "recovered work".into();
                            self.saved_id = u64::MAX;
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                    Err(e) => self.file_error = Some(e),
                }
                self.recovering = None;
            }
        }
    }

    /// Makes `lattice`, read from `path`, the document.
    fn install_document(&mut self, path: &std::path::Path, lattice: Lattice) {
        let is_project = is_project_path(path);
        self.recent.add(path);
        self.lattice = lattice;
        self.after_new_lattice();
        self.undo.clear();
        self.redo.clear();
        self.stroke = None;
        self.channel = 0;
        self.channel_edit = ChannelEdit::of(&self.lattice.channels()[0].channel);
        self.field = Field::Value(0);
        self.map_texture = None;
        self.pending_settings = self.lattice.geometry.settings;
        self.name = path
            .file_name()
            .map_or("document".into(), |n| n.to_string_lossy().to_string());
        self.project_path = is_project.then(|| path.to_owned());
        self.saved_id = 0;
        self.rebake = None;
        let s = &self.lattice.geometry.skin;
        self.camera = Camera::framing(s.lo, s.hi, ViewPreset::Front);
        // the brush keeps its share of the character's size, whatever the file's units
        self.brush.radius = 0.04 * s.diagonal;
        self.tex_view = FULL_UV;
        self.uv_overlay = None;
        self.new_scene();
    }

    /// Uploads the whole lattice anew (after it was replaced).
    fn new_scene(&mut self) {
        let (channel, field) = (self.channel, self.field);
        self.with_gpu_scene(|gpu, g, lat| {
            g.scene = SceneRenderer::new(
                gpu,
                marrow_viewer::OFFSCREEN_FORMAT,
                lat,
                Some(channel),
                field,
            );
        });
    }

    /// After the lattice was replaced: picking and slice positions follow it.
    fn after_new_lattice(&mut self) {
        self.picker = Picker::new(&self.lattice.geometry.skin);
        let dims = self.lattice.geometry.grid.dims;
        self.slice = [dims[0] / 2, dims[1] / 2, dims[2] / 2];
    }

    /// Whether a rebake is running (the old lattice stays shown until it is ready).
    pub fn rebaking(&self) -> bool {
        self.rebake.is_some()
    }

    /// The lattice settings of the document: those of a rebake under way, else the lattice's.
    pub fn document_settings(&self) -> Settings {
        self.rebake
            .as_ref()
            .map_or(self.lattice.geometry.settings, |r| r.settings)
    }

    /// Changes the lattice settings (undoable): rebakes in the background.
    pub fn change_settings(&mut self, settings: Settings) {
        let before = self.document_settings();
        if settings != before {
            self.push_action(Action::Settings(before));
            self.request_rebake(settings);
        }
    }

    /// Starts rebaking the lattice geometry with `settings` in a background thread (a rebake
    /// already running is dropped). The channels and maps are laid on the new geometry when it
    /// arrives, as they are then, so painting during a rebake is kept.
    pub fn request_rebake(&mut self, settings: Settings) {
        self.pending_settings = settings;
        self.error = None;
        if settings == self.lattice.geometry.settings {
            self.rebake = None;
            return;
        }
        let mesh = self.lattice.geometry.skin.mesh.clone();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let progress = |step: &str| {
                let _ = tx.send(RebakeMsg::Step(step.to_string()));
            };
            let result = Geometry::build_with_progress(mesh, settings, &progress);
            let _ = tx.send(RebakeMsg::Done(Box::new(result.map_err(|e| e.to_string()))));
        });
        self.rebake = Some(Rebake {
            settings,
            rx,
            started: Instant::now(),
            step: marrow_lattice::BUILD_STEPS[0].to_string(),
        });
    }

    /// Takes a finished rebake's geometry, if any, and lays the channels on it (called every
    /// frame).
    pub fn poll_rebake(&mut self) {
        let Some(r) = &mut self.rebake else {
            return;
        };
        let result = loop {
            match r.rx.try_recv() {
                Ok(RebakeMsg::Step(s)) => r.step = s,
                Ok(RebakeMsg::Done(g)) => break *g,
                Err(std::sync::mpsc::TryRecvError::Empty) => return,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    break Err("the rebake stopped".into())
                }
            }
        };
        self.rebake = None;
        let lattice = result.and_then(|geometry| {
            let mut lat = Lattice::new(geometry);
            lat.set_d_max(self.lattice.d_max_setting())
                .map_err(|e| e.to_string())?;
            for c in self.lattice.channels() {
                lat.add_channel(c.channel.clone(), c.source().clone())
                    .map_err(|e| e.to_string())?;
            }
            Ok(lat)
        });
        match lattice {
            Ok(lat) => {
                self.lattice = lat;
                self.after_new_lattice();
                self.new_scene();
            }
            Err(e) => {
                // the settings stay as they were: the change leaves the history
                if matches!(self.undo.last(), Some((_, Action::Settings(_)))) {
                    self.undo.pop();
                }
                self.pending_settings = self.lattice.geometry.settings;
                self.error = Some(e);
            }
        }
    }

    fn map(&self) -> Option<&MapImage> {
        match self.lattice.source(self.channel) {
            Ok(MapSource::Image(img)) => Some(img),
            _ => None,
        }
    }

    fn cut(&self) -> Option<Cut> {
        let (lo, hi) = (self.lattice.geometry.skin.lo, self.lattice.geometry.skin.hi);
        let a = self.cut_axis;
        self.cut_on.then(|| Cut {
            axis: a,
            position: (lo[a] + self.cut_fraction as f64 * (hi[a] - lo[a])) as f32,
            above: true,
        })
    }

    /// Runs `f` on the GPU scene (when there is one) and notes that the scene changed.
    fn with_gpu_scene(&mut self, f: impl FnOnce(&Gpu, &mut GpuScene, &Lattice)) {
        if let (Some(gpu), Some(s)) = (&self.gpu, &mut self.gpu_scene) {
            f(gpu, s, &self.lattice);
            s.generation += 1;
        }
    }

    /// Where the texture view was drawn in the last frame (screen points), if it was.
    pub fn texture_view_rect(&self) -> Option<egui::Rect> {
        self.tex_rect
    }

    /// How many times the 3D view and the three slices were rendered (none without a GPU).
    pub fn render_counts(&self) -> [u64; 4] {
        self.gpu_scene.as_ref().map_or([0; 4], |s| s.renders)
    }

    /// Applies the texels a dab (or an undo) changed: the incremental lattice update, then the
    /// in-place uploads of the map rectangle and the changed box of the field.
    fn apply_change(&mut self, channel: usize, texels: Vec<u32>) {
        if texels.is_empty() {
            return;
        }
        // the map rectangle is uploaded where the views show this channel's map
        let rect = match self.lattice.source(channel) {
            Ok(MapSource::Image(map)) if channel == self.channel => {
                brush::bounds(map, texels.iter().copied())
            }
            _ => None,
        };
        let t = Instant::now();
        let report = match self.lattice.update(channel, &Dirty::Texels(texels)) {
            Ok(r) => r,
            Err(_) => return,
        };
        self.last_update_ms = t.elapsed().as_secs_f64() * 1e3;
        let bounds = report.bounds(&self.lattice.geometry);
        let Ok(MapSource::Image(map)) = self.lattice.source(channel) else {
            return;
        };
        if let (Some(gpu), Some(s)) = (&self.gpu, &mut self.gpu_scene) {
            if let Some(r) = rect {
                s.scene.update_map_rect(gpu, map, r);
            }
            if let Some((lo, hi)) = bounds {
                s.scene.update_field_box(gpu, &self.lattice, lo, hi);
            }
            // as `with_gpu_scene` does (the map is borrowed from the lattice here)
            s.generation += 1;
        }
        if let (Some(tex), Some(r)) = (&mut self.map_texture, rect) {
            tex.set_partial(
                [r[0] as usize, r[1] as usize],
                map_image(map, r, self.diverging),
                egui::TextureOptions::NEAREST,
            );
        }
    }

    /// One dab at a point on the skin.
    pub fn dab_at(&mut self, centre: [f64; 3], pressure: f64) {
        let channel = self.channel;
        let d = &self.lattice.channels()[channel].channel;
        let default_t =
            ((d.to_work(d.default) - d.to_work(d.min)) / d.work_range()).clamp(0.0, 1.0);
        let brush = self.effective_brush();
        // the map is taken out for the dab, so the skin can be read while it is written
        let Ok(MapSource::Image(slot)) = self.lattice.source_mut(channel) else {
            return;
        };
        let mut map = std::mem::replace(slot, MapImage::filled(1, 1, 0.0));
        let before = brush::dab(
            &self.lattice.geometry.skin,
            self.picker.bvh(),
            &mut map,
            &brush,
            centre,
            pressure,
            default_t,
        );
        if let Ok(MapSource::Image(slot)) = self.lattice.source_mut(channel) {
            *slot = map;
        }
        self.record_dab(channel, before);
    }

    /// Adds a dab's changed texels (with their values before) to the stroke under way, and
    /// carries them into the lattice.
    fn record_dab(&mut self, channel: usize, before: HashMap<u32, f32>) {
        if before.is_empty() {
            return;
        }
        if self.stroke.as_ref().is_some_and(|s| s.channel != channel) {
            self.end_stroke();
        }
        if let Ok(MapSource::Image(map)) = self.lattice.source(channel) {
            self.stroke
                .get_or_insert_with(|| Stroke::new(channel))
                .record(map, &before);
        }
        self.apply_change(channel, before.into_keys().collect());
    }

    /// One texture-space dab at texel coordinates `c`; the radius follows the 3D brush's
    /// (its share of the skin's diagonal, as a share of the map's width, doubled).
    pub fn dab_texture_at(&mut self, c: [f64; 2]) {
        let channel = self.channel;
        let d = &self.lattice.channels()[channel].channel;
        let default_t =
            ((d.to_work(d.default) - d.to_work(d.min)) / d.work_range()).clamp(0.0, 1.0);
        let brush = self.effective_brush();
        let radius = self.texture_radius();
        let Ok(MapSource::Image(map)) = self.lattice.source_mut(channel) else {
            return;
        };
        let before = brush::dab_texture(map, &brush, c, radius, 1.0, default_t);
        self.record_dab(channel, before);
    }

    /// What lies under the pointer, for the status bar: the channel's value on the skin (3D
    /// view or map view) or at a lattice site (slice views).
    pub fn readout(&self) -> Option<String> {
        let c = &self.lattice.channels().get(self.channel)?.channel;
        let unit = |v: f64| format!("{} {:.4} {}", c.name, v, c.unit);
        if let Some((_, ijk)) = self.slice_hover {
            let g = &self.lattice.geometry;
            let Some(r) = g.rank_at(g.grid.linear(ijk)) else {
                return Some(format!("site {ijk:?}: outside the skin"));
            };
            let reached = self.lattice.propagated(self.channel, r).is_some();
            let defined = if reached {
                ""
            } else {
                ", paint does not reach it (default)"
            };
            return Some(format!(
                "site {ijk:?}, depth {}: {}{defined}",
                g.distance(r),
                unit(self.lattice.value(self.channel, r))
            ));
        }
        let t = self.map_value_under_pointer()?;
        Some(format!("skin: {} (map {:.3})", unit(c.t_to_unit(t)), t))
    }

    /// The map value `t` under the pointer: on the skin in the 3D view, or in the map view.
    fn map_value_under_pointer(&self) -> Option<f64> {
        let uv = self
            .hover
            .map(|h| h.uv)
            .filter(|uv| uv[0].is_finite())
            .or(self.texture_hover)?;
        Some(self.map()?.sample(uv))
    }

    /// The brush with the held modifier keys applied (as in Blender): Shift smooths, Ctrl
    /// inverts (add and subtract swap, set and erase-to-default swap).
    fn effective_brush(&self) -> Brush {
        let mut b = self.brush;
        if self.modifiers.shift {
            b.mode = Mode::Smooth;
        } else if self.modifiers.command {
            b.mode = match b.mode {
                Mode::Add => Mode::Subtract,
                Mode::Subtract => Mode::Add,
                Mode::Set => Mode::Erase,
                Mode::Erase => Mode::Set,
                Mode::Smooth => Mode::Smooth,
            };
        }
        b
    }

    /// The texture-space brush radius in texels of the current map (0 without one).
    fn texture_radius(&self) -> f64 {
        let diag = self.lattice.geometry.skin.diagonal;
        self.map()
            .map_or(0.0, |m| 2.0 * self.brush.radius / diag * m.width as f64)
    }

    fn end_stroke(&mut self) {
        if let Some(s) = self.stroke.take() {
            if !s.is_empty() {
                self.push_action(Action::Paint(s));
            }
        }
    }

    /// Adds a change to the history (the redo list is dropped, as in every editor).
    fn push_action(&mut self, a: Action) {
        self.undo.push((self.next_id, a));
        self.next_id += 1;
        if self.undo.len() > UNDO_DEPTH {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// The id of the document's state: the last change's in the history (0: none).
    fn state_id(&self) -> u64 {
        self.undo.last().map_or(0, |e| e.0)
    }

    /// Whether the document differs from what was last saved or opened: a stroke under way,
    /// or a history that does not end where it did then (so undoing back to the saved state
    /// makes the document clean again).
    pub fn is_modified(&self) -> bool {
        self.stroke.as_ref().is_some_and(|s| !s.is_empty()) || self.state_id() != self.saved_id
    }

    /// What undo would take back, if anything.
    pub fn undo_name(&self) -> Option<&'static str> {
        self.undo.last().map(|e| e.1.name())
    }

    /// What redo would bring back, if anything.
    pub fn redo_name(&self) -> Option<&'static str> {
        self.redo.last().map(|e| e.1.name())
    }

    /// Undoes the last change (a stroke, a settings or channel change).
    pub fn undo(&mut self) {
        self.end_stroke();
        if let Some((id, a)) = self.undo.pop() {
            if let Some(inverse) = self.apply_action(a) {
                self.redo.push((id, inverse));
            }
        }
    }

    /// Redoes the last undone change.
    pub fn redo(&mut self) {
        if let Some((id, a)) = self.redo.pop() {
            if let Some(inverse) = self.apply_action(a) {
                self.undo.push((id, inverse));
            }
        }
    }

    /// Applies a change from the history; returns the change that takes it back.
    fn apply_action(&mut self, a: Action) -> Option<Action> {
        let inverse = match a {
            Action::Paint(mut s) => {
                let Ok(MapSource::Image(map)) = self.lattice.source_mut(s.channel) else {
                    return None;
                };
                let changed = s.swap(map);
                let channel = s.channel;
                self.apply_change(channel, changed);
                Action::Paint(s)
            }
            Action::Settings(settings) => {
                let current = self.document_settings();
                self.request_rebake(settings);
                Action::Settings(current)
            }
            Action::DMax(d) => {
                let current = self.lattice.d_max_setting();
                self.lattice.set_d_max(d).ok()?;
                let field = self.field;
                self.set_field(field);
                Action::DMax(current)
            }
            Action::Channel { index, channel } => {
                let current = self.lattice.channels().get(index)?.channel.clone();
                self.lattice.set_channel(index, channel).ok()?;
                self.select_channel(index);
                Action::Channel {
                    index,
                    channel: current,
                }
            }
            Action::Insert {
                index,
                channel,
                source,
            } => {
                self.lattice.insert_channel(index, channel, source).ok()?;
                self.select_channel(index);
                Action::Remove { index }
            }
            Action::Remove { index } => {
                if self.lattice.channels().len() < 2 {
                    return None;
                }
                let layer = self.lattice.remove_channel(index).ok()?;
                let n = self.lattice.channels().len();
                self.select_channel(index.saturating_sub(1).min(n - 1));
                Action::Insert {
                    index,
                    channel: layer.channel.clone(),
                    source: layer.source().clone(),
                }
            }
            Action::Source { index, source } => {
                let current = self.lattice.source(index).ok()?.clone();
                self.lattice.set_source(index, source).ok()?;
                self.select_channel(index);
                Action::Source {
                    index,
                    source: current,
                }
            }
        };
        Some(inverse)
    }

    fn set_field(&mut self, field: Field) {
        self.field = field;
        self.with_gpu_scene(|gpu, s, lat| {
            s.scene.set_field(gpu, lat, field);
        });
    }

    fn view(&self, size: [u32; 2]) -> View {
        let mut v = View::new(self.camera, size);
        // egui shows a native Rgba8Unorm texture's values as they are
        v.linear_output = false;
        v.cut = self.cut();
        v.show_map = self.map().is_some();
        v.diverging = self.diverging;
        v.wireframe = self.wireframe;
        v.cursor = self.hover.map(|p| Cursor {
            centre: p.world.map(|x| x as f32),
            normal: p.normal.map(|x| x as f32),
            radius: self.brush.radius as f32,
        });
        v
    }

    /// The skin under `pixel` of a view `px` pixels large, unless the cut face hides it (no
    /// painting through the cross-section).
    fn pick_surface(&self, pixel: [f32; 2], px: [u32; 2]) -> Option<Pick> {
        let cut = self.cut();
        let hit = self
            .picker
            .pick(&self.lattice.geometry.skin, &self.camera, pixel, px, cut)?;
        if let Some(cut) = cut {
            let (o, d) = self.camera.ray(pixel, px);
            let a = cut.axis;
            if d[a].abs() > 1e-12 {
                let t = (cut.position as f64 - o[a]) / d[a];
                let q = [0, 1, 2].map(|k| o[k] + t * d[k]);
                let g = &self.lattice.geometry;
                let ijk = [0, 1, 2].map(|k| ((q[k] - g.grid.origin[k]) / g.grid.cell_size).floor());
                let in_grid = ijk
                    .iter()
                    .zip(g.grid.dims)
                    .all(|(&c, n)| c >= 0.0 && (c as usize) < n);
                let inside = in_grid && g.rank_at(g.grid.linear(ijk.map(|c| c as usize))).is_some();
                if t > 0.0 && t < distance(hit.world, o) && inside {
                    return None;
                }
            }
        }
        Some(hit)
    }

    fn viewport(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size();
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        // the background of the 3D view (a modelling tool's dark grey)
        ui.painter()
            .rect_filled(rect, 0.0, egui::Color32::from_rgb(44, 44, 46));
        let ppp = ui.ctx().pixels_per_point();
        let px = [
            (rect.width() * ppp).max(1.0) as u32,
            (rect.height() * ppp).max(1.0) as u32,
        ];
        // navigation: middle drag orbits, shift + middle pans, wheel zooms (Blender); alt +
        // left orbits (Maya)
        let (alt, shift) = ui.input(|i| (i.modifiers.alt, i.modifiers.shift));
        let delta = response.drag_delta();
        if response.dragged_by(PointerButton::Middle)
            || (alt && response.dragged_by(PointerButton::Primary))
        {
            if shift {
                self.camera.pan(delta.x, delta.y, rect.height());
            } else {
                self.camera.orbit(-delta.x * 0.01, delta.y * 0.01);
            }
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.dolly((-scroll * 0.002).exp());
            }
        }
        let pick = |app: &MarrowApp, p: egui::Pos2| {
            app.pick_surface([(p.x - rect.min.x) * ppp, (p.y - rect.min.y) * ppp], px)
        };
        self.hover = response.hover_pos().and_then(|p| pick(self, p));
        if response.dragged_by(PointerButton::Primary) && !alt {
            // a pen's pressure where the device reports one (egui's touch force), else full
            let pressure = ui.input(|i| {
                i.events.iter().rev().find_map(|e| match e {
                    egui::Event::Touch { force: Some(f), .. } => Some(*f as f64),
                    _ => None,
                })
            });
            if let Some(p) = pressure {
                self.pressure = p.clamp(0.0, 1.0);
            }
            // the stroke starts where the button went down, its dabs spaced on the skin
            let from = self
                .stroke_screen
                .or_else(|| ui.input(|i| i.pointer.press_origin()));
            if let (Some(p0), Some(p)) = (from, response.interact_pointer_pos()) {
                let dabs = stroke_dabs(
                    p0,
                    p,
                    self.stroke_screen.is_none(),
                    |q| pick(self, q).map(|h| h.world),
                    distance,
                    STROKE_SPACING * self.brush.radius,
                    self.last_dab,
                );
                for &w in &dabs {
                    self.dab_at(w, self.pressure);
                }
                self.last_dab = dabs.last().copied().or(self.last_dab);
                self.stroke_screen = Some(p);
            }
        }
        // a click without a drag paints one dab
        if response.clicked_by(PointerButton::Primary) && !alt {
            if let Some(hit) = self.hover {
                self.dab_at(hit.world, self.pressure);
            }
            self.end_stroke();
        }
        if response.drag_stopped() {
            self.pressure = 1.0;
            self.last_dab = None;
            self.stroke_screen = None;
            self.end_stroke();
        }
        let view = self.view(px);
        if let (Some(gpu), Some(s)) = (&self.gpu, &mut self.gpu_scene) {
            let (color, depth, id) = s.target(gpu, 0, px);
            if s.needs_render(0, DrawKey::View(view, s.generation)) {
                s.scene.render(gpu, &color, &depth, &view);
            }
            ui.painter().image(id, rect, FULL_UV, egui::Color32::WHITE);
        }
    }

    fn slices(&mut self, ui: &mut egui::Ui) {
        let dims = self.lattice.geometry.grid.dims;
        for axis in 0..3 {
            let name = ["x", "y", "z"][axis];
            ui.label(format!("Slice across {name}"));
            ui.add(
                egui::Slider::new(&mut self.slice[axis], 0..=dims[axis] - 1)
                    .text(format!("{name} site")),
            )
            .on_hover_text("Position of this slice; clicking in another slice moves it too.");
            let d = [dims[(axis + 1) % 3] as f32, dims[(axis + 2) % 3] as f32];
            let w = ui.available_width();
            let h = (w * d[1] / d[0]).min(220.0);
            let (rect, response) =
                ui.allocate_exact_size(egui::vec2(w, h), Sense::click_and_drag());
            // the slice's site column and row under a point
            let site_of = |p: egui::Pos2| {
                (
                    ((p.x - rect.min.x) / rect.width() * d[0]).clamp(0.0, d[0] - 1.0) as usize,
                    ((rect.max.y - p.y) / rect.height() * d[1]).clamp(0.0, d[1] - 1.0) as usize,
                )
            };
            if let Some(p) = response.hover_pos() {
                let (u, v) = site_of(p);
                let mut ijk = [0; 3];
                ijk[axis] = self.slice[axis];
                ijk[(axis + 1) % 3] = u;
                ijk[(axis + 2) % 3] = v;
                self.slice_hover = Some((axis, ijk));
            } else if self.slice_hover.is_some_and(|(a, _)| a == axis) {
                self.slice_hover = None;
            }
            if let Some(p) = response.interact_pointer_pos() {
                if response.clicked() || response.dragged() {
                    // a click moves the planes of the other two slices (linked crosshair)
                    let (u, v) = site_of(p);
                    self.slice[(axis + 1) % 3] = u;
                    self.slice[(axis + 2) % 3] = v;
                }
            }
            let ppp = ui.ctx().pixels_per_point();
            let px = [
                ((rect.width() * ppp) as u32).max(1),
                ((rect.height() * ppp) as u32).max(1),
            ];
            let view = self.view(px);
            let index = self.slice[axis];
            if let (Some(gpu), Some(s)) = (&self.gpu, &mut self.gpu_scene) {
                let (color, _, id) = s.target(gpu, 1 + axis, px);
                let key = DrawKey::Slice(index, px, view.diverging, s.generation);
                if s.needs_render(1 + axis, key) {
                    s.slices[axis].render(gpu, &s.scene, &view, axis, index, &color);
                }
                ui.painter().image(id, rect, FULL_UV, egui::Color32::WHITE);
            }
            // the crosshair: where the other two slices cross this one
            let cu = (self.slice[(axis + 1) % 3] as f32 + 0.5) / d[0];
            let cv = (self.slice[(axis + 2) % 3] as f32 + 0.5) / d[1];
            let stroke = egui::Stroke::new(
                1.0,
                egui::Color32::from_rgba_unmultiplied(255, 220, 80, 160),
            );
            let x = rect.min.x + cu * rect.width();
            let y = rect.max.y - cv * rect.height();
            ui.painter().line_segment(
                [egui::pos2(x, rect.min.y), egui::pos2(x, rect.max.y)],
                stroke,
            );
            ui.painter().line_segment(
                [egui::pos2(rect.min.x, y), egui::pos2(rect.max.x, y)],
                stroke,
            );
            ui.add_space(4.0);
        }
    }

    /// The texture-space view of the map, `max_side` points square at most.
    fn texture_view(&mut self, ui: &mut egui::Ui, max_side: f32) {
        let Some(map) = self.map() else {
            ui.label("This channel has no image map.");
            return;
        };
        let (mw, mh) = (map.width as f64, map.height as f64);
        let img = self
            .map_texture
            .is_none()
            .then(|| map_image(map, [0, 0, map.width, map.height], self.diverging));
        if let Some(img) = img {
            self.map_texture = Some(ui.ctx().load_texture(
                "material map",
                img,
                egui::TextureOptions::NEAREST,
            ));
        }
        ui.horizontal(|ui| {
            ui.label(format!("zoom {:.0}%", 100.0 / self.tex_view.width()));
            if ui
                .add_enabled(self.tex_view != FULL_UV, egui::Button::new("Fit"))
                .on_hover_text("Show the whole map again.")
                .clicked()
            {
                self.tex_view = FULL_UV;
            }
        });
        let w = ui.available_width().min(max_side).max(32.0);
        let tex = self.map_texture.as_ref().expect("created above");
        let response = ui
            .add(
                egui::Image::new((tex.id(), egui::vec2(w, w)))
                    .uv(self.tex_view)
                    .sense(Sense::click_and_drag()),
            )
            .on_hover_text(
                "Paint here in texture space (left drag); the wheel zooms, middle drag pans.",
            );
        // zoom about the pointer with the wheel, pan with the middle button
        let r = response.rect;
        self.tex_rect = Some(r);
        let uv_of =
            |p: egui::Pos2, view: egui::Rect| view.min + ((p - r.min) / r.size()) * view.size();
        if let Some(p) = response.hover_pos() {
            let scroll = ui.input_mut(|i| {
                // the wheel zooms the map: the side panel does not scroll under it
                std::mem::take(&mut i.smooth_scroll_delta).y
            });
            if scroll != 0.0 {
                let at = uv_of(p, self.tex_view);
                let size = (self.tex_view.width() * (-scroll * 0.004).exp()).clamp(1.0 / 64.0, 1.0);
                let min = at - (p - r.min) / r.size() * size;
                self.tex_view =
                    clamp_uv_view(egui::Rect::from_min_size(min, egui::vec2(size, size)));
            }
        }
        if response.dragged_by(PointerButton::Middle) {
            let d = response.drag_delta() / r.size() * self.tex_view.size();
            self.tex_view = clamp_uv_view(self.tex_view.translate(-d));
        }
        let view = self.tex_view;
        let texel_of = |p: egui::Pos2| {
            let uv = uv_of(p, view);
            [uv.x as f64 * mw, uv.y as f64 * mh]
        };
        let paint_at = response
            .interact_pointer_pos()
            .filter(|_| response.dragged_by(PointerButton::Primary) || response.clicked());
        // a stroke starts where the button went down (a click: where it was released)
        let from = self
            .texture_stroke
            .or_else(|| ui.input(|i| i.pointer.press_origin()))
            .or(paint_at);
        let stopped = response.drag_stopped() || response.clicked();
        // the UV layout over the map: every triangle's edges, drawn into a texture of the
        // view's pixel size whenever the view changes (one textured quad per frame however
        // dense the mesh)
        let rect = response.rect;
        let ppp = ui.ctx().pixels_per_point();
        let px = [
            (rect.width() * ppp).round().max(1.0) as usize,
            (rect.height() * ppp).round().max(1.0) as usize,
        ];
        let key = (view, px);
        if self.uv_overlay.as_ref().is_none_or(|(k, _)| *k != key) {
            let img = uv_layout_image(&self.lattice.geometry.skin, view, px);
            let tex = ui
                .ctx()
                .load_texture("uv layout", img, egui::TextureOptions::NEAREST);
            self.uv_overlay = Some((key, tex));
        }
        if let Some((_, tex)) = &self.uv_overlay {
            ui.painter_at(rect)
                .image(tex.id(), rect, FULL_UV, egui::Color32::WHITE);
        }
        // the map under the pointer, for S and the status bar
        self.texture_hover = response.hover_pos().map(|p| {
            let uv = uv_of(p, view);
            [uv.x as f64, uv.y as f64]
        });
        // the brush's reach on the map around the pointer
        if let Some(p) = response.hover_pos() {
            let radius = self.texture_radius() as f32 / mw as f32 / view.width() * rect.width();
            ui.painter_at(rect).circle_stroke(
                p,
                radius,
                egui::Stroke::new(1.0, egui::Color32::from_rgb(255, 220, 80)),
            );
        }
        if let (Some(p0), Some(p)) = (from, paint_at) {
            // dabs spaced along the path, as in the 3D view
            let dabs = stroke_dabs(
                p0,
                p,
                self.texture_stroke.is_none(),
                |q| Some(texel_of(q)),
                |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt(),
                (STROKE_SPACING * self.texture_radius()).max(0.5),
                self.last_texture_dab,
            );
            for &c in &dabs {
                self.dab_texture_at(c);
            }
            self.last_texture_dab = dabs.last().copied().or(self.last_texture_dab);
            self.texture_stroke = Some(p);
        }
        if stopped {
            self.last_texture_dab = None;
            self.texture_stroke = None;
            self.end_stroke();
        }
    }

    fn settings(&mut self, ui: &mut egui::Ui) {
        ui.heading("Brush");
        let diag = self.lattice.geometry.skin.diagonal;
        ui.add(
            egui::Slider::new(&mut self.brush.radius, diag * 0.002..=diag * 0.3)
                .logarithmic(true)
                .text("radius"),
        )
        .on_hover_text("Brush radius in world units ([ and ] change it).");
        ui.add(egui::Slider::new(&mut self.brush.strength, 0.0..=1.0).text("strength"))
            .on_hover_text("How much one dab changes the map.");
        ui.add(egui::Slider::new(&mut self.brush.value, 0.0..=1.0).text("value"))
            .on_hover_text("The map value Set paints (0: channel minimum, 1: maximum).");
        egui::ComboBox::from_label("mode")
            .selected_text(self.brush.mode.name())
            .show_ui(ui, |ui| {
                for m in Mode::ALL {
                    ui.selectable_value(&mut self.brush.mode, m, m.name());
                }
            })
            .response
            .on_hover_text("Add, subtract, set, smooth, or erase back to the channel's default.");
        egui::ComboBox::from_label("falloff")
            .selected_text(self.brush.falloff.name())
            .show_ui(ui, |ui| {
                for f in Falloff::ALL {
                    ui.selectable_value(&mut self.brush.falloff, f, f.name());
                }
            })
            .response
            .on_hover_text("How the brush weakens towards its rim.");
        let mut mirror = self.brush.mirror.map_or(3, |a| a);
        egui::ComboBox::from_label("mirror")
            .selected_text(["x", "y", "z", "off"][mirror])
            .show_ui(ui, |ui| {
                for (i, n) in ["x", "y", "z", "off"].iter().enumerate() {
                    ui.selectable_value(&mut mirror, i, *n);
                }
            })
            .response
            .on_hover_text("Paint mirrored across the skin's middle plane.");
        self.brush.mirror = (mirror < 3).then_some(mirror);
        if ui
            .button("Flood fill")
            .on_hover_text("Set the whole map of this channel to the brush value (undoable).")
            .clicked()
        {
            self.flood_fill();
        }
        ui.separator();
        ui.heading("Display");
        let mut field = self.field;
        egui::ComboBox::from_label("field")
            .selected_text(field_name(&self.lattice, field))
            .show_ui(ui, |ui| {
                for f in [
                    Field::Value(self.channel),
                    Field::Propagated(self.channel),
                    Field::Distance,
                    Field::Normal,
                    Field::Influence,
                    Field::Boundary,
                ] {
                    ui.selectable_value(&mut field, f, field_name(&self.lattice, f));
                }
            })
            .response
            .on_hover_text("What the cut face and the slices show.");
        if field != self.field {
            self.set_field(field);
        }
        let mut diverging = self.diverging;
        egui::ComboBox::from_label("colormap")
            .selected_text(if diverging { "cool-warm" } else { "viridis" })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut diverging, false, "viridis");
                ui.selectable_value(&mut diverging, true, "cool-warm");
            })
            .response
            .on_hover_text(
                "Viridis (perceptually uniform) or a diverging cool-warm map (white in the middle \
                 of the range) for the skin, the cut face, the slices and the map view.",
            );
        if diverging != self.diverging {
            self.diverging = diverging;
            // the map view's texture is drawn through the colormap on the CPU
            self.map_texture = None;
        }
        ui.checkbox(&mut self.wireframe, "wireframe")
            .on_hover_text("The skin's triangle edges over it.");
        ui.checkbox(&mut self.cut_on, "cross-section")
            .on_hover_text("Cut the skin away to show the interior.");
        ui.horizontal(|ui| {
            for (a, n) in ["x", "y", "z"].iter().enumerate() {
                ui.radio_value(&mut self.cut_axis, a, *n)
                    .on_hover_text("Axis of the cut plane.");
            }
        });
        ui.add(egui::Slider::new(&mut self.cut_fraction, 0.0..=1.0).text("cut position"))
            .on_hover_text("Where the cut plane lies across the skin.");
        let legend = marrow_viewer::legend(&self.lattice, self.field);
        ui.label(format!(
            "{}: {} to {} {}{}",
            legend.label,
            legend.min,
            legend.max,
            legend.unit,
            if legend.log { " (log)" } else { "" }
        ));
        ui.separator();
        ui.heading("Lattice");
        let mut ps = self.pending_settings;
        ui.add(egui::Slider::new(&mut ps.resolution, 16..=256).text("resolution"))
            .on_hover_text("Cells along the longest axis of the skin's bounding box.");
        ui.add(egui::Slider::new(&mut ps.tau, 0.0..=1.0).text("tau"))
            .on_hover_text("Influence threshold: inward neighbours whose carried normal is less aligned than this do not pass paint on.");
        egui::ComboBox::from_label("normals")
            .selected_text(ps.normals.name())
            .show_ui(ui, |ui| {
                ui.selectable_value(
                    &mut ps.normals,
                    marrow_lattice::NormalMode::Lattice,
                    "lattice",
                );
                ui.selectable_value(&mut ps.normals, marrow_lattice::NormalMode::Mesh, "mesh");
            })
            .response
            .on_hover_text("Boundary normals: the lattice rule, or the skin's own normals.");
        self.pending_settings = ps;
        let changed = ps != self.document_settings();
        let mut cancel = false;
        ui.horizontal(|ui| {
            if ui
                .add_enabled(changed, egui::Button::new("Rebake"))
                .on_hover_text(
                    "Build the lattice again with these settings, in the background (undoable).",
                )
                .clicked()
            {
                self.change_settings(ps);
            }
            if self.rebaking() {
                cancel = ui
                    .button("Cancel")
                    .on_hover_text("Stop the rebake and keep the lattice as it is.")
                    .clicked();
            }
        });
        if let Some(r) = &self.rebake {
            ui.add(egui::ProgressBar::new(r.fraction()).text(format!(
                "baking at {}: {} ({:.1} s)",
                r.settings.resolution,
                r.step,
                r.started.elapsed().as_secs_f64()
            )))
            .on_hover_text("The old lattice stays shown and paintable until the new one is ready.");
        }
        if cancel {
            // the change is dropped, as if it had not been asked for
            if matches!(self.undo.last(), Some((_, Action::Settings(_)))) {
                self.undo.pop();
            }
            self.request_rebake(self.lattice.geometry.settings);
        }
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(230, 110, 90), e);
        }
        let mut auto = self.lattice.d_max_setting().is_none();
        let mut d_max = self.lattice.d_max();
        let top = self.lattice.geometry.largest_distance().max(2);
        let r1 = ui
            .checkbox(&mut auto, "d_max: the lattice's depth")
            .on_hover_text("How deep paint reaches, in sites.");
        let r2 = ui.add_enabled(
            !auto,
            egui::Slider::new(&mut d_max, 2..=top.max(3) * 2).text("d_max"),
        )
        .on_hover_text("Paint fades linearly from the skin to the channel's default at this depth, in sites (applies at once, undoable).");
        if r1.changed() || r2.changed() {
            let before = self.lattice.d_max_setting();
            // one undo step per drag of the slider
            if !(self.dmax_dragging && matches!(self.undo.last(), Some((_, Action::DMax(_))))) {
                self.push_action(Action::DMax(before));
            }
            let _ = self
                .lattice
                .set_d_max(if auto { None } else { Some(d_max) });
            let field = self.field;
            self.set_field(field);
        }
        self.dmax_dragging = r2.dragged();
        ui.separator();
        ui.heading("Channels");
        let mut pick = None;
        for (i, c) in self.lattice.channels().iter().enumerate() {
            let d = &c.channel;
            let label = format!(
                "{} ({} to {} {}, {})",
                d.name,
                d.min,
                d.max,
                d.unit,
                d.scale.name()
            );
            if ui
                .selectable_label(i == self.channel, label)
                .on_hover_text("Paint and show this channel.")
                .clicked()
            {
                pick = Some(i);
            }
        }
        if let Some(i) = pick {
            self.select_channel(i);
        }
        let e = &mut self.channel_edit;
        ui.horizontal(|ui| {
            ui.label("name");
            ui.text_edit_singleline(&mut e.name)
                .on_hover_text("The channel's name in exports.");
        });
        ui.horizontal(|ui| {
            ui.label("unit");
            ui.text_edit_singleline(&mut e.unit)
                .on_hover_text("Free text: kPa, kg/m3, ...");
        });
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut e.min).speed(0.1).prefix("min "))
                .on_hover_text("The value where the map is 0.");
            ui.add(egui::DragValue::new(&mut e.max).speed(0.1).prefix("max "))
                .on_hover_text("The value where the map is 1.");
        });
        ui.add(
            egui::DragValue::new(&mut e.default)
                .speed(0.1)
                .prefix("default "),
        )
        .on_hover_text("The value where nothing is painted or the paint does not reach.");
        ui.checkbox(&mut e.log, "logarithmic").on_hover_text(
            "Map and average in ln(value): for quantities spanning decades, like Young's modulus.",
        );
        ui.horizontal(|ui| {
            if ui
                .button("Apply")
                .on_hover_text("Change the selected channel to these settings.")
                .clicked()
            {
                self.apply_channel_edit(false);
            }
            if ui
                .button("Add")
                .on_hover_text("Add a new channel with these settings and an unpainted map.")
                .clicked()
            {
                self.apply_channel_edit(true);
            }
            let can_remove = self.lattice.channels().len() > 1;
            if ui
                .add_enabled(can_remove, egui::Button::new("Remove"))
                .on_hover_text("Remove the selected channel.")
                .clicked()
            {
                self.remove_channel(self.channel);
            }
        });
        if let Some(err) = &self.channel_error {
            ui.colored_label(egui::Color32::from_rgb(230, 110, 90), err);
        }
    }

    /// Shows and paints channel `i`.
    pub fn select_channel(&mut self, i: usize) {
        if i >= self.lattice.channels().len() {
            return;
        }
        self.channel = i;
        self.channel_edit = ChannelEdit::of(&self.lattice.channels()[i].channel);
        self.channel_error = None;
        self.map_texture = None;
        let field = match self.field {
            Field::Value(_) => Field::Value(i),
            Field::Propagated(_) => Field::Propagated(i),
            f => f,
        };
        self.field = field;
        let map = self.map().cloned();
        self.with_gpu_scene(|gpu, s, lat| {
            s.scene.set_map(gpu, map.as_ref());
            s.scene.set_field(gpu, lat, field);
        });
    }

    /// Removes channel `index` (undoable); the last channel stays.
    pub fn remove_channel(&mut self, index: usize) {
        self.end_stroke();
        if let Some(inverse) = self.apply_action(Action::Remove { index }) {
            self.push_action(inverse);
        }
    }

    fn apply_channel_edit(&mut self, add: bool) {
        self.end_stroke();
        let e = &self.channel_edit;
        let scale = if e.log { Scale::Log } else { Scale::Linear };
        let old = self.lattice.channels()[self.channel].channel.clone();
        let result = Channel::new(e.name.trim(), e.unit.trim(), e.default, e.min, e.max, scale)
            .and_then(|c| {
                if add {
                    let source = match self.map() {
                        Some(m) => MapSource::Image(MapImage::filled(m.width, m.height, 0.0)),
                        None => MapSource::None,
                    };
                    self.lattice.add_channel(c, source).map(Some)
                } else {
                    self.lattice.set_channel(self.channel, c).map(|_| None)
                }
            });
        match result {
            Ok(added) => {
                self.push_action(match added {
                    Some(index) => Action::Remove { index },
                    None => Action::Channel {
                        index: self.channel,
                        channel: old,
                    },
                });
                let i = added.unwrap_or(self.channel);
                self.select_channel(i);
            }
            Err(err) => self.channel_error = Some(err.to_string()),
        }
    }

    /// Fills the whole map of the current channel with the brush value (one undoable stroke).
    pub fn flood_fill(&mut self) {
        let channel = self.channel;
        let value = self.brush.value as f32;
        let Ok(MapSource::Image(map)) = self.lattice.source_mut(channel) else {
            return;
        };
        let mut before = HashMap::new();
        for (i, t) in map.texels.iter_mut().enumerate() {
            if t.to_bits() != value.to_bits() {
                before.insert(i as u32, *t);
                *t = value;
            }
        }
        self.end_stroke();
        self.record_dab(channel, before);
        self.end_stroke();
    }

    /// Writes the lattice export the file name's extension names (the writers of `marrow bake`).
    pub fn export_lattice(&self, path: &std::path::Path) -> Result<(), String> {
        let arrays = marrow_io::SiteArrays::from_lattice(&self.lattice, &[]);
        marrow_io::export(path, &arrays).map_err(|e| e.to_string())
    }

    /// Replaces the current channel's map with an image (undoable where the size matches).
    pub fn import_map(&mut self, path: &std::path::Path) -> Result<(), String> {
        let mut img = marrow_io::read_map(path).map_err(|e| e.to_string())?;
        let channel = self.channel;
        let same_size = self
            .map()
            .is_some_and(|m| m.width == img.width && m.height == img.height);
        if same_size {
            let Ok(MapSource::Image(map)) = self.lattice.source_mut(channel) else {
                unreachable!()
            };
            img.wrap = map.wrap;
            let mut before = HashMap::new();
            for (i, (t, new)) in map.texels.iter_mut().zip(&img.texels).enumerate() {
                if t.to_bits() != new.to_bits() {
                    before.insert(i as u32, *t);
                    *t = *new;
                }
            }
            self.end_stroke();
            self.record_dab(channel, before);
            self.end_stroke();
        } else {
            if self.lattice.geometry.skin.mesh.texcoords.is_none() {
                return Err(
                    "the mesh has no texture coordinates, so an image map cannot be laid on it"
                        .into(),
                );
            }
            self.end_stroke();
            let old = self
                .lattice
                .source(channel)
                .map_err(|e| e.to_string())?
                .clone();
            self.lattice
                .set_source(channel, MapSource::Image(img))
                .map_err(|e| e.to_string())?;
            self.push_action(Action::Source {
                index: channel,
                source: old,
            });
            self.select_channel(channel);
        }
        Ok(())
    }

    /// Writes the current channel's map as a 16-bit grey PNG (atomically).
    pub fn export_map(&self, path: &std::path::Path) -> Result<(), String> {
        let map = self.map().ok_or("this channel has no image map")?;
        let img =
            image::ImageBuffer::<image::Luma<u16>, _>::from_fn(map.width, map.height, |x, y| {
                image::Luma([
                    (map.texels[(x + map.width * y) as usize].clamp(0.0, 1.0) * 65535.0).round()
                        as u16,
                ])
            });
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, image::ImageFormat::Png)
            .map_err(|e| e.to_string())?;
        marrow_io::write_atomic(path, |w| w.write_all(bytes.get_ref())).map_err(|e| e.to_string())
    }

    fn save_or_ask(&mut self) {
        match self.project_path.clone() {
            Some(p) => {
                if let Err(e) = self.save_to(&p) {
                    self.file_error = Some(e);
                }
            }
            None => self.choose_file(Purpose::SaveAs),
        }
    }

    /// Opens a file dialog for `purpose`: the platform's where there is one, else the
    /// built-in browser; it starts in the folder last used, with a name proposed.
    pub fn choose_file(&mut self, purpose: Purpose) {
        let dir = self.last_dir.clone().or_else(|| {
            self.project_path
                .as_ref()
                .and_then(|p| p.parent().map(Into::into))
        });
        let stem = std::path::Path::new(&self.name)
            .file_stem()
            .map_or("untitled".into(), |s| s.to_string_lossy().replace(' ', "-"));
        let name = match purpose {
            Purpose::Open | Purpose::ImportMap => String::new(),
            Purpose::SaveAs => format!("{stem}.marrow"),
            Purpose::ExportLattice => format!("{stem}.mlat"),
            Purpose::ExportMap => {
                format!("{}.png", self.lattice.channels()[self.channel].channel.name)
            }
        };
        self.dialog = Some(if self.native_dialogs {
            Dialog::Native(NativeDialog::open(purpose, dir, name))
        } else {
            Dialog::Browser(Browser::new(purpose, dir, name))
        });
    }

    /// Whether the built-in file browser is open (for the tests).
    pub fn browser_mut(&mut self) -> Option<&mut Browser> {
        match &mut self.dialog {
            Some(Dialog::Browser(b)) => Some(b),
            _ => None,
        }
    }

    /// Does what a file was chosen for.
    pub fn use_file(&mut self, purpose: Purpose, path: &std::path::Path) -> Result<(), String> {
        self.last_dir = path.parent().map(Into::into);
        let path = if purpose.writes() {
            purpose.name_to_write(path.to_path_buf(), 0)
        } else {
            path.to_path_buf()
        };
        match purpose {
            Purpose::Open => {
                self.request_open(&path);
                Ok(())
            }
            Purpose::SaveAs => self.save_to(&path),
            Purpose::ExportLattice => self.export_lattice(&path),
            Purpose::ImportMap => self.import_map(&path),
            Purpose::ExportMap => self.export_map(&path),
        }
    }

    /// The open file dialog's frame: shows the browser, or looks for the platform dialog's
    /// answer.
    fn file_dialog(&mut self, ctx: &egui::Context) {
        let (purpose, choice) = match &mut self.dialog {
            None => return,
            Some(Dialog::Native(d)) => {
                // the platform dialog runs on its own thread: look again soon
                ctx.request_repaint_after(std::time::Duration::from_millis(100));
                match d.poll() {
                    None => (d.purpose, Choice::Open),
                    Some(Some(p)) => (d.purpose, Choice::Chosen(p)),
                    Some(None) => (d.purpose, Choice::Cancelled),
                }
            }
            Some(Dialog::Browser(b)) => (b.purpose, b.show(ctx)),
        };
        match choice {
            Choice::Open => {}
            Choice::Cancelled => self.dialog = None,
            Choice::Chosen(p) => {
                self.dialog = None;
                if let Err(e) = self.use_file(purpose, &p) {
                    self.file_error = Some(e);
                }
            }
        }
    }

    /// Looks in `folder` for work a Marrow that did not end normally left unsaved; if there
    /// is some, the window offers to recover it.
    pub fn check_recovery(&mut self, folder: Option<std::path::PathBuf>) {
        self.recovery = folder.and_then(|f| crate::autosave::find_orphan(&f));
    }

    /// Opens the work offered for recovery (in the background); it arrives unsaved.
    pub fn recover(&mut self) {
        if let Some((path, _)) = self.recovery.take() {
            self.recovering = Some(path.clone());
            self.open_in_background(&path);
        }
    }

    /// The offer to recover unsaved work from a Marrow that did not end normally.
    fn recovery_window(&mut self, ctx: &egui::Context) {
        let Some((path, time)) = self.recovery.clone() else {
            return;
        };
        let minutes = time.elapsed().map_or(0, |d| d.as_secs() / 60);
        egui::Window::new("Recover unsaved work")
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label(format!(
                    "Marrow found work that was not saved, autosaved {minutes} min ago by a \
                     session that did not end normally."
                ));
                ui.horizontal(|ui| {
                    if ui
                        .button("Recover")
                        .on_hover_text("Open it (unsaved: save it under a name of your choice).")
                        .clicked()
                    {
                        self.recover();
                    }
                    if ui
                        .button("Discard")
                        .on_hover_text("Delete the autosaved copy.")
                        .clicked()
                    {
                        let _ = std::fs::remove_file(&path);
                        self.recovery = None;
                    }
                    if ui
                        .button("Not now")
                        .on_hover_text("Keep the copy; Marrow asks again next time.")
                        .clicked()
                    {
                        self.recovery = None;
                    }
                });
            });
    }

    /// Opens a file of the recent list (a file gone since is dropped from it, with a message).
    pub fn open_recent(&mut self, path: &std::path::Path) {
        if !path.exists() {
            self.recent.remove(path);
            self.file_error = Some(format!(
                "{} no longer exists (moved or deleted); it is removed from the recent files",
                path.display()
            ));
            return;
        }
        self.request_open(path);
    }

    /// Opens `path` as File > Open does: at once, or, with unsaved changes, after asking
    /// whether to save them first (the question shows until answered).
    pub fn request_open(&mut self, path: &std::path::Path) {
        if self.is_modified() {
            self.pending_open = Some(path.to_owned());
        } else {
            self.open_in_background(path);
        }
    }

    /// The question before opening over unsaved changes.
    fn confirm_open(&mut self, ctx: &egui::Context) {
        let Some(path) = self.pending_open.clone() else {
            return;
        };
        let name = path.file_name().map_or(path.display().to_string(), |n| {
            n.to_string_lossy().to_string()
        });
        let mut answer = None;
        egui::Window::new("Open over unsaved changes")
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label(format!(
                    "The document has changes that are not saved. Open {name} anyway?"
                ));
                ui.horizontal(|ui| {
                    let can_save = self.project_path.is_some();
                    if ui
                        .add_enabled(can_save, egui::Button::new("Save, then open"))
                        .on_hover_text("Save the project where it was saved last, then open.")
                        .on_disabled_hover_text(
                            "The document was never saved: use File > Save as first.",
                        )
                        .clicked()
                    {
                        answer = Some(true);
                    }
                    if ui
                        .button("Open without saving")
                        .on_hover_text(
                            "Open the file; the changes since the last save are dropped.",
                        )
                        .clicked()
                    {
                        answer = Some(false);
                    }
                    if ui
                        .button("Cancel")
                        .on_hover_text("Keep the document open as it is.")
                        .clicked()
                    {
                        self.pending_open = None;
                    }
                });
            });
        if let Some(save) = answer {
            self.pending_open = None;
            let saved = match (save, self.project_path.clone()) {
                (true, Some(p)) => self.save_to(&p),
                _ => Ok(()),
            };
            match saved {
                Ok(()) => self.open_in_background(&path),
                Err(e) => self.file_error = Some(e),
            }
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let (save, save_as, open) = ctx.input(|i| {
            let cmd = i.modifiers.command;
            (
                cmd && !i.modifiers.shift && i.key_pressed(egui::Key::S),
                cmd && i.modifiers.shift && i.key_pressed(egui::Key::S),
                cmd && i.key_pressed(egui::Key::O),
            )
        });
        if save {
            self.save_or_ask();
        }
        if save_as {
            self.choose_file(Purpose::SaveAs);
        }
        if open {
            self.choose_file(Purpose::Open);
        }
        // while a text field has the keyboard, its keys are its own (its own undo too)
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let (undo, redo, grow, shrink, home, help, sample) = ctx.input(|i| {
            let cmd = i.modifiers.command;
            (
                cmd && !i.modifiers.shift && i.key_pressed(egui::Key::Z),
                cmd && ((i.modifiers.shift && i.key_pressed(egui::Key::Z))
                    || i.key_pressed(egui::Key::Y)),
                i.key_pressed(egui::Key::CloseBracket),
                i.key_pressed(egui::Key::OpenBracket),
                i.key_pressed(egui::Key::Home) || i.key_pressed(egui::Key::Period),
                i.key_pressed(egui::Key::F1),
                !cmd && i.key_pressed(egui::Key::S),
            )
        });
        // S samples the map under the pointer into the brush value (Blender's sample colour)
        if sample {
            if let Some(t) = self.map_value_under_pointer() {
                self.brush.value = t.clamp(0.0, 1.0);
            }
        }
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        if grow {
            self.brush.radius *= 1.15;
        }
        // F held: horizontal mouse motion changes the radius (as Blender's F)
        let (f_down, dx) = ctx.input(|i| (i.key_down(egui::Key::F), i.pointer.delta().x));
        if f_down && dx != 0.0 {
            self.brush.radius = (self.brush.radius * (1.0 + 0.01 * dx as f64)).max(1e-6);
        }
        if shrink {
            self.brush.radius /= 1.15;
        }
        if home {
            let s = &self.lattice.geometry.skin;
            self.camera.frame(s.lo, s.hi);
        }
        if help {
            self.show_help = !self.show_help;
        }
    }
}

fn field_name(lat: &Lattice, f: Field) -> String {
    let ch = |c: usize| {
        lat.channels()
            .get(c)
            .map_or("?".to_string(), |l| l.channel.name.clone())
    };
    match f {
        Field::Value(c) => format!("{} value", ch(c)),
        Field::Propagated(c) => format!("{} propagated", ch(c)),
        Field::Distance => "surface distance".into(),
        Field::Normal => "normals".into(),
        Field::Influence => "influence".into(),
        Field::Boundary => "boundary / interior".into(),
    }
}

/// The edges of `skin`'s triangles in texture space, as seen through the window `view` (in
/// texture coordinates) on an image of `size` pixels: faint white lines on transparent.
pub fn uv_layout_image(
    skin: &marrow_lattice::Skin,
    view: egui::Rect,
    size: [usize; 2],
) -> egui::ColorImage {
    let (w, h) = (size[0], size[1]);
    let mut pixels = vec![egui::Color32::TRANSPARENT; w * h];
    let Some(tc) = &skin.mesh.texcoords else {
        return egui::ColorImage::new(size, pixels);
    };
    let line = egui::Color32::from_rgba_unmultiplied(255, 255, 255, 70);
    let to_px = |uv: [f64; 2]| {
        [
            (uv[0] as f32 - view.min.x) / view.width() * w as f32,
            (uv[1] as f32 - view.min.y) / view.height() * h as f32,
        ]
    };
    for &t in &skin.kept {
        let tri = skin.mesh.triangles[t as usize];
        let p = tri.map(|v| to_px(tc[v as usize]));
        if p.iter().any(|q| !q[0].is_finite() || !q[1].is_finite()) {
            continue;
        }
        // triangles wholly to one side of the image are skipped
        let outside =
            |k: usize, lo: f32, hi: f32| p.iter().all(|q| q[k] < lo) || p.iter().all(|q| q[k] > hi);
        if outside(0, 0.0, w as f32) || outside(1, 0.0, h as f32) {
            continue;
        }
        for (a, b) in [(p[0], p[1]), (p[1], p[2]), (p[2], p[0])] {
            let steps = (b[0] - a[0])
                .abs()
                .max((b[1] - a[1]).abs())
                .ceil()
                .clamp(1.0, 65_536.0);
            let n = steps as usize;
            for i in 0..=n {
                let s = i as f32 / steps;
                let x = a[0] + s * (b[0] - a[0]);
                let y = a[1] + s * (b[1] - a[1]);
                if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                    pixels[y as usize * w + x as usize] = line;
                }
            }
        }
    }
    egui::ColorImage::new(size, pixels)
}

/// The map's texels in `rect` as a colormapped image.
fn map_image(map: &MapImage, rect: [u32; 4], diverging: bool) -> egui::ColorImage {
    let (w, h) = ((rect[2] - rect[0]) as usize, (rect[3] - rect[1]) as usize);
    let mut pixels = Vec::with_capacity(w * h);
    for y in rect[1]..rect[3] {
        for x in rect[0]..rect[2] {
            let c = marrow_viewer::colormap_u8(map.texels[(x + map.width * y) as usize], diverging);
            pixels.push(egui::Color32::from_rgb(c[0], c[1], c[2]));
        }
    }
    egui::ColorImage::new([w, h], pixels)
}

impl eframe::App for MarrowApp {
    fn on_exit(&mut self) {
        // quitting normally: the autosaved copy is not needed for recovery
        self.autosave.discard();
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.poll_rebake();
        self.poll_opening(&ctx);
        self.recovery_window(&ctx);
        if let Some(e) = self.autosave.poll() {
            self.autosave_error = Some(e);
        }
        if self
            .autosave
            .due(self.is_modified() && !self.rebaking() && !self.opening())
        {
            self.autosave_error = None;
            let project = self.project();
            self.autosave.start(project);
        }
        // come back for the next copy even when nothing else happens
        if self.is_modified() {
            ctx.request_repaint_after(
                self.autosave
                    .interval
                    .max(std::time::Duration::from_secs(1)),
            );
        }
        self.modifiers = ctx.input(|i| i.modifiers);
        // dropped files open like File > Open
        let dropped: Vec<std::path::PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        if let Some(path) = dropped.first() {
            self.request_open(path);
        }
        self.confirm_open(&ctx);
        // quitting with unsaved changes asks first
        if ctx.input(|i| i.viewport().close_requested()) && self.is_modified() && !self.allow_close
        {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.confirm_close = true;
        }
        if self.confirm_close {
            egui::Window::new("Unsaved changes")
                .collapsible(false)
                .show(&ctx, |ui| {
                    ui.label("The document has changes that are not saved.");
                    ui.horizontal(|ui| {
                        if ui.button("Save").on_hover_text("Save the project (asks for a name if it has none), then quit again.").clicked() {
                            self.confirm_close = false;
                            self.save_or_ask();
                        }
                        if ui.button("Quit without saving").on_hover_text("Quit; the changes since the last save are lost.").clicked() {
                            self.allow_close = true;
                            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                        }
                        if ui.button("Cancel").on_hover_text("Keep working.").clicked() {
                            self.confirm_close = false;
                        }
                    });
                });
        }
        if self.rebaking() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        self.shortcuts(&ctx);
        let title = format!(
            "{}{} - Marrow",
            if self.is_modified() { "* " } else { "" },
            self.name
        );
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        egui::Panel::top("menu").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.menu_button("File", |ui| {
                    if ui
                        .add(egui::Button::new("Open...").shortcut_text("Ctrl+O"))
                        .on_hover_text("Open a project (.marrow) or a mesh (.glb, .gltf, .obj).")
                        .clicked()
                    {
                        self.choose_file(Purpose::Open);
                    }
                    ui.menu_button("Open recent", |ui| {
                        if self.recent.paths.is_empty() {
                            ui.label("No recent files");
                        }
                        let mut pick = None;
                        for p in &self.recent.paths {
                            let name = p
                                .file_name()
                                .map_or(p.display().to_string(), |n| n.to_string_lossy().to_string());
                            if ui
                                .button(name)
                                .on_hover_text(p.display().to_string())
                                .clicked()
                            {
                                pick = Some(p.clone());
                            }
                        }
                        if let Some(p) = pick {
                            self.open_recent(&p);
                        }
                        ui.separator();
                        if ui
                            .add_enabled(!self.recent.paths.is_empty(), egui::Button::new("Clear list"))
                            .on_hover_text("Forget the recent files (the files stay).")
                            .clicked()
                        {
                            self.recent.clear();
                        }
                    });
                    if ui
                        .add(egui::Button::new("Save").shortcut_text("Ctrl+S"))
                        .on_hover_text("Save the project (painted maps, channels, settings, mesh).")
                        .clicked()
                    {
                        self.save_or_ask();
                    }
                    if ui
                        .add(egui::Button::new("Save as...").shortcut_text("Ctrl+Shift+S"))
                        .on_hover_text("Save the project under a new name.")
                        .clicked()
                    {
                        self.choose_file(Purpose::SaveAs);
                    }
                    ui.separator();
                    if ui.button("Import map...").on_hover_text("Replace this channel's map with an image (PNG or EXR; the first channel is the value).").clicked() {
                        self.choose_file(Purpose::ImportMap);
                    }
                    if ui.button("Export map...").on_hover_text("Write this channel's map as a 16-bit grey PNG.").clicked() {
                        self.choose_file(Purpose::ExportMap);
                    }
                    if ui
                        .button("Export lattice...")
                        .on_hover_text(
                            "Write the lattice as .json, .mlat, .vti or .npz, as marrow bake does.",
                        )
                        .clicked()
                    {
                        self.choose_file(Purpose::ExportLattice);
                    }
                    ui.separator();
                    ui.checkbox(&mut self.native_dialogs, "System file dialogs")
                        .on_hover_text("Use the desktop's own file dialog (the XDG portal or zenity on Linux); off: Marrow's built-in browser.");
                });
                ui.menu_button("Edit", |ui| {
                    let undo = self.undo_name().map_or("Undo".into(), |n| format!("Undo {n}"));
                    if ui
                        .add_enabled(!self.undo.is_empty(), egui::Button::new(undo).shortcut_text("Ctrl+Z"))
                        .on_hover_text("Take back the last stroke or settings change.")
                        .clicked()
                    {
                        self.undo();
                    }
                    let redo = self.redo_name().map_or("Redo".into(), |n| format!("Redo {n}"));
                    if ui
                        .add_enabled(
                            !self.redo.is_empty(),
                            egui::Button::new(redo).shortcut_text("Ctrl+Shift+Z"),
                        )
                        .on_hover_text("Bring back what undo took back.")
                        .clicked()
                    {
                        self.redo();
                    }
                });
                ui.menu_button("View", |ui| {
                    for (l, name, tip) in [
                        (Layout::Model, "3D view", "The 3D view in the middle; the map in the side panel."),
                        (Layout::Split, "3D view and map", "The 3D view and a large texture-space map side by side."),
                        (Layout::Map, "Map", "A large texture-space map in the middle."),
                    ] {
                        if ui
                            .radio(self.layout == l, name)
                            .on_hover_text(tip)
                            .clicked()
                        {
                            self.layout = l;
                            ui.close();
                        }
                    }
                });
                ui.menu_button("Help", |ui| {
                    if ui.button("Shortcuts (F1)").on_hover_text("The list of mouse and keyboard shortcuts.").clicked() {
                        self.show_help = true;
                    }
                });
            });
        });
        let readout = self.readout();
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.label(format!(
                "{} | last update {:.2} ms | undo: {}{}",
                self.lattice.geometry.summary(),
                self.last_update_ms,
                self.undo.len(),
                readout.map_or(String::new(), |r| format!(" | {r}"))
            ));
            if let Some(e) = &self.autosave_error {
                ui.colored_label(egui::Color32::from_rgb(230, 110, 90), e);
            }
        });
        egui::Panel::left("settings")
            .resizable(true)
            .default_size(250.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.settings(ui));
            });
        let layout = self.layout;
        egui::Panel::right("slices")
            .resizable(true)
            .default_size(280.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.slices(ui);
                    if layout == Layout::Model {
                        ui.separator();
                        ui.label("Material map (texture space)");
                        self.texture_view(ui, 280.0);
                    }
                });
            });
        egui::CentralPanel::no_frame().show(ui, |ui| match layout {
            Layout::Model => self.viewport(ui),
            Layout::Split | Layout::Map => {
                let full = ui.available_rect_before_wrap();
                let map_rect = if layout == Layout::Split {
                    let (left, right) = full.split_left_right_at_fraction(0.5);
                    ui.scope_builder(egui::UiBuilder::new().max_rect(left), |ui| {
                        self.viewport(ui)
                    });
                    right
                } else {
                    full
                };
                ui.painter()
                    .rect_filled(map_rect, 0.0, ui.visuals().panel_fill);
                ui.scope_builder(
                    egui::UiBuilder::new().max_rect(map_rect.shrink(8.0)),
                    |ui| {
                        let side = ui.available_width().min(ui.available_height() - 32.0);
                        self.texture_view(ui, side);
                    },
                );
            }
        });
        self.file_dialog(&ctx);
        if let Some(e) = self.file_error.clone() {
            egui::Window::new("Could not complete that")
                .collapsible(false)
                .show(&ctx, |ui| {
                    ui.label(e);
                    ui.label("The open document is unchanged.");
                    if ui
                        .button("OK")
                        .on_hover_text("Close this message.")
                        .clicked()
                    {
                        self.file_error = None;
                    }
                });
        }
        if self.show_help {
            egui::Window::new("Shortcuts")
                .collapsible(false)
                .show(&ctx, |ui| {
                    for (k, what) in [
                        ("Left drag", "paint on the skin"),
                        ("Middle drag / Alt + left drag", "orbit"),
                        ("Shift + middle drag", "pan"),
                        ("Wheel", "zoom"),
                        ("Home or .", "frame all"),
                        ("[ and ]", "brush radius"),
                        ("Shift + left drag", "smooth"),
                        (
                            "Ctrl + left drag",
                            "invert: subtract for add, erase for set",
                        ),
                        ("S", "sample the map under the pointer into the brush value"),
                        ("Wheel / middle drag on the map", "zoom / pan the map view"),
                        ("F + mouse motion", "brush radius (as Blender's F)"),
                        ("Ctrl+O / Ctrl+S / Ctrl+Shift+S", "open, save, save as"),
                        ("Ctrl+Z", "undo a stroke or a settings change"),
                        ("Ctrl+Shift+Z or Ctrl+Y", "redo"),
                        ("F1", "this help"),
                    ] {
                        ui.horizontal(|ui| {
                            ui.strong(k);
                            ui.label(what);
                        });
                    }
                    if ui
                        .button("Close")
                        .on_hover_text("Close the shortcut list (F1 again also does).")
                        .clicked()
                    {
                        self.show_help = false;
                    }
                });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uv_layout_draws_every_edge_through_the_view_window() {
        // one triangle, its corners at texture coordinates (0, 0), (1, 0) and (0, 1)
        let skin = marrow_lattice::Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
            texcoords: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            normals: None,
            vertex_values: None,
        }
        .prepare()
        .unwrap();
        let set = |img: &egui::ColorImage, x: usize, y: usize| img.pixels[y * 20 + x].a() > 0;
        let img = uv_layout_image(&skin, FULL_UV, [20, 20]);
        // the two legs along the top and left edges, and the diagonal between them
        assert!(set(&img, 10, 0) && set(&img, 0, 10) && set(&img, 10, 10));
        // nothing inside the triangle or beyond the diagonal
        assert!(!set(&img, 5, 5) && !set(&img, 15, 15));
        let lit = img.pixels.iter().filter(|p| p.a() > 0).count();
        assert!((55..=65).contains(&lit), "{lit} pixels");
        // zoomed on the top-right quarter: only the top edge and the diagonal's part there
        let quarter = egui::Rect::from_min_max(egui::pos2(0.5, 0.0), egui::pos2(1.0, 0.5));
        let img = uv_layout_image(&skin, quarter, [20, 20]);
        assert!(set(&img, 10, 0) && set(&img, 10, 10));
        assert!(!set(&img, 0, 10) && !set(&img, 19, 19));
    }
}

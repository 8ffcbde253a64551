//! The timeline and the simulation playing in the window: what the paint does.
//!
//! The simulation (marrow-sim) is built from the document's lattice and rig the first time
//! it is needed, at the resolution the preview's rule chooses (`auto.rs`, [`crate::preview`])
//! or the one the artist pinned, and steps one step of [`FRAME`] seconds for every frame of real time (at
//! most [`MAX_STEPS`] a drawn frame: a slower machine plays in slow motion rather than
//! freezing; the status bar says how fast it runs). In the window it steps on a thread of
//! its own ([`Playback::set_background`]), one frame ahead: the steps a frame asks for are
//! sent off when the frame's update ends ([`Playback::launch`]) and run while the frame is
//! drawn; the next frame takes the result and draws it. Whatever needs the simulation
//! itself (a dab, the grab, a seek) waits for steps still running, so it acts on the
//! simulation exactly as without the thread. A dab reaches the running
//! simulation within its frame through the lattice's incremental report
//! ([`Playback::painted`]); a new lattice (a rebake, an opened file) or a change of the
//! settings rebuilds it at the current time. Scrubbing, stepping back and Home restart the
//! motion from the skinning pose at that time, at rest: a dynamic simulation has no way
//! back but to start again.

use glam::DVec3;
use marrow_sim::{SimSettings, Simulation};
use marrow_viewer::{Shown, SkinBinding};
use worker::{binding_of, Pose, Stepped};

use crate::document::Document;

/// Seconds of one simulation step and one timeline frame.
pub const FRAME: f64 = 1.0 / 60.0;

/// Most simulation steps a drawn frame.
pub const MAX_STEPS: usize = 2;

/// Elements along the longest axis of the simulation lattice until the preview's rule has
/// measured a body ([`crate::preview`]: it chooses the finest that keeps real time, and
/// starts from this guess).
pub const DEFAULT_SIM_RESOLUTION: u32 = crate::preview::START_RESOLUTION;

/// What the 3D view draws while the character moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Show {
    /// The simulated skin.
    #[default]
    Simulated,
    /// The skinning-only pose (no secondary motion).
    Skinned,
    /// The simulated skin with the skinning-only pose as a ghost wireframe.
    Both,
    /// The simulated skin coloured by its secondary motion: the distance from the
    /// skinning-only pose, through the colormap from 0 to [`MOTION_SCALE`] of the diagonal.
    Motion,
}

/// The secondary motion at the top of the colormap, as a fraction of the skin's diagonal.
pub const MOTION_SCALE: f64 = 0.02;

/// What the 3D view draws of the moving skin: positions, the ghost's, values in [0, 1].
pub type Skins = (Vec<[f32; 3]>, Option<Vec<[f32; 3]>>, Option<Vec<f32>>);

/// One frame of the moving skin for the GPU deformer: the skinning palette (column-major),
/// each simulation node's deviation from its target (mesh units), what is shown.
pub type Frame = (Vec<[f32; 16]>, Vec<[f32; 3]>, Shown);

/// The timeline and its simulation.
pub struct Playback {
    /// The simulation's settings (the panel edits them).
    pub settings: SimSettings,
    /// The clip played (an index into the rig's clips).
    pub clip: Option<usize>,
    /// Whether time runs.
    pub playing: bool,
    /// Playback speed (1: real time).
    pub speed: f64,
    /// What the 3D view draws.
    pub show: Show,
    sim: Option<Simulation>,
    /// Steps running on the worker thread: the simulation comes back through it.
    away: Option<std::sync::mpsc::Receiver<Stepped>>,
    /// The thread the simulation steps on (None: it steps where [`Playback::tick`] is called).
    worker: Option<std::sync::Arc<rayon::ThreadPool>>,
    /// Steps [`Playback::tick`] asked for, sent off by [`Playback::launch`].
    queued: usize,
    /// What the last steps left to draw.
    pose: Option<Pose>,
    /// The simulation's size and its last step's solver iterations (the panel's read-out).
    pub stats: Option<Stats>,
    /// What binds the skin to the simulation built now (for the GPU deformer).
    binding: Option<SkinBinding>,
    /// Time to restart at when the simulation is built next.
    time: f64,
    /// Real seconds not yet simulated.
    debt: f64,
    /// Why the simulation could not be built, if it could not.
    pub error: Option<String>,
    /// Bumped whenever the drawn skin changes.
    pub generation: u64,
    /// Simulated seconds per real second over the last frames (1: keeping up).
    pub rate: f64,
    /// The point the grab tool holds, if any.
    pub grab: Option<Grab>,
    /// Steps the body keeps moving while paused (after a grab lets go, it wobbles back).
    settle: usize,
    /// Whether the body has moved since it was last put at rest.
    stepped: bool,
    /// Bumped whenever a simulation is built (the GPU's skin binding follows it).
    pub built: u64,
    /// The simulation's resolution chosen by the preview's rule ([`crate::preview`]) when
    /// it is built and while it plays (false: the artist pinned `settings.resolution`).
    pub auto: bool,
    /// The body the rule chose, as it measured it.
    pub chosen: Option<crate::preview::Measured>,
    /// The running step time while it plays.
    drift: crate::preview::Drift,
    /// The rule's next first guess (the last choice, or the drift's).
    guess: Option<u32>,
    /// The painted lattice's resolution when the simulation was built.
    painted: u32,
}

/// The simulation's size and its last step's solver iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stats {
    /// Hexahedral elements.
    pub elements: usize,
    /// Lattice nodes.
    pub nodes: usize,
    /// Conjugate-gradient iterations of the last step.
    pub iterations: usize,
}

/// Simulates `sim` from rest through `seconds` at 60 frames a second and writes the skin's
/// motion to `out` (the writers of `marrow simulate`); the frames written, or why not.
pub fn export_motion(
    mut sim: Simulation,
    mesh: marrow_lattice::Mesh,
    seconds: f64,
    out: &std::path::Path,
    progress: &crate::background::Progress<Result<usize, String>>,
) -> Result<usize, String> {
    let frames = (seconds / FRAME).round() as usize + 1;
    sim.reset();
    let r = sim
        .record(frames, FRAME, 1, |k| {
            if k % 10 == 0 {
                progress.step(&format!("frame {} of {frames}", k + 1));
            }
            !progress.cancelled()
        })
        .map_err(|t| format!("the simulation became unstable at {t:.3} s; raise the damping"))?;
    if progress.cancelled() {
        // nothing written: the output, if it exists, is as it was
        return Err(CANCELLED.into());
    }
    progress.step(WRITING);
    let motion = marrow_io::Motion {
        mesh: &mesh,
        times: r.times,
        positions: r.positions,
        kinematic: r.kinematic,
    };
    marrow_io::write_motion(out, &motion).map_err(|e| e.to_string())?;
    Ok(frames)
}

/// What a cancelled motion export returns.
pub const CANCELLED: &str = "cancelled";

/// The motion export's last step: past it the file is being written and Cancel is gone.
pub const WRITING: &str = "writing";

/// Seconds a body let go of while paused keeps moving.
pub const SETTLE: f64 = 3.0;

/// The grab's spring: the body's mass times (2 pi GRAB_HZ)^2, so a grabbed character
/// follows the pointer softly, about as a one-hertz spring would carry it.
pub const GRAB_HZ: f64 = 1.0;

/// A point of the skin held by the grab tool: the element corners it is embedded in, with
/// their weights, and where the pointer holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grab {
    /// The skin vertex grabbed.
    pub vertex: usize,
    nodes: [u32; 8],
    weights: [f64; 8],
    /// Where the pointer holds it, mesh units.
    pub target: DVec3,
    /// The plane the pointer drags it in: its normal (the camera's viewing direction).
    pub normal: DVec3,
    /// And a point of it (where the grab began), mesh units.
    pub plane: DVec3,
}

impl Playback {
    /// A paused timeline at time 0 for `doc`: its first clip, the default settings with the
    /// painted lattice's stiffness channel.
    pub fn new(doc: &Document) -> Playback {
        let mut p = Playback {
            settings: SimSettings::default(),
            clip: None,
            playing: false,
            speed: 1.0,
            show: Show::Simulated,
            sim: None,
            away: None,
            worker: None,
            queued: 0,
            pose: None,
            stats: None,
            binding: None,
            time: 0.0,
            debt: 0.0,
            error: None,
            generation: 0,
            rate: 1.0,
            grab: None,
            settle: 0,
            stepped: false,
            built: 0,
            auto: true,
            chosen: None,
            drift: crate::preview::Drift::default(),
            guess: None,
            painted: 0,
        };
        p.adopt(doc);
        p
    }

    /// Takes a new document's settings: a project's own, or the defaults (its first clip,
    /// the interactive resolution and tolerance, metres per unit guessed from its size).
    pub fn adopt(&mut self, doc: &Document) {
        self.clip = doc
            .rig
            .as_ref()
            .and_then(|r| (!r.clips.is_empty()).then_some(0));
        self.settings = interactive_settings(&doc.lattice);
        self.auto = true;
        self.guess = None;
        // a project brings its own (no resolution: the preview's rule, as by default)
        if let Some((s, clip)) = &doc.simulation {
            self.auto = s.resolution.is_none();
            self.settings = s.clone();
            if self.auto {
                self.settings.resolution = Some(crate::preview::START_RESOLUTION);
            }
            let clips = doc.rig.as_ref().map_or(0, |r| r.clips.len());
            self.clip = clip.filter(|&c| c < clips);
        }
        self.playing = false;
        self.time = 0.0;
        self.drop_simulation();
        self.error = None;
        self.generation += 1;
    }

    /// The simulation, built on first use (None, with [`Playback::error`] set, when the
    /// lattice cannot be simulated).
    pub fn simulation(&mut self, doc: &Document) -> Option<&mut Simulation> {
        self.join();
        if self.sim.is_none() && self.error.is_none() {
            match self.build_now(doc) {
                Ok(mut s) => {
                    s.reset_at(self.time);
                    self.stats = Some(Stats {
                        elements: s.body.element_count(),
                        nodes: s.body.node_count(),
                        iterations: 0,
                    });
                    self.binding = Some(binding_of(&s));
                    self.sim = Some(s);
                    self.pose = None;
                    self.stepped = false;
                    self.built += 1;
                }
                Err(e) => {
                    self.error = Some(e.to_string());
                    self.playing = false;
                }
            }
        }
        self.sim.as_mut()
    }

    /// Whether a simulation exists now (built and not invalidated since).
    pub fn is_built(&self) -> bool {
        self.sim.is_some() || self.away.is_some()
    }

    /// Rebuilds at the current time on next use (a new lattice, new settings).
    pub fn invalidate(&mut self) {
        self.time = self.time();
        self.drop_simulation();
        self.grab = None;
        self.stepped = false;
        self.error = None;
        self.generation += 1;
    }

    /// Seconds on the timeline.
    pub fn time(&self) -> f64 {
        match (&self.sim, &self.pose) {
            (Some(s), _) => s.time(),
            // away: the time of what is drawn
            (None, Some(p)) if self.away.is_some() => p.time,
            _ => self.time,
        }
    }

    /// The clip's length (None without a clip).
    pub fn duration(&self, doc: &Document) -> Option<f64> {
        let rig = doc.rig.as_ref()?;
        Some(rig.clips.get(self.clip?)?.duration()).filter(|d| *d > 0.0)
    }

    /// Space: play or pause.
    pub fn toggle(&mut self) {
        self.playing = !self.playing;
        self.debt = 0.0;
        if self.playing && self.sim.is_none() && self.away.is_none() {
            // a simulation that could not be built (or was lost) is tried again
            self.error = None;
        }
    }

    /// Advances by `real` seconds of wall time while playing (or, paused, while the grab
    /// holds the body or it settles after one); whether the skin moved. With a worker thread
    /// it takes the steps that finished since the last frame, and the steps this frame asks
    /// for wait for [`Playback::launch`].
    pub fn tick(&mut self, doc: &Document, real: f64) -> bool {
        let landed = self.collect();
        if !self.running() {
            return landed;
        }
        self.debt += real.clamp(0.0, 0.25) * self.speed;
        if self.away.is_some() {
            // still stepping: this frame's time waits for the next
            return landed;
        }
        let wanted = (self.debt / FRAME).floor() as usize;
        let steps = wanted.min(MAX_STEPS);
        // what cannot be caught up is dropped: playback slows instead of spiralling
        self.debt = if wanted > MAX_STEPS {
            0.0
        } else {
            self.debt - steps as f64 * FRAME
        };
        if steps == 0 {
            return landed;
        }
        self.rate = 0.8 * self.rate + 0.2 * (steps as f64 / wanted.max(1) as f64);
        if self.worker.is_some() {
            self.queued = steps;
            return landed;
        }
        self.advance(doc, steps, self.playing) || landed
    }

    /// Whether time runs for the body: playing, or held by the grab, or settling after it.
    pub fn running(&self) -> bool {
        self.playing || self.grab.is_some() || self.settle > 0
    }

    /// `steps` steps of [`FRAME`] seconds, here and now. The clip loops (the rig samples it
    /// modulo its length), and the body keeps its motion across the seam. Paused, the clip
    /// stands still and only the body moves (the grab and the settling after it).
    fn advance(&mut self, doc: &Document, steps: usize, playing: bool) -> bool {
        if self.simulation(doc).is_none() {
            return false;
        }
        let Some(job) = self.job(steps, playing) else {
            return false;
        };
        let done = job.run();
        self.land(done);
        true
    }

    /// Grabs the skin at `vertex` (the tool picked it at `at`) to be dragged in the plane of
    /// normal `normal` through the simulated point; false where no simulation can be built.
    pub fn grab_start(&mut self, doc: &Document, vertex: usize, at: DVec3, normal: DVec3) -> bool {
        let Some(sim) = self.simulation(doc) else {
            return false;
        };
        let Some(&(nodes, weights)) = sim.body.embedding.get(vertex) else {
            return false;
        };
        let mut g = Grab {
            vertex,
            nodes,
            weights,
            target: at,
            normal,
            plane: at,
        };
        // held where the simulated point is now (at rest the view draws the bind pose, the
        // simulation holds the clip's pose)
        g.target = embedded(sim, &g);
        g.plane = g.target;
        self.grab = Some(g);
        self.debt = 0.0;
        true
    }

    /// The pointer moved: the grabbed point is drawn towards `target` (mesh units).
    pub fn grab_move(&mut self, target: DVec3) {
        if let Some(g) = &mut self.grab {
            g.target = target;
        }
    }

    /// The pointer's ray moved (origin and direction, mesh units): the target is where it
    /// meets the grab's plane (unchanged where it runs along the plane).
    pub fn grab_ray(&mut self, origin: DVec3, dir: DVec3) {
        if let Some(g) = &mut self.grab {
            let den = dir.dot(g.normal);
            if den.abs() > 1e-9 {
                let t = (g.plane - origin).dot(g.normal) / den;
                if t > 0.0 {
                    g.target = origin + t * dir;
                }
            }
        }
    }

    /// Lets go: the body wobbles back (paused, it keeps moving for [`SETTLE`] seconds).
    pub fn grab_end(&mut self) {
        self.join();
        if self.grab.take().is_some() {
            if let Some(sim) = &mut self.sim {
                sim.set_pulls(Vec::new());
            }
            self.settle = (SETTLE / FRAME) as usize;
        }
    }

    /// Where the grabbed point is now, mesh units.
    pub fn grabbed_point(&mut self) -> Option<DVec3> {
        self.join();
        let (g, sim) = (self.grab.as_ref()?, self.sim.as_ref()?);
        Some(embedded(sim, g))
    }

    /// The time within the clip (the timeline's position).
    pub fn clip_time(&self, doc: &Document) -> f64 {
        let t = self.time();
        match self.duration(doc) {
            Some(d) => t % d,
            None => t,
        }
    }

    /// Right: one frame forward (paused).
    pub fn step_forward(&mut self, doc: &Document) {
        self.playing = false;
        self.advance(doc, 1, true);
    }

    /// Left: one frame back (the motion restarts there).
    pub fn step_back(&mut self) {
        self.playing = false;
        self.seek((self.time() - FRAME).max(0.0));
    }

    /// Home: back to the start, at rest.
    pub fn home(&mut self) {
        self.seek(0.0);
    }

    /// Restarts the motion at `t` seconds.
    pub fn seek(&mut self, t: f64) {
        self.join();
        self.time = t.max(0.0);
        if let Some(s) = &mut self.sim {
            s.reset_at(self.time);
        }
        self.stepped = false;
        self.settle = 0;
        self.debt = 0.0;
        self.queued = 0;
        self.generation += 1;
    }

    /// The lattice changed at `ranks` (a dab, an undo): the running simulation takes the new
    /// material of exactly those elements.
    pub fn painted(&mut self, doc: &Document, ranks: &[u32]) {
        self.join();
        if let Some(s) = &mut self.sim {
            if !ranks.is_empty() {
                s.body.update_from_ranks(&doc.lattice, ranks);
            }
        }
    }

    /// Whether the drawn skin is the rest mesh (nothing simulated since the last reset).
    pub fn at_rest(&self) -> bool {
        self.pose.is_none() || !self.stepped
    }

    /// The skin to draw (world, mesh vertex order), the skinning-only pose for the ghost and
    /// the secondary motion's values, as [`Playback::show`] asks; None at rest. `diagonal` is
    /// the skin's (the motion's scale).
    pub fn skins(&self, diagonal: f64) -> Option<Skins> {
        let pose = self.pose.as_ref().filter(|_| self.stepped)?;
        let f = |v: &[DVec3]| v.iter().map(|p| p.as_vec3().to_array()).collect::<Vec<_>>();
        let (moved, kinematic) = (&pose.moved, &pose.kinematic);
        Some(match self.show {
            Show::Skinned => (f(kinematic), None, None),
            Show::Both => (f(moved), Some(f(kinematic)), None),
            Show::Motion => {
                let scale = 1.0 / (MOTION_SCALE * diagonal).max(1e-300);
                let values = moved
                    .iter()
                    .zip(kinematic)
                    .map(|(a, b)| ((*a - *b).length() * scale).min(1.0) as f32)
                    .collect();
                (f(moved), None, Some(values))
            }
            _ => (f(moved), None, None),
        })
    }

    /// The simulated skin's positions (world, mesh vertex order) as drawn, on the CPU: what
    /// picking on the moving skin needs (the GPU deforms the drawn copy); None at rest.
    pub fn moved_positions(&self) -> Option<Vec<[f32; 3]>> {
        let pose = self.pose.as_ref().filter(|_| self.stepped)?;
        let p = if self.show == Show::Skinned {
            &pose.kinematic
        } else {
            &pose.moved
        };
        Some(p.iter().map(|x| x.as_vec3().to_array()).collect())
    }

    /// What binds the skin to the simulation built now, for the GPU deformer: the
    /// simulation's [`Playback::built`] number and the binding.
    pub fn skin_binding(&self) -> Option<(u64, &SkinBinding)> {
        Some((self.built, self.binding.as_ref()?))
    }

    /// One frame of the moving skin for the GPU deformer (column-major skinning matrices,
    /// each node's deviation from its target in mesh units, and what is shown); None at
    /// rest. `diagonal` is the skin's (the secondary motion's scale).
    pub fn deformation(&self, diagonal: f64) -> Option<Frame> {
        let pose = self.pose.as_ref().filter(|_| self.stepped)?;
        let shown = match self.show {
            Show::Simulated => Shown::Simulated,
            Show::Skinned => Shown::Skinned,
            Show::Both => Shown::Both,
            Show::Motion => Shown::Motion((1.0 / (MOTION_SCALE * diagonal).max(1e-30)) as f32),
        };
        Some((pose.palette.clone(), pose.deviation.clone(), shown))
    }

    /// The simulation, if built (waiting for steps still running).
    pub fn current(&mut self) -> Option<&Simulation> {
        self.join();
        self.sim.as_ref()
    }
}

/// The grabbed skin point now, mesh units, as the 3D view draws it: its skinning-only
/// position plus its element's nodes' deviation from their targets, by its weights.
fn embedded(sim: &Simulation, g: &Grab) -> DVec3 {
    let (x, t) = (sim.positions(), sim.targets());
    let deviation: DVec3 = g
        .nodes
        .iter()
        .zip(&g.weights)
        .map(|(&n, &w)| w * (x[n as usize] - t[n as usize]))
        .sum();
    sim.skin_kinematic_vertex(g.vertex) + deviation / sim.body.meters_per_unit
}

/// The grab's springs (implicit in the step): each of the grabbed point's element nodes is
/// drawn, with its weight's share of the stiffness, to where it would be were the point at
/// the target.
fn grab_pulls(sim: &Simulation, g: &Grab) -> Vec<(u32, f64, DVec3)> {
    let body = &sim.body;
    let mass: f64 = body.mass.iter().sum();
    let k = mass * (2.0 * std::f64::consts::PI * GRAB_HZ).powi(2);
    let offset = (g.target - embedded(sim, g)) * body.meters_per_unit;
    let x = sim.positions();
    g.nodes
        .iter()
        .zip(&g.weights)
        .filter(|(_, &w)| w > 0.0)
        .map(|(&n, &w)| (n, w * k, x[n as usize] + offset))
        .collect()
}

/// The settings the window plays with: the stiffness channel of the lattice (the first
/// pressure channel where there is no `stiffness`), a coarse simulation lattice and a
/// relative residual of 1e-4 (`marrow simulate` and motion exports solve to 1e-3, whose
/// motion is as close to a converged solve's), metres per unit
/// guessed from the size (a character over 20 units tall is taken to be in centimetres).
pub fn interactive_settings(lattice: &marrow_lattice::Lattice) -> SimSettings {
    let channels = lattice.channels();
    let youngs = channels
        .iter()
        .find(|c| c.channel.name == "stiffness")
        .or_else(|| {
            channels
                .iter()
                .find(|c| marrow_sim::pressure_factor(&c.channel.unit).is_some())
        })
        .map_or("stiffness".to_string(), |c| c.channel.name.clone());
    let skin = &lattice.geometry.skin;
    let size = (0..3).map(|a| skin.hi[a] - skin.lo[a]).fold(0.0, f64::max);
    let meters_per_unit = if size > 20.0 { 0.01 } else { 1.0 };
    SimSettings {
        youngs,
        resolution: Some(DEFAULT_SIM_RESOLUTION),
        tolerance: 1e-4,
        meters_per_unit,
        ..SimSettings::default()
    }
}

/// A simulation of the document: driven by its rig where it has one, by pins at the feet
/// (the lowest 5 % of the body) otherwise.
pub fn build(
    doc: &Document,
    clip: Option<usize>,
    settings: &SimSettings,
) -> Result<Simulation, marrow_sim::SimError> {
    build_from(&doc.lattice, doc.rig.as_ref(), clip, settings)
}

/// [`build`] of a lattice and its rig (what `marrow simulate --preview` plays).
pub fn build_from(
    lattice: &marrow_lattice::Lattice,
    rig: Option<&marrow_sim::Rig>,
    clip: Option<usize>,
    settings: &SimSettings,
) -> Result<Simulation, marrow_sim::SimError> {
    marrow_sim::simulate(lattice, rig.cloned(), clip, &held_by_default(rig, settings))
}

/// The settings with the window's default hold: the feet (the lowest 5% along y) pinned
/// where there is no rig and no pin.
pub fn held_by_default(rig: Option<&marrow_sim::Rig>, settings: &SimSettings) -> SimSettings {
    let mut s = settings.clone();
    if rig.is_none() && s.pins.is_empty() {
        s.pins.push(marrow_sim::Pin {
            axis: 1,
            below: true,
            fraction: 0.05,
        });
    }
    s
}

mod auto;
#[cfg(test)]
mod tests;
mod worker;

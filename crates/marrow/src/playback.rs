//! The timeline and the simulation playing in the window: what the paint does.
//!
//! The simulation (marrow-sim) is built from the document's lattice and rig the first time
//! it is needed and steps on the UI thread, one step of [`FRAME`] seconds for every frame of
//! real time (at most [`MAX_STEPS`] a drawn frame: a slower machine plays in slow motion
//! rather than freezing; the status bar says how fast it runs). A dab reaches the running
//! simulation within its frame through the lattice's incremental report
//! ([`Playback::painted`]); a new lattice (a rebake, an opened file) or a change of the
//! settings rebuilds it at the current time. Scrubbing, stepping back and Home restart the
//! motion from the skinning pose at that time, at rest: a dynamic simulation has no way
//! back but to start again.

use glam::DVec3;
use marrow_sim::{Body, Drive, SimSettings, Simulation};

use crate::document::Document;

/// Seconds of one simulation step and one timeline frame.
pub const FRAME: f64 = 1.0 / 60.0;

/// Most simulation steps a drawn frame.
pub const MAX_STEPS: usize = 2;

/// Elements along the longest axis of the simulation lattice by default: fast enough to
/// play at 60 steps a second on two cores for a character (about 400 elements).
pub const DEFAULT_SIM_RESOLUTION: u32 = 24;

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
}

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
            time: 0.0,
            debt: 0.0,
            error: None,
            generation: 0,
            rate: 1.0,
        };
        p.adopt(doc);
        p
    }

    /// Takes a new document's defaults: its first clip, the interactive resolution and
    /// tolerance, metres per unit guessed from its size.
    pub fn adopt(&mut self, doc: &Document) {
        self.clip = doc
            .rig
            .as_ref()
            .and_then(|r| (!r.clips.is_empty()).then_some(0));
        self.settings = interactive_settings(doc);
        self.playing = false;
        self.time = 0.0;
        self.sim = None;
        self.error = None;
        self.generation += 1;
    }

    /// The simulation, built on first use (None, with [`Playback::error`] set, when the
    /// lattice cannot be simulated).
    pub fn simulation(&mut self, doc: &Document) -> Option<&mut Simulation> {
        if self.sim.is_none() && self.error.is_none() {
            match build(doc, self.clip, &self.settings) {
                Ok(mut s) => {
                    s.reset_at(self.time);
                    self.sim = Some(s);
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
        self.sim.is_some()
    }

    /// Rebuilds at the current time on next use (a new lattice, new settings).
    pub fn invalidate(&mut self) {
        self.time = self.time();
        self.sim = None;
        self.error = None;
        self.generation += 1;
    }

    /// Seconds on the timeline.
    pub fn time(&self) -> f64 {
        self.sim.as_ref().map_or(self.time, |s| s.time())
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
    }

    /// Advances by `real` seconds of wall time while playing; whether the skin moved.
    pub fn tick(&mut self, doc: &Document, real: f64) -> bool {
        if !self.playing {
            return false;
        }
        self.debt += real.clamp(0.0, 0.25) * self.speed;
        let wanted = (self.debt / FRAME).floor() as usize;
        let steps = wanted.min(MAX_STEPS);
        // what cannot be caught up is dropped: playback slows instead of spiralling
        self.debt = if wanted > MAX_STEPS {
            0.0
        } else {
            self.debt - steps as f64 * FRAME
        };
        if steps == 0 {
            return false;
        }
        self.rate = 0.8 * self.rate + 0.2 * (steps as f64 / wanted.max(1) as f64);
        self.advance(doc, steps)
    }

    /// `steps` steps of [`FRAME`] seconds. The clip loops (the rig samples it modulo its
    /// length), and the body keeps its motion across the seam.
    fn advance(&mut self, doc: &Document, steps: usize) -> bool {
        let Some(sim) = self.simulation(doc) else {
            return false;
        };
        for _ in 0..steps {
            sim.advance(FRAME, 1);
        }
        self.generation += 1;
        true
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
        self.advance(doc, 1);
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
        self.time = t.max(0.0);
        if let Some(s) = &mut self.sim {
            s.reset_at(self.time);
        }
        self.debt = 0.0;
        self.generation += 1;
    }

    /// The lattice changed at `ranks` (a dab, an undo): the running simulation takes the new
    /// material of exactly those elements.
    pub fn painted(&mut self, doc: &Document, ranks: &[u32]) {
        if let Some(s) = &mut self.sim {
            if !ranks.is_empty() {
                s.body.update_from_ranks(&doc.lattice, ranks);
            }
        }
    }

    /// Whether the drawn skin is the rest mesh (time 0, nothing simulated).
    pub fn at_rest(&self) -> bool {
        self.sim.as_ref().is_none_or(|s| s.time() == 0.0)
    }

    /// The skin to draw (world, mesh vertex order) and the skinning-only pose for the
    /// ghost, or None at rest.
    pub fn skins(&self) -> Option<(Vec<[f32; 3]>, Option<Vec<[f32; 3]>>)> {
        let sim = self.sim.as_ref().filter(|s| s.time() > 0.0)?;
        let f = |v: Vec<DVec3>| v.into_iter().map(|p| p.as_vec3().to_array()).collect();
        let kinematic = sim.skin_kinematic();
        Some(match self.show {
            Show::Skinned => (f(kinematic), None),
            Show::Simulated => (f(sim.skin_positions_from(&kinematic)), None),
            Show::Both => {
                let moved = sim.skin_positions_from(&kinematic);
                (f(moved), Some(f(kinematic)))
            }
        })
    }

    /// The simulation, if built (for the panel's read-outs and the tests).
    pub fn current(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }
}

/// The settings the window plays with: the stiffness channel of the lattice (the first
/// pressure channel where there is no `stiffness`), a coarse simulation lattice and a
/// relative residual of 1e-4 (a preview; `marrow simulate` solves to 1e-6), metres per unit
/// guessed from the size (a character over 20 units tall is taken to be in centimetres).
pub fn interactive_settings(doc: &Document) -> SimSettings {
    let channels = doc.lattice.channels();
    let youngs = channels
        .iter()
        .find(|c| c.channel.name == "stiffness")
        .or_else(|| {
            channels
                .iter()
                .find(|c| marrow_sim::pressure_factor(&c.channel.unit).is_some())
        })
        .map_or("stiffness".to_string(), |c| c.channel.name.clone());
    let skin = &doc.lattice.geometry.skin;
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
fn build(
    doc: &Document,
    clip: Option<usize>,
    settings: &SimSettings,
) -> Result<Simulation, marrow_sim::SimError> {
    let mut s = settings.clone();
    let lattice = &doc.lattice;
    let rig = doc.rig.clone();
    if rig.is_none() && s.pins.is_empty() {
        s.pins.push(marrow_sim::Pin {
            axis: 1,
            below: true,
            fraction: 0.05,
        });
    }
    let body = Body::build(lattice, rig.as_ref(), &s)?;
    let drive = match rig {
        Some(r) => Drive::rig(r, clip),
        None => Drive::pins(
            s.shake,
            lattice
                .geometry
                .skin
                .mesh
                .positions
                .iter()
                .map(|p| DVec3::from_array(*p))
                .collect(),
        ),
    };
    Ok(Simulation::new(body, drive, &s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::document::default_document;

    fn max_offset(a: &[[f32; 3]], b: &[[f64; 3]]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(p, q)| {
                (0..3)
                    .map(|k| (p[k] as f64 - q[k]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn playing_moves_the_skin_and_home_brings_it_back() {
        let doc = default_document();
        let mut pb = Playback::new(&doc);
        assert!(!pb.playing, "the window opens paused");
        assert!(pb.skins().is_none());
        pb.toggle();
        for _ in 0..12 {
            assert!(pb.tick(&doc, FRAME));
        }
        assert!((pb.time() - 12.0 * FRAME).abs() < 1e-9);
        let rest = &doc.lattice.geometry.skin.mesh.positions;
        let (skin, ghost) = pb.skins().expect("moving");
        assert!(ghost.is_none());
        // the jog lifts the hips: the skin is centimetres from rest
        assert!(
            max_offset(&skin, rest) > 0.01,
            "{}",
            max_offset(&skin, rest)
        );
        pb.show = Show::Both;
        let (sim, ghost) = pb.skins().unwrap();
        let ghost = ghost.expect("the skinning-only pose");
        assert_ne!(sim, ghost, "the simulation adds motion to the skinning");
        pb.home();
        assert_eq!(pb.time(), 0.0);
        assert!(pb.skins().is_none(), "at rest after Home");
        // a slow frame is not caught up beyond MAX_STEPS steps
        assert!(pb.tick(&doc, 1.0));
        assert!((pb.time() - MAX_STEPS as f64 * FRAME).abs() < 1e-9);
    }

    #[test]
    fn a_dab_while_playing_changes_exactly_its_elements_as_a_fresh_build() {
        let mut doc = default_document();
        let mut pb = Playback::new(&doc);
        pb.toggle();
        for _ in 0..3 {
            pb.tick(&doc, FRAME);
        }
        let before: Vec<marrow_sim::Material> = pb.current().unwrap().body.materials.clone();
        // paint the belly's tile (part 3) stiff
        let map = doc.map(0).unwrap();
        let (w, h) = (map.width, map.height);
        let texels: Vec<u32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let (u, v) = (x as f64 / w as f64, y as f64 / h as f64);
                (0.61..0.79).contains(&u) && (0.01..0.19).contains(&v)
            })
            .map(|(x, y)| y * w + x)
            .collect();
        if let Ok(marrow_lattice::MapSource::Image(m)) = doc.lattice.source_mut(0) {
            for &t in &texels {
                m.texels[t as usize] = 0.95;
            }
        }
        let up = doc.paint(0, texels, None).unwrap();
        assert!(!up.changed.is_empty());
        pb.painted(&doc, &up.changed);
        let sim = pb.current().unwrap();
        let fresh = Body::build(&doc.lattice, doc.rig.as_ref(), &pb.settings).unwrap();
        assert_eq!(
            sim.body.materials, fresh.materials,
            "equal to a fresh build"
        );
        let touched: std::collections::BTreeSet<u32> = up
            .changed
            .iter()
            .map(|&r| sim.body.element_of_rank[r as usize])
            .collect();
        let mut stiffer = 0;
        for (e, (a, b)) in before.iter().zip(&sim.body.materials).enumerate() {
            if touched.contains(&(e as u32)) {
                stiffer += usize::from(b.youngs > a.youngs);
            } else {
                assert_eq!(a, b, "element {e} outside the dab changed");
            }
        }
        assert!(stiffer > 0);
        // and the simulation goes on from where it was
        assert!(pb.tick(&doc, FRAME));
        assert!((pb.time() - 4.0 * FRAME).abs() < 1e-9);
    }

    #[test]
    fn centimetre_meshes_are_guessed() {
        let mut doc = default_document();
        assert_eq!(interactive_settings(&doc).meters_per_unit, 1.0);
        let mesh = {
            let mut m = crate::character::mesh();
            m.positions
                .iter_mut()
                .for_each(|p| *p = p.map(|x| 100.0 * x));
            m
        };
        doc.lattice = marrow_lattice::Lattice::assemble(
            marrow_lattice::Geometry::build(
                mesh,
                marrow_lattice::Settings {
                    resolution: 24,
                    ..Default::default()
                },
            )
            .unwrap(),
            None,
            [(
                crate::document::default_channel(),
                marrow_lattice::MapSource::None,
            )],
        )
        .unwrap();
        let s = interactive_settings(&doc);
        assert_eq!(s.meters_per_unit, 0.01);
        assert_eq!(s.youngs, "stiffness");
    }
}

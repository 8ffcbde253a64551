//! Where the steps run: in place, or on the simulation's own thread one frame ahead
//! ([`Playback::set_background`]); the simulation travels to the worker with its steps
//! ([`Job`]) and comes back with what the next frame draws ([`Pose`]).

use std::sync::mpsc;
use std::sync::Arc;

use glam::DVec3;
use marrow_sim::Simulation;
use marrow_viewer::SkinBinding;

use super::{grab_pulls, Grab, Playback, FRAME};
use crate::document::Document;

/// What steps leave to draw: the skinning palette (column-major), each node's deviation
/// from its target (mesh units), the skin's skinning-only and simulated positions (world,
/// mesh vertex order), the time.
pub(super) struct Pose {
    pub(super) palette: Vec<[f32; 16]>,
    pub(super) deviation: Vec<[f32; 3]>,
    pub(super) kinematic: Vec<DVec3>,
    pub(super) moved: Vec<DVec3>,
    pub(super) time: f64,
}

impl Pose {
    pub(super) fn of(sim: &Simulation) -> Pose {
        let kinematic = sim.skin_kinematic();
        Pose {
            palette: sim
                .skin_palette()
                .iter()
                .map(|m| m.as_mat4().to_cols_array())
                .collect(),
            deviation: sim
                .node_deviations()
                .iter()
                .map(|d| d.as_vec3().to_array())
                .collect(),
            moved: sim.skin_positions_from(&kinematic),
            kinematic,
            time: sim.time(),
        }
    }
}

/// Steps to take: the simulation, how many, whether the clip runs (else the drive is held:
/// the grab or the settling while paused), the grab.
pub(super) struct Job {
    pub(super) sim: Simulation,
    pub(super) steps: usize,
    pub(super) playing: bool,
    pub(super) grab: Option<Grab>,
}

/// Steps taken: the simulation, what it now draws, how many steps and how long they took.
pub(super) struct Stepped {
    pub(super) sim: Simulation,
    pub(super) pose: Pose,
    pub(super) steps: usize,
    pub(super) seconds: f64,
}

impl Job {
    pub(super) fn run(mut self) -> Stepped {
        let t0 = std::time::Instant::now();
        for _ in 0..self.steps {
            if let Some(g) = &self.grab {
                let pulls = grab_pulls(&self.sim, g);
                self.sim.set_pulls(pulls);
            }
            if self.playing {
                self.sim.advance(FRAME, 1);
            } else {
                self.sim.step_held(FRAME);
            }
        }
        let seconds = t0.elapsed().as_secs_f64();
        let pose = Pose::of(&self.sim);
        Stepped {
            sim: self.sim,
            pose,
            steps: self.steps,
            seconds,
        }
    }
}

/// What binds the skin to `sim` for the GPU deformer.
pub(super) fn binding_of(sim: &Simulation) -> SkinBinding {
    let influences = sim.drive.skin_influences();
    SkinBinding {
        local: influences
            .iter()
            .map(|(p, _)| p.as_vec3().to_array())
            .collect(),
        influences: influences
            .iter()
            .map(|(_, i)| i.map(|(j, w)| (j, w as f32)))
            .collect(),
        embedding: sim
            .body
            .embedding
            .iter()
            .map(|(n, w)| (*n, w.map(|x| x as f32)))
            .collect(),
        node_count: sim.body.node_count(),
        palette_len: sim.skin_palette().len(),
    }
}

impl Playback {
    /// Steps on a thread of its own (true: the window) or where [`Playback::tick`] is called
    /// (false, the default). Without a thread to be had it stays where it is.
    pub fn set_background(&mut self, on: bool) {
        self.join();
        self.worker = if on {
            // every core: while it plays the simulation is the window's main work (the
            // preview's rule leaves 40% of each frame for drawing and painting)
            rayon::ThreadPoolBuilder::new()
                .num_threads(std::thread::available_parallelism().map_or(1, |n| n.get()))
                .thread_name(|_| "marrow-simulation".into())
                .build()
                .ok()
                .map(Arc::new)
        } else {
            None
        };
    }

    /// Forgets the simulation (steps still running are let finish and dropped).
    pub(super) fn drop_simulation(&mut self) {
        self.sim = None;
        self.away = None;
        self.queued = 0;
        self.pose = None;
        self.stats = None;
        self.binding = None;
    }

    /// Waits for steps still running and takes their simulation back.
    pub(super) fn join(&mut self) {
        if let Some(rx) = self.away.take() {
            match rx.recv() {
                Ok(s) => self.land(s),
                Err(_) => self.lost(),
            }
        }
    }

    /// Takes back the simulation of finished steps, if they finished; whether they did.
    pub(super) fn collect(&mut self) -> bool {
        let Some(rx) = &self.away else {
            return false;
        };
        match rx.try_recv() {
            Ok(s) => {
                self.away = None;
                self.land(s);
                true
            }
            Err(mpsc::TryRecvError::Empty) => false,
            Err(mpsc::TryRecvError::Disconnected) => {
                self.away = None;
                self.lost();
                false
            }
        }
    }

    pub(super) fn land(&mut self, s: Stepped) {
        if let Some(st) = &mut self.stats {
            st.iterations = s.sim.last.iterations;
        }
        self.sim = Some(s.sim);
        self.pose = Some(s.pose);
        self.stepped = true;
        self.generation += 1;
        self.record_steps(s.steps, s.seconds);
    }

    /// The worker's steps panicked: the simulation is gone (built again on next use).
    fn lost(&mut self) {
        // restarted where it was last drawn
        let time = self.pose.as_ref().map_or(self.time, |p| p.time);
        self.drop_simulation();
        self.time = time;
        self.playing = false;
        self.error = Some("the simulation stopped unexpectedly; press Space to restart it".into());
        self.generation += 1;
    }

    /// Sends the steps [`Playback::tick`] asked for to the worker thread (the end of the
    /// window's update: they run while the frame is drawn).
    pub fn launch(&mut self, doc: &Document) {
        let steps = std::mem::take(&mut self.queued);
        if steps == 0 || self.away.is_some() || !self.running() {
            return;
        }
        let Some(pool) = self.worker.clone() else {
            return;
        };
        if self.simulation(doc).is_none() {
            return;
        }
        let Some(job) = self.job(steps, self.playing) else {
            return;
        };
        let (tx, rx) = mpsc::channel();
        pool.spawn(move || {
            // a panic drops the sender: the window says the simulation stopped
            if let Ok(s) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job.run())) {
                let _ = tx.send(s);
            }
        });
        self.away = Some(rx);
    }

    /// Takes the simulation out for `steps` steps (None where there is none), counting the
    /// settling down.
    pub(super) fn job(&mut self, steps: usize, playing: bool) -> Option<Job> {
        let sim = self.sim.take()?;
        if !playing && self.grab.is_none() {
            self.settle = self.settle.saturating_sub(steps);
        }
        Some(Job {
            sim,
            steps,
            playing,
            grab: self.grab,
        })
    }
}

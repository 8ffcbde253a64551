//! The app's glue to the timeline ([`crate::playback`]): the clock, the skin drawn as the
//! simulation moves it, the timeline's and the simulation panel's requests.

use std::time::Instant;

use super::MarrowApp;
use crate::playback::Show;

impl MarrowApp {
    /// Advances the timeline by the wall time since the last frame while it plays, and asks
    /// for the next frame.
    pub(super) fn tick_playback(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        let real = self
            .last_tick
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64());
        self.last_tick = Some(now);
        if self.playback.running() {
            self.playback.tick(&self.doc, real);
            ctx.request_repaint();
        }
        if let Some(p) = &mut self.probe {
            p.tick_ms = now.elapsed().as_secs_f64() * 1e3;
        }
        self.sync_pose();
    }

    /// Deforms the drawn skin as the timeline shows it, when it changed: on the GPU, or
    /// uploaded from the positions the simulation's thread computed on a software adapter
    /// ([`crate::gpu::skin_on_gpu`]).
    pub(super) fn sync_pose(&mut self) {
        if self.playback.generation == self.drawn_pose {
            return;
        }
        self.drawn_pose = self.playback.generation;
        self.view.ghost = self.playback.show == Show::Both;
        let diagonal = self.doc.lattice.geometry.skin.diagonal;
        self.view.skin_values = self.playback.show == Show::Motion && !self.playback.at_rest();
        let Some(g) = &mut self.gpu else {
            return;
        };
        if self.playback.at_rest() {
            g.set_pose(None, None, None);
        } else if g.skin_on_gpu {
            // the palette and deviations only where the GPU deforms
            let frame = self.playback.deformation(diagonal).expect("moving");
            g.deform(&self.playback, frame);
        } else {
            let (skin, ghost, values) = self.playback.skins(diagonal).expect("moving");
            g.set_pose(Some(&skin), ghost.as_deref(), values.as_deref());
        }
    }

    /// Deforms the moving skin on the GPU (true) or uploads it from the simulation's thread
    /// (false); the default follows the adapter ([`crate::gpu::skin_on_gpu`]).
    pub fn set_skin_on_gpu(&mut self, on: bool) {
        if let Some(g) = &mut self.gpu {
            g.skin_on_gpu = on;
        }
        self.drawn_pose = u64::MAX;
    }

    /// Where the moving skin is deformed now (None without a GPU).
    pub fn skin_on_gpu(&self) -> Option<bool> {
        self.gpu.as_ref().map(|g| g.skin_on_gpu)
    }

    /// The skin positions last drawn (None: the rest mesh): read back from the GPU where
    /// there is one (what the deformer wrote), else as the CPU computes them.
    pub fn drawn_skin(&self) -> Option<Vec<[f32; 3]>> {
        if self.playback.at_rest() {
            return None;
        }
        match &self.gpu {
            Some(g) => Some(g.drawn_positions()),
            None => self.playback.moved_positions(),
        }
    }

    /// Space: play or pause (the simulation is built on the first play).
    pub fn play_pause(&mut self) {
        self.playback.toggle();
        if self.playback.playing {
            // built now, so the first frame's step does not also pay for the build
            let _ = self.playback.simulation(&self.doc);
            self.last_tick = Some(Instant::now());
        }
    }

    /// File > Export motion: the clip simulated once through on a thread with the panel's
    /// settings (solved to the default tolerance; with the resolution for real time, at the painted
    /// lattice's own), written to `path`; the window goes on meanwhile.
    pub fn export_motion(
        &mut self,
        path: &std::path::Path,
    ) -> Result<(), crate::document::DocumentError> {
        marrow_io::MotionFormat::of(path)?;
        // the final run: with the preview's rule, at the painted resolution
        let mut settings = self.playback.saved_settings();
        settings.tolerance = marrow_sim::SimSettings::default().tolerance;
        let sim = match crate::playback::build(&self.doc, self.playback.clip, &settings) {
            Ok(s) => s,
            Err(e) => {
                self.dialogs.error = Some(format!("the motion cannot be simulated: {e}"));
                return Ok(());
            }
        };
        let seconds = self.playback.duration(&self.doc).unwrap_or(2.0);
        let mesh = self.doc.lattice.geometry.skin.mesh.clone();
        let out = path.to_owned();
        let job = crate::background::Background::spawn(move |p| {
            crate::playback::export_motion(sim, mesh, seconds, &out, p)
        });
        self.jobs.motion = Some((path.to_owned(), job));
        Ok(())
    }

    /// Takes the motion export's result when it arrives (shown in the timeline meanwhile).
    pub(super) fn poll_motion(&mut self, ctx: &egui::Context) {
        let Some((path, job)) = &mut self.jobs.motion else {
            return;
        };
        let result = match job.poll() {
            crate::background::Poll::Running => {
                ctx.request_repaint_after(std::time::Duration::from_millis(100));
                return;
            }
            crate::background::Poll::Done(r) => r,
            crate::background::Poll::Lost => Err("the export stopped unexpectedly".into()),
        };
        let path = path.clone();
        self.jobs.motion = None;
        match result {
            Ok(frames) => {
                self.panels.motion_note = Some(format!(
                    "{frames} frames of motion written to {}",
                    path.display()
                ))
            }
            Err(e) if e == crate::playback::CANCELLED => {
                self.panels.motion_note = Some(format!(
                    "the motion export to {} was cancelled; nothing was written",
                    path.display()
                ))
            }
            Err(e) => self.dialogs.error = Some(format!("{}: {e}", path.display())),
        }
    }

    /// Asks the motion export to stop: its simulation stops between two frames and nothing
    /// is written (the job's result says so; one already writing its file finishes).
    pub fn cancel_motion(&mut self) {
        if let Some((_, job)) = &self.jobs.motion {
            job.cancel();
        }
    }

    /// Whether a motion export runs.
    pub fn exporting_motion(&self) -> bool {
        self.jobs.motion.is_some()
    }

    /// New simulation settings: rebuilt at the current time.
    pub fn set_sim_settings(&mut self, s: marrow_sim::SimSettings) {
        if s != self.playback.settings {
            self.playback.settings = s;
            self.playback.invalidate();
        }
    }

    /// Another clip: rebuilt at its start.
    pub fn set_clip(&mut self, clip: Option<usize>) {
        if clip != self.playback.clip {
            self.playback.clip = clip;
            self.playback.invalidate();
            self.playback.home();
        }
    }
}

impl MarrowApp {
    /// Adds an attach channel painted from the skeleton (the size of the shown channel's
    /// map, 1024 square without one), makes the simulation read it and shows it; one undo
    /// removes it.
    pub fn attach_from_skeleton(&mut self) {
        self.end_stroke();
        let Some(rig) = &self.doc.rig else {
            return;
        };
        let [w, h] = self.doc.map(self.view.channel).map_or_else(
            || {
                crate::document::paint_map_size(&self.doc.lattice.geometry.skin.mesh)
                    .unwrap_or([1024, 1024])
            },
            |m| [m.width, m.height],
        );
        let mesh = &self.doc.lattice.geometry.skin.mesh;
        let Some(map) = marrow_sim::attach_map_from_skeleton(rig, mesh, w, h) else {
            self.dialogs.error = Some(
                "an attach channel from the skeleton needs a skeleton and texture coordinates"
                    .into(),
            );
            return;
        };
        let taken: Vec<String> = self
            .doc
            .lattice
            .channels()
            .iter()
            .map(|c| c.channel.name.clone())
            .collect();
        let name = std::iter::once("attach".to_string())
            .chain((2..).map(|k| format!("attach {k}")))
            .find(|n| !taken.contains(n))
            .expect("an unused name");
        let channel =
            marrow_lattice::Channel::new(&name, "", 0.0, 0.0, 1.0, marrow_lattice::Scale::Linear)
                .expect("a valid channel");
        match self
            .doc
            .lattice_mut()
            .add_channel(channel, marrow_lattice::MapSource::Image(map))
        {
            Ok(index) => {
                self.history.push(crate::history::Action::Remove { index });
                let mut s = self.playback.settings.clone();
                s.attach = Some(name);
                self.set_sim_settings(s);
                self.playback.invalidate();
                self.select_channel(index);
            }
            Err(e) => self.dialogs.error = Some(e.to_string()),
        }
    }

    /// Forgets an attach or density channel the simulation reads that no longer exists (an
    /// undo removed it): the bones alone hold the body, one density everywhere.
    pub(super) fn forget_missing_channels(&mut self) {
        let names: Vec<&str> = self
            .doc
            .lattice
            .channels()
            .iter()
            .map(|c| c.channel.name.as_str())
            .collect();
        let mut s = self.playback.settings.clone();
        if s.attach.as_deref().is_some_and(|a| !names.contains(&a)) {
            s.attach = None;
        }
        if let marrow_sim::Density::Channel(c) = &s.density {
            if !names.contains(&c.as_str()) {
                s.density = marrow_sim::Density::Value(1000.0);
            }
        }
        self.set_sim_settings(s);
    }
}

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
        self.sync_pose();
    }

    /// Uploads the skin as the timeline shows it, when it changed.
    pub(super) fn sync_pose(&mut self) {
        if self.playback.generation == self.drawn_pose {
            return;
        }
        self.drawn_pose = self.playback.generation;
        self.view.ghost = self.playback.show == Show::Both;
        let skins = self.playback.skins(self.doc.lattice.geometry.skin.diagonal);
        self.view.skin_values = skins.as_ref().is_some_and(|s| s.2.is_some());
        self.view.moved = skins.as_ref().map(|s| s.0.clone());
        if let Some(g) = &mut self.gpu {
            match &skins {
                Some((skin, ghost, values)) => {
                    g.set_pose(Some(skin), ghost.as_deref(), values.as_deref())
                }
                None => g.set_pose(None, None, None),
            }
        }
    }

    /// The skin positions last drawn (None: the rest mesh).
    pub fn drawn_skin(&self) -> Option<&[[f32; 3]]> {
        self.view.moved.as_deref()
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

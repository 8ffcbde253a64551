//! The simulation's resolution by the preview's rule ([`crate::preview`]): chosen when the
//! simulation is built, measured on the simulation's own thread, and chosen again when the
//! step time drifts while it plays.

use marrow_sim::{SimSettings, Simulation};

use super::{build, Playback};
use crate::document::Document;
use crate::preview::{choose, time_steps, Drift, START_RESOLUTION};

impl Playback {
    /// Builds the simulation: with [`Playback::auto`] at the resolution the rule chooses
    /// (which then shows in `settings.resolution`), else at the settings' own.
    pub(super) fn build_now(&mut self, doc: &Document) -> Result<Simulation, marrow_sim::SimError> {
        self.drift = Drift::default();
        if !self.auto {
            self.chosen = None;
            return build(doc, self.clip, &self.settings);
        }
        let painted = doc.lattice.geometry.settings.resolution;
        self.painted = painted;
        let start = self.guess.unwrap_or(START_RESOLUTION);
        let (clip, time, worker) = (self.clip, self.time, self.worker.clone());
        let (sim, settings, tried) = choose(
            &self.settings,
            painted,
            start,
            |s| build(doc, clip, s),
            // timed where it will run: on the simulation's thread
            |sim| match &worker {
                Some(pool) => pool.install(|| time_steps(sim, time)),
                None => time_steps(sim, time),
            },
        )?;
        let r = settings.resolution.unwrap_or(painted);
        self.chosen = tried.iter().rev().find(|m| m.resolution == r).copied();
        self.guess = Some(r);
        self.settings.resolution = Some(r);
        Ok(sim)
    }

    /// Pins the resolution (the panel's slider): `Some(r)`, or back to the rule (None).
    pub fn pin_resolution(&mut self, r: Option<u32>) {
        match r {
            Some(r) if !self.auto && self.settings.resolution == Some(r) => return,
            None if self.auto => return,
            _ => {}
        }
        self.auto = r.is_none();
        if let Some(r) = r {
            self.settings.resolution = Some(r);
        }
        self.invalidate();
    }

    /// The settings as a project saves them and a motion export runs them: with the rule,
    /// no resolution (the painted lattice's own: the final run the preview previews).
    pub fn saved_settings(&self) -> SimSettings {
        let mut s = self.settings.clone();
        if self.auto {
            s.resolution = None;
        }
        s
    }

    /// Steps that took `seconds`: with the rule, a lasting drift of the step time chooses
    /// the resolution again (rebuilt at the current time on next use).
    pub(super) fn record_steps(&mut self, steps: usize, seconds: f64) {
        if !self.auto || !self.playing {
            return;
        }
        let painted = self.painted;
        let r = self.settings.resolution.unwrap_or(painted);
        if self.drift.record(steps, seconds, r < painted) {
            self.guess = Some(self.drift.guess(r).min(painted));
            self.invalidate();
        }
    }
}

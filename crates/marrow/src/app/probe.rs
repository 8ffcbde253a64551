//! The screenshot probe (`marrow --screenshot PNG --frames N`): it counts and times the
//! frames, saves a picture of the window after `frames` of them, prints what it measured
//! and quits.

use std::time::Instant;

use super::MarrowApp;

/// A screenshot after some frames, with the frame times.
pub(super) struct Probe {
    frames: u64,
    path: std::path::PathBuf,
    seen: u64,
    intervals: Vec<f64>,
    /// This frame's timeline tick (the simulation's steps), ms.
    pub(super) tick_ms: f64,
    /// Per frame, in ms: the timeline's tick and the whole update (the panels laid out, the
    /// 3D view and slices submitted).
    parts: Vec<[f64; 2]>,
    last: Option<Instant>,
    /// The timeline's time and the wall clock at the first timed frame.
    started: Option<(f64, Instant)>,
    requested: bool,
    shot: std::sync::Arc<egui::mutex::Mutex<Option<std::sync::Arc<egui::ColorImage>>>>,
}

impl Probe {
    /// Records the end of a frame's update that began at `start`.
    pub(super) fn updated(&mut self, start: Instant) {
        self.parts
            .push([self.tick_ms, start.elapsed().as_secs_f64() * 1e3]);
        self.tick_ms = 0.0;
    }
}

impl MarrowApp {
    /// Saves a PNG of the window after `frames` frames, prints the frame times (median and
    /// 95th percentile of the intervals between frames) and the offscreen renders, and quits.
    pub fn screenshot_after(&mut self, frames: u64, path: std::path::PathBuf) {
        self.probe = Some(Probe {
            frames,
            path,
            seen: 0,
            intervals: Vec::new(),
            tick_ms: 0.0,
            parts: Vec::new(),
            last: None,
            started: None,
            requested: false,
            shot: Default::default(),
        });
    }

    /// The screenshot probe's frame: counts, times, asks for the picture, saves it.
    pub(super) fn run_probe(&mut self, ctx: &egui::Context) {
        let Some(p) = &mut self.probe else {
            return;
        };
        let now = Instant::now();
        if let Some(t) = p.last {
            p.intervals.push(now.duration_since(t).as_secs_f64() * 1e3);
        }
        if p.started.is_none() && self.playback.playing {
            p.started = Some((self.playback.time(), now));
        }
        p.last = Some(now);
        p.seen += 1;
        ctx.request_repaint();
        let shot = p.shot.lock().take();
        let renders = self.gpu.as_ref().map(|g| (g.renders, g.adapter()));
        if let Some(image) = shot {
            let mut t = p.intervals.clone();
            t.sort_by(f64::total_cmp);
            if !t.is_empty() {
                eprintln!(
                    "frames: {} timed, interval median {:.2} ms ({:.1} fps), p95 {:.2} ms",
                    t.len(),
                    t[t.len() / 2],
                    1e3 / t[t.len() / 2],
                    t[(t.len() * 95 / 100).min(t.len() - 1)]
                );
                let median = |i: usize| {
                    let mut v: Vec<f64> = p.parts.iter().map(|x| x[i]).collect();
                    v.sort_by(f64::total_cmp);
                    v[v.len() / 2]
                };
                eprintln!(
                    "medians a frame: simulation {:.2} ms, update (with the simulation, the \
                     panels and the 3D view submitted) {:.2} ms",
                    median(0),
                    median(1)
                );
            }
            if let Some((t0, w0)) = p.started {
                let (sim, wall) = (self.playback.time() - t0, w0.elapsed().as_secs_f64());
                eprintln!(
                    "simulated {sim:.2} s in {wall:.2} s of wall time ({:.0}% of real time)",
                    100.0 * sim / wall.max(1e-9)
                );
            }
            if let Some((renders, adapter)) = &renders {
                eprintln!(
                    "adapter {adapter}; target renders (3D view, slices x, y, z): {renders:?}"
                );
            }
            let [w, h] = image.size;
            let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
            match image::RgbaImage::from_raw(w as u32, h as u32, bytes).map(|i| i.save(&p.path)) {
                Some(Ok(())) => eprintln!("saved {}", p.path.display()),
                _ => eprintln!("could not save {}", p.path.display()),
            }
            self.dialogs.allow_close = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if p.seen >= p.frames && !p.requested {
            p.requested = true;
            let slot = p.shot.clone();
            let c = ctx.clone();
            ctx.request_screenshot(move |image| {
                *slot.lock() = Some(image);
                c.request_repaint();
            });
        }
    }
}

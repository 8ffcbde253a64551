//! The preview's resolution: the finest simulation lattice whose step keeps real time on
//! the machine the window runs on, measured on the body itself.
//!
//! The rule (the window's, and `marrow simulate --preview`'s):
//! 1. Build the body at a first guess (the last choice, else [`START_RESOLUTION`]), take
//!    [`WARM_STEPS`] steps of the clip from the time it will play from, then time
//!    [`TIMED_STEPS`] more and keep their median.
//! 2. A step may take [`STEP_BUDGET`] (60% of a 60 Hz frame: the rest is the window's, to
//!    draw and paint in). The next guess scales the resolution by the cube root of the
//!    budget over the time measured (a step's work grows with the nodes, about as the cube
//!    of the resolution), 3% under; at most [`TRIES`] builds, never finer than one known
//!    to be too slow nor coarser than one known to fit.
//! 3. The finest that fits is kept (the painted lattice's own resolution at most, where the
//!    preview is the final run); where none does, the coarsest tried ([`MIN_RESOLUTION`] at
//!    least), and playback slows down rather than freezing.
//! 4. While it plays, the window keeps a running mean of the step time ([`Drift`]): over
//!    [`SLOW`] times the budget for [`SLOW_STEPS`] steps (the machine got busy), or under
//!    [`FAST`] times it for [`FAST_STEPS`] steps while a finer lattice is possible, it
//!    chooses again from the time measured.
//!
//! Every other setting is the window's own ([`crate::playback::interactive_settings`]):
//! a relative residual of 1e-4, the stiffness channel, metres per unit guessed from the
//! size, the feet pinned where there is no skeleton.

use std::time::Instant;

use marrow_sim::{SimError, SimSettings, Simulation};

use crate::playback::FRAME;

/// What one step of the preview may take, seconds.
pub const STEP_BUDGET: f64 = 0.6 * FRAME;
/// The first guess without an earlier choice.
pub const START_RESOLUTION: u32 = 24;
/// The coarsest resolution the rule chooses.
pub const MIN_RESOLUTION: u32 = 8;
/// Most bodies built to choose.
pub const TRIES: usize = 4;
/// Steps taken before timing: the first steps from rest take twice the solver iterations
/// of the motion that follows (CesiumMan's walk: 9 to 13 a step, then 3 to 6).
pub const WARM_STEPS: usize = 6;
/// Steps timed; their median counts.
pub const TIMED_STEPS: usize = 5;
/// A running step time this many times the budget is too slow...
pub const SLOW: f64 = 1.35;
/// ...for this many steps in a row (two seconds of playback).
pub const SLOW_STEPS: usize = 120;
/// A running step time under this share of the budget leaves room for a finer lattice...
pub const FAST: f64 = 0.45;
/// ...after this many steps (five seconds).
pub const FAST_STEPS: usize = 300;

/// One body tried: its resolution (elements along the longest axis), size and step time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Elements along the longest axis.
    pub resolution: u32,
    /// Hexahedral elements.
    pub elements: usize,
    /// Nodes.
    pub nodes: usize,
    /// Median seconds a step.
    pub step: f64,
}

impl Measured {
    /// Simulated seconds per real second at this step time (1 a frame of [`FRAME`]).
    pub fn real_time_factor(&self) -> f64 {
        FRAME / self.step.max(1e-12)
    }
}

/// The settings at `resolution` elements along the longest axis (None, the painted
/// lattice's own, where it is that fine).
pub fn at_resolution(settings: &SimSettings, resolution: u32, painted: u32) -> SimSettings {
    let mut s = settings.clone();
    s.resolution = (resolution < painted).then_some(resolution);
    s
}

/// The resolution an element of whole sites gives for `r`: an element is `ceil(painted /
/// r)` sites wide, so every `r` between two such widths simulates the same lattice; this is
/// the finest `r` of it.
pub fn canonical(r: u32, painted: u32) -> u32 {
    let f = painted.div_ceil(r.max(1)).max(1);
    painted.div_ceil(f)
}

/// The next finer lattice than `r`'s: its elements a site narrower (`painted` at most).
pub fn finer(r: u32, painted: u32) -> u32 {
    let f = painted.div_ceil(r.max(1)).max(1);
    canonical(painted.div_ceil((f - 1).max(1)), painted)
}

/// The next coarser lattice than `r`'s: its elements a site wider.
pub fn coarser(r: u32, painted: u32) -> u32 {
    let f = painted.div_ceil(r.max(1)).max(1);
    canonical(painted.div_ceil(f + 1), painted)
}

/// Times a simulation's steps from `time` ([`WARM_STEPS`], then the median of
/// [`TIMED_STEPS`]) and puts it back at rest at `time`.
pub fn time_steps(sim: &mut Simulation, time: f64) -> f64 {
    sim.reset_at(time);
    for _ in 0..WARM_STEPS {
        sim.step(FRAME);
    }
    let mut t: Vec<f64> = (0..TIMED_STEPS)
        .map(|_| {
            let t0 = Instant::now();
            sim.step(FRAME);
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    sim.reset_at(time);
    t[t.len() / 2]
}

/// Chooses the resolution by the rule above: `build` makes a simulation from settings,
/// `clock` times one (in the window, on the simulation's thread: [`time_steps`]). Returns
/// the chosen simulation, its settings and every body tried, in order.
pub fn choose(
    settings: &SimSettings,
    painted: u32,
    start: u32,
    build: impl Fn(&SimSettings) -> Result<Simulation, SimError>,
    mut clock: impl FnMut(&mut Simulation) -> f64,
) -> Result<(Simulation, SimSettings, Vec<Measured>), SimError> {
    let floor = canonical(MIN_RESOLUTION.min(painted), painted);
    let mut r = canonical(start.clamp(MIN_RESOLUTION.min(painted), painted), painted);
    let mut tried: Vec<Measured> = Vec::new();
    // the finest body that fits, and the coarsest too slow: (resolution, body, settings)
    let mut fit: Option<(u32, Simulation, SimSettings)> = None;
    let mut coarsest: Option<(u32, Simulation, SimSettings)> = None;
    let mut too_slow = u32::MAX;
    for _ in 0..TRIES {
        let s = at_resolution(settings, r, painted);
        let mut sim = build(&s)?;
        let step = clock(&mut sim);
        tried.push(Measured {
            resolution: r,
            elements: sim.body.element_count(),
            nodes: sim.body.node_count(),
            step,
        });
        let fits = step <= STEP_BUDGET;
        // up: at least the next finer lattice, further where even a square law (a thin body's
        // nodes grow about as the square of the resolution) leaves room; down: at least the
        // next coarser one, further by the cube law
        let ratio = STEP_BUDGET / step.max(1e-12);
        let next = if fits {
            let guess = (r as f64 * ratio.sqrt() * 0.97).floor().min(painted as f64) as u32;
            canonical(guess, painted).max(finer(r, painted))
        } else {
            let guess = (r as f64 * ratio.cbrt() * 0.97).floor().max(1.0) as u32;
            canonical(guess, painted).min(coarser(r, painted))
        };
        if fits {
            if fit.as_ref().is_none_or(|f| r > f.0) {
                fit = Some((r, sim, s));
            }
        } else {
            too_slow = too_slow.min(r);
            if coarsest.as_ref().is_none_or(|c| r < c.0) {
                coarsest = Some((r, sim, s));
            }
        }
        let best = fit.as_ref().map_or(0, |f| f.0);
        let next = next.max(floor);
        if next == r || next >= too_slow || next <= best {
            break;
        }
        r = next;
    }
    let (_, sim, s) = fit.or(coarsest).expect("at least one body was built");
    Ok((sim, s, tried))
}

/// The running step time of the preview and when it calls for another choice.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Drift {
    /// Running mean of the step time, seconds (0 before the first step).
    pub mean: f64,
    /// Steps in a row over [`SLOW`] times the budget.
    slow: usize,
    /// Steps since the choice, all under [`FAST`] times the budget.
    fast: usize,
}

impl Drift {
    /// Takes `steps` steps that took `seconds`; whether the resolution should be chosen
    /// again (`finer_possible`: the choice is below the painted resolution).
    pub fn record(&mut self, steps: usize, seconds: f64, finer_possible: bool) -> bool {
        if steps == 0 {
            return false;
        }
        let per = seconds / steps as f64;
        self.mean = if self.mean == 0.0 {
            per
        } else {
            0.9 * self.mean + 0.1 * per
        };
        if self.mean > SLOW * STEP_BUDGET {
            self.slow += steps;
        } else {
            self.slow = 0;
        }
        if self.mean < FAST * STEP_BUDGET {
            self.fast += steps;
        } else {
            self.fast = 0;
        }
        self.slow >= SLOW_STEPS || (finer_possible && self.fast >= FAST_STEPS)
    }

    /// The next guess from the running step time at `resolution` (before
    /// [`canonical`]).
    pub fn guess(&self, resolution: u32) -> u32 {
        let s = (STEP_BUDGET / self.mean.max(1e-12)).cbrt() * 0.97;
        ((resolution as f64 * s).floor() as u32).max(MIN_RESOLUTION)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use marrow_lattice::{shapes, Channel, Geometry, Lattice, MapSource, Scale, Settings};

    fn lattice() -> Lattice {
        let geo = Geometry::build(
            shapes::uv_sphere([0.0; 3], 0.5, 16, 8),
            Settings {
                resolution: 40,
                ..Default::default()
            },
        )
        .unwrap();
        Lattice::assemble(
            geo,
            None,
            [(
                Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
                MapSource::None,
            )],
        )
        .unwrap()
    }

    /// A clock of a machine where a step takes 1 microsecond a node.
    fn per_node(sim: &mut Simulation) -> f64 {
        sim.body.node_count() as f64 * 1e-6
    }

    #[test]
    fn the_finest_resolution_within_the_budget_is_chosen() {
        let lat = lattice();
        let s = SimSettings {
            pins: vec![marrow_sim::Pin::parse("y<0.1").unwrap()],
            ..SimSettings::default()
        };
        let build = |s: &SimSettings| marrow_sim::simulate(&lat, None, None, s);
        let (sim, chosen, tried) = choose(&s, 40, 24, build, per_node).unwrap();
        let r = chosen.resolution.unwrap_or(40);
        assert!(per_node(&mut { sim }) <= STEP_BUDGET);
        // the next finer lattice is over the budget (or the choice is the painted one)
        if r < 40 {
            let mut next = build(&at_resolution(&s, finer(r, 40), 40)).unwrap();
            assert!(per_node(&mut next) > STEP_BUDGET, "{tried:?}");
        }
        assert!(tried.len() <= TRIES);
        assert_eq!(canonical(r, 40), r, "{tried:?}");
        // a machine fast enough runs the painted resolution itself
        let (_, fast, _) = choose(&s, 40, 24, build, |_| 1e-4).unwrap();
        assert_eq!(fast.resolution, None);
        // one too slow for anything keeps the coarsest it tried
        let (_, slow, tried) = choose(&s, 40, 24, build, |_| 1.0).unwrap();
        assert_eq!(slow.resolution, Some(canonical(MIN_RESOLUTION, 40)));
        assert_eq!(
            tried.last().unwrap().resolution,
            canonical(MIN_RESOLUTION, 40)
        );
        // 96 sites at 40 elements: an element is 3 sites wide, as at 32 and 33
        assert_eq!(
            (canonical(40, 96), canonical(48, 96), canonical(33, 96)),
            (32, 48, 32)
        );
        assert_eq!(
            (canonical(32, 96), canonical(7, 96), canonical(96, 96)),
            (32, 7, 96)
        );
        assert_eq!((finer(24, 96), finer(32, 96), finer(96, 96)), (32, 48, 96));
        assert_eq!((coarser(24, 96), coarser(48, 96)), (20, 32));
    }

    #[test]
    fn a_sustained_slowdown_or_spare_time_asks_for_another_choice() {
        let mut d = Drift::default();
        let slow = SLOW_STEPS;
        // on budget: nothing
        assert!(!(0..1000).any(|_| d.record(1, STEP_BUDGET, true)));
        // busy: twice the budget for two seconds
        let asked = (0..slow + 40).position(|_| d.record(1, 2.0 * STEP_BUDGET, true));
        assert!(
            asked.is_some_and(|k| k >= slow && k < slow + 30),
            "{asked:?}"
        );
        assert!(d.guess(40) < 40);
        // idle: a fifth of the budget, but no finer lattice to go to
        let mut d = Drift::default();
        assert!(!(0..1000).any(|_| d.record(1, 0.2 * STEP_BUDGET, false)));
        assert!((0..1000).any(|_| d.record(1, 0.2 * STEP_BUDGET, true)));
        assert!(d.guess(24) > 24);
    }
}

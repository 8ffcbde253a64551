//! Tests of the timeline and its simulation (`playback.rs`).

use super::*;
use crate::document::default_document;
use marrow_sim::Body;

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
    let diagonal = doc.lattice.geometry.skin.diagonal;
    assert!(pb.skins(diagonal).is_none());
    pb.toggle();
    for _ in 0..12 {
        assert!(pb.tick(&doc, FRAME));
    }
    assert!((pb.time() - 12.0 * FRAME).abs() < 1e-9);
    let rest = &doc.lattice.geometry.skin.mesh.positions;
    let (skin, ghost, values) = pb.skins(diagonal).expect("moving");
    assert!(ghost.is_none() && values.is_none());
    // the jog lifts the hips: the skin is centimetres from rest
    assert!(
        max_offset(&skin, rest) > 0.01,
        "{}",
        max_offset(&skin, rest)
    );
    pb.show = Show::Both;
    let (sim, ghost, _) = pb.skins(diagonal).unwrap();
    let ghost = ghost.expect("the skinning-only pose");
    assert_ne!(sim, ghost, "the simulation adds motion to the skinning");
    // the motion field is the distance between the two, scaled
    pb.show = Show::Motion;
    let (_, _, values) = pb.skins(diagonal).unwrap();
    let values = values.expect("values");
    let scale = MOTION_SCALE * diagonal;
    for ((a, b), t) in sim.iter().zip(&ghost).zip(&values) {
        let d = (0..3)
            .map(|k| ((a[k] - b[k]) as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((d / scale).min(1.0) - *t as f64 <= 1e-5 + 1e-6 / scale);
        assert!((0.0..=1.0).contains(t));
    }
    assert!(values.iter().any(|t| *t > 0.01), "something moves");
    pb.home();
    assert_eq!(pb.time(), 0.0);
    assert!(pb.skins(diagonal).is_none(), "at rest after Home");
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
    if let Ok(marrow_lattice::MapSource::Image(m)) = doc.lattice_mut().source_mut(0) {
        for &t in &texels {
            m.texels[t as usize] = 0.95;
        }
    }
    let up = doc.paint(0, texels, None).unwrap();
    assert!(!up.changed.is_empty());
    pb.painted(&doc, &up.changed);
    let settings = pb.settings.clone();
    let sim = pb.current().unwrap();
    let fresh = Body::build(&doc.lattice, doc.rig.as_ref(), &settings).unwrap();
    assert_eq!(
        sim.body.materials, fresh.materials,
        "equal to a fresh build"
    );
    assert_eq!(sim.body.stiffness, fresh.stiffness);
    assert_eq!(sim.body.mass, fresh.mass);
    assert_eq!(sim.body.attach, fresh.attach);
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
fn the_grab_pulls_the_skin_softly_and_it_wobbles_back() {
    let doc = default_document();
    let mut pb = Playback::new(&doc);
    // the front of the belly, paused: pulled 10 cm forward
    let rest = &doc.lattice.geometry.skin.mesh.positions;
    let v = (0..rest.len())
        .min_by(|&a, &b| {
            let d = |p: [f64; 3]| (p[0]).powi(2) + (p[1] - 1.08).powi(2) + (p[2] - 0.22).powi(2);
            d(rest[a]).total_cmp(&d(rest[b]))
        })
        .unwrap();
    let at = DVec3::from_array(rest[v]);
    assert!(pb.grab_start(&doc, v, at, DVec3::NEG_Z));
    assert!(pb.running(), "paused, the grab runs the body");
    let start = pb.grabbed_point().unwrap();
    assert_eq!(pb.grab.unwrap().target, start, "held where it is");
    // the clip's first pose is a few centimetres from the bind pose
    assert!((start - at).length() < 0.05);
    // a ray from the front through a point 10 cm right of the belly
    pb.grab_ray(DVec3::new(start.x + 0.1, start.y, 5.0), DVec3::NEG_Z);
    assert!((pb.grab.unwrap().target - (start + 0.1 * DVec3::X)).length() < 1e-9);
    for _ in 0..60 {
        pb.tick(&doc, FRAME);
    }
    assert_eq!(pb.time(), 0.0, "paused: the clip stands still");
    let pulled = pb.grabbed_point().unwrap() - start;
    assert!(pulled.x > 0.01, "the belly follows the pointer: {pulled}");
    assert!(pulled.x < 0.1, "softly, not rigidly: {pulled}");
    pb.grab_end();
    assert!(pb.running(), "it settles after the grab lets go");
    // against the same body left alone for as long (it sags under gravity, so rest is
    // not the skinning pose)
    let mut alone = Playback::new(&doc);
    let reference = |alone: &mut Playback, steps: usize| {
        let sim = alone.simulation(&doc).unwrap();
        for _ in 0..steps {
            sim.step_held(FRAME);
        }
        let k = sim.skin_kinematic();
        DVec3::from_array(sim.skin_positions_from(&k)[v].to_array())
    };
    let drawn = |pb: &Playback| {
        let (skin, _, _) = pb.skins(1.0).unwrap();
        DVec3::from_array(skin[v].map(f64::from))
    };
    let released = (drawn(&pb) - reference(&mut alone, 60)).length();
    assert!(released > 0.01);
    let settle = (SETTLE / FRAME) as usize;
    for _ in 0..settle {
        pb.tick(&doc, FRAME);
    }
    assert!(!pb.running(), "settled and stopped");
    let after = (drawn(&pb) - reference(&mut alone, settle)).length();
    assert!(
        after < 0.5 * released,
        "back towards rest: {after} after {released}"
    );
}

#[test]
fn centimetre_meshes_are_guessed() {
    let mut doc = default_document();
    assert_eq!(interactive_settings(&doc.lattice).meters_per_unit, 1.0);
    let mesh = {
        let mut m = crate::character::mesh();
        m.positions
            .iter_mut()
            .for_each(|p| *p = p.map(|x| 100.0 * x));
        m
    };
    doc.lattice = std::sync::Arc::new(
        marrow_lattice::Lattice::assemble(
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
        .unwrap(),
    );
    let s = interactive_settings(&doc.lattice);
    assert_eq!(s.meters_per_unit, 0.01);
    assert_eq!(s.youngs, "stiffness");
}

/// The window's way: each frame's steps go to the worker thread when its update ends and
/// land at the next frame's tick. The motion is the one stepped in place, bit for bit, one
/// frame later; while the steps run the timeline shows the drawn pose's time, and whatever
/// needs the simulation itself (here the read-out of its positions) waits for them.
#[test]
fn stepping_on_the_worker_thread_gives_the_motion_stepped_in_place() {
    let doc = default_document();
    let mut here = Playback::new(&doc);
    let mut away = Playback::new(&doc);
    // one resolution for both (the rule's choice depends on the time a step takes)
    here.pin_resolution(Some(24));
    away.pin_resolution(Some(24));
    away.set_background(true);
    here.toggle();
    away.toggle();
    // the first tick only asks for the step; launch sends it off
    assert!(!away.tick(&doc, FRAME), "nothing landed yet");
    assert_eq!(away.time(), 0.0);
    away.launch(&doc);
    assert!(away.is_built());
    for k in 1..=20 {
        assert!(here.tick(&doc, FRAME));
        // the step sent off last frame lands (waited for, so the test is deterministic)
        let _ = away.current();
        assert!(!away.tick(&doc, FRAME), "landed already, by current()");
        assert!((away.time() - k as f64 * FRAME).abs() < 1e-12);
        assert_eq!(
            away.current().unwrap().positions(),
            here.current().unwrap().positions(),
            "frame {k}"
        );
        assert_eq!(
            away.moved_positions(),
            here.moved_positions(),
            "the drawn skin at frame {k}"
        );
        away.launch(&doc);
        // in flight: the timeline shows what is drawn
        assert!((away.time() - k as f64 * FRAME).abs() < 1e-12);
    }
    // a seek waits for the steps in flight, then rests
    away.seek(0.0);
    assert!(away.at_rest());
    assert_eq!(away.time(), 0.0);
}

/// A tick while steps still run only adds to the time owed: nothing is sent twice and no
/// frame is lost when they land.
#[test]
fn a_slow_step_is_not_sent_twice() {
    let doc = default_document();
    let mut pb = Playback::new(&doc);
    pb.set_background(true);
    pb.toggle();
    pb.tick(&doc, FRAME);
    pb.launch(&doc);
    // the worker may or may not have finished: either way one step was taken
    pb.launch(&doc);
    let _ = pb.current();
    assert!((pb.time() - FRAME).abs() < 1e-12);
    pb.tick(&doc, FRAME);
    pb.launch(&doc);
    let _ = pb.current();
    assert!((pb.time() - 2.0 * FRAME).abs() < 1e-12);
}

/// The preview's rule while it plays: a machine that stays busy (every step three times
/// the budget for two seconds) has the resolution chosen again, from a coarser guess, and
/// the simulation rebuilt at the time it had reached; paused, step times are not counted.
#[test]
fn a_lasting_slowdown_chooses_the_resolution_again() {
    use crate::preview::{SLOW_STEPS, STEP_BUDGET};
    let doc = default_document();
    let mut pb = Playback::new(&doc);
    assert!(pb.auto);
    pb.toggle();
    assert!(pb.tick(&doc, FRAME));
    // the first frame's steps land (their real time counted) before the synthetic ones
    let _ = pb.current();
    let (built, r) = (pb.built, pb.settings.resolution.unwrap());
    assert!(pb.chosen.is_some_and(|m| m.resolution == r));
    // the running mean passes 1.35 budgets within a few steps, then two seconds of it
    let steps = (1..SLOW_STEPS + 30).find(|_| {
        pb.record_steps(1, 3.0 * STEP_BUDGET);
        !pb.is_built()
    });
    assert!(
        steps.is_some_and(|k| (SLOW_STEPS..SLOW_STEPS + 30).contains(&k)),
        "{steps:?}"
    );
    assert!(pb.guess.is_some_and(|g| g < r), "{:?} from {r}", pb.guess);
    let t = pb.time();
    assert!(pb.tick(&doc, FRAME));
    assert_eq!(pb.built, built + 1);
    assert!(
        (pb.time() - t - FRAME).abs() < 1e-9,
        "went on from where it was"
    );
    // paused: nothing counts
    pb.toggle();
    for _ in 0..2 * SLOW_STEPS {
        pb.record_steps(1, 3.0 * STEP_BUDGET);
    }
    assert!(pb.is_built());
}

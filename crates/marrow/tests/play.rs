//! The timeline in the window (egui_kittest on lavapipe): the built-in character plays with
//! Space, its drawn skin moves and comes back with Home; a dab and its undo while it plays
//! reach the simulation's material exactly as a fresh build would.

use egui::Key;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use marrow::app::MarrowApp;

mod common;
use common::harness_on;
use marrow::playback::FRAME;

fn harness() -> Harness<'static, MarrowApp> {
    harness_on(|cc| MarrowApp::default_character(cc))
}

fn offset(app: &MarrowApp) -> f64 {
    let rest = &app.doc.lattice.geometry.skin.mesh.positions;
    app.drawn_skin().map_or(0.0, |s| {
        s.iter()
            .zip(rest)
            .map(|(p, q)| {
                (0..3)
                    .map(|k| (p[k] as f64 - q[k]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    })
}

fn fresh_materials(app: &MarrowApp) -> Vec<marrow_sim::Material> {
    marrow_sim::Body::build(
        &app.doc.lattice,
        app.doc.rig.as_ref(),
        &app.playback.settings,
    )
    .unwrap()
    .materials
}

/// Space plays, Home brings the skin back to rest, Left and Right step; the skin deformed
/// on the GPU or uploaded from the simulation's thread.
fn space_plays_and_home_rests(skin_on_gpu: bool) {
    let mut h = harness();
    h.state_mut().set_skin_on_gpu(skin_on_gpu);
    h.step();
    assert_eq!(h.state().skin_on_gpu(), Some(skin_on_gpu));
    assert!(!h.state().playback.playing, "the window opens paused");
    assert!(h.state().drawn_skin().is_none());
    h.key_press(Key::Space);
    h.step();
    assert!(h.state().playback.playing);
    let mut frames = 0;
    // (six frames of 1/60 s sum to 0.09999999999999999); the steps run on their own
    // thread, so the frames it takes depend on the machine's load: bounded by time
    let start = std::time::Instant::now();
    while h.state().playback.time() < 0.1 - 1e-9 && start.elapsed().as_secs() < 120 {
        h.step();
        frames += 1;
    }
    let pb = &h.state().playback;
    assert!(
        pb.time() >= 0.1 - 1e-9,
        "{frames} frames did not play 0.1 s: t {}, error {:?}",
        pb.time(),
        pb.error
    );
    h.run_steps(2);
    let moved = offset(h.state());
    assert!(moved > 0.01, "the drawn skin is {moved} m from rest");
    // what was drawn is the simulation's skin as the CPU computes it
    let (cpu, drawn) = (
        h.state().playback.moved_positions().unwrap(),
        h.state().drawn_skin().unwrap(),
    );
    let off = cpu
        .iter()
        .zip(&drawn)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max))
        .fold(0.0, f32::max);
    assert!(off < 1e-4, "the drawn skin is {off} from the CPU's");
    h.key_press(Key::Space);
    h.step();
    assert!(!h.state().playback.playing);
    h.key_press(Key::Home);
    h.step();
    assert_eq!(h.state().playback.time(), 0.0);
    assert!(h.state().drawn_skin().is_none(), "back at rest");
    // Right steps exactly one frame, paused
    for _ in 0..3 {
        h.key_press(Key::ArrowRight);
        h.step();
    }
    assert!((h.state().playback.time() - 3.0 * FRAME).abs() < 1e-9);
    assert!(!h.state().playback.playing);
    assert!(offset(h.state()) > 0.0);
    h.key_press(Key::ArrowLeft);
    h.step();
    assert!((h.state().playback.time() - 2.0 * FRAME).abs() < 1e-9);
}

#[test]
fn space_plays_the_character_and_home_brings_it_to_rest() {
    space_plays_and_home_rests(true);
}

/// As a software adapter does by default (lavapipe here).
#[test]
fn space_plays_the_character_with_the_skin_deformed_on_the_cpu() {
    space_plays_and_home_rests(false);
}

#[test]
fn a_dab_and_its_undo_while_playing_reach_the_simulation() {
    let mut h = harness();
    h.step();
    h.key_press(Key::Space);
    h.run_steps(4);
    assert!(h.state().playback.is_built());
    let original = fresh_materials(h.state());
    assert_eq!(
        h.state_mut().playback.current().unwrap().body.materials,
        original
    );
    // a stiff dab on the front of the belly, through the app's dab path
    {
        let app = h.state_mut();
        app.tools.brush.value = 1.0;
        app.tools.brush.radius = 0.08;
        app.dab_at([0.0, 1.08, 0.22], 1.0);
    }
    h.step();
    let painted = fresh_materials(h.state());
    assert_ne!(painted, original, "the dab changed the material");
    assert_eq!(
        h.state_mut().playback.current().unwrap().body.materials,
        painted,
        "the running simulation has the dab's material"
    );
    assert!(h.state().playback.playing, "no restart");
    h.state_mut().undo();
    h.step();
    assert_eq!(fresh_materials(h.state()), original);
    assert_eq!(
        h.state_mut().playback.current().unwrap().body.materials,
        original,
        "undo reaches the simulation"
    );
}

/// The window paused 24 frames into the jog, the ghost shown, the resolution pinned at 24
/// (the rule's choice depends on the machine's speed).
fn playing_picture(skin_on_gpu: bool) -> Harness<'static, MarrowApp> {
    let mut h = harness();
    h.state_mut().playback.pin_resolution(Some(24));
    h.state_mut().set_skin_on_gpu(skin_on_gpu);
    h.step();
    h.state_mut().playback.show = marrow::playback::Show::Both;
    h.state_mut().playback.generation += 1;
    for _ in 0..24 {
        h.key_press(Key::ArrowRight);
        h.step();
    }
    h.run_steps(2);
    h
}

#[test]
fn the_window_playing() {
    // deterministic: paused, stepped frame by frame; the skin as a software adapter draws
    // it by default, uploaded from the simulation's thread
    playing_picture(false).snapshot("playing");
}

/// The same picture with the skin and the ghost deformed by the compute passes: their f32
/// normals differ from the CPU's in the last bits, which may turn a few edge pixels (3 of
/// the 1,024,000 here when this was written), so up to 16 may differ.
#[test]
fn the_window_playing_with_the_skin_deformed_on_the_gpu() {
    let options = egui_kittest::SnapshotOptions::new().max_failed_pixels(16);
    playing_picture(true).snapshot_options("playing", &options);
}

#[test]
fn the_grab_tool_pulls_the_skin_under_the_pointer_and_lets_it_go() {
    let mut h = harness();
    h.step();
    h.key_press(Key::G);
    h.step();
    assert!(h.state().tools.grab, "G takes the grab tool");
    // the belly, in the middle of the 3D view, dragged to the right (+x in the front view)
    let from = egui::pos2(632.0, 330.0);
    h.hover_at(from);
    h.step();
    h.drag_at(from);
    h.step();
    for i in 1..=12 {
        h.hover_at(egui::pos2(632.0 + 5.0 * i as f32, 330.0));
        h.step();
    }
    let g = h.state().playback.grab.expect("the drag took the skin");
    let rest = h.state().doc.lattice.geometry.skin.mesh.positions[g.vertex];
    assert!(
        (rest[1] - 1.08).abs() < 0.15,
        "the belly was grabbed: {rest:?}"
    );
    assert!(
        g.target.x > rest[0] + 0.05,
        "the pointer holds it to the right"
    );
    // held for a while, the skin under the pointer follows (the simulation is built and
    // steps on its own thread: under load its first steps may take longer than 30 frames)
    for _ in 0..30 {
        h.step();
    }
    let x = |h: &Harness<'static, MarrowApp>, v: usize| {
        h.state().drawn_skin().map_or(f64::NAN, |s| s[v][0] as f64)
    };
    let t = std::time::Instant::now();
    while !(x(&h, g.vertex) > rest[0] + 0.01) && t.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(10));
        h.step();
    }
    assert!(
        x(&h, g.vertex) > rest[0] + 0.01,
        "{} against {}",
        x(&h, g.vertex),
        rest[0]
    );
    assert_eq!(
        h.state().playback.time(),
        0.0,
        "paused: the clip stands still"
    );
    h.drop_at(egui::pos2(692.0, 330.0));
    h.step();
    assert!(h.state().playback.grab.is_none());
    assert!(h.state().playback.running(), "let go, it wobbles back");
    // painting still works with the tool off
    h.key_press(Key::G);
    h.step();
    assert!(!h.state().tools.grab);
}

#[test]
fn save_and_open_keep_the_simulation_settings_the_clip_and_the_rig() {
    let mut h = harness();
    h.step();
    let dir = std::env::temp_dir().join(format!("marrow-play-save-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("jiggle.marrow");
    // a pinned resolution is saved as it is (the rule's is saved as none)
    h.state_mut().playback.pin_resolution(Some(20));
    let chosen = marrow_sim::SimSettings {
        damping: 0.01,
        resolution: Some(20),
        poisson: 0.4,
        ..h.state().playback.settings.clone()
    };
    h.state_mut().set_sim_settings(chosen.clone());
    h.state_mut().set_clip(None);
    h.state_mut().save_to(&path).unwrap();
    // changed after the save, then the project opened again
    h.state_mut()
        .set_sim_settings(marrow_sim::SimSettings::default());
    h.state_mut().set_clip(Some(0));
    h.state_mut().open_path(&path).unwrap();
    h.step();
    let app = h.state();
    assert_eq!(app.playback.settings, chosen);
    assert_eq!(app.playback.clip, None);
    let rig = app.doc.rig.as_ref().expect("the rig is kept");
    assert_eq!(rig.clips[0].name, "jog");
    assert_eq!(rig.vertices, marrow::character::rig().vertices);
    // and it still plays the jog once chosen
    h.state_mut().set_clip(Some(0));
    h.key_press(Key::Space);
    for _ in 0..4 {
        h.step();
    }
    assert!(h.state().playback.is_built());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_motion_writes_the_clip_on_a_thread() {
    let mut h = harness();
    h.step();
    let dir = std::env::temp_dir().join(format!("marrow-play-motion-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // a file type the writers do not know is refused at once
    let e = h
        .state_mut()
        .export_motion(&dir.join("m.txt"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("npz") && e.contains("pc2") && e.contains("glb"),
        "{e}"
    );
    let out = dir.join("jog.npz");
    h.state_mut().export_motion(&out).unwrap();
    assert!(h.state().exporting_motion());
    let t = std::time::Instant::now();
    while h.state().exporting_motion() && t.elapsed().as_secs() < 120 {
        h.step();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().exporting_motion(), "the export finished");
    assert_eq!(h.state().dialogs.error, None);
    let a = marrow_io::read_npz(&out).unwrap();
    let frames = (marrow::character::JOG_PERIOD / FRAME).round() as usize + 1;
    let nv = h.state().doc.lattice.geometry.skin.mesh.positions.len();
    assert_eq!(a["positions"].shape, vec![frames, nv, 3]);
    assert_eq!(a["lbs"].shape, vec![frames, nv, 3]);
    // the secondary motion is there: the simulated skin leaves the skinning-only one
    assert_ne!(a["positions"].data, a["lbs"].data);
    assert!(h
        .state()
        .panels
        .motion_note
        .as_deref()
        .unwrap()
        .contains("jog.npz"));
    // Cancel: the export stops between frames, writes nothing and says so
    let again = dir.join("again.npz");
    // a fine simulation lattice, so the export runs long enough to be cancelled midway
    h.state_mut().playback.settings.resolution = Some(64);
    h.state_mut().export_motion(&again).unwrap();
    h.step();
    // by its id, not its place: the progress text before it changes width as frames go by
    h.get_by_label("Cancel").click_accesskit();
    let t = std::time::Instant::now();
    while h.state().exporting_motion() && t.elapsed().as_secs() < 60 {
        h.step();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().exporting_motion(), "the cancelled export ended");
    assert!(!again.exists(), "a cancelled export writes nothing");
    let note = h.state().panels.motion_note.clone().unwrap();
    assert!(
        note.contains("cancelled") && note.contains("again.npz"),
        "{note}"
    );
    assert_eq!(h.state().dialogs.error, None);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn attach_from_skeleton_adds_a_channel_the_simulation_reads_and_undo_removes_it() {
    let mut h = harness();
    h.step();
    let channels = h.state().doc.lattice.channels().len();
    let bones_only = marrow_sim::Body::build(
        &h.state().doc.lattice,
        h.state().doc.rig.as_ref(),
        &h.state().playback.settings,
    )
    .unwrap()
    .attach;
    h.get_by_label("Attach from skeleton").click_accesskit();
    h.run_steps(2);
    let app = h.state();
    let lattice = &app.doc.lattice;
    assert_eq!(lattice.channels().len(), channels + 1);
    let index = lattice.channels().len() - 1;
    assert_eq!(lattice.channels()[index].channel.name, "attach");
    assert_eq!(app.view.channel, index, "the new channel is shown");
    assert_eq!(app.playback.settings.attach.as_deref(), Some("attach"));
    let map = app.doc.map(index).unwrap();
    assert!(map.texels.contains(&1.0) && map.texels.contains(&0.0));
    // the body reads it: every node the bones held is still held, and more follow
    let body =
        marrow_sim::Body::build(lattice, app.doc.rig.as_ref(), &app.playback.settings).unwrap();
    assert!(bones_only.iter().zip(&body.attach).all(|(b, c)| *c >= *b));
    // (summed: on the coarse lattice a node is held by the share of its sites held)
    let held = |a: &[f64]| a.iter().sum::<f64>();
    assert!(
        held(&body.attach) > held(&bones_only) + bones_only.len() as f64 / 20.0,
        "{} nodes held with the channel, {} by the bones alone",
        held(&body.attach),
        held(&bones_only)
    );
    // one undo takes the channel away, and the simulation stops reading it
    h.state_mut().undo();
    h.step();
    assert_eq!(h.state().doc.lattice.channels().len(), channels);
    assert_eq!(h.state().playback.settings.attach, None);
    h.key_press(Key::Space);
    h.run_steps(3);
    assert!(
        h.state().playback.is_built(),
        "{:?}",
        h.state().playback.error
    );
}

#[test]
fn a_file_opened_with_play_starts_playing_once_it_is_open() {
    let dir = std::env::temp_dir().join(format!("marrow-play-open-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("character.marrow");
    let broken = dir.join("broken.marrow");
    std::fs::write(&broken, b"PK\x03\x04 not really").unwrap();
    let mut h = harness();
    h.step();
    h.state_mut().save_to(&file).unwrap();
    let open = |h: &mut Harness<'static, MarrowApp>, path: &std::path::Path| {
        // as `marrow FILE --play` does: the file opens in the background
        h.state_mut().play_on_open = true;
        h.state_mut().open_in_background(path);
        common::step_while(h, MarrowApp::opening, "opening the file");
        h.step();
    };
    // a file that does not open leaves the character paused, and forgets the wish
    open(&mut h, &broken);
    assert!(!h.state().playback.playing);
    assert!(!h.state().play_on_open);
    h.state_mut().dialogs.error = None;
    open(&mut h, &file);
    assert!(h.state().playback.playing, "playing once opened");
    assert!(
        h.state().playback.is_built(),
        "{:?}",
        h.state().playback.error
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_panel_shows_the_resolution_the_rule_chose_and_pins_it() {
    let mut h = harness();
    h.step();
    assert!(h.state().playback.auto, "the rule chooses by default");
    h.get_by_label_contains("until it plays");
    h.key_press(Key::Space);
    h.run_steps(3);
    let chosen = h.state().playback.chosen.expect("the rule measured a body");
    let painted = marrow::document::DEFAULT_RESOLUTION;
    assert!(chosen.resolution >= 8 && chosen.resolution <= painted);
    assert_eq!(
        h.state().playback.settings.resolution,
        Some(chosen.resolution)
    );
    let stats = h.state().playback.stats.unwrap();
    assert_eq!(stats.elements, chosen.elements);
    h.get_by_label_contains(&format!(
        "{} elements along the longest axis (painted: {painted}); a step",
        chosen.resolution
    ));
    // unticked: pinned where the rule left it, the slider shown
    h.get_by_label("resolution for real time").click_accesskit();
    h.run_steps(2);
    assert!(!h.state().playback.auto);
    assert_eq!(
        h.state().playback.settings.resolution,
        Some(chosen.resolution)
    );
    assert!(h.get_all_by_label("sim resolution").next().is_some());
    // a pinned resolution is what a saved project keeps; the rule's saves as none
    assert_eq!(
        h.state().playback.saved_settings().resolution,
        Some(chosen.resolution)
    );
    h.get_by_label("resolution for real time").click_accesskit();
    h.run_steps(2);
    assert!(h.state().playback.auto);
    assert_eq!(h.state().playback.saved_settings().resolution, None);
}

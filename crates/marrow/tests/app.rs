//! The painting application driven through egui_kittest with its wgpu renderer (lavapipe in
//! CI): the start-up window, and a stroke across the 3D view with undo.

use egui::pos2;
use egui_kittest::Harness;
use marrow::app::MarrowApp;

mod common;
use common::{chest_path, harness_on, map_of, step_while, stroke, values_of};
use marrow_lattice::MapSource;

/// The lattice the painting tests are written on: the generated humanoid at N = 64 with one
/// unpainted stiffness channel (its 512 x 512 map at 0.5), so every texel starts equal.
fn painting_lattice() -> marrow_lattice::Lattice {
    marrow_lattice::Lattice::assemble(
        marrow_lattice::Geometry::build(
            marrow_lattice::shapes::humanoid(),
            marrow_lattice::Settings {
                resolution: 64,
                ..Default::default()
            },
        )
        .unwrap(),
        None,
        [(
            marrow::document::default_channel(),
            MapSource::Image(marrow_lattice::MapImage::filled(512, 512, 0.5)),
        )],
    )
    .unwrap()
}

fn harness() -> Harness<'static, MarrowApp> {
    harness_on(|cc| MarrowApp::new(cc, painting_lattice(), "humanoid".into()))
}

/// File > Export lattice to `path`, waited for (it is written on a thread): no error shown.
fn export(h: &mut Harness<'static, MarrowApp>, path: &std::path::Path) {
    h.state_mut().export_lattice(path).unwrap();
    step_while(h, MarrowApp::exporting_lattice, "the lattice export");
    assert_eq!(h.state().dialogs.error, None);
}

/// A pen stroke: as [`stroke`], with the pen's pressure `force` reported on every frame (as
/// egui's touch events carry it).
fn pen_stroke(h: &mut Harness<'static, MarrowApp>, path: &[egui::Pos2], force: f32) {
    // kittest gives each queued event a frame of its own; egui-winit sends the touch in the
    // same frame as the pointer events it derives from it, before them
    let touch = |h: &mut Harness<'static, MarrowApp>, pos: egui::Pos2, phase: egui::TouchPhase| {
        h.input_mut().events.push(egui::Event::Touch {
            device_id: egui::TouchDeviceId(1),
            id: egui::TouchId(0),
            phase,
            pos,
            force: Some(force),
        });
    };
    h.hover_at(path[0]);
    h.run();
    touch(h, path[0], egui::TouchPhase::Start);
    h.drag_at(path[0]);
    h.run();
    for p in &path[1..] {
        touch(h, *p, egui::TouchPhase::Move);
        h.hover_at(*p);
        h.run();
    }
    let last = *path.last().unwrap();
    touch(h, last, egui::TouchPhase::End);
    h.drop_at(last);
    h.run();
}

/// Steps the app until the file it opens in the background is in.
fn wait_for_open(h: &mut Harness<'static, MarrowApp>) {
    step_while(h, MarrowApp::opening, "opening the file");
    h.run();
}

/// Steps the app until its rebake has finished.
fn wait_for_rebake(h: &mut Harness<'static, MarrowApp>) {
    step_while(h, MarrowApp::rebaking, "the rebake");
    assert_eq!(h.state().panels.rebake_error, None);
}

/// The channel form filled in for a density channel.
fn density() -> marrow::app::ChannelEdit {
    marrow::app::ChannelEdit {
        name: "density".into(),
        unit: "kg/m3".into(),
        min: 900.0,
        max: 1100.0,
        default: 1000.0,
        log: false,
    }
}

#[test]
fn startup_window() {
    let mut h = harness_on(|cc| MarrowApp::default_character(cc));
    h.run_steps(3);
    // the default character is baked and shown at once
    assert!(h.state().doc.lattice.geometry.site_count() > 1000);
    h.snapshot("startup");
}

#[test]
fn a_stroke_paints_under_it_and_undo_restores_map_and_lattice() {
    let mut h = harness();
    h.run_steps(2);
    let map0 = map_of(h.state());
    let values0 = values_of(&h.state().doc.lattice);
    // a stroke across the chest (the middle of the 3D view, a little above its centre)
    stroke(&mut h, &chest_path());
    let app = h.state();
    let map1 = map_of(app);
    let changed: Vec<usize> = (0..map0.len()).filter(|&i| map0[i] != map1[i]).collect();
    assert!(!changed.is_empty(), "the stroke painted nothing");
    // the chest is part 1 of the atlas: column 1 (u in 0.25..0.5), row 0 (v in 0..0.5); the
    // brush (radius 4% of the diagonal) reaches only the chest there, so every changed texel
    // lies in that cell
    let w = 512;
    for &i in &changed {
        let (u, v) = ((i % w) as f64 / w as f64, (i / w) as f64 / w as f64);
        assert!(
            (0.25..0.5).contains(&u) && (0.0..0.5).contains(&v),
            "texel ({u}, {v}) changed"
        );
    }
    // the lattice changed, only near the stroke, and equals a full recompute
    let values1 = values_of(&app.doc.lattice);
    let g = &app.doc.lattice.geometry;
    let changed_sites: Vec<usize> = (0..values0.len())
        .filter(|&r| values0[r] != values1[r])
        .collect();
    assert!(!changed_sites.is_empty());
    let chest = [0.0, 1.28, 0.0];
    for &r in &changed_sites {
        let c = g.grid.site_centre(g.grid.ijk(g.linear(r)));
        let d = ((c[0] - chest[0]).powi(2) + (c[1] - chest[1]).powi(2)).sqrt();
        assert!(d < 0.35, "site {r} at {c:?} changed, {d} from the chest");
    }
    // undo restores both bit for bit
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(map_of(h.state()), map0);
    assert_eq!(values_of(&h.state().doc.lattice), values0);
    // and redo brings the stroke back
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.run();
    assert_eq!(map_of(h.state()), map1);
    assert_eq!(values_of(&h.state().doc.lattice), values1);
}

#[test]
fn rebake_runs_in_the_background_and_keeps_the_paint() {
    let mut h = harness();
    h.run_steps(2);
    // paint first, so the rebake has a map to carry over
    let p = pos2(620.0, 280.0);
    stroke(&mut h, &[p, pos2(640.0, 280.0)]);
    let map0 = map_of(h.state());
    let old_dims = h.state().doc.lattice.geometry.grid.dims;
    let mut s = h.state().doc.lattice.geometry.settings;
    s.resolution = 40;
    h.state_mut().request_rebake(s);
    assert!(h.state().rebaking());
    wait_for_rebake(&mut h);
    let app = h.state();
    assert_eq!(app.panels.rebake_error, None);
    assert_eq!(app.doc.lattice.geometry.settings.resolution, 40);
    assert_ne!(app.doc.lattice.geometry.grid.dims, old_dims);
    assert_eq!(
        *app.doc.lattice.geometry.grid.dims.iter().max().unwrap(),
        42
    );
    // the map is kept, and the new lattice is propagated from it
    assert_eq!(map_of(app), map0);
    let mut check = marrow_lattice::Lattice::bake(marrow_lattice::shapes::humanoid(), s).unwrap();
    check
        .add_channel(
            app.doc.lattice.channels()[0].channel.clone(),
            app.doc.lattice.channels()[0].source().clone(),
        )
        .unwrap();
    let g = &app.doc.lattice.geometry;
    for r in (0..g.site_count()).step_by(7) {
        assert_eq!(
            app.doc.lattice.value(0, r).to_bits(),
            check.value(0, r).to_bits()
        );
    }
}

#[test]
fn f1_lists_every_command_with_the_shortcut_the_menus_show() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    h.key_press(egui::Key::F1);
    h.run();
    // the help and the menus read one table: each command's help line and shortcut
    for c in marrow::commands::Command::ALL {
        if c.shortcuts().is_empty() {
            continue;
        }
        assert!(
            h.query_by_label(c.help()).is_some(),
            "{c:?} missing from F1"
        );
    }
    assert!(h.query_by_label("Ctrl+Shift+Z or Ctrl+Y").is_some());
    h.snapshot("help");
    h.key_press(egui::Key::F1);
    h.run();
    assert!(h
        .query_by_label(marrow::commands::Command::Redo.help())
        .is_none());
}

#[test]
fn a_cancelled_rebake_leaves_no_history_entry_even_after_paint_during_it() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    let mut s = h.state().doc.lattice.geometry.settings;
    // large enough to be still baking when Cancel is clicked
    s.resolution = 320;
    h.state_mut().change_settings(s);
    assert_eq!(h.state().undo_name(), Some("lattice settings"));
    // paint while it bakes
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    assert!(
        h.state().rebaking(),
        "the rebake ended before the test could cancel it"
    );
    h.get_by_label("Cancel").click();
    h.run();
    let app = h.state();
    assert!(!app.rebaking());
    // the stroke is the only change: the settings entry under it is gone
    assert_eq!(app.history.undo_len(), 1);
    assert_eq!(app.undo_name(), Some("paint stroke"));
    assert_ne!(app.doc.lattice.geometry.settings.resolution, 320);
    assert_eq!(
        app.panels.pending_settings,
        app.doc.lattice.geometry.settings
    );
}

#[test]
fn channels_are_added_edited_and_refused_with_a_message() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().panels.channel_edit = density();
    h.get_by_label("Add").click();
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.doc.lattice.channels().len(), 2);
    assert_eq!(app.view.channel, 1);
    assert_eq!(app.doc.lattice.channels()[1].channel.unit, "kg/m3");
    // an unpainted map is t = 0: the boundary takes the minimum
    assert!((app.doc.lattice.value(1, 0) - 900.0).abs() < 1e-9);
    // an empty range is refused, and the channel stays as it was
    h.state_mut().panels.channel_edit.max = 800.0;
    h.get_by_label("Apply").click();
    h.run_steps(3);
    assert_eq!(h.state().doc.lattice.channels()[1].channel.max, 1100.0);
    assert!(h
        .query_by_label_contains("range [900, 800] is empty")
        .is_some());
    // removing it returns to the first channel
    h.get_by_label("Remove").click();
    h.run_steps(3);
    assert_eq!(h.state().doc.lattice.channels().len(), 1);
    assert_eq!(h.state().view.channel, 0);
}

#[test]
fn save_then_open_gives_an_identical_lattice_and_a_broken_file_changes_nothing() {
    let mut h = harness();
    h.run_steps(2);
    let p = pos2(620.0, 280.0);
    stroke(&mut h, &[p, pos2(650.0, 300.0)]);
    let dir = std::env::temp_dir().join(format!("marrow-app-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("painted.marrow");
    let before = marrow_io::SiteArrays::from_lattice(&h.state().doc.lattice, &[]);
    h.state_mut().save_to(&file).unwrap();
    assert!(!h.state().is_modified());
    // a broken file: an error, and the document stays as it was
    let broken = dir.join("broken.marrow");
    std::fs::write(&broken, b"PK\x03\x04 not really").unwrap();
    let err = h.state_mut().open_path(&broken).unwrap_err().to_string();
    assert!(err.contains("not a Marrow project"), "{err}");
    assert_eq!(
        marrow_io::SiteArrays::from_lattice(&h.state().doc.lattice, &[]),
        before
    );
    // opening the saved project gives the same lattice export
    h.state_mut().open_path(&file).unwrap();
    h.run_steps(2);
    assert_eq!(
        marrow_io::SiteArrays::from_lattice(&h.state().doc.lattice, &[]),
        before
    );
    assert_eq!(h.state().doc.project_path.as_deref(), Some(file.as_path()));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn flood_fill_is_one_undoable_stroke_and_the_menu_exports_the_lattice() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    let map0 = map_of(h.state());
    let values0 = values_of(&h.state().doc.lattice);
    h.state_mut().tools.brush.value = 0.9;
    h.get_by_label("Flood fill").click();
    h.run_steps(3);
    assert!(map_of(h.state()).iter().all(|&t| t == 0.9));
    // every boundary site is painted now
    let lat = &h.state().doc.lattice;
    let want = lat.channels()[0].channel.t_to_unit(0.9f32 as f64);
    assert!((lat.value(0, 0) - want).abs() < 1e-3 * want);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(map_of(h.state()), map0);
    assert_eq!(values_of(&h.state().doc.lattice), values0);
    // File > Export lattice writes the same arrays as marrow bake would
    let dir = std::env::temp_dir().join(format!("marrow-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("lattice.mlat");
    export(&mut h, &out);
    let back = marrow_io::read_binary(&out).unwrap();
    assert_eq!(
        back.index,
        marrow_io::SiteArrays::from_lattice(&h.state().doc.lattice, &[]).index
    );
    // and the OpenVDB volume for Houdini and Blender (read back by OpenVDB in tests/cli.rs)
    let vdb = dir.join("lattice.vdb");
    export(&mut h, &vdb);
    let bytes = std::fs::read(&vdb).unwrap();
    assert_eq!(
        &bytes[..12],
        b" BDV\0\0\0\0\xe0\0\0\0",
        "VDB magic, format 224"
    );
    let name = &h.state().doc.lattice.channels()[0].channel.name;
    assert!(bytes.windows(name.len()).any(|w| w == name.as_bytes()));
    let has = |b: &[u8], text: &str| b.windows(text.len()).any(|w| w == text.as_bytes());
    assert!(has(&bytes, "zip + active values"), "zipped by default");
    // File > Zip .vdb exports, off: the same grids unpacked
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Zip .vdb exports").click();
    h.run();
    assert!(!h.state().panels.vdb_zip);
    export(&mut h, &vdb);
    let unpacked = std::fs::read(&vdb).unwrap();
    assert!(!has(&unpacked, "zip + active values") && has(&unpacked, "active values"));
    assert!(
        unpacked.len() > bytes.len(),
        "{} unpacked against {} zipped",
        unpacked.len(),
        bytes.len()
    );
    let e = h
        .state_mut()
        .export_lattice(&dir.join("lattice.xyz"))
        .unwrap_err()
        .to_string();
    assert!(e.contains(".mlat") && e.contains(".vdb"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A lattice export reads the lattice on a thread while the window goes on drawing: its
/// note shows, and what would change the lattice (here an undo by its shortcut) waits for
/// it and comes after it, in order.
#[test]
fn edits_wait_for_a_lattice_export_and_follow_it() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    let map0 = map_of(h.state());
    h.state_mut().tools.brush.value = 0.9;
    h.state_mut().flood_fill();
    h.run();
    let filled = map_of(h.state());
    assert_ne!(filled, map0);
    // an export that holds the lattice until the test lets it go, as a slow disk would (at
    // most 30 s: a change that did not wait would wait for it in `lattice_mut`)
    let (go, gate) = std::sync::mpsc::channel::<()>();
    let lattice = std::sync::Arc::clone(&h.state().doc.lattice);
    let job = marrow::background::Background::spawn(move |_| {
        let _ = gate.recv_timeout(std::time::Duration::from_secs(30));
        drop(lattice);
        Ok(())
    });
    h.state_mut().jobs.export = Some(marrow::jobs::Exporting {
        path: "slow.mlat".into(),
        job,
        waiting: Vec::new(),
        close_after: false,
    });
    // (the note's spinner draws every frame: steps, not `run`)
    h.run_steps(2);
    assert!(h.query_by_label_contains("Exporting slow.mlat").is_some());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    assert!(map_of(h.state()) == filled, "the undo waits for the export");
    let waiting = h.state().jobs.export.as_ref().map(|e| e.waiting.len());
    assert_eq!(waiting, Some(1));
    go.send(()).unwrap();
    step_while(&mut h, MarrowApp::exporting_lattice, "the lattice export");
    h.run();
    assert!(
        map_of(h.state()) == map0,
        "the undo came once the export ended"
    );
    assert!(h.query_by_label_contains("Exporting").is_none());
}

#[test]
fn painting_in_texture_space_changes_the_texels_under_the_cursor() {
    let mut h = harness();
    h.run_steps(2);
    let map0 = map_of(h.state());
    // the texture view sits at the bottom of the right-hand panel
    let a = pos2(1140.0, 720.0);
    stroke(&mut h, &[a, pos2(1150.0, 722.0)]);
    let map1 = map_of(h.state());
    let changed: Vec<usize> = (0..map0.len()).filter(|&i| map0[i] != map1[i]).collect();
    assert!(!changed.is_empty(), "nothing painted");
    // all of it in one compact patch (the brush's disc along a short stroke)
    let (xs, ys): (Vec<usize>, Vec<usize>) = changed.iter().map(|&i| (i % 512, i / 512)).unzip();
    let (x0, x1) = (*xs.iter().min().unwrap(), *xs.iter().max().unwrap());
    let (y0, y1) = (*ys.iter().min().unwrap(), *ys.iter().max().unwrap());
    assert!(
        x1 - x0 < 120 && y1 - y0 < 100,
        "patch {x0}..{x1} x {y0}..{y1}"
    );
    // the lattice follows: it equals a fresh propagation of the painted map
    let app = h.state();
    let mut check = marrow_lattice::Lattice::bake(
        marrow_lattice::shapes::humanoid(),
        app.doc.lattice.geometry.settings,
    )
    .unwrap();
    check
        .add_channel(
            app.doc.lattice.channels()[0].channel.clone(),
            app.doc.lattice.channels()[0].source().clone(),
        )
        .unwrap();
    for r in (0..app.doc.lattice.geometry.site_count()).step_by(5) {
        assert_eq!(
            app.doc.lattice.value(0, r).to_bits(),
            check.value(0, r).to_bits()
        );
    }
    // and undo removes it
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(map_of(h.state()), map0);
}

#[test]
fn maps_export_as_16_bit_png_and_import_back() {
    let mut h = harness();
    h.run_steps(2);
    let p = pos2(620.0, 280.0);
    stroke(&mut h, &[p, pos2(640.0, 280.0)]);
    let painted = map_of(h.state());
    let dir = std::env::temp_dir().join(format!("marrow-maps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("stiffness.png");
    h.state().export_map(&file).unwrap();
    // start again, import the exported map: the 16-bit values come back within 1/65535
    h.state_mut().tools.brush.value = 0.0;
    h.state_mut().flood_fill();
    h.state_mut().import_map(&file).unwrap();
    let back = map_of(h.state());
    for (a, b) in painted.iter().zip(&back) {
        assert!((a - b).abs() <= 0.5 / 65535.0 + 1e-7, "{a} vs {b}");
    }
    // a file that is not an image: the message, and nothing changes
    std::fs::write(dir.join("junk.png"), b"junk").unwrap();
    let err = h
        .state_mut()
        .import_map(&dir.join("junk.png"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("cannot read the map image"), "{err}");
    assert_eq!(map_of(h.state()), back);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pen_pressure_scales_the_dab() {
    let path: Vec<egui::Pos2> = (0..4)
        .map(|i| pos2(600.0 + 14.0 * i as f32, 280.0))
        .collect();
    let painted = |force: Option<f32>| {
        let mut h = harness();
        h.run_steps(2);
        // add mode, weak enough that nothing reaches 1 and clamps
        h.state_mut().tools.brush.mode = marrow::brush::Mode::Add;
        h.state_mut().tools.brush.strength = 0.2;
        let before = map_of(h.state());
        match force {
            Some(f) => pen_stroke(&mut h, &path, f),
            None => stroke(&mut h, &path),
        }
        let after = map_of(h.state());
        before
            .iter()
            .zip(&after)
            .map(|(a, b)| (b - a) as f64)
            .collect::<Vec<f64>>()
    };
    let full = painted(None);
    let pen = painted(Some(0.25));
    let touched: Vec<usize> = (0..full.len()).filter(|&i| full[i] > 1e-4).collect();
    assert!(
        touched.len() > 50,
        "the stroke painted {} texels",
        touched.len()
    );
    // the same dabs at a quarter of the pressure add a quarter as much, texel by texel
    for &i in &touched {
        let ratio = pen[i] / full[i];
        assert!(
            (ratio - 0.25).abs() < 0.01,
            "texel {i}: {} vs {}",
            pen[i],
            full[i]
        );
    }
    // and nothing outside the full-pressure stroke (tiny changes may round away at 0.25)
    assert!((0..full.len()).all(|i| pen[i] == 0.0 || full[i] != 0.0));
}

#[test]
fn settings_and_channel_changes_undo_and_redo() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    let values0 = values_of(&h.state().doc.lattice);
    let s0 = h.state().doc.lattice.geometry.settings;
    // a resolution change rebakes; undo rebakes back to the same lattice, bit for bit
    let mut s1 = s0;
    s1.resolution = 40;
    h.state_mut().change_settings(s1);
    wait_for_rebake(&mut h);
    assert_eq!(h.state().doc.lattice.geometry.settings, s1);
    assert_eq!(h.state().undo_name(), Some("lattice settings"));
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    // undo of a settings change rebakes (it may be done already)
    assert_eq!(h.state().document_settings(), s0);
    wait_for_rebake(&mut h);
    assert_eq!(h.state().doc.lattice.geometry.settings, s0);
    assert_eq!(values_of(&h.state().doc.lattice), values0);
    // the stroke before it is still undoable, after the settings
    assert_eq!(h.state().undo_name(), Some("paint stroke"));
    assert_eq!(h.state().redo_name(), Some("lattice settings"));
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Y);
    h.run();
    wait_for_rebake(&mut h);
    assert_eq!(h.state().doc.lattice.geometry.settings, s1);
    h.state_mut().undo();
    wait_for_rebake(&mut h);

    // a second channel, painted, then removed: undo brings it back with its paint
    h.state_mut().panels.channel_edit = density();
    h.get_by_label("Add").click();
    h.run_steps(2);
    assert_eq!(h.state().view.channel, 1);
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    let density = h.state().doc.lattice.channels()[1].source().clone();
    let density_values: Vec<u64> = (0..h.state().doc.lattice.geometry.site_count())
        .map(|r| h.state().doc.lattice.value(1, r).to_bits())
        .collect();
    h.get_by_label("Remove").click();
    h.run_steps(2);
    assert_eq!(h.state().doc.lattice.channels().len(), 1);
    h.state_mut().undo();
    h.run();
    let lat = &h.state().doc.lattice;
    assert_eq!(lat.channels().len(), 2);
    assert_eq!(lat.channels()[1].channel.name, "density");
    assert!(matches!(
        (lat.channels()[1].source(), &density),
        (marrow_lattice::MapSource::Image(a), marrow_lattice::MapSource::Image(b)) if a.texels == b.texels
    ));
    let back: Vec<u64> = (0..lat.geometry.site_count())
        .map(|r| lat.value(1, r).to_bits())
        .collect();
    assert_eq!(back, density_values);
    // undo the stroke on it, then its adding: one channel again, the first one's paint kept
    h.state_mut().undo();
    h.state_mut().undo();
    h.run();
    assert_eq!(h.state().doc.lattice.channels().len(), 1);
    assert_eq!(values_of(&h.state().doc.lattice), values0);
    // a channel's range change and a d_max change undo too
    h.state_mut().select_channel(0);
    h.state_mut().panels.channel_edit.max = 2000.0;
    h.get_by_label("Apply").click();
    h.run_steps(2);
    assert_eq!(h.state().doc.lattice.channels()[0].channel.max, 2000.0);
    h.state_mut().undo();
    h.run();
    assert_eq!(h.state().doc.lattice.channels()[0].channel.max, 1000.0);
    assert_eq!(values_of(&h.state().doc.lattice), values0);
}

#[test]
fn idle_frames_render_nothing_and_a_dab_renders_the_views_again() {
    let mut h = harness();
    h.run_steps(3);
    let c0 = h.state().render_counts();
    assert!(
        c0.iter().all(|&c| c >= 1),
        "every view was rendered: {c0:?}"
    );
    // frames with nothing changed: nothing is rendered again
    h.run_steps(5);
    assert_eq!(h.state().render_counts(), c0);
    // a stroke: the 3D view and the slices (whose lattice data changed) are rendered again
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    let c1 = h.state().render_counts();
    assert!(c1.iter().zip(&c0).all(|(a, b)| a > b), "{c0:?} -> {c1:?}");
}

#[test]
fn files_open_and_save_through_the_built_in_browser_and_the_recent_list() {
    use egui_kittest::kittest::Queryable;
    let dir = std::env::temp_dir().join(format!("marrow-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("characters")).unwrap();
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().panels.recent = marrow::files::Recent::load(dir.join("recent-files.txt"));
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    let painted = marrow_io::SiteArrays::from_lattice(&h.state().doc.lattice, &[]);
    // File > Save as... opens the browser; it goes to the folder, the name is typed
    h.get_by_label("File").click();
    h.run();
    h.get_by_label_contains("Save as...").click();
    h.run();
    let b = h
        .state_mut()
        .browser_mut()
        .expect("the built-in browser is open");
    b.go(dir.join("characters"));
    b.name = "hero".into();
    h.run();
    h.get_by_label("Save").click();
    h.run();
    let file = dir.join("characters").join("hero.marrow");
    assert_eq!(h.state().dialogs.error, None);
    assert!(h.state_mut().browser_mut().is_none(), "the browser closed");
    assert!(file.is_file(), "saved with the project extension added");
    assert!(h.state_mut().browser_mut().is_none());
    assert!(!h.state().is_modified());
    // saving again under that name asks before replacing it
    h.state_mut().choose_file(marrow::files::Purpose::SaveAs);
    h.state_mut().browser_mut().unwrap().name = "hero".into();
    h.run();
    h.get_by_label("Save").click();
    h.run();
    assert!(h.query_by_label_contains("exists already").is_some());
    h.get_by_label("Replace").click();
    h.run();
    assert!(h.state_mut().browser_mut().is_none());
    // change the document; the saved project is first in the recent list
    h.state_mut().flood_fill();
    assert_eq!(h.state().panels.recent.paths[0], file);
    // Open... shows the folder: the project is listed; a click names it, Open opens it
    h.state_mut().choose_file(marrow::files::Purpose::Open);
    h.state_mut().browser_mut().unwrap().go(dir.clone());
    h.run();
    h.get_by_label("characters/").click();
    h.run();
    h.get_by_label("hero.marrow").click();
    h.run();
    h.get_by_label("Open").click();
    h.run();
    // the flood fill is not saved: asked first; then it opens in the background
    h.get_by_label("Open without saving").click();
    h.step();
    wait_for_open(&mut h);
    assert_eq!(h.state().doc.project_path.as_deref(), Some(file.as_path()));
    assert!(
        marrow_io::SiteArrays::from_lattice(&h.state().doc.lattice, &[]) == painted,
        "the project opened is not what was saved"
    );
    // the recent list, kept on disk, newest first; a file gone since is dropped with a message
    let kept = marrow::files::Recent::load(dir.join("recent-files.txt"));
    assert_eq!(kept.paths, vec![file.clone()]);
    std::fs::remove_file(&file).unwrap();
    h.state_mut().open_recent(&file);
    assert!(h
        .state()
        .dialogs
        .error
        .as_ref()
        .unwrap()
        .contains("no longer exists"));
    assert!(h.state().panels.recent.paths.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dabs_are_spaced_along_the_stroke_whatever_the_pointer_speed() {
    let painted = |path: &[egui::Pos2]| {
        let mut h = harness();
        h.run_steps(2);
        let before = map_of(h.state());
        stroke(&mut h, path);
        // a stroke is one undo step however many dabs it took
        assert_eq!(h.state().undo_name(), Some("paint stroke"));
        let after = map_of(h.state());
        (0..before.len())
            .filter(|&i| before[i] != after[i])
            .collect::<std::collections::BTreeSet<usize>>()
    };
    // across the chest in 4-pixel steps, and the same in one jump of 80 pixels
    let fine: Vec<egui::Pos2> = (0..=20)
        .map(|i| pos2(590.0 + 4.0 * i as f32, 280.0))
        .collect();
    let slow = painted(&fine);
    let fast = painted(&[fine[0], *fine.last().unwrap()]);
    // the jump is filled with dabs: it paints the same band (up to where the dabs fall, a
    // step of the path apart), not two discs with a gap between them
    let common = slow.intersection(&fast).count();
    assert!(
        common as f64 >= 0.9 * slow.len() as f64,
        "{common} of {} texels",
        slow.len()
    );
    assert!((fast.len() as f64) < 1.1 * slow.len() as f64);
    let middle = painted(&fine[10..11]);
    let covered = middle.intersection(&fast).count();
    assert!(
        covered as f64 >= 0.9 * middle.len() as f64,
        "the middle of the jump: {covered} of {} texels",
        middle.len()
    );
    // a click paints one dab, and a stroke starts where the button went down: both strokes
    // cover the click's dab at their first point
    let click = painted(&fine[..1]);
    assert!(click.len() > 20, "a click painted {} texels", click.len());
    assert!(click.is_subset(&slow) && click.is_subset(&fast));
}

#[test]
fn opening_over_unsaved_changes_asks_first() {
    use egui_kittest::kittest::Queryable;
    let dir = std::env::temp_dir().join(format!("marrow-ask-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut h = harness();
    h.run_steps(2);
    let file = dir.join("plain.marrow");
    h.state_mut().save_to(&file).unwrap();
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    assert!(h.state().is_modified());
    // undo back to the saved state is clean again (no question, no "*"), redo is not
    h.state_mut().undo();
    assert!(!h.state().is_modified());
    h.state_mut().redo();
    assert!(h.state().is_modified());
    let painted = map_of(h.state());
    // File > Open of another file (here the saved one) asks; Cancel keeps everything
    h.state_mut().request_open(&file);
    h.run();
    assert!(h
        .query_by_label_contains("changes that are not saved")
        .is_some());
    h.get_by_label("Cancel").click();
    h.run();
    assert_eq!(h.state().dialogs.pending_open, None);
    assert_eq!(map_of(h.state()), painted);
    // "Save, then open" saves the paint into the project it came from and opens the file
    h.state_mut().request_open(&file);
    h.run();
    h.get_by_label("Save, then open").click();
    h.step();
    assert!(h.state().opening(), "opens in the background");
    wait_for_open(&mut h);
    assert!(!h.state().is_modified());
    assert_eq!(map_of(h.state()), painted, "the saved paint came back");
    // "Open without saving" drops the changes
    h.state_mut().tools.brush.value = 0.0;
    h.state_mut().flood_fill();
    h.state_mut().request_open(&file);
    h.run();
    h.get_by_label("Open without saving").click();
    h.step();
    wait_for_open(&mut h);
    assert_eq!(map_of(h.state()), painted);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_colormap_choice_reaches_every_view() {
    let mut h = harness();
    h.run_steps(2);
    // the map view at the bottom right shows the unpainted map, t = 0.5: viridis' teal, or
    // the diverging map's light grey middle
    let light = |h: &mut Harness<'static, MarrowApp>| {
        let img = h.render().unwrap();
        let mut n = 0;
        for y in 700..770 {
            for x in 1020..1260 {
                let p = img.get_pixel(x, y);
                if p[0] > 180 && p[1] > 180 && p[2] > 180 {
                    n += 1;
                }
            }
        }
        n as f64 / (70.0 * 240.0)
    };
    assert!(light(&mut h) < 0.05);
    let renders = h.state().render_counts();
    use egui_kittest::kittest::Queryable;
    h.get_by_label("colormap").click();
    h.run();
    h.get_by_label("cool-warm").click();
    h.run_steps(2);
    assert!(h.state().view.diverging);
    assert!(light(&mut h) > 0.6);
    // and the 3D view and the slices were drawn again with it
    let again = h.state().render_counts();
    assert!(
        again.iter().zip(&renders).all(|(a, b)| a > b),
        "{renders:?} -> {again:?}"
    );
}

#[test]
fn the_texture_view_zooms_about_the_pointer_and_paints_where_it_shows() {
    let mut h = harness();
    h.run_steps(2);
    let r = h
        .state()
        .texture_view_rect()
        .expect("the map view is shown");
    // (the view's top lies on the screen; the side panel scrolls to show the rest)
    assert!(r.min.y + 0.15 * r.height() < 780.0, "{r:?}");
    // the wheel over a point zooms about it
    let at = r.min + r.size() * egui::vec2(0.25, 0.08);
    h.hover_at(at);
    h.run();
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, 350.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
        modifiers: egui::Modifiers::NONE,
    });
    // egui spreads a wheel step over a few frames
    h.run_steps(12);
    let v = h.state().view.tex_view;
    assert!(v.width() < 0.5, "zoomed to {v:?}");
    // the point under the pointer stays put: texture coordinates (0.25, 0.08)
    let under = v.min + (at - r.min) / r.size() * v.size();
    assert!(
        (under.x - 0.25).abs() < 1e-3 && (under.y - 0.08).abs() < 1e-3,
        "{under:?}"
    );
    // a click paints around the texel the zoomed view shows under it
    let before = map_of(h.state());
    let f = egui::vec2(0.6, 0.12);
    let c = r.min + r.size() * f;
    stroke(&mut h, &[c]);
    let after = map_of(h.state());
    let changed: Vec<usize> = (0..before.len())
        .filter(|&i| before[i] != after[i])
        .collect();
    assert!(!changed.is_empty());
    let n = changed.len() as f64;
    let cx = changed.iter().map(|&i| (i % 512) as f64).sum::<f64>() / n / 512.0;
    let cy = changed.iter().map(|&i| (i / 512) as f64).sum::<f64>() / n / 512.0;
    let want = v.min + f * v.size();
    assert!(
        (cx - want.x as f64).abs() < 0.01 && (cy - want.y as f64).abs() < 0.01,
        "painted around ({cx}, {cy}), the view shows {want:?} there"
    );
    // Fit shows the whole map again
    use egui_kittest::kittest::Queryable;
    h.get_by_label("Fit").click();
    h.run();
    assert_eq!(
        h.state().view.tex_view,
        egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0))
    );
}

#[test]
fn the_view_menu_shows_a_large_map_beside_the_3d_view() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    let small = h.state().texture_view_rect().unwrap();
    h.get_by_label("View").click();
    h.run();
    h.get_by_label("3D view and map").click();
    h.run_steps(2);
    let big = h.state().texture_view_rect().unwrap();
    // the map fills the right half of the middle, square, and on the screen
    assert!(big.width() > 1.3 * small.width(), "{small:?} -> {big:?}");
    assert!((big.width() - big.height()).abs() < 1.0);
    assert!(big.max.y <= 790.0 && big.max.x < 1000.0, "{big:?}");
    // painting there paints the map; the 3D view beside it still paints too
    let before = map_of(h.state());
    stroke(
        &mut h,
        &[big.center(), big.center() + egui::vec2(10.0, 0.0)],
    );
    assert_ne!(map_of(h.state()), before);
    // back to the 3D view alone
    h.get_by_label("View").click();
    h.run();
    h.get_by_label("3D view").click();
    h.run_steps(2);
    assert_eq!(h.state().view.layout, marrow::app::Layout::Model);
}

#[test]
fn ctrl_inverts_the_brush_s_samples_and_the_status_bar_reads_values() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().tools.brush.mode = marrow::brush::Mode::Add;
    let before = map_of(h.state());
    // Ctrl held: add becomes subtract
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::COMMAND));
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(640.0, 280.0)]);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run();
    let after = map_of(h.state());
    let changed: Vec<usize> = (0..before.len())
        .filter(|&i| before[i] != after[i])
        .collect();
    assert!(!changed.is_empty());
    assert!(
        changed.iter().all(|&i| after[i] < before[i]),
        "Ctrl subtracts"
    );
    // S over the painted chest takes its map value into the brush
    h.state_mut().tools.brush.value = 1.0;
    h.hover_at(pos2(630.0, 280.0));
    h.run();
    h.key_press(egui::Key::S);
    h.run();
    let v = h.state().tools.brush.value;
    assert!(v < 0.5, "sampled {v}");
    // the status bar reads the value under the pointer, in the channel's unit
    assert!(h.query_by_label_contains("skin: stiffness").is_some());
    assert!(h.query_by_label_contains("kPa (map").is_some());
    // over the z slice: the site, its depth and its value
    h.hover_at(pos2(1140.0, 540.0));
    h.run();
    assert!(
        h.query_by_label_contains(", depth ").is_some(),
        "{:?}",
        h.state().readout()
    );
}

#[test]
fn unsaved_work_is_autosaved_and_recovered_after_a_crash() {
    use egui_kittest::kittest::Queryable;
    use marrow::autosave::Autosave;
    let dir = std::env::temp_dir().join(format!("marrow-recover-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().jobs.autosave = Autosave::new(Some(dir.clone()));
    h.state_mut().jobs.autosave.interval = std::time::Duration::ZERO;
    stroke(&mut h, &[pos2(620.0, 280.0), pos2(650.0, 290.0)]);
    let painted = map_of(h.state());
    // the copy is written on a thread, atomically
    let copy = h.state().jobs.autosave.path.clone().unwrap();
    step_while(
        &mut h,
        |a| a.jobs.autosave.written_at.is_none(),
        "the autosave",
    );
    // (a copy of the interval-0 autosave may be under way: it replaces the file atomically)
    let saved = marrow_io::open_project(&copy).unwrap();
    assert!(matches!(&saved.channels[0].1, MapSource::Image(m) if m.texels == painted));
    // the process "dies": its copy is left under a pid that runs no Marrow
    let orphan = dir.join("4294967295.marrow");
    h.state_mut().jobs.autosave.interval = std::time::Duration::from_secs(3600);
    h.step();
    // (no copy under way: one finishing after the "death" would be an orphan too, newer)
    h.state_mut().jobs.autosave.wait();
    std::fs::rename(&copy, &orphan).unwrap();
    drop(h);
    // the next start offers it; Recover brings the paint back, unsaved
    let mut h = harness();
    h.run_steps(2);
    h.state_mut().check_recovery(Some(dir.clone()));
    h.run();
    assert!(h
        .query_by_label_contains("work that was not saved")
        .is_some());
    h.get_by_label("Recover").click();
    h.step();
    wait_for_open(&mut h);
    assert_eq!(map_of(h.state()), painted);
    assert!(h.state().is_modified());
    assert_eq!(h.state().doc.project_path, None);
    assert!(!orphan.exists(), "the recovered copy is removed");
    // its own copy goes once it is saved
    h.state_mut().jobs.autosave = Autosave::new(Some(dir.clone()));
    h.state_mut().jobs.autosave.interval = std::time::Duration::ZERO;
    let copy = h.state().jobs.autosave.path.clone().unwrap();
    step_while(
        &mut h,
        |a| a.jobs.autosave.written_at.is_none(),
        "the autosave",
    );
    h.state_mut().save_to(&dir.join("kept.marrow")).unwrap();
    assert!(!copy.exists());
    assert!(!h.state().is_modified());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_status_bar_says_when_undo_dropped_its_oldest_steps() {
    use egui_kittest::kittest::Queryable;
    let mut h = harness();
    h.run_steps(2);
    assert!(h.query_by_label_contains("oldest dropped").is_none());
    // a budget of one full-map stroke: the second fill drops the first
    h.state_mut().history.budget = 512 * 512 * 4 + 100_000;
    h.state_mut().tools.brush.value = 0.2;
    h.state_mut().flood_fill();
    h.state_mut().tools.brush.value = 0.8;
    h.state_mut().flood_fill();
    h.run_steps(2);
    assert_eq!(h.state().history.dropped, 1);
    assert_eq!(h.state().history.undo_len(), 1);
    assert!(h.query_by_label_contains("1 oldest dropped").is_some());
}

/// eframe's storage as a map, for the preferences test.
#[derive(Default)]
struct MemoryStorage(std::collections::HashMap<String, String>);

impl eframe::Storage for MemoryStorage {
    fn get_string(&self, key: &str) -> Option<String> {
        self.0.get(key).cloned()
    }
    fn set_string(&mut self, key: &str, value: String) {
        self.0.insert(key.to_string(), value);
    }
    fn remove_string(&mut self, key: &str) {
        self.0.remove(key);
    }
    fn flush(&mut self) {}
}

/// The brush (its radius as a fraction of the skin's size), the colormap, the layout and the
/// `.vdb` packing come back in the next run through eframe's storage; unreadable fields are
/// skipped one by one, and garbage changes nothing.
#[test]
fn the_brush_colormap_and_layout_are_remembered_between_runs() {
    use marrow::brush::{Falloff, Mode};
    let mut h = harness_on(|cc| MarrowApp::default_character(cc));
    h.step();
    let defaults = h.state().tools.brush;
    {
        let app = h.state_mut();
        let d = app.doc.lattice.geometry.skin.diagonal;
        app.tools.brush.radius = 0.1 * d;
        app.tools.brush.strength = 0.25;
        app.tools.brush.value = 0.75;
        app.tools.brush.falloff = Falloff::Sharp;
        app.tools.brush.mode = Mode::Erase;
        app.tools.brush.mirror = Some(0);
        app.view.diverging = true;
        app.view.layout = marrow::view::Layout::Split;
        app.panels.vdb_zip = false;
    }
    let mut storage = MemoryStorage::default();
    eframe::App::save(h.state_mut(), &mut storage);
    let stored = eframe::Storage::get_string(&storage, marrow::prefs::KEY).expect("saved");
    // the next run, on another mesh of another size: the same brush relative to it
    let mut next = harness_on(|cc| {
        MarrowApp::with_document(
            cc,
            marrow::document::Document::new(painting_lattice(), "humanoid".into()),
        )
    });
    next.step();
    next.state_mut().apply_preferences(&stored);
    let app = next.state();
    let b = app.tools.brush;
    let d = app.doc.lattice.geometry.skin.diagonal;
    assert!(
        (b.radius - 0.1 * d).abs() < 1e-12 * d,
        "{} of {d}",
        b.radius
    );
    assert_eq!(
        (b.strength, b.value, b.falloff, b.mode, b.mirror),
        (0.25, 0.75, Falloff::Sharp, Mode::Erase, Some(0))
    );
    assert!(app.view.diverging);
    assert_eq!(app.view.layout, marrow::view::Layout::Split);
    assert!(!app.panels.vdb_zip);
    // a broken or hostile store: ignored, field by field
    let mut third = harness_on(|cc| MarrowApp::default_character(cc));
    third.step();
    third.state_mut().apply_preferences("not json");
    third
        .state_mut()
        .apply_preferences(r#"{"brush":{"strength":7,"falloff":"spiky","mode":"set","mirror":5,"radius_of_size":-1},"layout":"nowhere","diverging":"yes","vdb_zip":"no"}"#);
    let b = third.state().tools.brush;
    assert_eq!(
        (b.strength, b.falloff, b.mirror, b.radius),
        (
            defaults.strength,
            defaults.falloff,
            defaults.mirror,
            defaults.radius
        )
    );
    assert_eq!(b.mode, Mode::Set);
    assert!(!third.state().view.diverging);
    assert!(third.state().panels.vdb_zip);
    assert_eq!(third.state().view.layout, marrow::view::Layout::Model);
}

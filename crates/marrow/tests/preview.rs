//! The preview moves as the painted resolution does: the window's settings at the
//! simulation resolution its rule chooses on a 2-core machine, against the same run at the
//! painted lattice's own resolution and the default tolerance, by `marrow compare`'s
//! measures over the first second (amplitude ratio 0.8 to 1.25, per-vertex correlation at
//! least 0.9, trajectory error at most 0.7); and today's mean at 24 elements, which the
//! coarse elements replaced, shown to miss them. Unpainted CesiumMan keeps its head.

use marrow_lattice::{Channel, Geometry, Lattice, MapImage, MapSource, Scale, Settings};
use marrow_sim::fidelity::{compare, Fidelity};
use marrow_sim::{Coarse, Recording, Rig, SimSettings};

/// Records `seconds` at 60 frames a second from rest.
fn record(lat: &Lattice, rig: &Rig, s: &SimSettings, seconds: f64) -> Recording {
    let mut sim = marrow::playback::build_from(lat, Some(rig), Some(0), s).unwrap();
    let frames = (seconds * 60.0).round() as usize + 1;
    sim.record(frames, 1.0 / 60.0, 1, |_| true).unwrap()
}

/// The window's settings at `resolution` elements (the rule's choice here) and `coarse`.
fn preview(lat: &Lattice, resolution: u32, coarse: Coarse) -> SimSettings {
    SimSettings {
        resolution: Some(resolution),
        coarse,
        ..marrow::playback::interactive_settings(lat)
    }
}

/// The final run: the painted resolution at the default tolerance.
fn painted(lat: &Lattice) -> SimSettings {
    SimSettings {
        resolution: None,
        tolerance: SimSettings::default().tolerance,
        ..marrow::playback::interactive_settings(lat)
    }
}

fn meets(f: &Fidelity) -> bool {
    (0.8..=1.25).contains(&f.amplitude_ratio) && f.correlation >= 0.9 && f.trajectory_error <= 0.7
}

/// The preview at `resolution` meets the targets over the first second; the mean at 24
/// misses them.
fn check(name: &str, lat: &Lattice, rig: &Rig, resolution: u32) {
    let reference = record(lat, rig, &painted(lat), 1.0);
    for (r, coarse, want) in [(resolution, Coarse::Sites, true), (24, Coarse::Mean, false)] {
        let run = record(lat, rig, &preview(lat, r, coarse), 1.0);
        let c = compare(&reference, &run).unwrap();
        let f = c.first_second;
        eprintln!(
            "{name}, {r} elements, {coarse:?}: amplitude ratio {:.2}, correlation {:.2}, trajectory error {:.2}",
            f.amplitude_ratio, f.correlation, f.trajectory_error
        );
        assert_eq!(f.frames, 61);
        assert_eq!(
            meets(&f),
            want,
            "{name} at {r} elements ({coarse:?}): {f:?}"
        );
    }
}

#[test]
fn the_built_in_characters_preview_moves_as_its_painted_resolution() {
    let lat = marrow::document::default_lattice();
    // the rule chose 27 or 40 elements here (N = 80: 3 or 2 sites an element)
    check(
        "the built-in character",
        &lat,
        &marrow::character::rig(),
        27,
    );
}

fn cesium_man(resolution: u32, map: Option<MapImage>) -> Option<(Lattice, Rig)> {
    let dir = marrow_testing::reference_meshes()?;
    let (mesh, _, rig) = marrow_io::load_mesh_rig(&dir.join("CesiumMan.glb")).unwrap();
    let geo = Geometry::build(
        mesh,
        Settings {
            resolution,
            ..Settings::default()
        },
    )
    .unwrap();
    let channel = Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
    let source = map.map_or(MapSource::None, MapSource::Image);
    let lat = Lattice::assemble(geo, None, [(channel, source)]).unwrap();
    Some((lat, rig.unwrap()))
}

/// A stiffness map that varies 63 times over the body: t from 0.2 to 0.8 on the log
/// channel of 1 to 1000 kPa (4 to 251 kPa), in three waves along u and v.
fn waves() -> MapImage {
    let n = 256u32;
    let texels = (0..n * n)
        .map(|i| {
            let (u, v) = ((i % n) as f64 + 0.5, (i / n) as f64 + 0.5);
            let w = |x: f64| (2.0 * std::f64::consts::PI * 3.0 * x / n as f64).sin();
            (0.5 + 0.3 * w(u) * w(v)) as f32
        })
        .collect();
    MapImage::new(n, n, texels).unwrap()
}

#[test]
fn cesium_mans_preview_moves_as_its_painted_resolution() {
    let Some((lat, rig)) = cesium_man(96, None) else {
        return;
    };
    // the rule chose 32 or 48 elements here at N = 96 (3 or 2 sites an element)
    check("CesiumMan, 10 kPa", &lat, &rig, 32);
    let (lat, rig) = cesium_man(96, Some(waves())).unwrap();
    check("CesiumMan, painted 4 to 251 kPa", &lat, &rig, 32);
}

/// The skin vertices of the head: those whose largest weight is the highest leaf bone's.
fn head(rig: &Rig) -> Vec<usize> {
    let leaf = rig.leaf_joints();
    let world = rig.world_matrices(None, 0.0);
    let height = |j: usize| {
        world[rig.joints[j].node]
            .transform_point3(glam::DVec3::ZERO)
            .y
    };
    let top = (0..rig.joints.len())
        .filter(|&j| leaf[j])
        .max_by(|&a, &b| height(a).total_cmp(&height(b)))
        .unwrap();
    (0..rig.vertices.len())
        .filter(|&v| {
            let inf = &rig.vertices[v].influences;
            let best = inf.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
            best.0 as usize == top
        })
        .collect()
}

#[test]
fn unpainted_cesium_man_keeps_its_head_on_its_shoulders() {
    // marrow simulate's defaults (N = 64, 10 kPa unpainted) over the whole walk, and the
    // preview's settings
    let Some((lat, rig)) = cesium_man(64, None) else {
        return;
    };
    let heads = head(&rig);
    assert!(heads.len() > 500, "{} head vertices", heads.len());
    let seconds = rig.clips[0].duration();
    let diagonal = lat.geometry.skin.diagonal;
    for (name, s) in [
        ("painted resolution", painted(&lat)),
        ("preview", preview(&lat, 32, Coarse::Sites)),
    ] {
        let r = record(&lat, &rig, &s, seconds);
        let worst = r
            .positions
            .iter()
            .zip(&r.kinematic)
            .flat_map(|(p, k)| {
                heads.iter().map(move |&v| {
                    (0..3)
                        .map(|a| (p[v][a] as f64 - k[v][a] as f64).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
            })
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: the head strays up to {:.2} mm ({:.3}% of the diagonal) over {seconds:.2} s",
            worst * 1e3,
            100.0 * worst / diagonal
        );
        assert!(worst < 0.01 * diagonal, "{name}: {worst} of {diagonal}");
    }
}

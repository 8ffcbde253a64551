//! The solver's plumbing: determinism, live material edits equal to a fresh build, coarse
//! simulation lattices, the skin following the lattice, settings refused with their fix, the
//! crate's dependencies, and CesiumMan's walk (with MARROW_REFERENCE_MESHES).

use glam::DVec3;
use marrow_lattice::{shapes, Channel, Dirty, Lattice, MapImage, MapSource, Scale, Settings};
use marrow_sim::{simulate, Body, Density, Pin, Shake, SimError, SimSettings};

fn box_lattice(n: u32) -> Lattice {
    let mut lat = Lattice::bake(
        shapes::cuboid([0.0; 3], [0.4, 0.1, 0.1]),
        Settings {
            resolution: n,
            ..Settings::default()
        },
    )
    .unwrap();
    lat.add_channel(
        Channel::new("stiffness", "kPa", 50.0, 1.0, 1000.0, Scale::Log).unwrap(),
        MapSource::Image(MapImage::filled(32, 32, 0.5)),
    )
    .unwrap();
    lat
}

fn pinned() -> SimSettings {
    SimSettings {
        pins: vec![Pin {
            axis: 0,
            below: true,
            fraction: 0.05,
        }],
        shake: Some(Shake {
            axis: 1,
            amplitude: 0.01,
            hz: 3.0,
        }),
        ..SimSettings::default()
    }
}

#[test]
fn runs_repeat_bit_for_bit() {
    let lat = box_lattice(24);
    let run = || {
        let mut sim = simulate(&lat, None, None, &pinned()).unwrap();
        for _ in 0..10 {
            sim.advance(1.0 / 60.0, 1);
        }
        sim.skin_positions()
    };
    let (a, b) = (run(), run());
    assert!(a.iter().zip(&b).all(|(p, q)| p.to_array() == q.to_array()));
    // it moved: the shake and gravity act
    let rest = &lat.geometry.skin.mesh.positions;
    assert!(a.iter().zip(rest).any(|(p, r)| (p.y - r[1]).abs() > 1e-4));
}

#[test]
fn a_painted_change_reaches_the_elements_as_a_fresh_build_has_it() {
    for resolution in [None, Some(8)] {
        let mut lat = box_lattice(24);
        let settings = SimSettings {
            resolution,
            ..pinned()
        };
        let mut body = Body::build(&lat, None, &settings).unwrap();
        // paint a corner of the map stiff, as a brush dab would
        let c = lat.channel_index("stiffness").unwrap();
        let MapSource::Image(img) = lat.source_mut(c).unwrap() else {
            unreachable!()
        };
        for y in 0..16 {
            for x in 0..16 {
                img.texels[(y * 32 + x) as usize] = 1.0;
            }
        }
        let report = lat
            .update(
                c,
                &Dirty::Rect {
                    x0: 0,
                    y0: 0,
                    x1: 8,
                    y1: 8,
                },
            )
            .unwrap();
        assert!(!report.changed.is_empty());
        let touched = body.update_from_ranks(&lat, &report.changed);
        assert!(
            touched.len() < body.element_count(),
            "an update touches only what changed"
        );
        let fresh = Body::build(&lat, None, &settings).unwrap();
        assert_eq!(body.materials, fresh.materials);
        assert_eq!(body.lame, fresh.lame);
        assert_eq!(body.mass, fresh.mass);
        assert_eq!(body.attach, fresh.attach);
        assert_eq!(body.spring, fresh.spring);
        // a coarse element's own stiffness and its corners' mass, from its sites
        assert_eq!(body.stiffness, fresh.stiffness);
        assert_eq!(body.corner_mass, fresh.corner_mass);
        assert_eq!(body.stiffness.is_some(), resolution.is_some());
        assert!(fresh.materials.iter().any(|m| m.youngs > 100e3));
    }
}

#[test]
fn a_coarse_simulation_lattice_keeps_uniform_moduli_and_the_mass() {
    let mut lat = box_lattice(32);
    let c = lat.channel_index("stiffness").unwrap();
    lat.set_source(c, MapSource::None).unwrap();
    let fine = Body::build(&lat, None, &pinned()).unwrap();
    let coarse = Body::build(
        &lat,
        None,
        &SimSettings {
            resolution: Some(8),
            ..pinned()
        },
    )
    .unwrap();
    assert_eq!(coarse.factor, 4);
    assert!(coarse.element_count() * 16 < fine.element_count());
    // the lattice keeps values as f32: 50 kPa to 1e-6 at every element, fine or coarse
    let e0 = fine.materials[0].youngs;
    assert!((e0 - 50e3).abs() < 50e3 * 1e-6, "{e0}");
    for m in fine.materials.iter().chain(&coarse.materials) {
        assert!((m.youngs - e0).abs() < e0 * 1e-6, "{} vs {e0}", m.youngs);
    }
    let (mf, mc) = (fine.total_mass(), coarse.total_mass());
    assert!((mf - mc).abs() < 1e-9 * mf, "mass {mf} vs {mc}");
    // the box of 0.4 x 0.1 x 0.1 m of water weighs 4 kg; the sites fill it to a cell
    assert!((mf - 4.0).abs() < 0.5, "{mf}");
}

#[test]
fn every_skin_vertex_is_embedded_with_weights_summing_to_one() {
    let lat = box_lattice(16);
    let body = Body::build(&lat, None, &pinned()).unwrap();
    assert_eq!(body.embedding.len(), lat.geometry.skin.mesh.positions.len());
    for (_, w) in &body.embedding {
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w.iter().all(|&x| x >= 0.0));
    }
    // at rest, the skin is where the mesh is
    let sim = simulate(&lat, None, None, &pinned()).unwrap();
    for (p, r) in sim
        .skin_positions()
        .iter()
        .zip(&lat.geometry.skin.mesh.positions)
    {
        assert_eq!(p.to_array(), *r);
    }
}

#[test]
fn settings_are_refused_naming_the_fix() {
    let mut lat = box_lattice(12);
    lat.add_channel(
        Channel::new("muscle", "", 0.0, 0.0, 1.0, Scale::Linear).unwrap(),
        MapSource::None,
    )
    .unwrap();
    let err = |s: SimSettings| simulate(&lat, None, None, &s).err().unwrap();
    match err(SimSettings {
        youngs: "muscle".into(),
        ..pinned()
    }) {
        SimError::NotAPressure { channel, .. } => assert_eq!(channel, "muscle"),
        e => panic!("{e}"),
    }
    let e = err(SimSettings {
        youngs: "nothing".into(),
        ..pinned()
    });
    assert!(e.to_string().contains("stiffness, muscle"), "{e}");
    assert_eq!(
        err(SimSettings {
            pins: vec![],
            shake: None,
            ..pinned()
        }),
        SimError::Unheld
    );
    assert!(matches!(
        err(SimSettings {
            poisson: 0.5,
            ..pinned()
        }),
        SimError::Setting(_)
    ));
    assert!(matches!(
        err(SimSettings {
            density: Density::Channel("muscle".into()),
            ..pinned()
        }),
        SimError::NotADensity { .. }
    ));
}

#[test]
fn sim_crate_depends_on_no_gpu_ui_or_file_format_crate() {
    marrow_testing::assert_depends_only_on(
        "marrow-sim",
        &[
            "marrow-lattice",
            "glam",
            "robust",
            "rustc-hash",
            "multiversion",
            "multiversion-macros",
            "target-features",
        ],
    );
}

/// RMS over vertices and frames of the distance between simulated and skinning-only skin.
fn rms_deviation(sim: &mut marrow_sim::Simulation, frames: usize) -> f64 {
    let mut sum = 0.0;
    let mut count = 0usize;
    for _ in 0..frames {
        sim.advance(1.0 / 60.0, 1);
        let k = sim.skin_kinematic();
        let p = sim.skin_positions_from(&k);
        sum += p
            .iter()
            .zip(&k)
            .map(|(a, b)| (*a - *b).length_squared())
            .sum::<f64>();
        count += p.len();
    }
    (sum / count as f64).sqrt()
}

#[test]
fn cesium_man_walks_soft_paint_jiggles_more_and_full_attach_is_the_skinning() {
    let Some(dir) = marrow_testing::reference_meshes() else {
        return;
    };
    let path = dir.join("CesiumMan.glb");
    let (mesh, _, rig) = marrow_io::load_gltf_rig(&path).unwrap();
    assert_eq!(rig.vertices.len(), mesh.positions.len());
    assert!(rig.has_skeleton() && !rig.clips.is_empty());
    // the rig's rest pose is the imported mesh
    let rest = rig.skin(&rig.pose(None, 0.0));
    for (a, b) in rest.iter().zip(&mesh.positions) {
        assert!((*a - DVec3::from_array(*b)).length() < 1e-6);
    }
    let geo = marrow_lattice::Geometry::build(
        mesh,
        Settings {
            resolution: 40,
            ..Settings::default()
        },
    )
    .unwrap();
    let diag = geo.skin.diagonal;
    let mut lat = Lattice::new(geo);
    let with = |lat: &mut Lattice, kpa: f64| {
        if let Some(c) = lat.channel_index("stiffness") {
            lat.remove_channel(c).unwrap();
        }
        lat.add_channel(
            Channel::new("stiffness", "kPa", kpa, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::None,
        )
        .unwrap();
    };
    let frames = 60;
    with(&mut lat, 3.0);
    let mut soft = simulate(&lat, Some(rig.clone()), Some(0), &SimSettings::default()).unwrap();
    let soft_rms = rms_deviation(&mut soft, frames);
    with(&mut lat, 300.0);
    let mut stiff = simulate(&lat, Some(rig.clone()), Some(0), &SimSettings::default()).unwrap();
    let stiff_rms = rms_deviation(&mut stiff, frames);
    eprintln!(
        "CesiumMan at N = 40: {} elements; RMS deviation soft {soft_rms:.5}, stiff {stiff_rms:.5}",
        soft.body.element_count()
    );
    assert!(
        soft_rms > 2.0 * stiff_rms,
        "soft {soft_rms} vs stiff {stiff_rms}"
    );
    assert!(stiff_rms > 0.0);

    // attach = 1 everywhere: the skinning exactly
    lat.add_channel(
        Channel::new("attach", "", 1.0, 0.0, 1.0, Scale::Linear).unwrap(),
        MapSource::None,
    )
    .unwrap();
    let mut held = simulate(
        &lat,
        Some(rig),
        Some(0),
        &SimSettings {
            attach: Some("attach".into()),
            ..SimSettings::default()
        },
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..30 {
        held.advance(1.0 / 60.0, 1);
        let (p, k) = (held.skin_positions(), held.skin_kinematic());
        worst = p
            .iter()
            .zip(&k)
            .map(|(a, b)| (*a - *b).length())
            .fold(worst, f64::max);
    }
    assert!(worst <= 1e-5 * diag, "attach 1 deviates {worst}");
    // and the walk moves the skin
    let k0 = held.drive.skin_targets(0.0);
    let k1 = held.drive.skin_targets(0.5);
    assert!(k0
        .iter()
        .zip(&k1)
        .any(|(a, b)| (*a - *b).length() > 0.01 * diag));
}

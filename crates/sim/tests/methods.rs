//! The matrix-free solver (the default) moves as the assembled one did at its converged
//! tolerance: on a cantilever and on 1 s of CesiumMan's walk at N = 48, soft and stiff,
//! the default run's skin stays within a trajectory error of 0.05 of the motion of the
//! assembled method's run at a relative residual of 1e-6. Bit-for-bit repeatability of the
//! default solver is checked here too.

mod common;

use marrow_lattice::{Channel, Geometry, Lattice, MapSource, Scale, Settings};
use marrow_sim::{fidelity, simulate, Method, Pin, Recording, Rig, SimSettings};

/// The assembled method at 1e-6: "today's converged motion".
fn converged() -> SimSettings {
    SimSettings {
        method: Method::Assembled,
        tolerance: 1e-6,
        ..SimSettings::default()
    }
}

fn record(
    lat: &Lattice,
    rig: Option<Rig>,
    s: &SimSettings,
    frames: usize,
    substeps: usize,
) -> Recording {
    let clip = rig
        .as_ref()
        .and_then(|r| (!r.clips.is_empty()).then_some(0));
    let mut sim = simulate(lat, rig, clip, s).unwrap();
    sim.record(frames, 1.0 / 60.0, substeps, |_| true).unwrap()
}

fn check(name: &str, reference: &Recording, run: &Recording) {
    let c = fidelity::compare(reference, run).unwrap();
    eprintln!(
        "{name}: trajectory error {:.4}, amplitude ratio {:.4}, correlation {:.4}; iterations {} against {}",
        c.whole.trajectory_error,
        c.whole.amplitude_ratio,
        c.whole.correlation,
        run.iterations,
        reference.iterations
    );
    assert!(
        c.whole.trajectory_error <= 0.05,
        "{name}: trajectory error {} over 0.05",
        c.whole.trajectory_error
    );
    assert!(
        (c.whole.amplitude_ratio - 1.0).abs() <= 0.05,
        "{name}: {c:?}"
    );
}

/// The 1 x 0.1 x 0.1 m steel-soft bar of the physics tests (N = 80, E = 1e8 Pa), pinned at
/// x = 0 and dropped under gravity: 1 s at 240 steps a second.
#[test]
fn the_cantilever_moves_as_the_converged_assembled_solve() {
    let mut lat = common::bar_lattice();
    lat.add_channel(
        Channel::new("stiffness", "Pa", 1e8, 1e7, 1e9, Scale::Log).unwrap(),
        MapSource::None,
    )
    .unwrap();
    let pins = vec![Pin {
        axis: 0,
        below: true,
        fraction: 0.03,
    }];
    let reference = record(
        &lat,
        None,
        &SimSettings {
            pins: pins.clone(),
            ..converged()
        },
        60,
        4,
    );
    let s = SimSettings {
        pins,
        ..SimSettings::default()
    };
    let run = record(&lat, None, &s, 60, 4);
    check("cantilever", &reference, &run);
    // the same input twice: the same output, bit for bit
    let again = record(&lat, None, &s, 60, 4);
    assert_eq!(run.positions, again.positions);
}

#[test]
fn cesium_mans_walk_moves_as_the_converged_assembled_solve_soft_and_stiff() {
    let Some(dir) = marrow_testing::reference_meshes() else {
        eprintln!("MARROW_REFERENCE_MESHES not set: skipped");
        return;
    };
    let (mesh, _, rig) = marrow_io::load_gltf_rig(&dir.join("CesiumMan.glb")).unwrap();
    for kpa in [10.0, 300.0] {
        let settings = Settings {
            resolution: 48,
            ..Settings::default()
        };
        let mut lat = Lattice::new(Geometry::build(mesh.clone(), settings).unwrap());
        lat.add_channel(
            Channel::new("stiffness", "kPa", kpa, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::None,
        )
        .unwrap();
        let reference = record(&lat, Some(rig.clone()), &converged(), 61, 1);
        let run = record(&lat, Some(rig.clone()), &SimSettings::default(), 61, 1);
        check(&format!("CesiumMan N = 48 at {kpa} kPa"), &reference, &run);
    }
}

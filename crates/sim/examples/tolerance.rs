//! The curve the default tolerance was chosen from: `MARROW_REFERENCE_MESHES=../shared/meshes
//! cargo run --release -p marrow-sim --example tolerance`. For the cantilever of the
//! physics tests (2 s, 240 steps a second) and 2 s of CesiumMan's walk at N = 48 (10 and
//! 300 kPa) and N = 96 (10 kPa), each tolerance of the matrix-free solver against the
//! assembled method at 1e-6: the trajectory error (RMS distance between the skins over the
//! reference's RMS secondary motion), solver iterations and seconds of the run.

use marrow_lattice::{shapes, Channel, Geometry, Lattice, MapSource, Scale, Settings};
use marrow_sim::{fidelity, simulate, Method, Pin, Recording, Rig, SimSettings};

/// Output frames recorded (2 s at 60 a second).
const FRAMES: usize = 121;

fn record(lat: &Lattice, rig: Option<Rig>, s: &SimSettings, substeps: usize) -> (Recording, f64) {
    let clip = rig
        .as_ref()
        .and_then(|r| (!r.clips.is_empty()).then_some(0));
    let mut sim = simulate(lat, rig, clip, s).unwrap();
    let t = std::time::Instant::now();
    let r = sim.record(FRAMES, 1.0 / 60.0, substeps, |_| true).unwrap();
    (r, t.elapsed().as_secs_f64())
}

fn curve(name: &str, lat: &Lattice, rig: Option<Rig>, base: &SimSettings, substeps: usize) {
    let reference = SimSettings {
        method: Method::Assembled,
        tolerance: 1e-6,
        ..base.clone()
    };
    let (r, secs) = record(lat, rig.clone(), &reference, substeps);
    println!(
        "{name}: assembled 1e-6: {} iterations, {secs:.2} s",
        r.iterations
    );
    for tol in [1e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3] {
        let s = SimSettings {
            tolerance: tol,
            ..base.clone()
        };
        let (run, secs) = record(lat, rig.clone(), &s, substeps);
        let c = fidelity::compare(&r, &run).unwrap();
        println!(
            "{name}: matrix-free {tol:e}: trajectory error {:.4} (first second {:.4}), amplitude ratio {:.4}, {} iterations, {secs:.2} s",
            c.whole.trajectory_error, c.first_second.trajectory_error, c.whole.amplitude_ratio, run.iterations
        );
    }
}

fn main() {
    let mut mesh = shapes::cuboid([0.0; 3], [1.0, 0.1, 0.1]);
    mesh.texcoords = Some(mesh.positions.iter().map(|p| [p[0], 0.5]).collect());
    let mut bar = Lattice::bake(
        mesh,
        Settings {
            resolution: 80,
            ..Settings::default()
        },
    )
    .unwrap();
    bar.set_d_max(Some(1000)).unwrap();
    bar.add_channel(
        Channel::new("stiffness", "Pa", 1e8, 1e7, 1e9, Scale::Log).unwrap(),
        MapSource::None,
    )
    .unwrap();
    let pinned = SimSettings {
        pins: vec![Pin {
            axis: 0,
            below: true,
            fraction: 0.03,
        }],
        ..SimSettings::default()
    };
    curve("cantilever", &bar, None, &pinned, 4);
    let Some(dir) = marrow_testing::reference_meshes() else {
        return;
    };
    let (mesh, _, rig) = marrow_io::load_gltf_rig(&dir.join("CesiumMan.glb")).unwrap();
    for (n, kpa) in [(48, 10.0), (48, 300.0), (96, 10.0)] {
        let geo = Geometry::build(
            mesh.clone(),
            Settings {
                resolution: n,
                ..Settings::default()
            },
        )
        .unwrap();
        let mut lat = Lattice::new(geo);
        lat.add_channel(
            Channel::new("stiffness", "kPa", kpa, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::None,
        )
        .unwrap();
        curve(
            &format!("CesiumMan N = {n}, {kpa} kPa"),
            &lat,
            Some(rig.clone()),
            &SimSettings::default(),
            1,
        );
    }
}

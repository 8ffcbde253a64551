//! Physics that a wrong or under-converged solver fails: a cantilever against
//! Euler-Bernoulli beam theory and its scaling laws, a painted gradient, a patch test of
//! Poisson's ratio, and a stiff core in soft flesh kept bounded.

use glam::DVec3;
use marrow_lattice::{shapes, Channel, Lattice, MapImage, MapSource, Scale, Settings, Wrap};
use marrow_sim::{simulate, Density, Pin, SimSettings, Simulation};

const RHO: f64 = 1000.0;
const G: f64 = 9.81;
const A: f64 = 0.1; // cross-section side, m
const E: f64 = 1e8; // Pa

/// The 1 x 0.1 x 0.1 m bar along x, 8 sites across (N = 80), texture u along its length.
fn bar_lattice() -> Lattice {
    let mut mesh = shapes::cuboid([0.0; 3], [1.0, A, A]);
    mesh.texcoords = Some(mesh.positions.iter().map(|p| [p[0], 0.5]).collect());
    let mut lat = Lattice::bake(
        mesh,
        Settings {
            resolution: 80,
            ..Settings::default()
        },
    )
    .unwrap();
    // paint reaches through the whole section (the bar is 4 sites deep)
    lat.set_d_max(Some(1000)).unwrap();
    lat
}

/// Young's modulus E uniform, or graded along the bar from `e_root` to `e_tip` by a map.
fn bar(e_root: f64, e_tip: f64) -> Simulation {
    let mut lat = bar_lattice();
    let ch = Channel::new("stiffness", "Pa", e_root, e_root.min(e_tip), e_root.max(e_tip) * 1.0000001, Scale::Log).unwrap();
    let source = if e_root == e_tip {
        MapSource::None
    } else {
        // t runs 0 to 1 along u: the log channel goes from e_root to e_tip
        let w = 64;
        let mut img = MapImage::new(w, 1, (0..w).map(|i| (i as f32 + 0.5) / w as f32).collect()).unwrap();
        img.wrap = [Wrap::Clamp; 2];
        MapSource::Image(img)
    };
    lat.add_channel(ch, source).unwrap();
    let settings = SimSettings {
        youngs: "stiffness".into(),
        pins: vec![Pin { axis: 0, below: true, fraction: 0.03 }],
        poisson: 0.45,
        ..SimSettings::default()
    };
    simulate(&lat, None, None, &settings).unwrap()
}

struct Run {
    mean: f64,
    frequency: f64,
    /// Peak-to-peak amplitude over the first and the last cycle.
    first_swing: f64,
    last_swing: f64,
}

/// 2 s at 240 steps a second; the tip's mean vertical displacement over the skin vertices
/// at x = 1.
fn run(mut sim: Simulation) -> Run {
    let rest = sim.skin_kinematic();
    let tip: Vec<usize> = (0..rest.len()).filter(|&v| rest[v].x > 0.999).collect();
    assert!(!tip.is_empty());
    let mut ys = Vec::new();
    let mut its = 0;
    for _ in 0..480 {
        its += sim.advance(1.0 / 240.0, 1).iterations;
        let p = sim.skin_positions();
        ys.push(tip.iter().map(|&v| p[v].y - rest[v].y).sum::<f64>() / tip.len() as f64);
    }
    eprintln!("mean CG iterations {} ({} levels)", its as f64 / 480.0, sim.levels);
    let mean = ys.iter().sum::<f64>() / ys.len() as f64;
    // upward zero crossings of y - mean, interpolated
    let mut crossings = Vec::new();
    for k in 1..ys.len() {
        let (a, b) = (ys[k - 1] - mean, ys[k] - mean);
        if a < 0.0 && b >= 0.0 {
            crossings.push((k as f64 - 1.0 + a / (a - b)) / 240.0);
        }
    }
    assert!(crossings.len() >= 3, "no oscillation: {crossings:?}");
    let periods = (crossings.len() - 1) as f64;
    let frequency = periods / (crossings[crossings.len() - 1] - crossings[0]);
    let cycle = (240.0 / frequency).ceil() as usize;
    let swing = |s: &[f64]| {
        s.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - s.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    Run {
        mean: -mean,
        frequency,
        first_swing: swing(&ys[..cycle]),
        last_swing: swing(&ys[ys.len() - cycle..]),
    }
}

fn euler_bernoulli(e: f64) -> (f64, f64) {
    let l: f64 = 1.0 - 0.025; // free length: the nodes at x <= 0.03 are held (x = 0.025 the last)
    let deflection = 1.5 * RHO * G * l.powi(4) / (e * A * A);
    let frequency = 1.8751f64.powi(2) / (2.0 * std::f64::consts::PI)
        * (e * A * A / (12.0 * RHO * l.powi(4))).sqrt();
    (deflection, frequency)
}

#[test]
fn cantilever_matches_beam_theory_and_its_scaling_laws() {
    let soft = run(bar(E, E));
    let (d, f) = euler_bernoulli(E);
    eprintln!(
        "E: deflection {:.5} m (beam theory {d:.5}), frequency {:.3} Hz ({f:.3}), swing {:.5} -> {:.5}",
        soft.mean, soft.frequency, soft.first_swing, soft.last_swing
    );
    assert!((soft.mean / d - 1.0).abs() < 0.35, "deflection {} vs {d}", soft.mean);
    assert!((soft.frequency / f - 1.0).abs() < 0.35, "frequency {} vs {f}", soft.frequency);
    assert!(soft.last_swing > 0.5 * soft.first_swing, "numerical damping: {} -> {}", soft.first_swing, soft.last_swing);

    let stiff = run(bar(4.0 * E, 4.0 * E));
    eprintln!(
        "4E: deflection {:.5} m, frequency {:.3} Hz, swing {:.5} -> {:.5}",
        stiff.mean, stiff.frequency, stiff.first_swing, stiff.last_swing
    );
    assert!((stiff.mean / soft.mean - 0.25).abs() < 0.25 * 0.15, "deflection ratio {}", stiff.mean / soft.mean);
    assert!((stiff.frequency / soft.frequency - 2.0).abs() < 0.2, "frequency ratio {}", stiff.frequency / soft.frequency);
    assert!(stiff.last_swing > 0.5 * stiff.first_swing);

    // soft root, stiff tip, painted through the texture map
    let graded = run(bar(E, 4.0 * E));
    eprintln!("graded: deflection {:.5} m, frequency {:.3} Hz", graded.mean, graded.frequency);
    assert!(graded.mean < soft.mean && graded.mean > stiff.mean, "graded {} between {} and {}", graded.mean, stiff.mean, soft.mean);
}

//! Physics that a wrong or under-converged solver fails: a cantilever against
//! Euler-Bernoulli beam theory and its scaling laws, a painted gradient, a patch test of
//! Poisson's ratio, and a stiff core in soft flesh kept bounded.

mod common;

use glam::DVec3;
use marrow_lattice::{shapes, Channel, Lattice, MapImage, MapSource, Scale, Settings, Wrap};
use marrow_sim::{simulate, Coarse, Pin, SimSettings, Simulation};

const RHO: f64 = 1000.0;
const G: f64 = 9.81;
const A: f64 = 0.1; // cross-section side, m
const E: f64 = 1e8; // Pa

/// Young's modulus E uniform, or graded along the bar from `e_root` to `e_tip` by a map.
fn bar(e_root: f64, e_tip: f64) -> Simulation {
    bar_at(e_root, e_tip, None, Coarse::Sites)
}

/// [`bar`] simulated at `resolution` elements along the longest axis (None: the painted 80).
fn bar_at(e_root: f64, e_tip: f64, resolution: Option<u32>, coarse: Coarse) -> Simulation {
    let mut lat = common::bar_lattice();
    let ch = Channel::new(
        "stiffness",
        "Pa",
        e_root,
        e_root.min(e_tip),
        e_root.max(e_tip) * 1.0000001,
        Scale::Log,
    )
    .unwrap();
    let source = if e_root == e_tip {
        MapSource::None
    } else {
        // t runs 0 to 1 along u: the log channel goes from e_root to e_tip
        let w = 64;
        let mut img =
            MapImage::new(w, 1, (0..w).map(|i| (i as f32 + 0.5) / w as f32).collect()).unwrap();
        img.wrap = [Wrap::Clamp; 2];
        MapSource::Image(img)
    };
    lat.add_channel(ch, source).unwrap();
    let settings = SimSettings {
        youngs: "stiffness".into(),
        pins: vec![Pin {
            axis: 0,
            below: true,
            fraction: 0.03,
        }],
        poisson: 0.45,
        resolution,
        coarse,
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
    eprintln!(
        "mean CG iterations {} ({} levels)",
        its as f64 / 480.0,
        sim.levels
    );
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
    assert!(
        (soft.mean / d - 1.0).abs() < 0.35,
        "deflection {} vs {d}",
        soft.mean
    );
    assert!(
        (soft.frequency / f - 1.0).abs() < 0.35,
        "frequency {} vs {f}",
        soft.frequency
    );
    assert!(
        soft.last_swing > 0.5 * soft.first_swing,
        "numerical damping: {} -> {}",
        soft.first_swing,
        soft.last_swing
    );

    let stiff = run(bar(4.0 * E, 4.0 * E));
    eprintln!(
        "4E: deflection {:.5} m, frequency {:.3} Hz, swing {:.5} -> {:.5}",
        stiff.mean, stiff.frequency, stiff.first_swing, stiff.last_swing
    );
    assert!(
        (stiff.mean / soft.mean - 0.25).abs() < 0.25 * 0.15,
        "deflection ratio {}",
        stiff.mean / soft.mean
    );
    assert!(
        (stiff.frequency / soft.frequency - 2.0).abs() < 0.2,
        "frequency ratio {}",
        stiff.frequency / soft.frequency
    );
    assert!(stiff.last_swing > 0.5 * stiff.first_swing);

    // the bar 8 sites thick simulated at 4 elements across (40 along it), each element
    // carrying its sites (-5.6% in deflection, +2.2% in frequency when this was written);
    // the mean's rule, which makes every element a full cube of its
    // sites' mean, was 58% too stiff here (deflection) and 51% too high in frequency
    for (coarse, name) in [(Coarse::Sites, "sites"), (Coarse::Mean, "mean")] {
        let c = run(bar_at(E, E, Some(40), coarse));
        eprintln!(
            "4 elements across, {name}: deflection {:.5} m ({:+.1}% of the fine bar's), frequency {:.3} Hz ({:+.1}%)",
            c.mean,
            100.0 * (c.mean / soft.mean - 1.0),
            c.frequency,
            100.0 * (c.frequency / soft.frequency - 1.0)
        );
        if coarse == Coarse::Sites {
            assert!(
                (c.mean / soft.mean - 1.0).abs() < 0.2,
                "deflection {} against {}",
                c.mean,
                soft.mean
            );
            assert!(
                (c.frequency / soft.frequency - 1.0).abs() < 0.2,
                "frequency {} against {}",
                c.frequency,
                soft.frequency
            );
        }
    }

    // soft root, stiff tip, painted through the texture map
    let graded = run(bar(E, 4.0 * E));
    eprintln!(
        "graded: deflection {:.5} m, frequency {:.3} Hz",
        graded.mean, graded.frequency
    );
    assert!(
        graded.mean < soft.mean && graded.mean > stiff.mean,
        "graded {} between {} and {}",
        graded.mean,
        stiff.mean,
        soft.mean
    );
}

/// A free cube pulled at its two x faces: the middle contracts sideways by nu times the
/// axial strain.
fn patch(nu: f64) -> f64 {
    let side = 0.1;
    let mut lat = Lattice::bake(
        shapes::cuboid([0.0; 3], [side; 3]),
        Settings {
            resolution: 10,
            ..Settings::default()
        },
    )
    .unwrap();
    lat.add_channel(
        Channel::new("stiffness", "kPa", 100.0, 1.0, 1000.0, Scale::Log).unwrap(),
        MapSource::None,
    )
    .unwrap();
    let settings = SimSettings {
        poisson: nu,
        gravity: [0.0; 3],
        // overdamped (the lowest mode of the cube is about 50 Hz): it settles into the
        // static stretch
        damping: 0.01,
        ..SimSettings::default()
    };
    let mut sim = simulate(&lat, None, None, &settings).unwrap();
    // 1 kPa on each end face, split over its nodes by their share of the face
    let rest = sim.body.rest.clone();
    let h = sim.body.h;
    let (lo, hi) = rest
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        });
    let (ylo, yhi) = rest
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.y), b.max(p.y))
        });
    let (zlo, zhi) = rest
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.z), b.max(p.z))
        });
    let edge = |v: f64, l: f64, u: f64| {
        if (v - l).abs() < 1e-9 || (v - u).abs() < 1e-9 {
            0.5
        } else {
            1.0
        }
    };
    let forces: Vec<DVec3> = rest
        .iter()
        .map(|p| {
            let share = edge(p.y, ylo, yhi) * edge(p.z, zlo, zhi) * h * h * 1e3;
            if (p.x - lo).abs() < 1e-9 {
                DVec3::new(-share, 0.0, 0.0)
            } else if (p.x - hi).abs() < 1e-9 {
                DVec3::new(share, 0.0, 0.0)
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    sim.set_external_forces(forces);
    for _ in 0..60 {
        sim.advance(0.01, 1);
    }
    let x = sim.positions();
    let mean = |f: &dyn Fn(&DVec3) -> bool, c: usize| {
        let v: Vec<f64> = (0..x.len())
            .filter(|&i| f(&rest[i]))
            .map(|i| x[i][c] - rest[i][c])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
    let (x1, x3) = (lo + 0.2 * (hi - lo), lo + 0.8 * (hi - lo));
    let axial = (mean(&|p| near(p.x, x3), 0) - mean(&|p| near(p.x, x1), 0)) / (x3 - x1);
    let mid = 0.5 * (lo + hi);
    let lateral = (mean(&|p| near(p.x, mid) && near(p.y, yhi), 1)
        - mean(&|p| near(p.x, mid) && near(p.y, ylo), 1))
        / (yhi - ylo);
    // 1 kPa on 100 kPa: a strain of about 1%
    assert!((axial - 0.01).abs() < 0.002, "axial strain {axial}");
    -lateral / axial
}

#[test]
fn patch_test_contracts_by_poissons_ratio() {
    for nu in [0.3, 0.45, 0.49] {
        let measured = patch(nu);
        eprintln!("nu {nu}: lateral / axial strain {measured:.4}");
        assert!(
            (measured / nu - 1.0).abs() < 0.1,
            "nu {nu}: measured {measured}"
        );
    }
}

#[test]
fn a_stiff_core_in_soft_flesh_stays_bounded() {
    // soft flesh 3 sites deep (the paint), a core 100,000 times stiffer (the default beyond)
    let mut lat = Lattice::bake(
        shapes::ellipsoid([0.0; 3], [0.3, 0.1, 0.1], 24, 12),
        Settings {
            resolution: 24,
            ..Settings::default()
        },
    )
    .unwrap();
    lat.set_d_max(Some(3)).unwrap();
    lat.add_channel(
        Channel::new("stiffness", "kPa", 1e5, 1.0, 1e5, Scale::Log).unwrap(),
        MapSource::Image(MapImage::filled(16, 16, 0.0)),
    )
    .unwrap();
    let settings = SimSettings {
        pins: vec![Pin {
            axis: 0,
            below: true,
            fraction: 0.1,
        }],
        ..SimSettings::default()
    };
    let mut sim = simulate(&lat, None, None, &settings).unwrap();
    let e = &sim.body.materials;
    let (lo, hi) = e.iter().fold((f64::INFINITY, 0.0f64), |(a, b), m| {
        (a.min(m.youngs), b.max(m.youngs))
    });
    assert!(hi / lo > 9e4, "contrast {}", hi / lo);
    let total = |s: &Simulation| {
        let (k, el, g) = s.energy();
        k + el + g
    };
    let e0 = total(&sim);
    let g0 = sim.energy().2;
    let mut exchanged: f64 = 0.0;
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..600 {
        sim.advance(1.0 / 60.0, 1);
        let p = sim.skin_positions();
        assert!(p.iter().all(|v| v.is_finite()));
        let e = total(&sim);
        exchanged = exchanged.max(g0 - sim.energy().2);
        worst = worst.max(e - e0);
    }
    // held at one end and pulled by gravity, the body can only lose energy (the scheme's
    // damping of the stiff core); the scale is the potential energy it turned into motion
    let scale = exchanged.max(1e-12);
    assert!(exchanged > 0.0);
    eprintln!("energy drop {scale:.3e} J, largest rise above the start {worst:.3e} J");
    assert!(
        worst < 0.01 * scale,
        "energy grew by {worst} (scale {scale})"
    );
}

/// The bar with a stiff skin of paint (2 sites deep, `E`) over a core a hundred times softer
/// (the channel's default beyond the paint), at `resolution` (None: the painted 80).
fn shell_bar(resolution: Option<u32>, coarse: Coarse) -> Simulation {
    let mut lat = common::bar_lattice();
    lat.set_d_max(Some(2)).unwrap();
    lat.add_channel(
        Channel::new("stiffness", "Pa", E / 100.0, E / 100.0, E, Scale::Log).unwrap(),
        MapSource::Image(MapImage::filled(16, 16, 1.0)),
    )
    .unwrap();
    let settings = SimSettings {
        pins: vec![Pin {
            axis: 0,
            below: true,
            fraction: 0.03,
        }],
        resolution,
        coarse,
        ..SimSettings::default()
    };
    simulate(&lat, None, None, &settings).unwrap()
}

#[test]
fn a_thin_stiff_shell_over_a_soft_core_keeps_its_stiffness_on_coarse_elements() {
    let fine = run(shell_bar(None, Coarse::Sites));
    let sites = run(shell_bar(Some(40), Coarse::Sites));
    let mean = run(shell_bar(Some(40), Coarse::Mean));
    let off = |r: &Run| r.mean / fine.mean - 1.0;
    eprintln!(
        "shell: fine deflection {:.5} m, {:.3} Hz; 4 elements across, sites {:.5} m ({:+.1}%), {:.3} Hz; mean {:.5} m ({:+.1}%), {:.3} Hz",
        fine.mean,
        fine.frequency,
        sites.mean,
        100.0 * off(&sites),
        sites.frequency,
        mean.mean,
        100.0 * off(&mean),
        mean.frequency
    );
    // each coarse element of the skin holds a stiff site and a soft one across: their
    // energies summed keep the shell's bending stiffness; the mean (geometric, in ln) is
    // ten times softer than the shell
    assert!(
        off(&sites).abs() < 0.2,
        "sites: {} against {}",
        sites.mean,
        fine.mean
    );
    assert!(
        off(&mean).abs() > 0.4,
        "the mean was expected to be far off: {}",
        mean.mean
    );
}

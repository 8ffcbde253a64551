use glam::DVec3;
use marrow_lattice::{shapes, Channel, Lattice, MapSource, Scale, Settings};
use marrow_sim::{simulate, SimSettings};
fn main() {
    let mut lat = Lattice::bake(
        shapes::cuboid([0.0; 3], [0.1; 3]),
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
    let mut sim = simulate(
        &lat,
        None,
        None,
        &SimSettings {
            gravity: [0.0; 3],
            ..SimSettings::default()
        },
    )
    .unwrap();
    let rest = sim.body.rest.clone();
    let lo = rest.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let hi = rest.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
    eprintln!("lo {lo} hi {hi} nodes {}", rest.len());
    let f: Vec<DVec3> = rest
        .iter()
        .map(|p| {
            if (p.x - lo).abs() < 1e-9 {
                DVec3::new(-1e-3, 0.0, 0.0)
            } else if (p.x - hi).abs() < 1e-9 {
                DVec3::new(1e-3, 0.0, 0.0)
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    sim.set_external_forces(f);
    for k in 0..8 {
        let st = sim.advance(1.0, 1);
        let x = sim.positions();
        let m = |t: f64| {
            let v: Vec<f64> = (0..x.len())
                .filter(|&i| (rest[i].x - t).abs() < 1e-9)
                .map(|i| x[i].x - rest[i].x)
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        eprintln!(
            "step {k} its {} res {:.1e}: lo {:.3e} hi {:.3e}",
            st.iterations,
            st.residual,
            m(lo),
            m(hi)
        );
    }
}

use marrow_lattice::{shapes, Channel, Lattice, MapImage, MapSource, Scale, Settings};
use marrow_sim::{simulate, Pin, SimSettings};
fn main() {
    let ratio: f64 = std::env::args().nth(1).map_or(1e5, |s| s.parse().unwrap());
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
        Channel::new("stiffness", "kPa", ratio, 1.0, ratio, Scale::Log).unwrap(),
        MapSource::Image(MapImage::filled(16, 16, 0.0)),
    )
    .unwrap();
    let s = SimSettings {
        pins: vec![Pin {
            axis: 0,
            below: true,
            fraction: 0.1,
        }],
        ..SimSettings::default()
    };
    let mut sim = simulate(&lat, None, None, &s).unwrap();
    for k in 0..600 {
        let st = sim.advance(1.0 / 60.0, 1);
        let (ke, el, g) = sim.energy();
        let vmax = sim
            .velocities()
            .iter()
            .map(|v| v.length())
            .fold(0.0, f64::max);
        if k % 50 == 0 || !ke.is_finite() || ke > 1.0 {
            eprintln!(
                "step {k}: its {} res {:.2e} ke {ke:.3e} el {el:.3e} g {g:.3e} vmax {vmax:.3e}",
                st.iterations, st.residual
            );
        }
        if !ke.is_finite() || ke > 1e3 {
            break;
        }
    }
}

use marrow_lattice::{shapes, Channel, Lattice, MapSource, Scale, Settings};
use marrow_sim::{simulate, Pin, SimSettings};
fn main() {
    let e: f64 = std::env::args().nth(1).map_or(1e8, |s| s.parse().unwrap());
    let mesh = shapes::cuboid([0.0; 3], [1.0, 0.1, 0.1]);
    let mut lat = Lattice::bake(mesh, Settings { resolution: 80, ..Settings::default() }).unwrap();
    lat.add_channel(Channel::new("stiffness", "Pa", e, e, e * 2.0, Scale::Log).unwrap(), MapSource::None).unwrap();
    let s = SimSettings { pins: vec![Pin { axis: 0, below: true, fraction: 0.03 }], ..SimSettings::default() };
    let t = std::time::Instant::now();
    let mut sim = simulate(&lat, None, None, &s).unwrap();
    eprintln!("build {:?}: {} elements {} nodes", t.elapsed(), sim.body.element_count(), sim.body.node_count());
    for k in 0..20 {
        let t = std::time::Instant::now();
        let st = sim.advance(1.0 / 240.0, 1);
        let tip = sim.positions().iter().zip(&sim.body.rest).filter(|(_, r)| r.x > 0.999).map(|(p, r)| p.y - r.y).sum::<f64>();
        eprintln!("step {k}: {:?} its {} res {:.2e} levels {} tip {tip:.3e}", t.elapsed(), st.iterations, st.residual, sim.levels);
    }
}

//! What the benchmarks share.

use marrow_lattice::{Channel, Lattice, MapImage, MapSource, Mesh, Scale, Settings};

/// `mesh` baked at resolution `n` with a stiffness channel (1 to 1000 kPa, log) whose map
/// is 1024 x 1024 texels of `t`, ready for brush strokes.
pub fn stiffness_lattice(mesh: Mesh, n: u32, t: f32) -> Lattice {
    let mut lat = Lattice::bake(
        mesh,
        Settings {
            resolution: n,
            ..Default::default()
        },
    )
    .unwrap();
    // as the app does when it loads or rebakes (`document::for_painting`)
    lat.geometry.prepare_updates();
    lat.add_channel(
        Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
        MapSource::Image(MapImage::filled(1024, 1024, t)),
    )
    .unwrap();
    lat
}

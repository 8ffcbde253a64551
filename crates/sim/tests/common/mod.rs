//! Shapes the sim crate's test files share.

use marrow_lattice::{shapes, Lattice, Settings};

/// The 1 x 0.1 x 0.1 m bar along x, 8 sites across (N = 80), texture u along its length,
/// paint reaching through the whole section (the bar is 4 sites deep); no channel yet.
pub fn bar_lattice() -> Lattice {
    let mut mesh = shapes::cuboid([0.0; 3], [1.0, 0.1, 0.1]);
    mesh.texcoords = Some(mesh.positions.iter().map(|p| [p[0], 0.5]).collect());
    let mut lat = Lattice::bake(
        mesh,
        Settings {
            resolution: 80,
            ..Settings::default()
        },
    )
    .unwrap();
    lat.set_d_max(Some(1000)).unwrap();
    lat
}

//! # marrow-lattice
//!
//! The pure-Rust core of Marrow: the regular lattice enclosed by a skin mesh and the
//! material values painted on the skin carried into it, exactly as `SPEC.md` defines.
//!
//! - [`Mesh`] / [`Skin`]: the skin, independent of any file format (`mesh.rs`).
//! - [`Grid`]: SPEC 1, where the lattice lies (`grid.rs`).
//! - SPEC 2, occupancy by the generalized winding number, exact on the grid (`occupancy.rs`).
//! - SPEC 3, surface distance (`distance.rs`); SPEC 4, normals, SPEC 5, registration
//!   through a BVH (`bvh.rs`), and SPEC 6's propagation weights, all in [`Geometry`]
//!   (`lattice.rs`).
//! - [`Lattice`]: channels ([`Channel`], SPEC 7) painted from maps ([`MapSource`]),
//!   propagated in full or incrementally after a brush stroke ([`Lattice::update`])
//!   (`propagate.rs`).
//!
//! The crate depends on no GPU, window, UI or file-format crate (a test checks it).

pub mod atlas;
mod budget;
mod bvh;
mod channel;
mod distance;
mod error;
mod grid;
mod lattice;
mod layers;
mod maps;
mod mesh;
mod occupancy;
mod propagate;
pub mod shapes;
#[cfg(test)]
mod test_random;
mod weights;

pub use atlas::Atlas;
pub use budget::{estimate_bytes, BYTES_PER_CELL, BYTES_PER_SITE, DEFAULT_MEMORY_BUDGET};
pub use bvh::{closest_on_triangle, Bvh, RayHit, SurfaceHit};
pub use channel::{Channel, Scale, RESERVED_NAMES};
pub use distance::surface_distance;
pub use error::{LatticeError, Result};
pub use grid::{suggested_resolution, Grid, AXES, CEIL_EPS};
pub use lattice::{
    blend, depth_weight, BakeStats, Geometry, NormalMode, Registration, Settings, SiteFields,
    BUILD_STEPS, EMPTY,
};
pub use maps::{
    raster_box, raster_triangle, raster_triangle_margin, Dirty, Footprint, MapImage, MapSource,
    Wrap,
};
pub use mesh::{Mesh, Skin};
pub use occupancy::{occupancy, winding_number_direct, OccupancyStats};
pub use propagate::{ChannelLayer, Lattice, UpdateReport};

/// The largest resolution accepted (cells along the longest axis).
pub const MAX_RESOLUTION: u32 = 4096;

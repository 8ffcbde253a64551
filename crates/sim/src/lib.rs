//! # marrow-sim
//!
//! Marrow's lattice solver: what the painted stiffness does. Voxel finite elements (McAdams
//! et al. 2011): every occupied site of the simulation lattice is a hexahedral element, the
//! voxel around its centre, with nodes at the voxel corners shared between neighbours.
//!
//! - [`SimSettings`] (`settings.rs`): material, units, gravity, accuracy, pins and shake.
//! - [`Body`] (`body.rs`): elements, nodes, the material of each element read from the
//!   lattice's channels (Young's modulus from a pressure channel, density, attach), the skin
//!   embedded in the elements, and the live update after a brush dab
//!   ([`Body::update_from_ranks`]).
//! - [`hex`]: the element (trilinear, corotated linear elasticity, selective reduced
//!   integration against volume locking).
//! - [`coarse`]: elements several painted sites wide that carry their sites' stiffness,
//!   mass and attach (the window's preview); `hold.rs`: what the bones hold; `embed.rs`:
//!   the skin in the elements.
//! - [`fidelity`]: how far one run of the skin's motion is from another (`marrow compare`).
//! - [`Simulation`] (`solver.rs`): BDF2 time steps, each a linear solve by preconditioned
//!   conjugate gradients (`cg.rs`): by default matrix-free (`matrix_free/`: element
//!   products on the shared unit-cube matrix, SIMD chosen at run time, coarse levels kept
//!   across steps and turned by the rotations), or on the assembled matrix (`mg.rs`,
//!   [`Method::Assembled`], kept to measure against).
//! - [`Rig`] (`rig.rs`) and [`Drive`] (`drive.rs`): skeletons, clips, skinning; what the
//!   attached nodes follow.
//!
//! The crate depends on no GPU, window, UI or file-format crate (a test checks it).

mod attach;
mod body;
mod cg;
pub mod coarse;
mod drive;
mod embed;
mod error;
pub mod fidelity;
pub mod hex;
mod hold;
mod matrix_free;
mod mg;
pub mod rig;
mod settings;
mod solver;

pub use attach::{attach_at, attach_map_from_skeleton, ATTACH_FAR, ATTACH_NEAR};
pub use body::{Body, Material, NONE};
pub use drive::Drive;
pub use error::{Result, SimError};
pub use hold::LEAF_HOLD;
pub use rig::{Clip, Interpolation, Joint, Local, Pose, Property, Rig, RigNode, Track, VertexSkin};
pub use settings::{pressure_factor, Coarse, Density, Method, Pin, Shake, SimSettings};
pub use solver::{Phases, Recording, Simulation, StepStats};

/// Builds a body and a simulation of it in one call: driven by `rig`'s clip where the mesh
/// has a skeleton, by the settings' pins otherwise.
pub fn simulate(
    lattice: &marrow_lattice::Lattice,
    rig: Option<Rig>,
    clip: Option<usize>,
    settings: &SimSettings,
) -> Result<Simulation> {
    let body = Body::build(lattice, rig.as_ref(), settings)?;
    let drive = match rig {
        Some(r) if r.has_skeleton() || r.is_animated() => Drive::rig(r, clip),
        _ => Drive::pins(
            settings.shake,
            lattice
                .geometry
                .skin
                .mesh
                .positions
                .iter()
                .map(|p| glam::DVec3::from_array(*p))
                .collect(),
        ),
    };
    Ok(Simulation::new(body, drive, settings))
}

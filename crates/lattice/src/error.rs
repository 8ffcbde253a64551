//! Errors of the lattice crate.

use thiserror::Error;

/// What can go wrong when a lattice is built or updated.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LatticeError {
    /// The mesh has no triangles at all.
    #[error("the mesh has no triangles; give a triangle mesh (a closed skin works best)")]
    NoTriangles,
    /// Every triangle has zero area.
    #[error("every one of the mesh's {0} triangles has zero area; nothing to fill")]
    AllDegenerate(usize),
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex} has a non-finite position {position:?}; fix or remove it in the modelling tool")]
    NonFinitePosition {
        /// Index of the vertex.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A vertex position too large for the lattice's arithmetic (its squares overflow).
    #[error("vertex {vertex} lies at {position:?}, beyond 1e150 where the lattice's arithmetic overflows; scale the mesh down (to metres or centimetres) or fix the vertex")]
    PositionTooLarge {
        /// Index of the vertex.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A triangle references a vertex that does not exist.
    #[error(
        "triangle {triangle} references vertex {vertex}, but the mesh has only {vertices} vertices"
    )]
    BadIndex {
        /// Index of the triangle.
        triangle: usize,
        /// The offending vertex index.
        vertex: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// An optional per-vertex array has the wrong length.
    #[error("the mesh's {what} has {got} entries for {expected} vertices")]
    AttributeLength {
        /// Which attribute.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The number of vertices.
        expected: usize,
    },
    /// The resolution is outside the supported range.
    #[error("resolution {0} is out of range; use a resolution from 2 to {max}", max = crate::MAX_RESOLUTION)]
    Resolution(u32),
    /// The mesh has zero extent.
    #[error("the mesh has zero extent (all vertices coincide); nothing to fill")]
    ZeroExtent,
    /// The request would use more memory than allowed.
    #[error("a lattice of {dims:?} sites ({sites} occupied) needs about {} MiB, over the memory budget of {} MiB; lower the resolution (memory grows with its cube) or raise the budget", estimate / (1 << 20), budget / (1 << 20))]
    OverBudget {
        /// Lattice dimensions.
        dims: [usize; 3],
        /// Occupied sites (or the whole grid where not yet known).
        sites: usize,
        /// Estimated bytes.
        estimate: u64,
        /// The budget in bytes.
        budget: u64,
    },
    /// No site lies inside the mesh.
    #[error("no lattice site is inside the mesh at this resolution; raise the resolution, or check that the skin is closed and its normals face outwards")]
    Empty,
    /// A parameter is invalid.
    #[error("{0}")]
    Parameter(String),
    /// A map is malformed.
    #[error("{0}")]
    Map(String),
    /// A channel index does not exist.
    #[error("there is no channel {0}")]
    NoChannel(usize),
}

/// Result alias of the lattice crate.
pub type Result<T, E = LatticeError> = std::result::Result<T, E>;

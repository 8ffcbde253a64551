//! Errors of the simulation crate.

use thiserror::Error;

/// What can go wrong setting a simulation up.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A channel named in the settings does not exist.
    #[error("there is no channel {name:?} for {role} (channels: {available}); name one of them or add it with --channel")]
    NoChannel {
        /// The name given.
        name: String,
        /// What it was for.
        role: &'static str,
        /// The channels there are.
        available: String,
    },
    /// Young's modulus read from a channel that is not a pressure.
    #[error("channel {channel:?} has unit {unit:?}, not a pressure; Young's modulus needs a channel in Pa, kPa, MPa or GPa")]
    NotAPressure {
        /// The channel.
        channel: String,
        /// Its unit.
        unit: String,
    },
    /// A density channel not in kg/m^3.
    #[error("channel {channel:?} has unit {unit:?}; a density channel needs kg/m3 (or g/cm3)")]
    NotADensity {
        /// The channel.
        channel: String,
        /// Its unit.
        unit: String,
    },
    /// A setting out of its range.
    #[error("{0}")]
    Setting(String),
    /// Nothing holds the body against gravity: no skeleton and no pins.
    #[error("the mesh has no skeleton, so nothing holds it; pin part of it (for example --pin 'y<0.05', the lowest 5% along y) or give a skinned mesh")]
    Unheld,
    /// Pins that hold no node.
    #[error("the pin {0} holds no lattice node; widen the fraction")]
    EmptyPin(String),
    /// The lattice has no occupied site.
    #[error("the lattice has no occupied site; raise the resolution")]
    Empty,
}

/// Result with [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;

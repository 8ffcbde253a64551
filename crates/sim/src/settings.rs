//! What the user sets up: material, units, gravity, accuracy, and what holds a mesh without
//! a skeleton (pins and a shake).

use glam::DVec3;

/// Density of the body.
#[derive(Debug, Clone, PartialEq)]
pub enum Density {
    /// One value in kg/m^3.
    Value(f64),
    /// A channel (unit kg/m3 or g/cm3).
    Channel(String),
}

/// A pin: nodes whose rest position lies in a fraction of the bounding box along an axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pin {
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
    /// `AXIS<F` (true) or `AXIS>F` (false).
    pub below: bool,
    /// The fraction F in [0, 1].
    pub fraction: f64,
}

impl Pin {
    /// Parses `x<0.05` or `y>0.9`.
    pub fn parse(s: &str) -> Option<Pin> {
        let (below, (a, f)) = if let Some(p) = s.split_once('<') {
            (true, p)
        } else {
            (false, s.split_once('>')?)
        };
        let axis = ["x", "y", "z"].iter().position(|&n| n == a.trim())?;
        let fraction: f64 = f.trim().parse().ok()?;
        (0.0..=1.0).contains(&fraction).then_some(Pin {
            axis,
            below,
            fraction,
        })
    }

    pub(crate) fn holds(&self, p: DVec3, lo: DVec3, hi: DVec3) -> bool {
        let (l, h) = (lo[self.axis], hi[self.axis]);
        let cut = l + self.fraction * (h - l);
        if self.below {
            p[self.axis] <= cut
        } else {
            p[self.axis] >= cut
        }
    }
}

impl std::fmt::Display for Pin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = ["x", "y", "z"][self.axis];
        write!(
            f,
            "{a}{}{}",
            if self.below { '<' } else { '>' },
            self.fraction
        )
    }
}

/// A sinusoidal shake of the pinned nodes: `AXIS:AMPLITUDE:HZ`, amplitude in mesh units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shake {
    /// 0, 1 or 2.
    pub axis: usize,
    /// Amplitude, mesh units.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub hz: f64,
}

impl Shake {
    /// Parses `x:0.05:2`.
    pub fn parse(s: &str) -> Option<Shake> {
        let mut it = s.split(':');
        let a = it.next()?.trim();
        let axis = ["x", "y", "z"].iter().position(|&n| n == a)?;
        let amplitude: f64 = it.next()?.trim().parse().ok()?;
        let hz: f64 = it.next()?.trim().parse().ok()?;
        (it.next().is_none() && amplitude.is_finite() && hz.is_finite() && hz >= 0.0).then_some(
            Shake {
                axis,
                amplitude,
                hz,
            },
        )
    }

    /// The offset at time t, mesh units.
    pub fn offset(&self, t: f64) -> DVec3 {
        let mut d = DVec3::ZERO;
        d[self.axis] = self.amplitude * (2.0 * std::f64::consts::PI * self.hz * t).sin();
        d
    }
}

/// What a simulation element several painted sites wide takes from them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Coarse {
    /// The stiffness, mass and attach of the sites it covers ([`crate::coarse`]).
    #[default]
    Sites,
    /// The mean of its sites' material over its whole cube (the rule before the sites'
    /// was written; kept to measure against).
    Mean,
}

/// How a step's linear system is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Matrix-free products and smoothing on the fine level, coarse levels kept across
    /// steps and turned by the elements' rotations (`matrix_free`).
    #[default]
    MatrixFree,
    /// The assembled matrix and a Galerkin hierarchy formed every step (the method before
    /// the matrix-free one, kept to measure against).
    Assembled,
}

/// How the body is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// The channel that holds Young's modulus (a pressure).
    pub youngs: String,
    /// Density.
    pub density: Density,
    /// Poisson's ratio, in [0, 0.49].
    pub poisson: f64,
    /// Stiffness-proportional (Rayleigh) damping coefficient in seconds; 0: none. A mode of
    /// frequency f is damped with ratio `pi f damping`.
    pub damping: f64,
    /// The channel of `attach` in [0, 1] (1: follows the skinning), added to what the bones
    /// hold (`attach_radius`); [`crate::attach_map_from_skeleton`] paints its default.
    pub attach: Option<String>,
    /// Distance from the bones within which nodes follow the skinning (with or without an
    /// attach channel), as a fraction of the bounding box's longest side (at least one
    /// element's edge, so every bone holds some nodes on a coarse simulation lattice).
    pub attach_radius: f64,
    /// Gravity, m/s^2.
    pub gravity: [f64; 3],
    /// Metres per mesh unit.
    pub meters_per_unit: f64,
    /// Elements along the longest axis of the simulation lattice (None: the painted
    /// lattice's own resolution).
    pub resolution: Option<u32>,
    /// What a coarse element takes from the sites it covers.
    pub coarse: Coarse,
    /// Pins (meshes without a skeleton).
    pub pins: Vec<Pin>,
    /// Shake of the pinned nodes.
    pub shake: Option<Shake>,
    /// Relative residual at which the linear solve of a step stops (1e-3 by default: on
    /// the cantilever and 2 s of CesiumMan's walk its motion is within 0.003 of the motion
    /// of a converged solve's, ARCHITECTURE.md "The solver's speed").
    pub tolerance: f64,
    /// Most conjugate-gradient iterations a step.
    pub max_iterations: usize,
    /// How the step's linear system is solved.
    pub method: Method,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            youngs: "stiffness".into(),
            density: Density::Value(1000.0),
            poisson: 0.45,
            damping: 0.0,
            attach: None,
            attach_radius: 0.025,
            gravity: [0.0, -9.81, 0.0],
            meters_per_unit: 1.0,
            resolution: None,
            coarse: Coarse::Sites,
            pins: Vec::new(),
            shake: None,
            tolerance: 1e-3,
            max_iterations: 2000,
            method: Method::MatrixFree,
        }
    }
}

/// Pressure units accepted for Young's modulus, in pascals.
pub fn pressure_factor(unit: &str) -> Option<f64> {
    match unit.trim() {
        "Pa" => Some(1.0),
        "kPa" => Some(1e3),
        "MPa" => Some(1e6),
        "GPa" => Some(1e9),
        _ => None,
    }
}

pub(crate) fn density_factor(unit: &str) -> Option<f64> {
    match unit.trim() {
        "kg/m3" | "kg/m^3" | "kg/m³" | "kg m-3" => Some(1.0),
        "g/cm3" | "g/cm^3" | "g/cm³" => Some(1000.0),
        _ => None,
    }
}

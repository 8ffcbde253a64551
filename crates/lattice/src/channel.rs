//! SPEC section 7: channels, named scalar fields with a unit, a range, a default and a scale.

use crate::error::{LatticeError, Result};

/// How a map's `t` in [0, 1] maps to the channel's unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// `min + t * (max - min)`.
    Linear,
    /// `exp(ln min + t * (ln max - ln min))`; averages and falloff work on `ln(value)`.
    Log,
}

impl Scale {
    /// The name used in exports: "linear" or "log".
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// A material channel (for example Young's modulus in kPa, logarithmic, from 1 to 1000).
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Name, unique within a lattice.
    pub name: String,
    /// Unit, free text ("kPa", "kg/m3", "").
    pub unit: String,
    /// Value where nothing is painted or the paint does not reach.
    pub default: f64,
    /// Value at t = 0.
    pub min: f64,
    /// Value at t = 1.
    pub max: f64,
    /// Linear or logarithmic mapping.
    pub scale: Scale,
}

/// Names the exports give built-in fields, which no channel may take.
pub const RESERVED_NAMES: [&str; 10] = [
    "index",
    "occupied",
    "distance",
    "normal",
    "depth_weight",
    "influence",
    "grid_origin",
    "grid_cell_size",
    "grid_dims",
    "meta_json",
];

impl Channel {
    /// A checked channel: `min < max`, finite numbers, and for a log channel `min > 0` and
    /// `default > 0`.
    pub fn new(
        name: impl Into<String>,
        unit: impl Into<String>,
        default: f64,
        min: f64,
        max: f64,
        scale: Scale,
    ) -> Result<Channel> {
        let name = name.into();
        if name.is_empty() {
            return Err(LatticeError::Parameter("a channel needs a name".into()));
        }
        if name
            .chars()
            .any(|c| c.is_control() || c == '/' || c == '\\')
        {
            return Err(LatticeError::Parameter(format!(
                "channel {name:?}: a name may not hold control characters or slashes; use \
                 letters, digits, spaces, - or _"
            )));
        }
        if RESERVED_NAMES.contains(&name.as_str()) || name.ends_with("_propagated") {
            return Err(LatticeError::Parameter(format!(
                "channel {name:?}: the exports use that name for a built-in field ({}, and \
                 NAME_propagated); choose another",
                RESERVED_NAMES.join(", ")
            )));
        }
        if !(default.is_finite() && min.is_finite() && max.is_finite()) {
            return Err(LatticeError::Parameter(format!(
                "channel {name}: default, min and max must be finite numbers"
            )));
        }
        if !(max > min) {
            return Err(LatticeError::Parameter(format!(
                "channel {name}: range [{min}, {max}] is empty; give MIN < MAX"
            )));
        }
        if !(max - min).is_finite() {
            return Err(LatticeError::Parameter(format!(
                "channel {name}: range [{min}, {max}] is wider than a double can hold; give a \
                 narrower range"
            )));
        }
        if scale == Scale::Log && !(min > 0.0 && default > 0.0) {
            return Err(LatticeError::Parameter(format!(
                "channel {name}: a log channel needs MIN > 0 and DEFAULT > 0"
            )));
        }
        Ok(Channel {
            name,
            unit: unit.into(),
            default,
            min,
            max,
            scale,
        })
    }

    /// The working space of sections 6 and 7: the unit, or its logarithm.
    #[inline]
    pub fn to_work(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => x,
            Scale::Log => x.ln(),
        }
    }

    /// Back from the working space to the unit.
    #[inline]
    pub fn from_work(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => x,
            Scale::Log => x.exp(),
        }
    }

    /// A map's `t` in the working space.
    #[inline]
    pub fn t_to_work(&self, t: f64) -> f64 {
        let a = self.to_work(self.min);
        let b = self.to_work(self.max);
        a + t * (b - a)
    }

    /// A map's `t` in the unit.
    pub fn t_to_unit(&self, t: f64) -> f64 {
        self.from_work(self.t_to_work(t))
    }

    /// The default in the working space.
    pub fn default_work(&self) -> f64 {
        self.to_work(self.default)
    }

    /// Width of the range in the working space.
    pub fn work_range(&self) -> f64 {
        self.to_work(self.max) - self.to_work(self.min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_channel_maps_decades() {
        let c = Channel::new("E", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
        assert!((c.t_to_unit(0.0) - 1.0).abs() < 1e-12);
        assert!((c.t_to_unit(1.0 / 3.0) - 10.0).abs() < 1e-9);
        assert!((c.t_to_unit(1.0) - 1000.0).abs() < 1e-9);
        let l = Channel::new("d", "kg/m3", 1000.0, 900.0, 1100.0, Scale::Linear).unwrap();
        assert_eq!(l.t_to_unit(0.5), 1000.0);
    }

    #[test]
    fn bad_channels_are_refused() {
        assert!(Channel::new("E", "kPa", 10.0, 0.0, 1000.0, Scale::Log).is_err());
        assert!(Channel::new("E", "kPa", 10.0, 5.0, 5.0, Scale::Linear).is_err());
        assert!(Channel::new("", "", 0.0, 0.0, 1.0, Scale::Linear).is_err());
    }

    #[test]
    fn names_of_built_in_fields_control_characters_and_overflowing_ranges_are_refused() {
        let new = |name: &str, min: f64, max: f64| {
            Channel::new(name, "", 0.0, min, max, Scale::Linear).map_err(|e| e.to_string())
        };
        for name in [
            "distance",
            "normal",
            "influence",
            "index",
            "stiffness_propagated",
        ] {
            let e = new(name, 0.0, 1.0).unwrap_err();
            assert!(e.contains("built-in field"), "{name}: {e}");
        }
        for name in ["a\nb", "tab\there", "a/b"] {
            let e = new(name, 0.0, 1.0).unwrap_err();
            assert!(e.contains("control characters"), "{name:?}: {e}");
        }
        // max - min overflows to infinity: every value would be NaN
        let e = new("wide", -1e308, 1e308).unwrap_err();
        assert!(e.contains("wider than a double"), "{e}");
        assert!(new("fine name-1", -1e307, 1e307).is_ok());
    }
}

//! The lattice gathered into per-site arrays in export order (increasing linear index).

use marrow_lattice::{Channel, Grid, Lattice};

/// One channel's arrays over the sites.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelArrays {
    /// Definition.
    pub channel: Channel,
    /// Map file, as recorded.
    pub map: Option<String>,
    /// Propagated value in the unit; NaN where undefined.
    pub propagated: Vec<f64>,
    /// Final value in the unit.
    pub values: Vec<f64>,
}

/// Everything an export holds, format-neutral.
#[derive(Debug, Clone, PartialEq)]
pub struct SiteArrays {
    /// The grid.
    pub grid: Grid,
    /// SPEC 1's N.
    pub resolution: u32,
    /// SPEC 7's d_max in effect.
    pub d_max: u32,
    /// SPEC 6's tau.
    pub tau: f64,
    /// "lattice" or "mesh".
    pub normals: String,
    /// Linear indices `i + nx * (j + ny * k)`, increasing.
    pub index: Vec<u32>,
    /// Surface distance.
    pub distance: Vec<u32>,
    /// Unit normal.
    pub normal: Vec<[f32; 3]>,
    /// Depth falloff s.
    pub depth_weight: Vec<f64>,
    /// dot(m, n), 0 outside every influence area.
    pub influence: Vec<f32>,
    /// Channels.
    pub channels: Vec<ChannelArrays>,
}

impl SiteArrays {
    /// Gathers a lattice; `maps[c]` is channel c's map file as recorded (or `None`).
    pub fn from_lattice(lat: &Lattice, maps: &[Option<String>]) -> SiteArrays {
        let g = &lat.geometry;
        let order = g.ranks_by_linear();
        let d_max = lat.d_max();
        SiteArrays {
            grid: g.grid,
            resolution: g.settings.resolution,
            d_max,
            tau: g.settings.tau,
            normals: g.settings.normals.name().to_string(),
            index: order.iter().map(|&r| g.linear(r as usize) as u32).collect(),
            distance: order.iter().map(|&r| g.distance(r as usize)).collect(),
            normal: order.iter().map(|&r| g.normal(r as usize)).collect(),
            depth_weight: order
                .iter()
                .map(|&r| g.depth_weight(r as usize, d_max))
                .collect(),
            influence: order.iter().map(|&r| g.influence(r as usize)).collect(),
            channels: lat
                .channels()
                .iter()
                .enumerate()
                .map(|(c, layer)| ChannelArrays {
                    channel: layer.channel.clone(),
                    map: maps.get(c).cloned().flatten(),
                    propagated: order
                        .iter()
                        .map(|&r| lat.propagated(c, r as usize).unwrap_or(f64::NAN))
                        .collect(),
                    values: order.iter().map(|&r| lat.value(c, r as usize)).collect(),
                })
                .collect(),
        }
    }

    /// Number of sites.
    pub fn count(&self) -> usize {
        self.index.len()
    }
}

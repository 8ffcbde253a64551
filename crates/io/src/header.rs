//! The JSON header every format carries (the grid, the parameters, the channels): written
//! and read here only.

use marrow_lattice::{Channel, Grid, Scale};

use crate::sites::Sites;

/// The metadata shared by every format, as a JSON object (no per-site arrays).
pub fn header_json(s: &dyn Sites) -> serde_json::Value {
    let g = s.grid();
    serde_json::json!({
        "format": "marrow-lattice",
        "version": 1,
        "grid": { "origin": g.origin, "cell_size": g.cell_size, "dims": g.dims },
        "params": { "resolution": s.resolution(), "d_max": s.d_max(), "tau": s.tau(), "normals": s.normals() },
        "sites": { "count": s.count() },
        "channels": (0..s.channel_count()).map(|c| {
            let ch = s.channel(c);
            serde_json::json!({
                "name": ch.name, "unit": ch.unit, "default": ch.default,
                "range": [ch.min, ch.max], "scale": ch.scale.name(), "map": s.map(c),
            })
        }).collect::<Vec<_>>(),
    })
}

pub(crate) fn parse_grid(h: &serde_json::Value) -> Option<Grid> {
    let g = &h["grid"];
    let v3 = |x: &serde_json::Value| -> Option<[f64; 3]> {
        let a = x.as_array()?;
        Some([
            a.first()?.as_f64()?,
            a.get(1)?.as_f64()?,
            a.get(2)?.as_f64()?,
        ])
    };
    let d = v3(&g["dims"])?;
    Some(Grid {
        origin: v3(&g["origin"])?,
        cell_size: g["cell_size"].as_f64()?,
        dims: d.map(|x| x as usize),
    })
}

pub(crate) fn parse_channel(c: &serde_json::Value) -> Option<Channel> {
    let scale = match c["scale"].as_str()? {
        "log" => Scale::Log,
        _ => Scale::Linear,
    };
    Channel::new(
        c["name"].as_str()?,
        c["unit"].as_str()?,
        c["default"].as_f64()?,
        c["range"][0].as_f64()?,
        c["range"][1].as_f64()?,
        scale,
    )
    .ok()
}

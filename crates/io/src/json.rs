//! The JSON export: the layout of SPEC's checking tools (`format: marrow-lattice`).

use std::io::Write;
use std::path::Path;

use crate::atomic::write_atomic;
use crate::error::Result;
use crate::sites::{ChannelArrays, SiteArrays, Sites};

struct Floats<'a, I: Iterator<Item = f64>>(&'a mut dyn Write, I);

impl<I: Iterator<Item = f64>> Floats<'_, I> {
    fn write(self) -> std::io::Result<()> {
        let Floats(w, it) = self;
        w.write_all(b"[")?;
        for (i, x) in it.enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            if x.is_finite() {
                write!(w, "{x}")?;
            } else {
                w.write_all(b"null")?;
            }
        }
        w.write_all(b"]")
    }
}

fn floats(w: &mut dyn Write, it: impl Iterator<Item = f64>) -> std::io::Result<()> {
    Floats(w, it).write()
}

fn ints(w: &mut dyn Write, it: impl Iterator<Item = u64>) -> std::io::Result<()> {
    w.write_all(b"[")?;
    for (i, x) in it.enumerate() {
        if i > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{x}")?;
    }
    w.write_all(b"]")
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialize")
}

/// Writes the JSON export (the layout in README.md and the checking tools' README).
pub fn write_json(path: &Path, s: &dyn Sites) -> Result<()> {
    write_atomic(path, |w| json_body(w, s))
}

fn json_body(w: &mut dyn Write, s: &dyn Sites) -> std::io::Result<()> {
    let g = s.grid();
    let m = s.count();
    write!(
        w,
        "{{\"format\":\"marrow-lattice\",\"version\":1,\"grid\":{{\"origin\":[{},{},{}],\"cell_size\":{},\"dims\":[{},{},{}]}},",
        g.origin[0], g.origin[1], g.origin[2], g.cell_size, g.dims[0], g.dims[1], g.dims[2]
    )?;
    write!(
        w,
        "\"params\":{{\"resolution\":{},\"d_max\":{},\"tau\":{},\"normals\":{}}},",
        s.resolution(),
        s.d_max(),
        s.tau(),
        json_str(s.normals())
    )?;
    write!(w, "\"sites\":{{\"count\":{m},\"index\":")?;
    ints(w, (0..m).map(|e| s.index(e) as u64))?;
    w.write_all(b",\"distance\":")?;
    ints(w, (0..m).map(|e| s.distance(e) as u64))?;
    w.write_all(b",\"normal\":")?;
    floats(w, (0..m).flat_map(|e| s.normal(e).map(|x| x as f64)))?;
    w.write_all(b",\"depth_weight\":")?;
    floats(w, (0..m).map(|e| s.depth_weight(e)))?;
    w.write_all(b",\"influence\":")?;
    floats(w, (0..m).map(|e| s.influence(e) as f64))?;
    w.write_all(b"},\"channels\":[")?;
    for c in 0..s.channel_count() {
        if c > 0 {
            w.write_all(b",")?;
        }
        let d = s.channel(c);
        let map = s.map(c).map_or("null".to_string(), json_str);
        write!(
            w,
            "{{\"name\":{},\"unit\":{},\"default\":{},\"range\":[{},{}],\"scale\":\"{}\",\"map\":{},\"propagated\":",
            json_str(&d.name),
            json_str(&d.unit),
            d.default,
            d.min,
            d.max,
            d.scale.name(),
            map
        )?;
        floats(w, (0..m).map(|e| s.propagated(c, e)))?;
        w.write_all(b",\"values\":")?;
        floats(w, (0..m).map(|e| s.value(c, e)))?;
        w.write_all(b"}")?;
    }
    w.write_all(b"]}")
}

/// Reads a JSON export back.
pub fn read_json(path: &Path) -> Result<SiteArrays> {
    let text = crate::error::read_file(path)?;
    let bad = |m: &str| crate::error::malformed(path, m);
    let j: serde_json::Value = serde_json::from_slice(&text).map_err(|e| bad(&e.to_string()))?;
    if j["format"] != "marrow-lattice" {
        return Err(bad("not a marrow-lattice export"));
    }
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
            .unwrap_or_default()
    };
    let st = &j["sites"];
    let normal = nums(&st["normal"]);
    let mut channels = Vec::new();
    for c in j["channels"].as_array().cloned().unwrap_or_default() {
        channels.push(ChannelArrays {
            channel: crate::header::parse_channel(&c).ok_or_else(|| bad("bad channel"))?,
            map: c["map"].as_str().map(str::to_string),
            propagated: nums(&c["propagated"]),
            values: nums(&c["values"]),
        });
    }
    Ok(SiteArrays {
        grid: crate::header::parse_grid(&j).ok_or_else(|| bad("bad grid"))?,
        resolution: j["params"]["resolution"].as_u64().unwrap_or(0) as u32,
        d_max: j["params"]["d_max"].as_u64().unwrap_or(0) as u32,
        tau: j["params"]["tau"].as_f64().unwrap_or(0.0),
        normals: j["params"]["normals"].as_str().unwrap_or("").to_string(),
        index: nums(&st["index"]).iter().map(|&x| x as u32).collect(),
        distance: nums(&st["distance"]).iter().map(|&x| x as u32).collect(),
        normal: normal
            .chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect(),
        depth_weight: nums(&st["depth_weight"]),
        influence: nums(&st["influence"]).iter().map(|&x| x as f32).collect(),
        channels,
    })
}

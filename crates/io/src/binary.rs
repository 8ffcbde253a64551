//! Marrow's binary lattice format (`.mlat`), documented in `docs/binary-format.md`.
//!
//! Little-endian. Bytes 0..8: the magic `MARROWLT`; 8..12: format version (u32, 1);
//! 12..16: header length H (u32); 16..16+H: a UTF-8 JSON header (the JSON export's
//! metadata plus an `arrays` table: name, NumPy dtype, shape, byte offset from the start of
//! the file); then the arrays, each starting on an 8-byte boundary.

use std::path::Path;

use crate::error::{IoError, Result};
use crate::sites::{ChannelArrays, SiteArrays, Sites};

/// The file's first eight bytes.
pub const MAGIC: &[u8; 8] = b"MARROWLT";
/// The format version written.
pub const VERSION: u32 = 1;

/// Writes the binary format (atomically), streaming each array from `s`.
pub fn write_binary(path: &Path, s: &dyn Sites) -> Result<()> {
    let fields = crate::chunks::fields(s);
    let m = s.count();
    // every element type is four bytes
    let sizes: Vec<usize> = fields.iter().map(|f| m * f.components * 4).collect();
    // the header holds the offsets, which depend on its length: lay it out twice
    let layout = |start: usize| {
        let mut off = start.div_ceil(8) * 8;
        let mut table = Vec::new();
        for (f, size) in fields.iter().zip(&sizes) {
            table.push(serde_json::json!({ "name": f.binary_name, "dtype": f.dtype, "shape": f.shape(m), "offset": off }));
            off = (off + size).div_ceil(8) * 8;
        }
        let mut h = crate::header::header_json(s);
        h["arrays"] = serde_json::Value::Array(table);
        serde_json::to_vec(&h).expect("json")
    };
    let mut header = layout(16);
    loop {
        let again = layout(16 + header.len());
        if again.len() == header.len() {
            header = again;
            break;
        }
        header = again;
    }
    // the arrays in one run of chunks (`write_segments`)
    let zeros = [0u8; 8];
    let mut segments = Vec::with_capacity(fields.len());
    let mut pos = 16 + header.len();
    for (f, size) in fields.iter().zip(&sizes) {
        // each array behind its padding to 8 bytes
        let pad = pos.div_ceil(8) * 8 - pos;
        segments.push(crate::chunks::Segment {
            before: &zeros[..pad],
            count: m,
            fill: &*f.fill,
        });
        pos += pad + size;
    }
    crate::atomic::write_atomic(path, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&VERSION.to_le_bytes())?;
        w.write_all(&(header.len() as u32).to_le_bytes())?;
        w.write_all(&header)?;
        crate::chunks::write_segments(w, &segments)
    })
}

fn bad(path: &Path, what: &str) -> IoError {
    IoError::Export {
        path: path.to_owned(),
        message: what.to_string(),
    }
}

/// Reads a binary export back (f32 arrays widen to f64).
pub fn read_binary(path: &Path) -> Result<SiteArrays> {
    let b = crate::error::read_file(path)?;
    if b.len() < 16 || &b[..8] != MAGIC {
        return Err(bad(path, "not a Marrow binary lattice (no MARROWLT magic)"));
    }
    let version = u32::from_le_bytes(b[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(bad(
            path,
            &format!("format version {version}; this Marrow reads version {VERSION}"),
        ));
    }
    let hlen = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let h: serde_json::Value = b
        .get(16..16 + hlen)
        .and_then(|x| serde_json::from_slice(x).ok())
        .ok_or_else(|| bad(path, "unreadable header"))?;
    let arr = |name: &str| -> Result<(&[u8], String)> {
        let a = h["arrays"]
            .as_array()
            .and_then(|t| t.iter().find(|a| a["name"] == name))
            .ok_or_else(|| bad(path, &format!("no array {name}")))?;
        let off = a["offset"].as_u64().unwrap_or(u64::MAX) as usize;
        let n: usize = a["shape"]
            .as_array()
            .map(|s| s.iter().map(|x| x.as_u64().unwrap_or(0) as usize).product())
            .unwrap_or(0);
        let bytes = b
            .get(off..off.saturating_add(n * 4))
            .ok_or_else(|| bad(path, &format!("array {name} runs past the end of the file")))?;
        Ok((bytes, a["dtype"].as_str().unwrap_or("").to_string()))
    };
    let u32s = |name: &str| -> Result<Vec<u32>> {
        let (x, dt) = arr(name)?;
        if dt != "<u4" {
            return Err(bad(path, &format!("array {name} has dtype {dt}")));
        }
        Ok(x.chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    };
    let f32s = |name: &str| -> Result<Vec<f32>> {
        let (x, dt) = arr(name)?;
        if dt != "<f4" {
            return Err(bad(path, &format!("array {name} has dtype {dt}")));
        }
        Ok(x.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    };
    let grid = crate::header::parse_grid(&h).ok_or_else(|| bad(path, "bad grid"))?;
    let normal = f32s("normal")?;
    let mut channels = Vec::new();
    for (c, ch) in h["channels"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .enumerate()
    {
        channels.push(ChannelArrays {
            channel: crate::header::parse_channel(ch).ok_or_else(|| bad(path, "bad channel"))?,
            map: ch["map"].as_str().map(str::to_string),
            propagated: f32s(&format!("channels/{c}/propagated"))?
                .into_iter()
                .map(f64::from)
                .collect(),
            values: f32s(&format!("channels/{c}/values"))?
                .into_iter()
                .map(f64::from)
                .collect(),
        });
    }
    Ok(SiteArrays {
        grid,
        resolution: h["params"]["resolution"].as_u64().unwrap_or(0) as u32,
        d_max: h["params"]["d_max"].as_u64().unwrap_or(0) as u32,
        tau: h["params"]["tau"].as_f64().unwrap_or(0.0),
        normals: h["params"]["normals"].as_str().unwrap_or("").to_string(),
        index: u32s("index")?,
        distance: u32s("distance")?,
        normal: normal.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        depth_weight: f32s("depth_weight")?.into_iter().map(f64::from).collect(),
        influence: f32s("influence")?,
        channels,
    })
}

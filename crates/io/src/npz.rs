//! NumPy `.npz` export (an uncompressed zip of `.npy` arrays) and a reader for it.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{IoError, Result};
use crate::sites::SiteArrays;

/// One array: NumPy dtype string, shape, little-endian bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// dtype, for example `<f4`.
    pub dtype: String,
    /// Shape (C order).
    pub shape: Vec<usize>,
    /// Raw little-endian data.
    pub data: Vec<u8>,
}

impl NpyArray {
    /// An array from its dtype, shape and little-endian bytes.
    pub fn new(dtype: &str, shape: Vec<usize>, data: Vec<u8>) -> NpyArray {
        NpyArray {
            dtype: dtype.into(),
            shape,
            data,
        }
    }
    /// The data as f32 (for `<f4` arrays).
    pub fn f32s(&self) -> Vec<f32> {
        self.data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    /// The data as u32 (for `<u4` arrays).
    pub fn u32s(&self) -> Vec<u32> {
        self.data
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    /// The data as f64 (for `<f8` arrays).
    pub fn f64s(&self) -> Vec<f64> {
        self.data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    /// The array as a `.npy` file.
    pub fn npy(&self) -> Vec<u8> {
        let shape = match self.shape.len() {
            1 => format!("({},)", self.shape[0]),
            _ => format!(
                "({})",
                self.shape
                    .iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let mut dict = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
            self.dtype, shape
        );
        // magic (6) + version (2) + length (2) + dict + '\n', padded to 64 bytes
        let total = (10 + dict.len() + 1).div_ceil(64) * 64;
        while 10 + dict.len() + 1 < total {
            dict.push(' ');
        }
        dict.push('\n');
        let mut out = Vec::with_capacity(total + self.data.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        out.extend_from_slice(dict.as_bytes());
        out.extend_from_slice(&self.data);
        out
    }
}

pub(crate) fn f32_bytes(it: impl Iterator<Item = f32>) -> Vec<u8> {
    it.flat_map(|x| x.to_le_bytes()).collect()
}

/// The arrays of an export as written to `.npz`: the site lists of the JSON export (f32
/// values), the grid, and `meta_json` (the JSON header's bytes as uint8).
pub fn npz_arrays(s: &SiteArrays) -> BTreeMap<String, NpyArray> {
    let m = s.count();
    let mut a = BTreeMap::new();
    let g = &s.grid;
    a.insert(
        "grid_origin".into(),
        NpyArray::new(
            "<f8",
            vec![3],
            g.origin.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ),
    );
    a.insert(
        "grid_cell_size".into(),
        NpyArray::new("<f8", vec![1], g.cell_size.to_le_bytes().to_vec()),
    );
    a.insert(
        "grid_dims".into(),
        NpyArray::new(
            "<u4",
            vec![3],
            g.dims
                .iter()
                .flat_map(|&x| (x as u32).to_le_bytes())
                .collect(),
        ),
    );
    a.insert(
        "index".into(),
        NpyArray::new(
            "<u4",
            vec![m],
            s.index.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ),
    );
    a.insert(
        "distance".into(),
        NpyArray::new(
            "<u4",
            vec![m],
            s.distance.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ),
    );
    a.insert(
        "normal".into(),
        NpyArray::new(
            "<f4",
            vec![m, 3],
            f32_bytes(s.normal.iter().flatten().copied()),
        ),
    );
    a.insert(
        "depth_weight".into(),
        NpyArray::new(
            "<f4",
            vec![m],
            f32_bytes(s.depth_weight.iter().map(|&x| x as f32)),
        ),
    );
    a.insert(
        "influence".into(),
        NpyArray::new("<f4", vec![m], f32_bytes(s.influence.iter().copied())),
    );
    for (c, ch) in s.channels.iter().enumerate() {
        a.insert(
            format!("channel{c}_propagated"),
            NpyArray::new(
                "<f4",
                vec![m],
                f32_bytes(ch.propagated.iter().map(|&x| x as f32)),
            ),
        );
        a.insert(
            format!("channel{c}_values"),
            NpyArray::new(
                "<f4",
                vec![m],
                f32_bytes(ch.values.iter().map(|&x| x as f32)),
            ),
        );
    }
    let meta = serde_json::to_vec(&s.header_json()).expect("json");
    a.insert(
        "meta_json".into(),
        NpyArray::new("|u1", vec![meta.len()], meta),
    );
    a
}

/// Writes `.npz` (stored, uncompressed zip; atomic).
pub fn write_npz(path: &Path, s: &SiteArrays) -> Result<()> {
    write_arrays(
        path,
        npz_arrays(s).iter().map(|(k, v)| (k.as_str(), v)),
        "export .mlat instead",
    )
}

/// Writes named arrays as `.npz` (atomic); an array over 4 GiB, more than a plain zip
/// holds, is refused with `instead` as the way out.
pub(crate) fn write_arrays<'a>(
    path: &Path,
    arrays: impl Iterator<Item = (&'a str, &'a NpyArray)>,
    instead: &str,
) -> Result<()> {
    let members: Vec<(String, Vec<u8>)> =
        arrays.map(|(k, v)| (format!("{k}.npy"), v.npy())).collect();
    if members.iter().any(|(_, d)| d.len() > u32::MAX as usize) {
        return Err(IoError::Export {
            path: path.to_owned(),
            message: format!("an array is over 4 GiB, more than a plain zip holds; {instead}"),
        });
    }
    crate::zip::write_zip(path, &members, crate::zip::Packing::Stored)
}

/// Reads an `.npz` written by [`write_npz`] (stored members only).
pub fn read_npz(path: &Path) -> Result<BTreeMap<String, NpyArray>> {
    let bad = |m: &str| crate::error::malformed(path, m);
    let mut out = BTreeMap::new();
    for (name, data) in crate::zip::read_zip(path)? {
        if data.len() < 10 || &data[..6] != b"\x93NUMPY" {
            return Err(bad(&format!("{name} is not an .npy array")));
        }
        let hl = u16::from_le_bytes([data[8], data[9]]) as usize;
        let head = String::from_utf8_lossy(
            data.get(10..10 + hl)
                .ok_or_else(|| bad("truncated header"))?,
        )
        .to_string();
        let descr = head
            .split("'descr': '")
            .nth(1)
            .and_then(|s| s.split('\'').next())
            .unwrap_or("")
            .to_string();
        let shape: Vec<usize> = head
            .split("'shape': (")
            .nth(1)
            .and_then(|s| s.split(')').next())
            .unwrap_or("")
            .split(',')
            .filter_map(|x| x.trim().parse().ok())
            .collect();
        out.insert(
            name.trim_end_matches(".npy").to_string(),
            NpyArray::new(&descr, shape, data[10 + hl..].to_vec()),
        );
    }
    Ok(out)
}

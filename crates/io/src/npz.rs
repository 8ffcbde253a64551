//! NumPy `.npz` export (an uncompressed zip of `.npy` arrays) and a reader for it.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use crate::error::Result;
use crate::sites::Sites;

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
        let mut out = npy_header(&self.dtype, &self.shape);
        out.extend_from_slice(&self.data);
        out
    }
}

/// A `.npy` file's header (version 1.0) for an array of `dtype` and `shape`, C order.
fn npy_header(dtype: &str, shape: &[usize]) -> Vec<u8> {
    let shape = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '{dtype}', 'fortran_order': False, 'shape': {shape}, }}");
    // magic (6) + version (2) + length (2) + dict + '\n', padded to 64 bytes
    let total = (10 + dict.len() + 1).div_ceil(64) * 64;
    while 10 + dict.len() + 1 < total {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

pub(crate) fn f32_bytes(it: impl Iterator<Item = f32>) -> Vec<u8> {
    it.flat_map(|x| x.to_le_bytes()).collect()
}

/// The layout of the `.npz` arrays, in `meta_json`'s `npz_layout` (2: each channel's values
/// under its name and `NAME_propagated`; version 1 named them `channelC_values` and
/// `channelC_propagated`).
pub const NPZ_LAYOUT: u32 = 2;

/// Writes `.npz` (stored, uncompressed zip; atomic): the site lists of the JSON export (f32
/// values), each channel's under its name, the grid, and `meta_json` (the JSON header's bytes
/// as uint8, with `npz_layout`). Each array is streamed from `s` into its member.
pub fn write_npz(path: &Path, s: &dyn Sites) -> Result<()> {
    let g = s.grid();
    let m = s.count();
    let mut header = crate::header::header_json(s);
    // the layout of the arrays (2: channels keyed by name; 1 had `channelC_values`)
    header["npz_layout"] = NPZ_LAYOUT.into();
    let meta = serde_json::to_vec(&header).expect("json");
    let small = [
        (
            "grid_origin",
            NpyArray::new(
                "<f8",
                vec![3],
                g.origin.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
        ),
        (
            "grid_cell_size",
            NpyArray::new("<f8", vec![1], g.cell_size.to_le_bytes().to_vec()),
        ),
        (
            "grid_dims",
            NpyArray::new(
                "<u4",
                vec![3],
                g.dims
                    .iter()
                    .flat_map(|&x| (x as u32).to_le_bytes())
                    .collect(),
            ),
        ),
        ("meta_json", NpyArray::new("|u1", vec![meta.len()], meta)),
    ];
    // keyed by the channel's name: no channel may take a built-in array's name or end in
    // `_propagated` (marrow_lattice::RESERVED_NAMES), so the keys never collide
    let fields = crate::chunks::fields(s);
    crate::atomic::write_atomic(path, |w| {
        // a stream writer: each member's sizes follow it in a data descriptor
        let mut zip = ZipWriter::new_stream(w);
        let stored = |size: u64| {
            SimpleFileOptions::default()
                .compression_method(CompressionMethod::Stored)
                .large_file(size >= crate::zip::ZIP64_FROM)
        };
        for f in &fields {
            let head = npy_header(f.dtype, &f.shape(m));
            let size = head.len() as u64 + (m * f.components * 4) as u64;
            zip.start_file(format!("{}.npy", f.npz_name), stored(size))
                .map_err(std::io::Error::other)?;
            zip.write_all(&head)?;
            crate::chunks::write_field(&mut zip, m, &*f.fill)?;
        }
        for (name, a) in &small {
            let npy = a.npy();
            zip.start_file(format!("{name}.npy"), stored(npy.len() as u64))
                .map_err(std::io::Error::other)?;
            zip.write_all(&npy)?;
        }
        zip.finish().map_err(std::io::Error::other)?;
        Ok(())
    })
}

/// Writes named arrays as `.npz` (atomic; ZIP64 records for arrays of 4 GiB or more, which
/// NumPy's zipfile reads).
pub(crate) fn write_arrays<'a>(
    path: &Path,
    arrays: impl Iterator<Item = (&'a str, &'a NpyArray)>,
) -> Result<()> {
    let members: Vec<(String, Vec<u8>)> =
        arrays.map(|(k, v)| (format!("{k}.npy"), v.npy())).collect();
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

//! The zip container shared by `.npz` files (stored members, as numpy writes them) and
//! projects (deflated: the mesh and the EXR maps compress well), through the `zip` crate:
//! members of 4 GiB or more, and archives past 4 GiB, get ZIP64 records.

use std::io::Read;
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipArchive, ZipWriter};

use crate::error::Result;

/// How members are packed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Packing {
    /// Uncompressed (what `np.savez` writes; the fastest to write and to memory-map).
    Stored,
    /// Deflate at zlib's default level.
    Deflated,
}

/// The member size from which ZIP64 records are written (what the 32-bit fields hold).
pub(crate) const ZIP64_FROM: u64 = u32::MAX as u64;

/// Writes a zip of `members`, atomically.
pub fn write_zip(path: &Path, members: &[(String, Vec<u8>)], packing: Packing) -> Result<()> {
    write_zip_with(path, members, packing, ZIP64_FROM)
}

/// [`write_zip`] with ZIP64 records for every member of `zip64_from` bytes or more (the
/// tests force them on small members).
pub fn write_zip_with(
    path: &Path,
    members: &[(String, Vec<u8>)],
    packing: Packing,
    zip64_from: u64,
) -> Result<()> {
    crate::atomic::write_atomic(path, |w| {
        // a stream writer: the sizes follow each member in a data descriptor, so the writer
        // needs no seeking (and the output no second copy in memory)
        let mut zip = ZipWriter::new_stream(w);
        for (name, data) in members {
            let method = match packing {
                Packing::Stored => CompressionMethod::Stored,
                Packing::Deflated => CompressionMethod::Deflated,
            };
            let options = SimpleFileOptions::default()
                .compression_method(method)
                .large_file(data.len() as u64 >= zip64_from);
            zip.start_file(name.as_str(), options)
                .map_err(std::io::Error::other)?;
            std::io::Write::write_all(&mut zip, data)?;
        }
        zip.finish().map_err(std::io::Error::other)?;
        Ok(())
    })
}

/// Deflate expands at most 1032 times: a member that claims more than that of its
/// compressed bytes is damaged (or a decompression bomb) and is refused before it is read.
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Reads every member of a zip (stored or deflated), checking each one's CRC-32.
pub fn read_zip(path: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    let b = crate::error::read_file(path)?;
    let bad = |m: &str| crate::error::malformed(path, m);
    let mut archive = ZipArchive::new(std::io::Cursor::new(&b[..])).map_err(|e| {
        bad(&format!(
            "the archive's directory is missing or damaged (the file is truncated or not a \
             zip archive: {e})"
        ))
    })?;
    if archive.is_empty() {
        return Err(bad("the archive has no members"));
    }
    let mut out = Vec::with_capacity(archive.len());
    for i in 0..archive.len() {
        let mut member = archive
            .by_index(i)
            .map_err(|e| bad(&format!("member {i} is damaged: {e}")))?;
        let name = String::from_utf8_lossy(member.name_raw()).into_owned();
        let (size, packed) = (member.size(), member.compressed_size());
        let plausible = match member.compression() {
            CompressionMethod::Stored => size == packed,
            CompressionMethod::Deflated => size <= packed.saturating_mul(DEFLATE_MAX_RATIO) + 1024,
            m => {
                return Err(bad(&format!(
                    "member {name} is packed with {m}; Marrow reads stored and deflated members"
                )))
            }
        };
        if !plausible || size > b.len() as u64 * DEFLATE_MAX_RATIO {
            return Err(bad(&format!(
                "member {name} claims {size} bytes from {packed} (the file is damaged)"
            )));
        }
        let mut data = Vec::new();
        // at most the declared size (and one byte more, to see a member that runs past it)
        let read = (&mut member).take(size + 1).read_to_end(&mut data);
        match read {
            Ok(n) if n as u64 == size => {}
            Ok(_) => {
                return Err(bad(&format!(
                    "member {name} is not the {size} bytes it declares (the file is damaged)"
                )))
            }
            Err(e) => {
                return Err(bad(&format!(
                    "member {name} does not match its checksum or is cut short (the file is \
                     damaged: {e})"
                )))
            }
        }
        out.push((name, data));
    }
    Ok(out)
}

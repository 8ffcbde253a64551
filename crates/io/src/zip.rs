//! The zip container (stored members, CRC-32), shared by `.npz` files and projects.

use std::path::Path;

use crate::error::Result;

/// Writes a zip of stored (uncompressed) members, atomically.
pub fn write_zip(path: &Path, members: &[(String, Vec<u8>)]) -> Result<()> {
    crate::atomic::write_atomic(path, |w| {
        let mut central = Vec::new();
        let mut offset = 0u32;
        for (name, data) in members {
            let crc = crc32fast::hash(data);
            let mut local = Vec::new();
            local.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
            local.extend_from_slice(&[20, 0, 0, 0, 0, 0, 0, 0, 0x21, 0]); // version, flags, stored, time, date (1980-01-01)
            local.extend_from_slice(&crc.to_le_bytes());
            local.extend_from_slice(&(data.len() as u32).to_le_bytes());
            local.extend_from_slice(&(data.len() as u32).to_le_bytes());
            local.extend_from_slice(&(name.len() as u16).to_le_bytes());
            local.extend_from_slice(&0u16.to_le_bytes());
            local.extend_from_slice(name.as_bytes());
            w.write_all(&local)?;
            w.write_all(data)?;
            central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
            central.extend_from_slice(&[20, 0, 20, 0, 0, 0, 0, 0, 0, 0, 0x21, 0]);
            central.extend_from_slice(&crc.to_le_bytes());
            central.extend_from_slice(&(data.len() as u32).to_le_bytes());
            central.extend_from_slice(&(data.len() as u32).to_le_bytes());
            central.extend_from_slice(&(name.len() as u16).to_le_bytes());
            central.extend_from_slice(&[0; 12]); // extra, comment, disk, internal and external attributes
            central.extend_from_slice(&offset.to_le_bytes());
            central.extend_from_slice(name.as_bytes());
            offset = offset
                .checked_add((local.len() + data.len()) as u32)
                .ok_or_else(|| {
                    std::io::Error::other("the archive is over 4 GiB; export .mlat instead")
                })?;
        }
        w.write_all(&central)?;
        let mut end = Vec::new();
        end.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
        end.extend_from_slice(&[0, 0, 0, 0]);
        end.extend_from_slice(&(members.len() as u16).to_le_bytes());
        end.extend_from_slice(&(members.len() as u16).to_le_bytes());
        end.extend_from_slice(&(central.len() as u32).to_le_bytes());
        end.extend_from_slice(&offset.to_le_bytes());
        end.extend_from_slice(&0u16.to_le_bytes());
        w.write_all(&end)
    })
}

/// Reads the members of a zip of stored members (as [`write_zip`] writes).
pub fn read_zip(path: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    let b = crate::error::read_file(path)?;
    let bad = |m: &str| crate::error::malformed(path, m);
    let u16_at = |i: usize| {
        b.get(i..i + 2)
            .map(|x| u16::from_le_bytes(x.try_into().unwrap()) as usize)
    };
    let u32_at = |i: usize| {
        b.get(i..i + 4)
            .map(|x| u32::from_le_bytes(x.try_into().unwrap()) as usize)
    };
    let mut out = Vec::new();
    let mut i = 0;
    while u32_at(i) == Some(0x0403_4b50) {
        let method = u16_at(i + 8).ok_or_else(|| bad("truncated"))?;
        let size = u32_at(i + 18).ok_or_else(|| bad("truncated"))?;
        let nlen = u16_at(i + 26).ok_or_else(|| bad("truncated"))?;
        let xlen = u16_at(i + 28).ok_or_else(|| bad("truncated"))?;
        let name = b
            .get(i + 30..i + 30 + nlen)
            .ok_or_else(|| bad("truncated"))?;
        let name = String::from_utf8_lossy(name).to_string();
        let start = i + 30 + nlen + xlen;
        let data = b
            .get(start..start + size)
            .ok_or_else(|| bad("truncated member"))?;
        if method != 0 {
            return Err(bad("compressed members are not supported"));
        }
        let crc = u32_at(i + 14).ok_or_else(|| bad("truncated"))? as u32;
        if crc32fast::hash(data) != crc {
            return Err(bad(&format!(
                "member {name} does not match its checksum (the file is damaged)"
            )));
        }
        out.push((name, data.to_vec()));
        i = start + size;
    }
    if out.is_empty() {
        return Err(bad("not a zip archive of stored members"));
    }
    // the central directory and the end record close the archive: a file cut anywhere
    // after its last member lacks them
    let end = b.len().checked_sub(22).ok_or_else(|| bad("truncated"))?;
    let closed = u32_at(end) == Some(0x0605_4b50)
        && u16_at(end + 10) == Some(out.len())
        && u32_at(end + 16) == Some(i)
        && u32_at(end + 12).is_some_and(|size| i + size == end);
    if !closed {
        return Err(bad(
            "the archive's directory is missing or damaged (the file is truncated)",
        ));
    }
    Ok(out)
}

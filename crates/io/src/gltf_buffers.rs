//! A glTF file's bytes before any geometry is read: its declared version, its buffers
//! (read only up to their declared lengths) and every view and accessor inside them.

use std::path::Path;

/// The major version a glTF file declares: the binary container's version, or the JSON's
/// `asset.version` (a file with `meshes` as an object and no version is glTF 1.0).
pub(crate) fn gltf_major_version(bytes: &[u8]) -> Option<u32> {
    if bytes.len() >= 8 && &bytes[..4] == b"glTF" {
        return Some(u32::from_le_bytes(bytes[4..8].try_into().ok()?));
    }
    let j: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    match j["asset"]["version"].as_str() {
        Some(v) => v.split('.').next()?.trim().parse().ok(),
        None => j["meshes"].is_object().then_some(1),
    }
}

/// The buffers' bytes: a file named by a URI is read only up to the buffer's declared
/// byteLength (a URI naming an endless device, or a file far larger than declared, costs
/// no more than the declaration), and one shorter than declared is refused by name; data
/// URIs and the binary chunk go through the glTF crate.
pub(crate) fn import_buffers(
    doc: &gltf::Document,
    base: &Path,
    mut blob: Option<Vec<u8>>,
) -> std::result::Result<Vec<gltf::buffer::Data>, String> {
    use std::io::Read;
    let mut out = Vec::new();
    for b in doc.buffers() {
        let want = b.length();
        let data = match b.source() {
            gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => {
                let name = percent_decode(uri).unwrap_or_else(|| uri.to_string());
                let file = base.join(&name);
                let f = std::fs::File::open(&file).map_err(|e| {
                    format!("buffer {}: cannot open {} ({e})", b.index(), file.display())
                })?;
                let mut bytes = Vec::with_capacity(want.min(1 << 30));
                f.take(want as u64).read_to_end(&mut bytes).map_err(|e| {
                    format!("buffer {}: cannot read {} ({e})", b.index(), file.display())
                })?;
                if bytes.len() < want {
                    return Err(format!(
                        "buffer {} declares {want} bytes but {} holds {}: the file is truncated \
                         or malformed; export it again",
                        b.index(),
                        file.display(),
                        bytes.len()
                    ));
                }
                while bytes.len() % 4 != 0 {
                    bytes.push(0);
                }
                gltf::buffer::Data(bytes)
            }
            source => {
                let d = gltf::buffer::Data::from_source_and_blob(source, Some(base), &mut blob)
                    .map_err(|e| format!("buffer {}: {e}", b.index()))?;
                if d.0.len() < want {
                    return Err(format!(
                        "buffer {} declares {want} bytes but holds {}: the file is malformed; \
                         export it again",
                        b.index(),
                        d.0.len()
                    ));
                }
                d
            }
        };
        out.push(data);
    }
    Ok(out)
}

/// A URI's percent-decoding (None where a % does not start two hex digits or the bytes are
/// not UTF-8).
pub(crate) fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Every buffer view inside its buffer and every accessor inside its view: a file whose
/// data lies about its own size is malformed, not a mesh with fewer triangles.
pub(crate) fn check_bounds(
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(), String> {
    for v in doc.views() {
        let have = buffers.get(v.buffer().index()).map_or(0, |b| b.0.len());
        let end = v.offset().checked_add(v.length());
        if end.is_none_or(|e| e > have) {
            return Err(format!(
                "buffer view {} (bytes {} to {}) runs past the end of buffer {} ({have} bytes): \
                 the file is malformed; export it again",
                v.index(),
                v.offset(),
                v.offset().saturating_add(v.length()),
                v.buffer().index()
            ));
        }
    }
    for a in doc.accessors() {
        let (Some(v), n) = (a.view(), a.count()) else {
            continue;
        };
        if n == 0 {
            continue;
        }
        let size = a.size();
        let stride = v.stride().unwrap_or(size).max(size);
        let end = (n - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(size))
            .and_then(|x| x.checked_add(a.offset()));
        if end.is_none_or(|e| e > v.length()) {
            return Err(format!(
                "accessor {} ({n} elements of {size} bytes from byte {}) does not fit in buffer \
                 view {} ({} bytes): the file is malformed; export it again",
                a.index(),
                a.offset(),
                v.index(),
                v.length()
            ));
        }
    }
    Ok(())
}

//! VTK XML image data (`.vti`): the lattice as cell data, for ParaView.
//!
//! The image's cells are the lattice's sites: origin = the grid's corner, spacing = the
//! cell size, so cell (i, j, k) is centred where SPEC 1 puts site (i, j, k). Arrays:
//! `occupied`, `distance`, `normal` (3 components), `depth_weight`, `influence`, and per
//! channel `<name>_propagated` (NaN where undefined) and `<name>` (the final value); NaN (or
//! 0 for integers) outside the skin.

use std::path::Path;

use crate::error::Result;
use crate::sites::Sites;

pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// VTK's name of a per-site field's NumPy dtype (every field is `<u4` or `<f4`).
pub(crate) fn vtk_type(dtype: &str) -> &'static str {
    match dtype {
        "<u4" => "UInt32",
        _ => "Float32",
    }
}

/// One dense array of the image: its VTK type, components, the bytes of a cell outside the
/// skin, and how to append a site's.
type Dense<'a> = (
    String,
    &'static str,
    usize,
    Vec<u8>,
    crate::chunks::Fill<'a>,
);

/// Writes the `.vti` file (atomic), streaming every array (cells in linear order, sites
/// merged in): `occupied`, then the per-site fields of the other formats but the index,
/// 0 outside the skin for the distance and the normal, NaN for the rest.
pub fn write_vti(path: &Path, s: &dyn Sites) -> Result<()> {
    let g = s.grid();
    let cells = g.len();
    let mut arrays: Vec<Dense> = vec![(
        "occupied".into(),
        "UInt8",
        1,
        vec![0],
        crate::chunks::each(|_, b: &mut Vec<u8>| b.push(1)),
    )];
    for f in crate::chunks::fields(s) {
        if f.npz_name == "index" {
            continue;
        }
        let empty = if f.dtype == "<u4" || f.npz_name == "normal" {
            vec![0; 4 * f.components]
        } else {
            f32::NAN.to_le_bytes().to_vec()
        };
        arrays.push((
            xml_escape(&f.npz_name),
            vtk_type(f.dtype),
            f.components,
            empty,
            f.fill,
        ));
    }
    let [nx, ny, nz] = g.dims;
    let mut xml = String::new();
    xml.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    xml.push_str(&format!(
        "  <ImageData WholeExtent=\"0 {nx} 0 {ny} 0 {nz}\" Origin=\"{} {} {}\" Spacing=\"{h} {h} {h}\">\n    <Piece Extent=\"0 {nx} 0 {ny} 0 {nz}\">\n      <CellData Scalars=\"distance\" Vectors=\"normal\">\n",
        g.origin[0], g.origin[1], g.origin[2], h = g.cell_size
    ));
    let mut offset = 0usize;
    for (name, ty, comps, empty, _) in &arrays {
        xml.push_str(&format!(
            "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"appended\" offset=\"{offset}\"/>\n"
        ));
        offset += 8 + cells * empty.len();
    }
    xml.push_str(
        "      </CellData>\n    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _",
    );
    let sizes: Vec<[u8; 8]> = arrays
        .iter()
        .map(|a| ((cells * a.3.len()) as u64).to_le_bytes())
        .collect();
    let fills: Vec<_> = arrays
        .iter()
        .map(|(_, _, _, empty, fill)| crate::chunks::dense_fill(s, empty, &**fill))
        .collect();
    let segments: Vec<crate::chunks::Segment> = sizes
        .iter()
        .zip(&fills)
        .map(|(size, fill)| crate::chunks::Segment {
            before: size,
            count: cells,
            fill,
        })
        .collect();
    write_appended(path, &xml, &segments)
}

/// Writes a VTK XML file of raw appended data (atomic): `xml` up to the data's `_`, then
/// each array (its byte count, then its items; the arrays in one run of chunks), then the
/// closing tags.
pub(crate) fn write_appended(
    path: &Path,
    xml: &str,
    segments: &[crate::chunks::Segment],
) -> Result<()> {
    let tail = b"\n  </AppendedData>\n</VTKFile>\n";
    crate::atomic::write_atomic(path, |w| {
        w.write_all(xml.as_bytes())?;
        crate::chunks::write_segments(w, segments)?;
        w.write_all(tail)
    })
}

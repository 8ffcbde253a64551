//! VTK XML image data (`.vti`): the lattice as cell data, for ParaView.
//!
//! The image's cells are the lattice's sites: origin = the grid's corner, spacing = the
//! cell size, so cell (i, j, k) is centred where SPEC 1 puts site (i, j, k). Arrays:
//! `occupied`, `distance`, `normal` (3 components), `depth_weight`, `influence`, and per
//! channel `<name>_propagated` (NaN where undefined) and `<name>` (the final value); NaN (or
//! 0 for integers) outside the skin.

use std::path::Path;

use crate::error::Result;
use crate::sites::SiteArrays;

pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Writes the `.vti` file (atomic).
pub fn write_vti(path: &Path, s: &SiteArrays) -> Result<()> {
    let g = &s.grid;
    let cells = g.len();
    let dense_f32 = |vals: &dyn Fn(usize) -> f32| -> Vec<u8> {
        let mut d = vec![f32::NAN; cells];
        for (e, &l) in s.index.iter().enumerate() {
            d[l as usize] = vals(e);
        }
        d.iter().flat_map(|x| x.to_le_bytes()).collect()
    };
    let mut arrays: Vec<(String, &'static str, usize, Vec<u8>)> = Vec::new();
    let mut occ = vec![0u8; cells];
    let mut dist = vec![0u32; cells];
    let mut nrm = vec![0f32; cells * 3];
    for (e, &l) in s.index.iter().enumerate() {
        occ[l as usize] = 1;
        dist[l as usize] = s.distance[e];
        nrm[l as usize * 3..l as usize * 3 + 3].copy_from_slice(&s.normal[e]);
    }
    arrays.push(("occupied".into(), "UInt8", 1, occ));
    arrays.push((
        "distance".into(),
        "UInt32",
        1,
        dist.iter().flat_map(|x| x.to_le_bytes()).collect(),
    ));
    arrays.push((
        "normal".into(),
        "Float32",
        3,
        nrm.iter().flat_map(|x| x.to_le_bytes()).collect(),
    ));
    arrays.push((
        "depth_weight".into(),
        "Float32",
        1,
        dense_f32(&|e| s.depth_weight[e] as f32),
    ));
    arrays.push((
        "influence".into(),
        "Float32",
        1,
        dense_f32(&|e| s.influence[e]),
    ));
    for ch in &s.channels {
        let name = xml_escape(&ch.channel.name);
        arrays.push((
            format!("{name}_propagated"),
            "Float32",
            1,
            dense_f32(&|e| ch.propagated[e] as f32),
        ));
        arrays.push((
            name.clone(),
            "Float32",
            1,
            dense_f32(&|e| ch.values[e] as f32),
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
    for (name, ty, comps, data) in &arrays {
        xml.push_str(&format!(
            "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"appended\" offset=\"{offset}\"/>\n"
        ));
        offset += 8 + data.len();
    }
    xml.push_str(
        "      </CellData>\n    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _",
    );
    crate::atomic::write_atomic(path, |w| {
        w.write_all(xml.as_bytes())?;
        for (_, _, _, data) in &arrays {
            w.write_all(&(data.len() as u64).to_le_bytes())?;
            w.write_all(data)?;
        }
        w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
    })
}

//! VTK XML unstructured grid (`.vtu`): the occupied sites as hexahedra, for finite-element
//! users (ParaView reads it, meshio converts it to Abaqus, Gmsh and others).
//!
//! Site (i, j, k) is the cube from `origin + h (i, j, k)` to `origin + h (i + 1, j + 1,
//! k + 1)`, centred where SPEC 1 puts the site. Neighbouring cubes share their corner
//! points, so the mesh is conforming. Points are listed by their lattice corner index
//! `i + (nx + 1) (j + (ny + 1) k)`, increasing; cells follow the sites' linear order (the
//! order of the JSON export) in VTK's hexahedron order: the corners at z = k
//! counter-clockwise from (i, j), then those at z = k + 1 the same way. Cell data:
//! `site_index` (the linear index), `ijk`, `distance`, `normal` (3 components),
//! `depth_weight`, `influence`, and per channel `<name>_propagated` (NaN where undefined)
//! and `<name>` (the final value).

use std::path::Path;

use crate::error::Result;
use rayon::prelude::*;

use crate::sites::{each, Fill, Sites};

/// VTK's cell type of a linear hexahedron.
const VTK_HEXAHEDRON: u8 = 12;

/// The corner offsets of a hexahedron, in VTK's order.
const CORNERS: [[u64; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];

/// Writes the `.vtu` file (atomic).
pub fn write_vtu(path: &Path, s: &dyn Sites) -> Result<()> {
    let g = s.grid();
    let m = s.count();
    let [nx, ny, _] = g.dims.map(|d| d as u64);
    let (px, py) = (nx + 1, ny + 1);
    let site = |e: usize| s.ijk(e).map(|c| c as u64);
    let corner =
        |p: [u64; 3], c: [u64; 3]| (p[0] + c[0]) + px * ((p[1] + c[1]) + py * (p[2] + c[2]));
    // every corner of every site, sorted once: a point's index is its rank among them
    let mut points: Vec<u64> = (0..m)
        .into_par_iter()
        .flat_map_iter(|e| {
            let p = site(e);
            CORNERS.map(|c| corner(p, c))
        })
        .collect();
    points.par_sort_unstable();
    points.dedup();
    let point_of = |id: u64| points.binary_search(&id).expect("a corner of a site") as i64;
    let put = |b: &mut Vec<u8>, x: &[u8]| b.extend_from_slice(x);
    let cells = m;
    // every array as its length in bytes and how to append item e's bytes; all streamed
    let mut arrays: Vec<(String, &'static str, usize, usize, usize, Fill)> = Vec::new();
    // (name, VTK type, components, items, bytes an item, fill)
    arrays.push((
        "Points".into(),
        "Float64",
        3,
        points.len(),
        24,
        each(|e, b| {
            let id = points[e];
            let p = [id % px, (id / px) % py, id / (px * py)];
            for a in 0..3 {
                put(b, &(g.origin[a] + g.cell_size * p[a] as f64).to_le_bytes());
            }
        }),
    ));
    arrays.push((
        "connectivity".into(),
        "Int64",
        1,
        cells,
        64,
        each(|e, b| {
            let p = site(e);
            for c in CORNERS {
                put(b, &point_of(corner(p, c)).to_le_bytes());
            }
        }),
    ));
    arrays.push((
        "offsets".into(),
        "Int64",
        1,
        cells,
        8,
        each(|e, b| put(b, &(8 * (e as i64 + 1)).to_le_bytes())),
    ));
    arrays.push((
        "types".into(),
        "UInt8",
        1,
        cells,
        1,
        each(|_, b| b.push(VTK_HEXAHEDRON)),
    ));
    // cell data: the per-site fields of the other formats, the index as `site_index`,
    // followed by `ijk`
    let cell_data_from = arrays.len();
    for f in crate::sites::fields(s) {
        let index = f.npz_name == "index";
        let name = if index {
            "site_index".to_string()
        } else {
            crate::vti::xml_escape(&f.npz_name)
        };
        arrays.push((
            name,
            crate::vti::vtk_type(f.dtype),
            f.components,
            cells,
            4 * f.components,
            f.fill,
        ));
        if index {
            arrays.push((
                "ijk".into(),
                "Int32",
                3,
                cells,
                12,
                each(|e, b| {
                    for x in site(e) {
                        put(b, &(x as i32).to_le_bytes());
                    }
                }),
            ));
        }
    }
    let mut xml = String::new();
    xml.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n",
    );
    xml.push_str(&format!(
        "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{cells}\">\n",
        points.len()
    ));
    let mut offset = 0usize;
    for (k, (name, ty, comps, items, size, _)) in arrays.iter().enumerate() {
        match k {
            0 => xml.push_str("      <Points>\n"),
            1 => xml.push_str("      </Points>\n      <Cells>\n"),
            _ if k == cell_data_from => xml.push_str(
                "      </Cells>\n      <CellData Scalars=\"distance\" Vectors=\"normal\">\n",
            ),
            _ => {}
        }
        xml.push_str(&format!(
            "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" \
             format=\"appended\" offset=\"{offset}\"/>\n"
        ));
        offset += 8 + items * size;
    }
    xml.push_str(
        "      </CellData>\n    </Piece>\n  </UnstructuredGrid>\n  \
         <AppendedData encoding=\"raw\">\n   _",
    );
    crate::atomic::write_atomic(path, |w| {
        w.write_all(xml.as_bytes())?;
        for (_, _, _, items, size, fill) in &arrays {
            w.write_all(&((items * size) as u64).to_le_bytes())?;
            crate::sites::write_field(w, *items, &**fill)?;
        }
        w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sites::{ChannelArrays, SiteArrays};
    use marrow_lattice::{Channel, Grid, Scale};

    /// The `DataArray`s of a file this module wrote: (name, type, components, raw bytes).
    fn arrays(file: &[u8]) -> Vec<(String, String, usize, Vec<u8>)> {
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let base = file
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("appended data")
            + marker.len();
        let head = String::from_utf8_lossy(&file[..base]).to_string();
        let attr = |tag: &str, key: &str| -> String {
            let k = format!("{key}=\"");
            let i = tag.find(&k).unwrap() + k.len();
            tag[i..i + tag[i..].find('"').unwrap()].to_string()
        };
        head.split("<DataArray ")
            .skip(1)
            .map(|tag| {
                let off: usize = attr(tag, "offset").parse().unwrap();
                let len = u64::from_le_bytes(file[base + off..base + off + 8].try_into().unwrap());
                let data = file[base + off + 8..base + off + 8 + len as usize].to_vec();
                (
                    attr(tag, "Name"),
                    attr(tag, "type"),
                    attr(tag, "NumberOfComponents").parse().unwrap(),
                    data,
                )
            })
            .collect()
    }

    /// Three sites of a 3 x 2 x 2 grid, (0,0,0), (1,0,0) and (1,1,0): cubes sharing a face
    /// each with the middle one, so 16 points (3 x 2 x 2 for the first two, 4 more for the
    /// third), every shared corner listed once.
    #[test]
    fn three_sites_are_three_hexahedra_on_sixteen_shared_points() {
        let channel = Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
        let s = SiteArrays {
            grid: Grid {
                origin: [1.0, 2.0, 3.0],
                cell_size: 0.5,
                dims: [3, 2, 2],
            },
            resolution: 3,
            d_max: 1,
            tau: 0.0,
            normals: "lattice".into(),
            index: vec![0, 1, 4],
            distance: vec![1, 1, 1],
            normal: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            depth_weight: vec![1.0, 1.0, 1.0],
            influence: vec![0.5, 0.25, 1.0],
            channels: vec![ChannelArrays {
                channel,
                map: None,
                propagated: vec![20.0, f64::NAN, 40.0],
                values: vec![20.0, 10.0, 40.0],
            }],
        };
        let dir = std::env::temp_dir().join(format!("marrow-vtu-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("three.vtu");
        write_vtu(&path, &s).unwrap();
        let file = std::fs::read(&path).unwrap();
        let head = String::from_utf8_lossy(&file[..600]).to_string();
        assert!(
            head.contains("NumberOfPoints=\"16\" NumberOfCells=\"3\""),
            "{head}"
        );
        let a = arrays(&file);
        let get = |n: &str| a.iter().find(|x| x.0 == n).unwrap_or_else(|| panic!("{n}"));
        let f64s = |b: &[u8]| {
            b.chunks(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect::<Vec<_>>()
        };
        let i64s = |b: &[u8]| {
            b.chunks(8)
                .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                .collect::<Vec<_>>()
        };
        let f32s = |b: &[u8]| {
            b.chunks(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect::<Vec<_>>()
        };
        let points = f64s(&get("Points").3);
        assert_eq!(points.len(), 16 * 3);
        let conn = i64s(&get("connectivity").3);
        assert_eq!(conn.len(), 24);
        assert_eq!(i64s(&get("offsets").3), vec![8, 16, 24]);
        assert_eq!(get("types").3, vec![12u8; 3]);
        // each cell's corners in VTK's order, at the cube of its site
        for (c, ijk) in [[0, 0, 0], [1, 0, 0], [1, 1, 0]].iter().enumerate() {
            for (k, off) in CORNERS.iter().enumerate() {
                let p = conn[8 * c + k] as usize;
                let want = [0, 1, 2].map(|a| [1.0, 2.0, 3.0][a] + 0.5 * (ijk[a] + off[a]) as f64);
                assert_eq!(&points[3 * p..3 * p + 3], &want, "cell {c} corner {k}");
            }
        }
        // the middle cube shares its -x face with the first, its +y face with the third
        let corners = |c: usize| conn[8 * c..8 * c + 8].to_vec();
        let shared =
            |a: usize, b: usize| corners(a).iter().filter(|p| corners(b).contains(p)).count();
        assert_eq!((shared(0, 1), shared(1, 2), shared(0, 2)), (4, 4, 2));
        assert_eq!(get("ijk").2, 3);
        assert_eq!(get("normal").2, 3);
        assert_eq!(f32s(&get("influence").3), vec![0.5, 0.25, 1.0]);
        assert_eq!(f32s(&get("stiffness").3), vec![20.0, 10.0, 40.0]);
        let p = f32s(&get("stiffness_propagated").3);
        assert!(p[0] == 20.0 && p[1].is_nan() && p[2] == 40.0);
    }
}

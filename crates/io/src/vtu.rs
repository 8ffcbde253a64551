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

use crate::chunks::{each, Fill};
use crate::sites::Sites;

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
    let site = |e: usize| s.ijk(e).map(|c| c as u64);
    let corners = Corners::new(s);
    let put = |b: &mut Vec<u8>, x: &[u8]| b.extend_from_slice(x);
    let cells = m;
    // every array as its length in bytes and how to append item e's bytes; all streamed
    let mut arrays: Vec<(String, &'static str, usize, usize, usize, Fill)> = Vec::new();
    // (name, VTK type, components, items, bytes an item, fill)
    arrays.push((
        "Points".into(),
        "Float64",
        3,
        corners.count,
        24,
        Box::new(|a, end, b| {
            corners.each_from(a, end - a, |p| {
                for a in 0..3 {
                    put(b, &(g.origin[a] + g.cell_size * p[a] as f64).to_le_bytes());
                }
            })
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
                let at = [0, 1, 2].map(|a| (p[a] + c[a]) as usize);
                put(b, &(corners.rank(at) as i64).to_le_bytes());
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
    for f in crate::chunks::fields(s) {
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
        corners.count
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
    let sizes: Vec<[u8; 8]> = arrays
        .iter()
        .map(|a| ((a.3 * a.4) as u64).to_le_bytes())
        .collect();
    let segments: Vec<crate::chunks::Segment> = arrays
        .iter()
        .zip(&sizes)
        .map(|((_, _, _, items, _, fill), size)| crate::chunks::Segment {
            before: size,
            count: *items,
            fill: &**fill,
        })
        .collect();
    crate::vti::write_appended(path, &xml, &segments)
}

/// The lattice corners some site has, one bit a corner in rows of whole words (a corner row
/// along x at each (j, k)), with the count of corners before each word: a point's index,
/// its rank among the corners in increasing corner index, is a lookup and a popcount. (The
/// sort of every site's eight corners it replaces took 150 MB at N = 256 and most of the
/// export's time.)
struct Corners {
    /// Corners a side: the grid's dims plus one.
    dims: [usize; 3],
    /// Words a row.
    row: usize,
    bits: Vec<u64>,
    /// Corners set in the words before each word.
    before: Vec<u64>,
    /// Corners set.
    count: usize,
}

impl Corners {
    fn new(s: &dyn Sites) -> Corners {
        let [nx, ny, nz] = s.grid().dims;
        // the sites, one bit a site in rows of whole words, plane by plane in parallel (a
        // plane's sites are a range of the export order)
        let srow = nx.div_ceil(64);
        let first_from = |l: usize| crate::chunks::first_from(s, l);
        let mut sites = vec![0u64; srow * ny * nz];
        if srow > 0 && ny > 0 {
            sites
                .par_chunks_mut(srow * ny)
                .enumerate()
                .for_each(|(k, plane)| {
                    for e in first_from(k * nx * ny)..first_from((k + 1) * nx * ny) {
                        let [i, j, _] = s.ijk(e);
                        plane[j * srow + i / 64] |= 1 << (i % 64);
                    }
                });
        }
        // a corner is set where one of the (up to) eight sites around it is: each corner
        // row is the sites' rows at j - 1, j and k - 1, k, each spread by one along x
        let dims = [nx + 1, ny + 1, nz + 1];
        let row = dims[0].div_ceil(64);
        let mut bits = vec![0u64; row * dims[1] * dims[2]];
        bits.par_chunks_mut(row * dims[1])
            .enumerate()
            .for_each(|(ck, plane)| {
                for (cj, out) in plane.chunks_mut(row).enumerate() {
                    for k in ck.saturating_sub(1)..(ck + 1).min(nz) {
                        for j in cj.saturating_sub(1)..(cj + 1).min(ny) {
                            let from = (k * ny + j) * srow;
                            for (w, &x) in sites[from..from + srow].iter().enumerate() {
                                out[w] |= x | (x << 1);
                                if w + 1 < row {
                                    out[w + 1] |= x >> 63;
                                }
                            }
                        }
                    }
                }
            });
        let mut before = Vec::with_capacity(bits.len());
        let mut count = 0u64;
        for w in &bits {
            before.push(count);
            count += w.count_ones() as u64;
        }
        Corners {
            dims,
            row,
            bits,
            before,
            count: count as usize,
        }
    }

    /// The index of corner (i, j, k), which must be set.
    #[inline]
    fn rank(&self, [i, j, k]: [usize; 3]) -> u64 {
        let w = (k * self.dims[1] + j) * self.row + i / 64;
        self.before[w] + (self.bits[w] & ((1u64 << (i % 64)) - 1)).count_ones() as u64
    }

    /// Gives `to` the (i, j, k) of `n` corners from index `first` on, in order.
    fn each_from(&self, first: usize, n: usize, mut to: impl FnMut([u64; 3])) {
        let first = first as u64;
        // the word holding corner `first`: the last one with fewer corners before it
        let mut w = self
            .before
            .partition_point(|&b| b <= first)
            .saturating_sub(1);
        let mut skip = first - self.before.get(w).copied().unwrap_or(0);
        let mut left = n;
        while left > 0 && w < self.bits.len() {
            let mut x = self.bits[w];
            let (row, at) = (w / self.row, (w % self.row) * 64);
            let (j, k) = (row % self.dims[1], row / self.dims[1]);
            while x != 0 && left > 0 {
                let b = x.trailing_zeros() as usize;
                x &= x - 1;
                if skip > 0 {
                    skip -= 1;
                    continue;
                }
                to([(at + b) as u64, j as u64, k as u64]);
                left -= 1;
            }
            w += 1;
        }
    }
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

    /// The corners' numbering is the rank among every site's corners sorted (what the writer
    /// did before): on random sites of a grid 130 sites wide (rows of three words, a corner
    /// row one bit longer than a site row) and on a full one, each point listed once and in
    /// order.
    #[test]
    fn corners_are_numbered_as_their_sorted_list() {
        for (dims, fill) in [([130, 5, 4], 3u64), ([64, 3, 2], 1), ([1, 1, 1], 1)] {
            let grid = Grid {
                origin: [0.0; 3],
                cell_size: 1.0,
                dims,
            };
            let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
            let index: Vec<u32> = (0..grid.len() as u32)
                .filter(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x.is_multiple_of(fill)
                })
                .collect();
            let m = index.len();
            let s = SiteArrays {
                grid,
                resolution: 8,
                d_max: 2,
                tau: 0.0,
                normals: "lattice".into(),
                index,
                distance: vec![1; m],
                normal: vec![[1.0, 0.0, 0.0]; m],
                depth_weight: vec![1.0; m],
                influence: vec![1.0; m],
                channels: vec![],
            };
            let [px, py] = [dims[0] + 1, dims[1] + 1];
            let id = |p: [usize; 3]| p[0] + px * (p[1] + py * p[2]);
            let mut sorted: Vec<usize> = (0..m)
                .flat_map(|e| {
                    let p = s.ijk(e);
                    CORNERS.map(|c| id([0, 1, 2].map(|a| p[a] + c[a] as usize)))
                })
                .collect();
            sorted.sort_unstable();
            sorted.dedup();
            let corners = Corners::new(&s);
            assert_eq!(corners.count, sorted.len(), "{dims:?}");
            for (r, &c) in sorted.iter().enumerate() {
                let p = [c % px, (c / px) % py, c / (px * py)];
                assert_eq!(corners.rank(p), r as u64, "{dims:?} corner {p:?}");
            }
            // listed from anywhere, in order
            let firsts = [0, 1, 63, 64, 65, sorted.len() / 2, sorted.len() - 1];
            for first in firsts.into_iter().filter(|&f| f < sorted.len()) {
                let mut got = Vec::new();
                corners.each_from(first, 70, |p| got.push(id(p.map(|c| c as usize))));
                let want = &sorted[first..(first + 70).min(sorted.len())];
                assert_eq!(got, want, "{dims:?} from {first}");
            }
        }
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

//! The writer read back by a reader written here from the same format description (the
//! integration test `a_vdb_export_reads_back_in_openvdb_as_the_json_export` reads it with
//! OpenVDB itself).

use std::collections::BTreeMap;
use std::io::Read;

use super::*;
use crate::sites::{ChannelArrays, SiteArrays};
use marrow_lattice::{Channel, Grid, Scale};

/// A metadata map as read: name to (type name, raw bytes).
type MetaMap = BTreeMap<String, (String, Vec<u8>)>;

/// A little-endian reader over a file's bytes.
struct In<'a> {
    b: &'a [u8],
    at: usize,
}

impl In<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        s
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let n = self.u32() as usize;
        String::from_utf8(self.take(n).to_vec()).unwrap()
    }
    fn words(&mut self, n: usize) -> Vec<u64> {
        (0..n)
            .map(|_| u64::from_le_bytes(self.take(8).try_into().unwrap()))
            .collect()
    }
    /// A metadata map: name to (type, raw bytes).
    fn meta(&mut self) -> MetaMap {
        let n = self.u32();
        (0..n)
            .map(|_| {
                let name = self.string();
                let ty = self.string();
                let len = self.u32() as usize;
                (name, (ty, self.take(len).to_vec()))
            })
            .collect()
    }
    /// `readCompressedValues` for mask-compressed data with no inactive values stored:
    /// the metadata byte, then `count` values of `size` bytes, zipped or not.
    fn values(&mut self, zip: bool, count: usize, size: usize) -> Vec<u8> {
        assert_eq!(self.take(1)[0], NO_MASK_OR_INACTIVE_VALS);
        if !zip {
            return self.take(count * size).to_vec();
        }
        let n = self.i64();
        if n <= 0 {
            assert_eq!((-n) as usize, count * size);
            return self.take((-n) as usize).to_vec();
        }
        let mut out = Vec::new();
        flate2::read::ZlibDecoder::new(self.take(n as usize))
            .read_to_end(&mut out)
            .unwrap();
        assert_eq!(out.len(), count * size);
        out
    }
}

fn bits(words: &[u64]) -> Vec<usize> {
    (0..words.len() * 64)
        .filter(|&n| words[n >> 6] >> (n & 63) & 1 == 1)
        .collect()
}

/// A grid as read: its type, metadata, transform and active voxels (ijk to value bytes).
struct ReadGrid {
    ty: String,
    meta: MetaMap,
    translation: [f64; 3],
    scale: [f64; 3],
    voxels: BTreeMap<[i32; 3], Vec<u8>>,
}

/// Reads a whole file: its metadata and its grids by name, checking the stream offsets on
/// the way.
fn read(b: &[u8]) -> (MetaMap, BTreeMap<String, ReadGrid>) {
    let mut r = In { b, at: 0 };
    assert_eq!(r.i64(), MAGIC);
    assert_eq!(r.u32(), 224);
    assert_eq!((r.u32(), r.u32()), (10, 0));
    assert_eq!(r.take(1)[0], 1, "grid offsets");
    let uuid = String::from_utf8(r.take(36).to_vec()).unwrap();
    assert_eq!(uuid.matches('-').count(), 4, "{uuid}");
    let file_meta = r.meta();
    let count = r.i32();
    let mut grids = BTreeMap::new();
    for _ in 0..count {
        let name = r.string();
        let ty = r.string();
        assert_eq!(r.string(), "", "no instance parent");
        let (grid_pos, block_pos, end_pos) = (r.i64(), r.i64(), r.i64());
        assert_eq!(grid_pos as usize, r.at, "{name}: grid position");
        let flags = r.u32();
        assert!(flags & COMPRESS_ACTIVE_MASK != 0);
        let zip = flags & COMPRESS_ZIP != 0;
        let meta = r.meta();
        assert_eq!(r.string(), "UniformScaleTranslateMap");
        let translation = [r.f64(), r.f64(), r.f64()];
        let scale = [r.f64(), r.f64(), r.f64()];
        let h = scale[0];
        for want in [h, 1.0 / h, 1.0 / (h * h), 0.5 / h] {
            assert_eq!(
                [r.f64(), r.f64(), r.f64()],
                [want; 3],
                "{name}: derived scales"
            );
        }
        let size = if ty == "Tree_vec3s_5_4_3" { 12 } else { 4 };
        assert_eq!(r.u32(), 1, "buffer count");
        assert_eq!(r.take(size), vec![0u8; size], "background 0");
        assert_eq!(r.u32(), 0, "no root tiles");
        let uppers = r.u32();
        // topology: leaf origins and masks, in the order their buffers follow
        let mut leaves: Vec<([i32; 3], Vec<u64>)> = Vec::new();
        for _ in 0..uppers {
            let origin = [r.i32(), r.i32(), r.i32()];
            let child = r.words(512);
            assert!(r.words(512).iter().all(|&w| w == 0), "no active tiles");
            assert!(r.values(zip, 0, size).is_empty());
            for n in bits(&child) {
                let lo = [
                    origin[0] + ((n >> 10) as i32) * 128,
                    origin[1] + (((n >> 5) & 31) as i32) * 128,
                    origin[2] + ((n & 31) as i32) * 128,
                ];
                let child = r.words(64);
                assert!(r.words(64).iter().all(|&w| w == 0));
                assert!(r.values(zip, 0, size).is_empty());
                for m in bits(&child) {
                    let o = [
                        lo[0] + ((m >> 8) as i32) * 8,
                        lo[1] + (((m >> 4) & 15) as i32) * 8,
                        lo[2] + ((m & 15) as i32) * 8,
                    ];
                    leaves.push((o, r.words(8)));
                }
            }
        }
        assert_eq!(block_pos as usize, r.at, "{name}: block position");
        let mut voxels = BTreeMap::new();
        for (o, mask) in leaves {
            assert_eq!(r.words(8), mask, "a leaf's buffer repeats its mask");
            let on = bits(&mask);
            let data = r.values(zip, on.len(), size);
            for (q, n) in on.into_iter().enumerate() {
                let p = [
                    o[0] + (n >> 6) as i32,
                    o[1] + ((n >> 3) & 7) as i32,
                    o[2] + (n & 7) as i32,
                ];
                voxels.insert(p, data[q * size..(q + 1) * size].to_vec());
            }
        }
        assert_eq!(end_pos as usize, r.at, "{name}: end position");
        grids.insert(
            name,
            ReadGrid {
                ty,
                meta,
                translation,
                scale,
                voxels,
            },
        );
    }
    assert_eq!(r.at, b.len(), "nothing after the last grid");
    (file_meta, grids)
}

/// Four sites of a 200 x 3 x 2 grid in three leaves, two lower nodes and one upper node:
/// (0,0,0) and (1,0,0) share a leaf, (9,0,1) is the next leaf along x, (130,2,1) is in the
/// next 128-wide lower node.
fn four_sites() -> SiteArrays {
    let channel = Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
    let lin = |[i, j, k]: [u32; 3]| i + 200 * (j + 3 * k);
    let sites = [[0, 0, 0], [1, 0, 0], [9, 0, 1], [130, 2, 1]];
    let mut index: Vec<u32> = sites.iter().map(|&p| lin(p)).collect();
    index.sort();
    assert_eq!(index, vec![0, 1, 609, 1130]);
    SiteArrays {
        grid: Grid {
            origin: [1.0, 2.0, 3.0],
            cell_size: 0.5,
            dims: [200, 3, 2],
        },
        resolution: 200,
        d_max: 2,
        tau: 0.25,
        normals: "lattice".into(),
        index,
        distance: vec![1, 2, 1, 1],
        normal: vec![
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.6, 0.8, 0.0],
        ],
        depth_weight: vec![1.0; 4],
        influence: vec![0.5, 0.25, 1.0, 0.125],
        channels: vec![ChannelArrays {
            channel,
            map: None,
            propagated: vec![20.0, f64::NAN, 40.0, 30.0],
            values: vec![20.0, 10.0, 40.0, 30.0],
        }],
    }
}

#[test]
fn keys_follow_openvdbs_node_offsets() {
    // leaf voxel: x << 6 | y << 3 | z; lower child: x << 8 | y << 4 | z (in 8s); upper
    // child: x << 10 | y << 5 | z (in 128s)
    assert_eq!(key([1, 2, 3]), (1 << 6) | (2 << 3) | 3);
    assert_eq!(key([8, 0, 0]), 1 << (9 + 8));
    assert_eq!(key([0, 0, 8]), 1 << 9);
    assert_eq!(key([128, 0, 0]), 1 << (21 + 10));
    assert_eq!(key([0, 128, 0]), 1 << (21 + 5));
    assert_eq!(key([4096, 0, 0]), 1 << (36 + 8));
    // x is the slowest axis everywhere
    assert!(key([1, 0, 0]) > key([0, 7, 7]));
    assert!(key([8, 0, 0]) > key([7, 127, 127]));
}

#[test]
fn four_sites_read_back_as_three_leaves_with_their_values() {
    let s = four_sites();
    let dir = std::env::temp_dir().join(format!("marrow-vdb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for compression in [VdbCompression::None, VdbCompression::Zip] {
        let path = dir.join(format!("four-{compression:?}.vdb"));
        write_vdb_with(&path, &s, compression).unwrap();
        let (file_meta, grids) = read(&std::fs::read(&path).unwrap());
        assert_eq!(
            file_meta["resolution"],
            ("int32".into(), 200i32.to_le_bytes().to_vec())
        );
        assert_eq!(file_meta["normals"], ("string".into(), b"lattice".to_vec()));
        assert_eq!(
            grids.keys().collect::<Vec<_>>(),
            ["distance", "influence", "normal", "stiffness"]
        );
        let f32s = |g: &ReadGrid| -> BTreeMap<[i32; 3], Vec<f32>> {
            g.voxels
                .iter()
                .map(|(p, b)| {
                    let v = b
                        .chunks(4)
                        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                        .collect();
                    (*p, v)
                })
                .collect()
        };
        let want = |vals: [Vec<f32>; 4]| -> BTreeMap<[i32; 3], Vec<f32>> {
            [[0, 0, 0], [1, 0, 0], [9, 0, 1], [130, 2, 1]]
                .into_iter()
                .zip(vals)
                .collect()
        };
        let st = &grids["stiffness"];
        assert_eq!(st.ty, "Tree_float_5_4_3");
        assert_eq!(
            f32s(st),
            want([vec![20.0], vec![10.0], vec![40.0], vec![30.0]])
        );
        assert_eq!(st.meta["unit"], ("string".into(), b"kPa".to_vec()));
        assert_eq!(st.meta["scale"], ("string".into(), b"log".to_vec()));
        let range: Vec<u8> = [1.0f64, 1000.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        assert_eq!(st.meta["range"], ("vec2d".into(), range));
        let bbox = |v: [i32; 3]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        assert_eq!(st.meta["file_bbox_min"].1, bbox([0, 0, 0]));
        assert_eq!(st.meta["file_bbox_max"].1, bbox([130, 2, 1]));
        assert_eq!(st.meta["file_voxel_count"].1, 4i64.to_le_bytes());
        assert_eq!(
            f32s(&grids["distance"]),
            want([vec![1.0], vec![2.0], vec![1.0], vec![1.0]])
        );
        assert_eq!(
            f32s(&grids["influence"]),
            want([vec![0.5], vec![0.25], vec![1.0], vec![0.125]])
        );
        let n = &grids["normal"];
        assert_eq!(n.ty, "Tree_vec3s_5_4_3");
        assert_eq!(n.meta["vector_type"].1, b"covariant_normalize".to_vec());
        assert_eq!(
            f32s(n),
            want([
                vec![1.0, 0.0, 0.0],
                vec![0.0, 1.0, 0.0],
                vec![0.0, 0.0, 1.0],
                vec![0.6, 0.8, 0.0]
            ])
        );
        // voxel (i, j, k) at origin + h (i + 1/2, j + 1/2, k + 1/2)
        for g in grids.values() {
            assert_eq!(g.translation, [1.25, 2.25, 3.25]);
            assert_eq!(g.scale, [0.5; 3]);
        }
    }
}

#[test]
fn an_empty_lattice_writes_grids_with_no_nodes() {
    let mut s = four_sites();
    s.index.clear();
    s.distance.clear();
    s.normal.clear();
    s.depth_weight.clear();
    s.influence.clear();
    s.channels[0].values.clear();
    s.channels[0].propagated.clear();
    let dir = std::env::temp_dir().join(format!("marrow-vdb-empty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("empty.vdb");
    write_vdb(&path, &s).unwrap();
    let (_, grids) = read(&std::fs::read(&path).unwrap());
    assert_eq!(grids.len(), 4);
    assert!(grids.values().all(|g| g.voxels.is_empty()));
}

/// A lattice spanning two root children (x past 4096) keeps them in OpenVDB's order.
#[test]
fn sites_past_4096_go_to_a_second_upper_node() {
    let mut s = four_sites();
    s.grid.dims = [4100, 1, 1];
    s.index = vec![3, 4097];
    s.distance = vec![1, 1];
    s.normal = vec![[1.0, 0.0, 0.0]; 2];
    s.depth_weight = vec![1.0; 2];
    s.influence = vec![0.0; 2];
    s.channels[0].values = vec![5.0, 7.0];
    s.channels[0].propagated = vec![5.0, 7.0];
    let dir = std::env::temp_dir().join(format!("marrow-vdb-wide-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("wide.vdb");
    write_vdb(&path, &s).unwrap();
    let (_, grids) = read(&std::fs::read(&path).unwrap());
    let st = &grids["stiffness"];
    let got: Vec<([i32; 3], f32)> = st
        .voxels
        .iter()
        .map(|(p, b)| (*p, f32::from_le_bytes(b[..4].try_into().unwrap())))
        .collect();
    assert_eq!(got, vec![([3, 0, 0], 5.0), ([4097, 0, 0], 7.0)]);
}

/// `unkey` undoes `key` over every bit of each axis's 16.
#[test]
fn a_key_gives_back_its_coordinates() {
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    for _ in 0..10_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let p = [x & 0xffff, (x >> 16) & 0xffff, (x >> 32) & 0xffff];
        assert_eq!(unkey(key(p)), p);
    }
    assert_eq!(unkey(key([65535, 0, 4096])), [65535, 0, 4096]);
}

/// A ball of more sites than a chunk of the unpacked writer holds (so leaves straddle the
/// chunks' ends), each with values of its own: both packings read back with every site's
/// values at its (i, j, k), and the same grids.
#[test]
fn a_ball_of_many_chunks_reads_back_site_for_site_in_both_packings() {
    let n = 64u32;
    let mut index = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let d = [i, j, k].map(|c| c as f64 - 31.5);
                if d.iter().map(|x| x * x).sum::<f64>() < 30.0 * 30.0 {
                    index.push(i + n * (j + n * k));
                }
            }
        }
    }
    let m = index.len();
    assert!(m > 2 * crate::chunks::CHUNK, "{m} sites");
    let mut s = four_sites();
    s.grid.dims = [n as usize; 3];
    s.distance = (0..m as u32).map(|e| e % 23).collect();
    s.normal = (0..m)
        .map(|e| [e as f32, -(e as f32), 0.5 * e as f32])
        .collect();
    s.depth_weight = vec![1.0; m];
    s.influence = (0..m).map(|e| 1.0 / (1 + e) as f32).collect();
    s.channels[0].values = (0..m).map(|e| 1.0 + e as f64).collect();
    s.channels[0].propagated = s.channels[0].values.clone();
    s.index = index;
    let dir = std::env::temp_dir().join(format!("marrow-vdb-ball-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut read_back = Vec::new();
    for compression in [VdbCompression::None, VdbCompression::Zip] {
        let path = dir.join(format!("ball-{compression:?}.vdb"));
        write_vdb_with(&path, &s, compression).unwrap();
        let (_, grids) = read(&std::fs::read(&path).unwrap());
        for e in 0..m {
            let p = s.ijk(e).map(|c| c as i32);
            let f = |name: &str| grids[name].voxels[&p].clone();
            let f32s = |x: &[f32]| x.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>();
            assert_eq!(f("distance"), f32s(&[s.distance[e] as f32]), "{e}");
            assert_eq!(f("influence"), f32s(&[s.influence[e]]), "{e}");
            assert_eq!(f("normal"), f32s(&s.normal[e]), "{e}");
            assert_eq!(f("stiffness"), f32s(&[(1 + e) as f32]), "{e}");
        }
        assert!(grids.values().all(|g| g.voxels.len() == m));
        read_back.push(grids.into_values().map(|g| g.voxels).collect::<Vec<_>>());
    }
    assert!(read_back[0] == read_back[1]);
    std::fs::remove_dir_all(&dir).unwrap();
}

//! OpenVDB (`.vdb`): the volume format Houdini, Blender and Maya read natively, written from
//! the format as OpenVDB 10 writes it (file format 224), since no Rust crate writes it.
//!
//! One grid per channel (its final value, `Tree_float_5_4_3`, named by the channel, with
//! `unit`, `range` (min, max), `default` and `scale` as grid metadata), then `distance` and
//! `influence` (float grids) and `normal` (a `Tree_vec3s_5_4_3` grid whose `vector_type` is
//! `covariant_normalize`). Voxel (i, j, k) of every grid is site (i, j, k): the transform is a
//! `UniformScaleTranslateMap` of scale h and translation `origin + h / 2`, so OpenVDB's voxel
//! centres (integer index coordinates) fall on SPEC 1's site centres
//! `origin + h (i + 0.5, j + 0.5, k + 0.5)`. Only occupied sites are active; every inactive
//! voxel holds the background, 0. File metadata: `creator`, `resolution`, `d_max`, `tau`,
//! `normals`.
//!
//! Layout, as `openvdb::io::Archive` writes it: the header (magic, format version, library
//! version, "has grid offsets", a 36-character UUID), the file's metadata, the grid count,
//! then per grid its descriptor (unique name, type, instance parent), its three stream
//! offsets, the compression flags, its metadata, its transform, its topology (root, internal
//! and leaf node masks, depth first) and its leaf buffers. Compression is "active values"
//! (only active voxels' values are stored) with zlib on every buffer by default, what
//! OpenVDB built without Blosc writes and every reader accepts; [`VdbCompression::None`]
//! leaves the zlib out.

use std::io::Write;
use std::ops::Range;
use std::path::Path;

use rayon::prelude::*;

use crate::error::{IoError, Result};
use crate::sites::{Quantity, Sites};

/// The format's magic number (`"VDB "` little-endian, as an int64).
const MAGIC: i64 = 0x5644_4220;
/// File format version: 224, OpenVDB 6 to 12's (multi-pass I/O).
const FILE_VERSION: u32 = 224;
/// The library version written (the format of OpenVDB 10, Debian's).
const LIBRARY_VERSION: (u32, u32) = (10, 0);
const COMPRESS_ZIP: u32 = 0x1;
const COMPRESS_ACTIVE_MASK: u32 = 0x2;
/// `NO_MASK_OR_INACTIVE_VALS`: every inactive value is the background, only active values
/// follow.
const NO_MASK_OR_INACTIVE_VALS: u8 = 0;

/// How the buffers are packed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VdbCompression {
    /// Active values only, uncompressed.
    None,
    /// Active values only, each buffer zlib-compressed (OpenVDB's `COMPRESS_ZIP`).
    Zip,
}

/// Writes the `.vdb` file (atomic), zlib-compressed.
pub fn write_vdb(path: &Path, s: &dyn Sites) -> Result<()> {
    write_vdb_with(path, s, VdbCompression::Zip)
}

/// [`write_vdb`] with the compression chosen.
pub fn write_vdb_with(path: &Path, s: &dyn Sites, compression: VdbCompression) -> Result<()> {
    if s.grid().dims.iter().any(|&d| d >= 1 << 16) {
        return Err(IoError::Export {
            path: path.to_owned(),
            message: format!(
                "a lattice of {:?} sites is too large for the VDB writer (at most 65535 a \
                 side); bake at a lower resolution",
                s.grid().dims
            ),
        });
    }
    let tree = Tree::build(s);
    let mut grids: Vec<GridSpec> = Vec::new();
    for k in 0..s.channel_count() {
        let c = s.channel(k);
        grids.push(GridSpec {
            name: c.name.clone(),
            meta: vec![
                ("unit".into(), Meta::Str(c.unit.clone())),
                ("range".into(), Meta::Vec2d([c.min, c.max])),
                ("default".into(), Meta::F64(c.default)),
                ("scale".into(), Meta::Str(c.scale.name().into())),
            ],
            values: Values::Channel(k),
        });
    }
    grids.push(GridSpec {
        name: "distance".into(),
        meta: vec![(
            "description".into(),
            Meta::Str("SPEC 3's surface distance d, in sites".into()),
        )],
        values: Values::Distance,
    });
    grids.push(GridSpec {
        name: "influence".into(),
        meta: vec![(
            "description".into(),
            Meta::Str("dot(m, n), 0 outside every influence area".into()),
        )],
        values: Values::Influence,
    });
    grids.push(GridSpec {
        name: "normal".into(),
        meta: vec![(
            "vector_type".into(),
            Meta::Str("covariant_normalize".into()),
        )],
        values: Values::Normal,
    });
    let flags = match compression {
        VdbCompression::None => COMPRESS_ACTIVE_MASK,
        VdbCompression::Zip => COMPRESS_ACTIVE_MASK | COMPRESS_ZIP,
    };
    let file_meta = vec![
        (
            "creator".into(),
            Meta::Str(format!("Marrow {}", env!("CARGO_PKG_VERSION"))),
        ),
        ("resolution".into(), Meta::I32(s.resolution() as i32)),
        ("d_max".into(), Meta::I32(s.d_max() as i32)),
        ("tau".into(), Meta::F64(s.tau())),
        ("normals".into(), Meta::Str(s.normals().to_string())),
    ];
    crate::atomic::write_atomic(path, |w| {
        let mut out = Counted { w, at: 0 };
        let mut head = Vec::new();
        put_header(&mut head);
        put_meta(&mut head, &file_meta);
        put(&mut head, &(grids.len() as i32).to_le_bytes());
        out.write(&head)?;
        // the leaves read each site's value from the lattice in tree order
        // (`Sites::put_slots`): no field is copied in export order first
        for g in &grids {
            let (q, value_size) = match g.values {
                Values::Channel(c) => (Quantity::Value(c), 4),
                Values::Distance => (Quantity::Distance, 4),
                Values::Influence => (Quantity::Influence, 4),
                Values::Normal => (Quantity::Normal, 12),
            };
            let head = grid_head(g, &tree, s, flags, value_size);
            // zlib's leaves are made first (their lengths go into the descriptor); the
            // others' lengths are known, so they are made as they are written
            let zipped =
                (flags & COMPRESS_ZIP != 0).then(|| zipped_leaves(&tree, s, q, value_size));
            let leaves_len = match &zipped {
                Some(b) => b.iter().map(Vec::len).sum::<usize>(),
                None => tree.leaves.len() * LEAF_HEAD + tree.order.len() * value_size,
            };
            let mut desc = Vec::new();
            put_string(&mut desc, &g.name);
            put_string(
                &mut desc,
                match g.values {
                    Values::Normal => "Tree_vec3s_5_4_3",
                    _ => "Tree_float_5_4_3",
                },
            );
            put_string(&mut desc, "");
            let grid_pos = out.at + desc.len() as u64 + 24;
            for p in [
                grid_pos,
                grid_pos + head.len() as u64,
                grid_pos + (head.len() + leaves_len) as u64,
            ] {
                put(&mut desc, &(p as i64).to_le_bytes());
            }
            desc.extend_from_slice(&head);
            match zipped {
                Some(buffers) => {
                    out.write(&desc)?;
                    for b in &buffers {
                        out.write(b)?;
                    }
                }
                None => {
                    // the leaves in chunks of sites, each made by the pool and written in
                    // turn while the next are made (the writes beside the making)
                    let fill =
                        |a: usize, b: usize, o: &mut Vec<u8>| raw_leaves(&tree, s, q, a, b, o);
                    crate::chunks::write_segments(
                        out.w,
                        &[crate::chunks::Segment {
                            before: &desc,
                            count: tree.order.len(),
                            fill: &fill,
                        }],
                    )?;
                    out.at += (desc.len() + leaves_len) as u64;
                }
            }
        }
        Ok(())
    })
}

/// A writer that counts what it wrote: the grid offsets are absolute file positions.
struct Counted<'a> {
    w: &'a mut (dyn Write + Send),
    at: u64,
}

impl Counted<'_> {
    fn write(&mut self, b: &[u8]) -> std::io::Result<()> {
        self.at += b.len() as u64;
        self.w.write_all(b)
    }
}

/// One grid to write.
struct GridSpec {
    name: String,
    meta: Vec<(String, Meta)>,
    values: Values,
}

/// Which field a grid holds (written as 32-bit floats).
enum Values {
    /// Channel c's final value.
    Channel(usize),
    Distance,
    Influence,
    Normal,
}

/// Metadata values, by OpenVDB's type names.
#[derive(Clone)]
enum Meta {
    Str(String),
    F64(f64),
    I32(i32),
    I64(i64),
    Vec2d([f64; 2]),
    Vec3i([i32; 3]),
}

fn put(v: &mut Vec<u8>, b: &[u8]) {
    v.extend_from_slice(b);
}

fn put_string(v: &mut Vec<u8>, s: &str) {
    put(v, &(s.len() as u32).to_le_bytes());
    put(v, s.as_bytes());
}

fn put_header(v: &mut Vec<u8>) {
    put(v, &MAGIC.to_le_bytes());
    put(v, &FILE_VERSION.to_le_bytes());
    put(v, &LIBRARY_VERSION.0.to_le_bytes());
    put(v, &LIBRARY_VERSION.1.to_le_bytes());
    v.push(1); // has grid offsets
    put(v, uuid().as_bytes());
}

/// A random-enough UUID (version 4 layout, 36 characters) from the clock and the process:
/// OpenVDB uses it only to tell files apart.
fn uuid() -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let mut x = (t as u64) ^ ((std::process::id() as u64) << 32) ^ 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        // splitmix64
        x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let (a, b) = (next(), next());
    format!(
        "{:08x}-{:04x}-4{:03x}-{:04x}-{:012x}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xfff,
        0x8000 | ((b >> 48) & 0x3fff),
        b & 0xffff_ffff_ffff
    )
}

fn put_meta(v: &mut Vec<u8>, meta: &[(String, Meta)]) {
    put(v, &(meta.len() as u32).to_le_bytes());
    for (name, m) in meta {
        put_string(v, name);
        let (ty, bytes): (&str, Vec<u8>) = match m {
            Meta::Str(s) => ("string", s.as_bytes().to_vec()),
            Meta::F64(x) => ("double", x.to_le_bytes().to_vec()),
            Meta::I32(x) => ("int32", x.to_le_bytes().to_vec()),
            Meta::I64(x) => ("int64", x.to_le_bytes().to_vec()),
            Meta::Vec2d(x) => ("vec2d", x.iter().flat_map(|c| c.to_le_bytes()).collect()),
            Meta::Vec3i(x) => ("vec3i", x.iter().flat_map(|c| c.to_le_bytes()).collect()),
        };
        put_string(v, ty);
        put(v, &(bytes.len() as u32).to_le_bytes());
        put(v, &bytes);
    }
}

/// A grid's bytes from its compression flags down to its topology: what comes before its
/// leaves' buffers.
fn grid_head(g: &GridSpec, tree: &Tree, s: &dyn Sites, flags: u32, value_size: usize) -> Vec<u8> {
    let zip = flags & COMPRESS_ZIP != 0;
    let mut v = Vec::new();
    put(&mut v, &flags.to_le_bytes());
    let (lo, hi) = tree.bbox;
    let mut meta = vec![
        ("class".to_string(), Meta::Str("unknown".into())),
        ("name".to_string(), Meta::Str(g.name.clone())),
        (
            "file_compression".to_string(),
            Meta::Str(
                if zip {
                    "zip + active values"
                } else {
                    "active values"
                }
                .into(),
            ),
        ),
        ("file_bbox_min".to_string(), Meta::Vec3i(lo)),
        ("file_bbox_max".to_string(), Meta::Vec3i(hi)),
        (
            "file_voxel_count".to_string(),
            Meta::I64(tree.order.len() as i64),
        ),
    ];
    meta.extend(g.meta.iter().cloned());
    put_meta(&mut v, &meta);
    // the transform: index (i, j, k) to world origin + h (i + 1/2, j + 1/2, k + 1/2)
    put_string(&mut v, "UniformScaleTranslateMap");
    let grid = s.grid();
    let h = grid.cell_size;
    for a in 0..3 {
        put(&mut v, &(grid.origin[a] + 0.5 * h).to_le_bytes());
    }
    // ScaleTranslateMap's fields: the scale, then what OpenVDB derives from it (the voxel
    // size, 1 / s, 1 / s², 1 / 2s)
    for x in [h, h.abs(), 1.0 / h, 1.0 / (h * h), 0.5 / h] {
        for _ in 0..3 {
            put(&mut v, &x.to_le_bytes());
        }
    }
    // topology
    put(&mut v, &1u32.to_le_bytes()); // buffer count
    put(&mut v, &vec![0u8; value_size]); // background
    put(&mut v, &0u32.to_le_bytes()); // root tiles
    put(&mut v, &(tree.uppers.len() as u32).to_le_bytes());
    let no_values = |v: &mut Vec<u8>| {
        v.push(NO_MASK_OR_INACTIVE_VALS);
        if zip {
            put(v, &0i64.to_le_bytes()); // an empty chunk, stored
        }
    };
    for u in &tree.uppers {
        for c in u.origin {
            put(&mut v, &c.to_le_bytes());
        }
        put_words(&mut v, &u.mask[..]);
        put(&mut v, &[0u8; 4096]); // no active tiles
        no_values(&mut v);
        for l in &tree.lowers[u.lowers.clone()] {
            put_words(&mut v, &l.mask);
            put(&mut v, &[0u8; 512]);
            no_values(&mut v);
            for leaf in &tree.leaves[l.leaves.clone()] {
                put_words(&mut v, &leaf.mask);
            }
        }
    }
    v
}

/// Appends quantity `q` of `sites` (their slots, [`Sites::slots`]) as a grid stores it: the
/// distance as a float.
fn put_values(s: &dyn Sites, q: Quantity, sites: &[u32], out: &mut Vec<u8>) {
    let at = out.len();
    s.put_slots(q, sites, out);
    if q == Quantity::Distance {
        for x in out[at..].chunks_exact_mut(4) {
            let v = u32::from_le_bytes(x.try_into().expect("four bytes")) as f32;
            x.copy_from_slice(&v.to_le_bytes());
        }
    }
}

/// The bytes before a leaf's values: its value mask and the values' packing.
const LEAF_HEAD: usize = 64 + 1;

fn put_leaf_head(v: &mut Vec<u8>, leaf: &Leaf) {
    put_words(v, &leaf.mask);
    v.push(NO_MASK_OR_INACTIVE_VALS);
}

/// A node's mask: its 64-bit words, little-endian.
fn put_words(v: &mut Vec<u8>, w: &[u64]) {
    for x in w {
        put(v, &x.to_le_bytes());
    }
}

/// The uncompressed leaves' bytes for sites `a..b` in tree order: a leaf's head where its
/// first site falls, then its sites' values of quantity `q`.
fn raw_leaves(tree: &Tree, s: &dyn Sites, q: Quantity, a: usize, b: usize, out: &mut Vec<u8>) {
    let mut l = tree.leaves.partition_point(|leaf| leaf.sites.start < a);
    let mut e = a;
    while e < b {
        if let Some(leaf) = tree.leaves.get(l).filter(|leaf| leaf.sites.start == e) {
            put_leaf_head(out, leaf);
            l += 1;
        }
        let end = tree.leaves.get(l).map_or(b, |leaf| leaf.sites.start.min(b));
        put_values(s, q, &tree.order[e..end], out);
        e = end;
    }
}

/// Every leaf's buffer, zlib-compressed (zlib is most of the time: the leaves go in
/// parallel).
fn zipped_leaves(tree: &Tree, s: &dyn Sites, q: Quantity, value_size: usize) -> Vec<Vec<u8>> {
    let leaf_buffer = |(z, raw): &mut (flate2::Compress, Vec<u8>), leaf: &Leaf| {
        let mut b = Vec::with_capacity(72 + 512 * value_size);
        put_leaf_head(&mut b, leaf);
        raw.clear();
        put_values(s, q, &tree.order[leaf.sites.clone()], raw);
        put_zipped(&mut b, raw, z);
        b
    };
    tree.leaves
        .par_iter()
        .map_init(
            || {
                let z = flate2::Compress::new(flate2::Compression::fast(), true);
                (z, Vec::with_capacity(512 * value_size))
            },
            leaf_buffer,
        )
        .collect()
}

/// OpenVDB's `zipToStream`: the zlib stream's length and the stream, or, where zlib does not
/// make it smaller, minus the raw length and the raw bytes. `z` is reused (a new stream
/// zeroes its window: most of the time for chunks of at most 6 KiB).
fn put_zipped(v: &mut Vec<u8>, raw: &[u8], z: &mut flate2::Compress) {
    z.reset();
    let mut out = Vec::with_capacity(raw.len() + 64);
    let done = z.compress_vec(raw, &mut out, flate2::FlushCompress::Finish);
    match done {
        Ok(flate2::Status::StreamEnd) if out.len() < raw.len() => {
            put(v, &(out.len() as i64).to_le_bytes());
            put(v, &out);
        }
        _ => {
            put(v, &(-(raw.len() as i64)).to_le_bytes());
            put(v, raw);
        }
    }
}

/// The standard tree (5, 4, 3) over the occupied sites: upper internal nodes of 4096³
/// voxels, lower internal nodes of 128³, leaves of 8³, each listed depth first in OpenVDB's
/// order (x slowest, z fastest).
struct Tree {
    /// The sites' slots ([`Sites::slots`], what the leaves read) in tree order.
    order: Vec<u32>,
    /// The active voxels' bounding box, inclusive (the origin alone when empty).
    bbox: ([i32; 3], [i32; 3]),
    uppers: Vec<Upper>,
    lowers: Vec<Lower>,
    leaves: Vec<Leaf>,
}

struct Upper {
    origin: [i32; 3],
    /// Child mask: 32³ bits.
    mask: Box<[u64; 512]>,
    lowers: Range<usize>,
}

struct Lower {
    /// Child mask: 16³ bits.
    mask: [u64; 64],
    leaves: Range<usize>,
}

struct Leaf {
    /// Value mask: 8³ bits.
    mask: [u64; 8],
    sites: Range<usize>,
}

/// A site's place in the tree as one sortable key: the root child (4 bits an axis, for
/// sides under 65536), the upper node's child (15 bits), the lower node's child (12 bits),
/// the leaf's voxel (9 bits), each OpenVDB's `coordToOffset`.
fn key([x, y, z]: [u64; 3]) -> u64 {
    let root = ((x >> 12) << 8) | ((y >> 12) << 4) | (z >> 12);
    let upper = (((x >> 7) & 31) << 10) | (((y >> 7) & 31) << 5) | ((z >> 7) & 31);
    let lower = (((x >> 3) & 15) << 8) | (((y >> 3) & 15) << 4) | ((z >> 3) & 15);
    let voxel = ((x & 7) << 6) | ((y & 7) << 3) | (z & 7);
    (root << 36) | (upper << 21) | (lower << 9) | voxel
}

/// The (x, y, z) of a [`key`].
fn unkey(k: u64) -> [u64; 3] {
    let (root, upper, lower, voxel) = (k >> 36, (k >> 21) & 0x7fff, (k >> 9) & 0xfff, k & 511);
    let axis = |r: u64, u: u64, l: u64, v: u64| (r << 12) | (u << 7) | (l << 3) | v;
    [
        axis(root >> 8, upper >> 10, lower >> 8, voxel >> 6),
        axis(
            (root >> 4) & 15,
            (upper >> 5) & 31,
            (lower >> 4) & 15,
            (voxel >> 3) & 7,
        ),
        axis(root & 15, upper & 31, lower & 15, voxel & 7),
    ]
}

impl Tree {
    /// The tree over the sites, without sorting them: a leaf's sites lie in one slab of
    /// eight planes, which is a range of the export order, so the slabs find their leaves
    /// and set the leaves' voxel bits in parallel; the few thousand occupied leaves are
    /// sorted by their place in the tree; a site's place in tree order is then its leaf's
    /// start plus the voxel bits set before its own. (Sorting every site's key took a
    /// third of the export's time.) The leaves' masks are dense over the grid's blocks of
    /// 8³: 64 bytes a block, an eighth of a byte a cell, against the 4 bytes a cell the
    /// lattice's own rank grid holds.
    fn build(s: &dyn Sites) -> Tree {
        let dims = s.grid().dims;
        let [bx, by, bz] = dims.map(|d| d.div_ceil(8));
        let plane = dims[0] * dims[1];
        let slabs: Vec<Range<usize>> = (0..bz)
            .map(|z| {
                let from = |k: usize| crate::chunks::first_from(s, k * plane);
                from(8 * z)..from((8 * z + 8).min(dims[2]))
            })
            .collect();
        let block = |[i, j, k]: [usize; 3]| ((k / 8 * by + j / 8) * bx + i / 8, voxel([i, j, k]));
        // each block's voxel bits, slab by slab, and the sites' bounding box
        let mut masks = vec![[0u64; 8]; bx * by * bz];
        let boxes: Vec<Option<([usize; 3], [usize; 3])>> = masks
            .par_chunks_mut((bx * by).max(1))
            .zip(&slabs)
            .map(|(slab, range)| {
                let mut bounds: Option<([usize; 3], [usize; 3])> = None;
                for_each_ijk(s, range.clone(), |_, p| {
                    let (b, v) = block(p);
                    slab[b % (bx * by)][v >> 6] |= 1 << (v & 63);
                    bounds = Some(match bounds {
                        None => (p, p),
                        Some((lo, hi)) => (
                            [0, 1, 2].map(|a| lo[a].min(p[a])),
                            [0, 1, 2].map(|a| hi[a].max(p[a])),
                        ),
                    });
                });
                bounds
            })
            .collect();
        let bbox = boxes
            .into_iter()
            .flatten()
            .reduce(|(lo, hi), (l, h)| {
                (
                    [0, 1, 2].map(|a| lo[a].min(l[a])),
                    [0, 1, 2].map(|a| hi[a].max(h[a])),
                )
            })
            .map_or(([0; 3], [0; 3]), |(lo, hi)| {
                (lo.map(|c| c as i32), hi.map(|c| c as i32))
            });
        // the occupied leaves in tree order, by their key's leaf part
        let mut leaves: Vec<(u64, usize)> = masks
            .iter()
            .enumerate()
            .filter(|(_, m)| m.iter().any(|&w| w != 0))
            .map(|(b, _)| {
                let p = [b % bx, b / bx % by, b / (bx * by)].map(|c| (c * 8) as u64);
                (key(p) >> 9, b)
            })
            .collect();
        leaves.sort_unstable();
        let mut t = Tree {
            order: Vec::new(),
            bbox,
            uppers: Vec::new(),
            lowers: Vec::new(),
            leaves: Vec::new(),
        };
        // where each block's sites start in tree order
        let mut start = vec![0usize; masks.len()];
        let (mut last_upper, mut last_lower, mut at) = (u64::MAX, u64::MAX, 0usize);
        for &(lk, b) in &leaves {
            if lk >> 27 != last_upper {
                last_upper = lk >> 27;
                let lowers = t.lowers.len();
                t.uppers.push(Upper {
                    origin: unkey(lk << 9).map(|c| (c & !4095) as i32),
                    mask: Box::new([0; 512]),
                    lowers: lowers..lowers,
                });
            }
            if lk >> 12 != last_lower {
                last_lower = lk >> 12;
                let bit = ((lk >> 12) & 0x7fff) as usize;
                let u = t.uppers.last_mut().expect("an upper node");
                u.mask[bit >> 6] |= 1 << (bit & 63);
                u.lowers.end += 1;
                let first = t.leaves.len();
                t.lowers.push(Lower {
                    mask: [0; 64],
                    leaves: first..first,
                });
            }
            let bit = (lk & 0xfff) as usize;
            let l = t.lowers.last_mut().expect("a lower node");
            l.mask[bit >> 6] |= 1 << (bit & 63);
            l.leaves.end += 1;
            let n: usize = masks[b].iter().map(|w| w.count_ones() as usize).sum();
            start[b] = at;
            t.leaves.push(Leaf {
                mask: masks[b],
                sites: at..at + n,
            });
            at += n;
        }
        // each site to its place: its leaf's start and the voxel bits before its own (the
        // slabs write disjoint places; relaxed atomic stores are plain stores)
        let order: Vec<std::sync::atomic::AtomicU32> = (0..at)
            .map(|_| std::sync::atomic::AtomicU32::new(0))
            .collect();
        // (per block and word of its mask, where the word's sites start in tree order: a
        // site's place is then one look-up and one count of bits)
        let word_start: Vec<[u32; 8]> = masks
            .par_iter()
            .zip(&start)
            .map(|(m, &at)| {
                let mut w = [0u32; 8];
                let mut at = at as u32;
                for (w, x) in w.iter_mut().zip(m) {
                    *w = at;
                    at += x.count_ones();
                }
                w
            })
            .collect();
        slabs.par_iter().for_each(|range| {
            for_each_ijk(s, range.clone(), |e, p| {
                let (b, v) = block(p);
                let below = (masks[b][v >> 6] & ((1u64 << (v & 63)) - 1)).count_ones();
                order[(word_start[b][v >> 6] + below) as usize]
                    .store(e as u32, std::sync::atomic::Ordering::Relaxed);
            });
        });
        t.order = order.into_iter().map(|x| x.into_inner()).collect();
        // export ranks to slots, looked up once for the four grids or more that read them
        t.order.par_chunks_mut(1 << 15).for_each(|c| s.slots(c));
        t
    }
}

/// `f(e, (i, j, k))` for the sites `range`, their linear indices taken a few thousand at a
/// time by one `Sites::put` (a site at a time, `Sites::ijk` was two dynamic calls). Sites go
/// in linear order, so a site further along the same row as the one before it has the
/// same j and k: three divisions are made only where a row changes.
fn for_each_ijk(s: &dyn Sites, range: Range<usize>, mut f: impl FnMut(usize, [usize; 3])) {
    let grid = s.grid();
    let nx = grid.dims[0];
    let mut bytes = Vec::with_capacity(4 * 4096);
    // the last site's linear index and (i, j, k), and where its row ends
    let (mut last, mut p, mut row_end) = (0usize, [0usize; 3], 0usize);
    for a in range.clone().step_by(4096) {
        let b = (a + 4096).min(range.end);
        bytes.clear();
        s.put(Quantity::Index, a, b, &mut bytes);
        for (e, x) in (a..b).zip(bytes.chunks_exact(4)) {
            let l = u32::from_le_bytes(x.try_into().expect("four bytes")) as usize;
            if l >= last && l < row_end {
                p[0] += l - last;
            } else {
                p = grid.ijk(l);
                row_end = l - p[0] + nx;
            }
            last = l;
            f(e, p);
        }
    }
}

/// A voxel's bit in its leaf (OpenVDB's `coordToOffset`: x slowest, z fastest).
fn voxel([i, j, k]: [usize; 3]) -> usize {
    ((i & 7) << 6) | ((j & 7) << 3) | (k & 7)
}

#[cfg(test)]
mod tests;

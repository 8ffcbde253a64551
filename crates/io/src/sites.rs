//! What the exports read, site by site in export order (increasing linear index): the
//! [`Sites`] trait, over a lattice in place ([`LatticeSites`], what `bake` and the app
//! export: no copy of the lattice) or over owned arrays ([`SiteArrays`], what the readers
//! return).

use marrow_lattice::{Channel, Grid, Lattice};

/// An export's sites and fields, read one site at a time by export rank `e` (the sites in
/// increasing linear index `i + nx * (j + ny * k)`).
pub trait Sites: Sync {
    /// The grid.
    fn grid(&self) -> Grid;
    /// SPEC 1's N.
    fn resolution(&self) -> u32;
    /// SPEC 7's d_max in effect.
    fn d_max(&self) -> u32;
    /// SPEC 6's tau.
    fn tau(&self) -> f64;
    /// "lattice" or "mesh".
    fn normals(&self) -> &str;
    /// Number of sites.
    fn count(&self) -> usize;
    /// Linear index of site e.
    fn index(&self, e: usize) -> u32;
    /// Surface distance.
    fn distance(&self, e: usize) -> u32;
    /// Unit normal.
    fn normal(&self, e: usize) -> [f32; 3];
    /// Depth falloff s.
    fn depth_weight(&self, e: usize) -> f64;
    /// dot(m, n), 0 outside every influence area.
    fn influence(&self, e: usize) -> f32;
    /// Number of channels.
    fn channel_count(&self) -> usize;
    /// Channel c's definition.
    fn channel(&self, c: usize) -> &Channel;
    /// Channel c's map file, as recorded.
    fn map(&self, c: usize) -> Option<&str>;
    /// Channel c's propagated value in the unit; NaN where undefined.
    fn propagated(&self, c: usize, e: usize) -> f64;
    /// Channel c's final value in the unit.
    fn value(&self, c: usize, e: usize) -> f64;
    /// The (i, j, k) of site e.
    fn ijk(&self, e: usize) -> [usize; 3] {
        self.grid().ijk(self.index(e) as usize)
    }
    /// Appends quantity `q` of sites `a..b` to `out` as the exports store it (little-endian
    /// `u32` or `f32`, the normal's three components per site): one call per chunk, its
    /// loop compiled for each implementation, where a call per site through `dyn Sites` was
    /// most of an export's time.
    fn put(&self, q: Quantity, a: usize, b: usize, out: &mut Vec<u8>) {
        put_each(self, q, a, b, out)
    }
    /// Appends channel c's values of sites `a..b` to `out`, at full precision: the final
    /// values where `last`, else the propagated ones (NaN where undefined). One call per
    /// chunk, as [`Sites::put`].
    fn channel_values(&self, c: usize, last: bool, a: usize, b: usize, out: &mut Vec<f64>) {
        out.extend((a..b).map(|e| {
            if last {
                self.value(c, e)
            } else {
                self.propagated(c, e)
            }
        }))
    }
}

/// A per-site quantity of the exports, as [`Sites::put`] writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Linear index (`u32`).
    Index,
    /// Surface distance (`u32`).
    Distance,
    /// Unit normal (3 x `f32`).
    Normal,
    /// Depth falloff s (`f32`).
    DepthWeight,
    /// Influence (`f32`).
    Influence,
    /// Channel c's propagated value (`f32`, NaN where undefined).
    Propagated(usize),
    /// Channel c's final value (`f32`).
    Value(usize),
}

/// [`Sites::put`] from the per-site methods.
fn put_each<S: Sites + ?Sized>(s: &S, q: Quantity, a: usize, b: usize, out: &mut Vec<u8>) {
    let mut put = |x: [u8; 4]| out.extend_from_slice(&x);
    for e in a..b {
        match q {
            Quantity::Index => put(s.index(e).to_le_bytes()),
            Quantity::Distance => put(s.distance(e).to_le_bytes()),
            Quantity::Normal => {
                for x in s.normal(e) {
                    put(x.to_le_bytes());
                }
            }
            Quantity::DepthWeight => put((s.depth_weight(e) as f32).to_le_bytes()),
            Quantity::Influence => put(s.influence(e).to_le_bytes()),
            Quantity::Propagated(c) => put((s.propagated(c, e) as f32).to_le_bytes()),
            Quantity::Value(c) => put((s.value(c, e) as f32).to_le_bytes()),
        }
    }
}

/// A lattice read in place, in export order.
pub struct LatticeSites<'a> {
    lat: &'a Lattice,
    maps: &'a [Option<String>],
    order: &'a [u32],
    d_max: u32,
}

impl<'a> LatticeSites<'a> {
    /// The sites of `lat`; `maps[c]` is channel c's map file as recorded (or `None`).
    pub fn new(lat: &'a Lattice, maps: &'a [Option<String>]) -> LatticeSites<'a> {
        LatticeSites {
            lat,
            maps,
            order: lat.geometry.ranks_by_linear(),
            d_max: lat.d_max(),
        }
    }
    fn rank(&self, e: usize) -> usize {
        self.order[e] as usize
    }
}

impl Sites for LatticeSites<'_> {
    fn grid(&self) -> Grid {
        self.lat.geometry.grid
    }
    fn resolution(&self) -> u32 {
        self.lat.geometry.settings.resolution
    }
    fn d_max(&self) -> u32 {
        self.d_max
    }
    fn tau(&self) -> f64 {
        self.lat.geometry.settings.tau
    }
    fn normals(&self) -> &str {
        self.lat.geometry.settings.normals.name()
    }
    fn count(&self) -> usize {
        self.order.len()
    }
    fn index(&self, e: usize) -> u32 {
        self.lat.geometry.linear(self.rank(e)) as u32
    }
    fn distance(&self, e: usize) -> u32 {
        self.lat.geometry.distance(self.rank(e))
    }
    fn normal(&self, e: usize) -> [f32; 3] {
        self.lat.geometry.normal(self.rank(e))
    }
    fn depth_weight(&self, e: usize) -> f64 {
        self.lat.geometry.depth_weight(self.rank(e), self.d_max)
    }
    fn influence(&self, e: usize) -> f32 {
        self.lat.geometry.influence(self.rank(e))
    }
    fn channel_count(&self) -> usize {
        self.lat.channels().len()
    }
    fn channel(&self, c: usize) -> &Channel {
        &self.lat.channels()[c].channel
    }
    fn map(&self, c: usize) -> Option<&str> {
        self.maps.get(c).and_then(|m| m.as_deref())
    }
    fn propagated(&self, c: usize, e: usize) -> f64 {
        self.lat.propagated(c, self.rank(e)).unwrap_or(f64::NAN)
    }
    fn value(&self, c: usize, e: usize) -> f64 {
        self.lat.value(c, self.rank(e))
    }
    /// The channels' values with what is the same for every site worked out once a chunk
    /// (the default in the working space, the value where nothing is propagated): the same
    /// numbers as [`Lattice::value`] and [`Lattice::propagated`] give, at a fraction of
    /// their cost. The rest as [`Sites::put`] does it.
    fn put(&self, q: Quantity, a: usize, b: usize, out: &mut Vec<u8>) {
        match q {
            Quantity::Value(c) => self.each_channel_value(c, true, a, b, |v| {
                out.extend_from_slice(&(v as f32).to_le_bytes())
            }),
            Quantity::Propagated(c) => self.each_channel_value(c, false, a, b, |v| {
                out.extend_from_slice(&(v as f32).to_le_bytes())
            }),
            _ => put_each(self, q, a, b, out),
        }
    }
    fn channel_values(&self, c: usize, last: bool, a: usize, b: usize, out: &mut Vec<f64>) {
        self.each_channel_value(c, last, a, b, |v| out.push(v))
    }
}

impl LatticeSites<'_> {
    /// Channel c's final (`last`) or propagated values of sites `a..b`, in order, each given
    /// to `to`: what is the same for every site worked out once.
    #[inline]
    fn each_channel_value(
        &self,
        c: usize,
        last: bool,
        a: usize,
        b: usize,
        mut to: impl FnMut(f64),
    ) {
        let ch = &self.lat.channels()[c].channel;
        if last {
            let def = ch.default_work();
            let undefined = ch.from_work(def);
            for e in a..b {
                let r = self.rank(e);
                to(if self.lat.propagated_work(c, r).is_nan() {
                    undefined
                } else {
                    ch.from_work(self.lat.value_work_given(c, r, def))
                });
            }
        } else {
            for e in a..b {
                let p = self.lat.propagated_work(c, self.rank(e));
                to(if p.is_nan() {
                    f64::NAN
                } else {
                    ch.from_work(p)
                });
            }
        }
    }
}

impl Sites for SiteArrays {
    fn grid(&self) -> Grid {
        self.grid
    }
    fn resolution(&self) -> u32 {
        self.resolution
    }
    fn d_max(&self) -> u32 {
        self.d_max
    }
    fn tau(&self) -> f64 {
        self.tau
    }
    fn normals(&self) -> &str {
        &self.normals
    }
    fn count(&self) -> usize {
        self.index.len()
    }
    fn index(&self, e: usize) -> u32 {
        self.index[e]
    }
    fn distance(&self, e: usize) -> u32 {
        self.distance[e]
    }
    fn normal(&self, e: usize) -> [f32; 3] {
        self.normal[e]
    }
    fn depth_weight(&self, e: usize) -> f64 {
        self.depth_weight[e]
    }
    fn influence(&self, e: usize) -> f32 {
        self.influence[e]
    }
    fn channel_count(&self) -> usize {
        self.channels.len()
    }
    fn channel(&self, c: usize) -> &Channel {
        &self.channels[c].channel
    }
    fn map(&self, c: usize) -> Option<&str> {
        self.channels[c].map.as_deref()
    }
    fn propagated(&self, c: usize, e: usize) -> f64 {
        self.channels[c].propagated[e]
    }
    fn value(&self, c: usize, e: usize) -> f64 {
        self.channels[c].values[e]
    }
}

/// One channel's arrays over the sites.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelArrays {
    /// Definition.
    pub channel: Channel,
    /// Map file, as recorded.
    pub map: Option<String>,
    /// Propagated value in the unit; NaN where undefined.
    pub propagated: Vec<f64>,
    /// Final value in the unit.
    pub values: Vec<f64>,
}

/// Everything an export holds, format-neutral.
#[derive(Debug, Clone, PartialEq)]
pub struct SiteArrays {
    /// The grid.
    pub grid: Grid,
    /// SPEC 1's N.
    pub resolution: u32,
    /// SPEC 7's d_max in effect.
    pub d_max: u32,
    /// SPEC 6's tau.
    pub tau: f64,
    /// "lattice" or "mesh".
    pub normals: String,
    /// Linear indices `i + nx * (j + ny * k)`, increasing.
    pub index: Vec<u32>,
    /// Surface distance.
    pub distance: Vec<u32>,
    /// Unit normal.
    pub normal: Vec<[f32; 3]>,
    /// Depth falloff s.
    pub depth_weight: Vec<f64>,
    /// dot(m, n), 0 outside every influence area.
    pub influence: Vec<f32>,
    /// Channels.
    pub channels: Vec<ChannelArrays>,
}

impl SiteArrays {
    /// Gathers a lattice; `maps[c]` is channel c's map file as recorded (or `None`).
    pub fn from_lattice(lat: &Lattice, maps: &[Option<String>]) -> SiteArrays {
        SiteArrays::from_sites(&LatticeSites::new(lat, maps))
    }

    /// Gathers any sites into arrays.
    pub fn from_sites(s: &dyn Sites) -> SiteArrays {
        let m = s.count();
        SiteArrays {
            grid: s.grid(),
            resolution: s.resolution(),
            d_max: s.d_max(),
            tau: s.tau(),
            normals: s.normals().to_string(),
            index: (0..m).map(|e| s.index(e)).collect(),
            distance: (0..m).map(|e| s.distance(e)).collect(),
            normal: (0..m).map(|e| s.normal(e)).collect(),
            depth_weight: (0..m).map(|e| s.depth_weight(e)).collect(),
            influence: (0..m).map(|e| s.influence(e)).collect(),
            channels: (0..s.channel_count())
                .map(|c| ChannelArrays {
                    channel: s.channel(c).clone(),
                    map: s.map(c).map(str::to_string),
                    propagated: (0..m).map(|e| s.propagated(c, e)).collect(),
                    values: (0..m).map(|e| s.value(c, e)).collect(),
                })
                .collect(),
        }
    }

    /// Number of sites.
    pub fn count(&self) -> usize {
        self.index.len()
    }
}

/// Sites a chunk of [`write_field`] holds.
pub(crate) const CHUNK: usize = 1 << 15;

/// Writes one field of every site as little-endian bytes, `fill(a, b, out)` appending sites
/// a..b's: chunk by chunk (a few chunks filled in parallel, then written in order), so no
/// array of the whole field is ever in memory.
pub(crate) fn write_field(
    w: &mut (dyn std::io::Write + Send),
    count: usize,
    fill: &(dyn Fn(usize, usize, &mut Vec<u8>) + Sync),
) -> std::io::Result<()> {
    write_chunks(w, count, &|a, b| {
        let mut out = Vec::with_capacity(CHUNK * 12);
        fill(a, b, &mut out);
        out
    })
}

/// Writes `count` items chunk by chunk, `chunk(start, end)` making the bytes of items
/// `start..end`: a group of chunks is made in parallel while the group before is written,
/// so the disk and the cores work at the same time.
fn write_chunks(
    w: &mut (dyn std::io::Write + Send),
    count: usize,
    chunk: &(dyn Fn(usize, usize) -> Vec<u8> + Sync),
) -> std::io::Result<()> {
    use rayon::prelude::*;
    let group = CHUNK * 2 * rayon::current_num_threads().max(1);
    let make = |start: usize, end: usize| -> Vec<Vec<u8>> {
        (start..end)
            .step_by(CHUNK)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|a| chunk(a, (a + CHUNK).min(end)))
            .collect()
    };
    let mut pending: Vec<Vec<u8>> = Vec::new();
    for start in (0..count).step_by(group) {
        let end = (start + group).min(count);
        let (wrote, next) = rayon::join(
            || pending.iter().try_for_each(|b| w.write_all(b)),
            || make(start, end),
        );
        wrote?;
        pending = next;
    }
    pending.iter().try_for_each(|b| w.write_all(b))
}

/// Appends the bytes of items a..b of an array to a buffer (a call per chunk, not per item).
pub(crate) type Fill<'a> = Box<dyn Fn(usize, usize, &mut Vec<u8>) + Sync + 'a>;

/// A [`Fill`] from what appends one item's bytes, compiled into the chunk's loop.
pub(crate) fn each<'a>(item: impl Fn(usize, &mut Vec<u8>) + Sync + 'a) -> Fill<'a> {
    Box::new(move |a, b, out| (a..b).for_each(|e| item(e, out)))
}

/// An export's per-site fields in the order of the binary and NumPy formats, each with its
/// NumPy dtype, its components per site and the bytes of one site.
pub(crate) struct Field<'a> {
    /// The field's name in the binary format's table.
    pub binary_name: String,
    /// Its key in `.npz`.
    pub npz_name: String,
    /// `<u4` or `<f4`.
    pub dtype: &'static str,
    /// Components per site (3 for the normal).
    pub components: usize,
    /// Appends the bytes of sites a..b.
    pub fill: Fill<'a>,
}

impl Field<'_> {
    /// The array's shape for `m` sites: `[m]`, or `[m, components]`.
    pub fn shape(&self, m: usize) -> Vec<usize> {
        if self.components == 1 {
            vec![m]
        } else {
            vec![m, self.components]
        }
    }
}

/// The per-site fields every array format writes: index, distance, normal, depth_weight,
/// influence, then per channel its propagated and final values (f32).
pub(crate) fn fields(s: &dyn Sites) -> Vec<Field<'_>> {
    let field = |name: &str, npz: &str, dtype, components, q: Quantity| Field {
        binary_name: name.to_string(),
        npz_name: npz.to_string(),
        dtype,
        components,
        fill: Box::new(move |a, b, out| s.put(q, a, b, out)),
    };
    let mut out = vec![
        field("index", "index", "<u4", 1, Quantity::Index),
        field("distance", "distance", "<u4", 1, Quantity::Distance),
        field("normal", "normal", "<f4", 3, Quantity::Normal),
        field(
            "depth_weight",
            "depth_weight",
            "<f4",
            1,
            Quantity::DepthWeight,
        ),
        field("influence", "influence", "<f4", 1, Quantity::Influence),
    ];
    for c in 0..s.channel_count() {
        let name = &s.channel(c).name;
        out.push(field(
            &format!("channels/{c}/propagated"),
            &format!("{name}_propagated"),
            "<f4",
            1,
            Quantity::Propagated(c),
        ));
        out.push(field(
            &format!("channels/{c}/values"),
            name,
            "<f4",
            1,
            Quantity::Value(c),
        ));
    }
    out
}

/// The export rank of the first site at or past linear index `l` (the count where none is).
pub(crate) fn first_from(s: &dyn Sites, l: usize) -> usize {
    let (mut lo, mut hi) = (0, s.count());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if (s.index(mid) as usize) < l {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Writes one field over every cell of the grid in linear order (a dense array), `empty` for
/// the cells outside and `fill(a, b, out)` for each run a..b of sites on consecutive cells:
/// chunk by chunk as [`write_field`].
pub(crate) fn write_dense_field(
    w: &mut (dyn std::io::Write + Send),
    s: &dyn Sites,
    empty: &[u8],
    fill: &(dyn Fn(usize, usize, &mut Vec<u8>) + Sync),
) -> std::io::Result<()> {
    let cells = s.grid().len();
    // runs of empty cells are copied from a run of empties made once
    const EMPTIES: usize = 4096;
    let empties = empty.repeat(EMPTIES);
    write_chunks(w, cells, &|a, b_end| {
        let mut b = Vec::with_capacity((b_end - a) * empty.len());
        // the chunk's sites and their linear indices, taken in bulk (one call, not two
        // dynamic calls and a gather a cell)
        let (e0, e1) = (first_from(s, a), first_from(s, b_end));
        let mut bytes = Vec::with_capacity((e1 - e0) * 4);
        s.put(Quantity::Index, e0, e1, &mut bytes);
        let index: Vec<usize> = bytes
            .chunks_exact(4)
            .map(|x| u32::from_le_bytes(x.try_into().expect("four bytes")) as usize)
            .collect();
        let (mut e, mut l) = (0, a);
        while l < b_end {
            // the empty cells before the next site (or the chunk's end)
            let next = index.get(e).copied().unwrap_or(b_end).min(b_end);
            while l < next {
                let n = (next - l).min(EMPTIES);
                b.extend_from_slice(&empties[..n * empty.len()]);
                l += n;
            }
            if l == b_end {
                break;
            }
            // a run of sites on consecutive cells
            let run = e;
            while e < index.len() && index[e] == l && l < b_end {
                e += 1;
                l += 1;
            }
            fill(e0 + run, e0 + e, &mut b);
        }
        b
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use marrow_lattice::{Grid, MapImage, MapSource, Scale, Settings};

    /// A dense field is every cell in linear order, the site's bytes where there is one and
    /// `empty` elsewhere: against a cell-by-cell reference on 70 000 cells (three chunks),
    /// with gaps longer than the run of empties kept, runs across chunk borders, and sites on
    /// the first and the last cell.
    #[test]
    fn a_dense_field_puts_every_site_on_its_cell() {
        let dims = [100, 70, 10];
        let cells = dims[0] * dims[1] * dims[2];
        let mut index: Vec<u32> = vec![0, 1, 2];
        index.extend((5000..5010).chain(32760..32780).chain(60000..60003));
        index.extend((10000..30000).step_by(7));
        index.push(cells as u32 - 1);
        index.sort_unstable();
        index.dedup();
        let m = index.len();
        let s = SiteArrays {
            grid: Grid {
                origin: [0.0; 3],
                cell_size: 1.0,
                dims,
            },
            resolution: 8,
            d_max: 2,
            tau: 0.0,
            normals: "lattice".into(),
            distance: (0..m as u32).map(|e| 1000 + e).collect(),
            index,
            normal: vec![[0.0; 3]; m],
            depth_weight: vec![1.0; m],
            influence: vec![1.0; m],
            channels: vec![],
        };
        let empty = [0xAB, 0xCD, 0xEF, 0x01];
        let mut got = Vec::new();
        write_dense_field(&mut got, &s, &empty, &|a, b, out| {
            s.put(Quantity::Distance, a, b, out)
        })
        .unwrap();
        let mut want = Vec::new();
        let mut e = 0;
        for l in 0..cells {
            if e < m && s.index[e] as usize == l {
                want.extend_from_slice(&s.distance[e].to_le_bytes());
                e += 1;
            } else {
                want.extend_from_slice(&empty);
            }
        }
        assert_eq!(got.len(), cells * 4);
        assert!(got == want);
    }

    /// What `LatticeSites` writes in bulk for the quantities it computes itself (the
    /// channels' values; the others go through `put_each`, the very code compared against)
    /// is what the per-site methods give, over chunks that start and end anywhere: on an
    /// ellipsoid with a log and a linear channel painted from a map, and a threshold high
    /// enough that some sites are left undefined (NaN propagated, the default as final
    /// value).
    #[test]
    fn bulk_values_equal_the_per_site_ones() {
        let mesh = marrow_lattice::shapes::ellipsoid([0.0; 3], [1.0, 0.7, 0.5], 24, 12);
        let settings = Settings {
            resolution: 24,
            tau: 0.9,
            ..Default::default()
        };
        let mut lat = Lattice::bake(mesh, settings).unwrap();
        let w = 64;
        let texels: Vec<f32> = (0..w * w)
            .map(|i| ((i * 37) % 101) as f32 / 100.0)
            .collect();
        for (name, scale) in [("stiffness", Scale::Log), ("mass", Scale::Linear)] {
            let channel = Channel::new(name, "u", 10.0, 1.0, 1000.0, scale).unwrap();
            let map = MapImage::new(w, w, texels.clone()).unwrap();
            lat.add_channel(channel, MapSource::Image(map)).unwrap();
        }
        let maps = [None, None];
        let s = LatticeSites::new(&lat, &maps);
        let m = s.count();
        assert!((0..m).any(|e| s.propagated(0, e).is_nan()));
        assert!((0..m).any(|e| !s.propagated(0, e).is_nan()));
        let quantities = [
            Quantity::Propagated(0),
            Quantity::Value(0),
            Quantity::Propagated(1),
            Quantity::Value(1),
        ];
        for q in quantities {
            let mut one = Vec::new();
            put_each(&s, q, 0, m, &mut one);
            let mut bulk = Vec::new();
            let mut a = 0;
            while a < m {
                let b = (a + 1 + a % 97).min(m);
                s.put(q, a, b, &mut bulk);
                a = b;
            }
            assert!(one == bulk, "{q:?} differs");
        }
        for c in 0..2 {
            for last in [false, true] {
                let one: Vec<u64> = (0..m)
                    .map(|e| {
                        if last {
                            s.value(c, e)
                        } else {
                            s.propagated(c, e)
                        }
                        .to_bits()
                    })
                    .collect();
                let mut bulk = Vec::new();
                let mut a = 0;
                while a < m {
                    let b = (a + 1 + a % 89).min(m);
                    s.channel_values(c, last, a, b, &mut bulk);
                    a = b;
                }
                let bulk: Vec<u64> = bulk.iter().map(|v| v.to_bits()).collect();
                assert!(one == bulk, "channel {c} (final: {last}) differs");
            }
        }
    }
}

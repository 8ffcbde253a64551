//! What the exports read, site by site in export order (increasing linear index): the
//! [`Sites`] trait, over a lattice in place ([`LatticeSites`], what `bake` and the app
//! export: no copy of the lattice) or over owned arrays ([`SiteArrays`], what the readers
//! return).

use marrow_lattice::{depth_weight, Channel, Grid, Lattice, Scale, SiteFields};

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
    /// Turns export ranks into this implementation's own places of their sites ("slots",
    /// read by [`Sites::put_slots`]), in place. By default the export ranks themselves.
    fn slots(&self, _sites: &mut [u32]) {}
    /// Appends quantity `q` of the sites at `slots` ([`Sites::slots`], in any order) to
    /// `out`, as [`Sites::put`] stores it: what a format that lays the sites out in an order
    /// of its own (the `.vdb`'s leaves) reads, with no copy of the field in export order.
    fn put_slots(&self, q: Quantity, slots: &[u32], out: &mut Vec<u8>) {
        for &e in slots {
            self.put(q, e as usize, e as usize + 1, out)
        }
    }
    /// Appends the depth weights of sites `a..b` to `out`, at full precision: one call per
    /// chunk, as [`Sites::put`].
    fn depth_weights(&self, a: usize, b: usize, out: &mut Vec<f64>) {
        out.extend((a..b).map(|e| self.depth_weight(e)))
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
    fields: SiteFields<'a>,
    /// SPEC 7's s of every surface distance 0..=largest, as [`depth_weight`] gives it.
    weights: Vec<f64>,
}

impl<'a> LatticeSites<'a> {
    /// The sites of `lat`; `maps[c]` is channel c's map file as recorded (or `None`).
    pub fn new(lat: &'a Lattice, maps: &'a [Option<String>]) -> LatticeSites<'a> {
        let d_max = lat.d_max();
        LatticeSites {
            lat,
            maps,
            order: lat.geometry.ranks_by_linear(),
            d_max,
            fields: lat.geometry.site_fields(),
            weights: (0..=lat.geometry.largest_distance())
                .map(|d| depth_weight(d, d_max))
                .collect(),
        }
    }
    fn rank(&self, e: usize) -> usize {
        self.order[e] as usize
    }
}

impl LatticeSites<'_> {
    /// [`Sites::put`] of the sites at lattice ranks `ranks`: every quantity gathered from the
    /// lattice's arrays by rank, a block of sites at a time ([`gather`]), with what is the
    /// same for every site worked out once a call (the default in the working space, the
    /// value where nothing is propagated, the depth weight of each distance): the same
    /// numbers as the per-site methods give.
    fn put_ranks(&self, q: Quantity, ranks: &[u32], out: &mut Vec<u8>) {
        let f = &self.fields;
        match q {
            Quantity::Index => gather(ranks, out, |r| f.linear[r].to_le_bytes()),
            Quantity::Distance => gather(ranks, out, |r| u32::from(f.distance[r]).to_le_bytes()),
            Quantity::Normal => gather(ranks, out, |r| {
                let [x, y, z] = f.normal[r];
                let mut v = [0u8; 12];
                v[..4].copy_from_slice(&x.to_le_bytes());
                v[4..8].copy_from_slice(&y.to_le_bytes());
                v[8..].copy_from_slice(&z.to_le_bytes());
                v
            }),
            Quantity::DepthWeight => gather(ranks, out, |r| {
                (self.weights[f.distance[r] as usize] as f32).to_le_bytes()
            }),
            Quantity::Influence => gather(ranks, out, |r| f.influence[r].to_le_bytes()),
            Quantity::Value(c) | Quantity::Propagated(c) => {
                let (rd, scale) = self.channel_reader(c, matches!(q, Quantity::Value(_)));
                match scale {
                    Scale::Linear => gather(ranks, out, |r| {
                        (rd.value(r, rd.undefined, |x| x) as f32).to_le_bytes()
                    }),
                    // libm's f32 of exp, bit for bit, without libm's call for most values
                    Scale::Log => gather(ranks, out, |r| {
                        let undefined = rd.undefined as f32;
                        rd.value(r, undefined, crate::exp32::exp_f32).to_le_bytes()
                    }),
                }
            }
        }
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
    /// The sites' ranks, gathered by [`LatticeSites::put_ranks`].
    fn put(&self, q: Quantity, a: usize, b: usize, out: &mut Vec<u8>) {
        self.put_ranks(q, &self.order[a..b], out)
    }
    /// A site's slot is its rank in the lattice: the look-up `put` makes for every site,
    /// made once for a format that reads the sites in an order of its own.
    fn slots(&self, sites: &mut [u32]) {
        for e in sites {
            *e = self.order[*e as usize];
        }
    }
    fn put_slots(&self, q: Quantity, slots: &[u32], out: &mut Vec<u8>) {
        self.put_ranks(q, slots, out)
    }
    fn depth_weights(&self, a: usize, b: usize, out: &mut Vec<f64>) {
        let d = self.fields.distance;
        out.extend(
            self.order[a..b]
                .iter()
                .map(|&r| self.weights[d[r as usize] as usize]),
        )
    }
    fn channel_values(&self, c: usize, last: bool, a: usize, b: usize, out: &mut Vec<f64>) {
        let ranks = self.order[a..b].iter().map(|&r| r as usize);
        let (rd, scale) = self.channel_reader(c, last);
        match scale {
            Scale::Linear => out.extend(ranks.map(|r| rd.value(r, rd.undefined, |x| x))),
            Scale::Log => out.extend(ranks.map(|r| rd.value(r, rd.undefined, f64::exp))),
        }
    }
}

impl LatticeSites<'_> {
    /// Channel c's final (`last`) or propagated values, with what is the same for every site
    /// worked out once, and its scale.
    fn channel_reader(&self, c: usize, last: bool) -> (ChannelReader<'_>, Scale) {
        let ch = &self.lat.channels()[c].channel;
        let def = ch.default_work();
        let reader = ChannelReader {
            p: self.lat.propagated_work_all(c),
            distance: self.fields.distance,
            weights: &self.weights,
            def,
            undefined: if last { ch.from_work(def) } else { f64::NAN },
            last,
        };
        (reader, ch.scale)
    }
}

/// A channel's final or propagated value of any rank ([`LatticeSites::channel_reader`]).
#[derive(Clone, Copy)]
struct ChannelReader<'a> {
    /// Propagated values in the working space, NaN where undefined.
    p: &'a [f32],
    distance: &'a [u16],
    /// SPEC 7's s by surface distance.
    weights: &'a [f64],
    /// The default in the working space.
    def: f64,
    /// The value where nothing is propagated.
    undefined: f64,
    /// Final values (else the propagated ones).
    last: bool,
}

impl ChannelReader<'_> {
    /// The value of rank `r`: `from_work` (the scale's way back from the working space, to
    /// an f64 or straight to an f32) of SPEC 7's [`marrow_lattice::blend`], as
    /// `Lattice::value_work_given` works it out, or `undefined` where nothing is propagated.
    #[inline(always)]
    fn value<T>(&self, r: usize, undefined: T, from_work: impl Fn(f64) -> T) -> T {
        let w = self.p[r] as f64;
        if w.is_nan() {
            undefined
        } else if self.last {
            let s = self.weights[self.distance[r] as usize];
            from_work(marrow_lattice::blend(self.def, s, w))
        } else {
            from_work(w)
        }
    }
}

/// Appends `f(rank)` of each of `ranks`, in order, through a block on the stack: the loads
/// of a block's sites wait neither on each other nor on the vector's length (a push per
/// site stored the length back each time).
#[inline(always)]
fn gather<const W: usize>(ranks: &[u32], out: &mut Vec<u8>, f: impl Fn(usize) -> [u8; W]) {
    const BLOCK: usize = 64;
    out.reserve(ranks.len() * W);
    let mut buf = [[0u8; W]; BLOCK];
    for block in ranks.chunks(BLOCK) {
        for (slot, &r) in buf.iter_mut().zip(block) {
            *slot = f(r as usize);
        }
        out.extend_from_slice(buf[..block.len()].as_flattened());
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

#[cfg(test)]
mod tests {
    use super::*;
    use marrow_lattice::{MapImage, MapSource, Scale, Settings};

    /// What `LatticeSites` writes in bulk (every quantity gathered a block at a time, the
    /// log channels' f32 through the fast exp, the depth weights from a table) is what the
    /// per-site methods give, bit for bit, over chunks that start and end anywhere: on an
    /// ellipsoid with a log and a linear channel painted from a map, a threshold high
    /// enough that some sites are left undefined (NaN propagated, the default as final
    /// value), and `d_max` both the default and small enough that the deep sites' weight is
    /// 0.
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
        for d_max in [None, Some(3)] {
            lat.set_d_max(d_max).unwrap();
            bulk_equals_per_site(&LatticeSites::new(&lat, &maps));
        }
    }

    fn bulk_equals_per_site(s: &LatticeSites) {
        let m = s.count();
        assert!((0..m).any(|e| s.propagated(0, e).is_nan()));
        assert!((0..m).any(|e| !s.propagated(0, e).is_nan()));
        let quantities = [
            Quantity::Index,
            Quantity::Distance,
            Quantity::Normal,
            Quantity::DepthWeight,
            Quantity::Influence,
            Quantity::Propagated(0),
            Quantity::Value(0),
            Quantity::Propagated(1),
            Quantity::Value(1),
        ];
        for q in quantities {
            let mut one = Vec::new();
            put_each(s, q, 0, m, &mut one);
            let mut bulk = Vec::new();
            let mut a = 0;
            while a < m {
                let b = (a + 1 + a % 97).min(m);
                s.put(q, a, b, &mut bulk);
                a = b;
            }
            assert!(one == bulk, "{q:?} differs");
            // any sites in any order, by their slots, as the per-site values of those
            // sites
            let width = one.len() / m;
            let sites: Vec<u32> = (0..m as u32).rev().step_by(3).chain(0..m as u32).collect();
            let mut slots = sites.clone();
            s.slots(&mut slots);
            let mut picked = Vec::new();
            for block in slots.chunks(300) {
                s.put_slots(q, block, &mut picked);
            }
            let want: Vec<u8> = sites
                .iter()
                .flat_map(|&e| &one[e as usize * width..(e as usize + 1) * width])
                .copied()
                .collect();
            assert!(picked == want, "{q:?} of chosen sites differs");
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
        let one: Vec<u64> = (0..m).map(|e| s.depth_weight(e).to_bits()).collect();
        let mut bulk = Vec::new();
        s.depth_weights(0, m / 3, &mut bulk);
        s.depth_weights(m / 3, m, &mut bulk);
        let bulk: Vec<u64> = bulk.iter().map(|v| v.to_bits()).collect();
        assert!(one == bulk, "depth weights differ");
        if s.d_max() == 3 {
            // the clamp is exercised: sites deeper than d_max, at weight 0
            assert!((0..m).any(|e| s.distance(e) > 3));
        }
    }
}

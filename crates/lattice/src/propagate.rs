//! SPEC sections 5 to 7 for the painted values: surface values, propagation into the
//! interior, the depth falloff and the final channel values; full and incremental.

use rayon::prelude::*;

use crate::channel::Channel;
use crate::error::{LatticeError, Result};
use crate::lattice::{blend, depth_weight, Geometry, Settings};
use crate::maps::{Dirty, Footprint, MapSource};
use crate::mesh::Mesh;

/// Edge of the texel tiles of the reverse index (texels to boundary sites).
const TILE: u32 = 16;

/// Where each boundary site reads its map.
#[derive(Debug, Clone)]
enum Reads {
    None,
    Image {
        foot: Vec<Option<Footprint>>,
        tiles_x: u32,
        tile_start: Vec<u32>,
        tile_sites: Vec<u32>,
    },
    Vertex {
        vertex_start: Vec<u32>,
        vertex_sites: Vec<u32>,
    },
}

/// One channel over a lattice: its map, surface values and propagated values.
#[derive(Debug, Clone)]
pub struct ChannelLayer {
    /// The channel definition.
    pub channel: Channel,
    source: MapSource,
    reads: Reads,
    /// Propagated value per rank in the working space; NaN where undefined.
    p: Vec<f32>,
}

/// What an incremental update changed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateReport {
    /// Boundary sites whose footprint touched the change.
    pub touched_boundary: usize,
    /// Ranks whose propagated value changed (boundary and interior).
    pub changed: Vec<u32>,
}

impl UpdateReport {
    /// Smallest and largest (i, j, k) over the changed sites, if any.
    pub fn bounds(&self, geometry: &Geometry) -> Option<([usize; 3], [usize; 3])> {
        let mut it = self.changed.iter();
        let first = geometry.grid.ijk(geometry.linear(*it.next()? as usize));
        let (mut lo, mut hi) = (first, first);
        for &r in it {
            let ijk = geometry.grid.ijk(geometry.linear(r as usize));
            for a in 0..3 {
                lo[a] = lo[a].min(ijk[a]);
                hi[a] = hi[a].max(ijk[a]);
            }
        }
        Some((lo, hi))
    }
}

/// A lattice geometry with any number of channels.
pub struct Lattice {
    /// The geometry shared by all channels.
    pub geometry: Geometry,
    channels: Vec<ChannelLayer>,
    d_max: Option<u32>,
    stamp: Vec<u32>,
    generation: u32,
    mark: Vec<u64>,
}

impl Lattice {
    /// Bakes the geometry of `mesh` (see [`Geometry::build`]) with no channel yet.
    pub fn bake(mesh: Mesh, settings: Settings) -> Result<Lattice> {
        Ok(Lattice::new(Geometry::build(mesh, settings)?))
    }

    /// The one recipe for a document's lattice, used by the command line, opening a file and
    /// the rebake: `geometry`, the paint depth `d_max` (None: the lattice's depth) and the
    /// channels with their sources, in order.
    pub fn assemble(
        geometry: Geometry,
        d_max: Option<u32>,
        channels: impl IntoIterator<Item = (Channel, MapSource)>,
    ) -> Result<Lattice> {
        let mut lat = Lattice::new(geometry);
        lat.set_d_max(d_max)?;
        for (c, src) in channels {
            lat.add_channel(c, src)?;
        }
        Ok(lat)
    }

    /// Wraps a geometry.
    pub fn new(geometry: Geometry) -> Lattice {
        let m = geometry.site_count();
        Lattice {
            geometry,
            channels: Vec::new(),
            d_max: None,
            stamp: vec![0; m],
            generation: 0,
            mark: vec![0; m.div_ceil(64)],
        }
    }

    /// The channels, in the order they were added.
    pub fn channels(&self) -> &[ChannelLayer] {
        &self.channels
    }

    /// Index of the channel with this name.
    pub fn channel_index(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c.channel.name == name)
    }

    /// Adds a channel painted from `source` and propagates it; returns its index.
    pub fn add_channel(&mut self, channel: Channel, source: MapSource) -> Result<usize> {
        self.insert_channel(self.channels.len(), channel, source)
    }

    /// Inserts a channel at `index` (at most the number of channels), painted from `source`
    /// and propagated; the channels from `index` on move up by one.
    pub fn insert_channel(
        &mut self,
        index: usize,
        channel: Channel,
        source: MapSource,
    ) -> Result<usize> {
        if index > self.channels.len() {
            return Err(LatticeError::NoChannel(index));
        }
        if self.channel_index(&channel.name).is_some() {
            return Err(LatticeError::Parameter(format!(
                "a channel named {} exists already; give each channel its own name",
                channel.name
            )));
        }
        let reads = self.reads_for(&channel.name, &source)?;
        let mut layer = ChannelLayer {
            channel,
            source,
            reads,
            // filled in parallel (`vec!` of a NaN writes it on one core)
            p: rayon::iter::repeat_n(f32::NAN, self.geometry.site_count()).collect(),
        };
        propagate_full(&self.geometry, &mut layer);
        self.channels.insert(index, layer);
        Ok(index)
    }

    /// Removes a channel.
    pub fn remove_channel(&mut self, index: usize) -> Result<ChannelLayer> {
        if index >= self.channels.len() {
            return Err(LatticeError::NoChannel(index));
        }
        Ok(self.channels.remove(index))
    }

    /// Replaces a channel's definition (name, unit, range, default, scale), keeping its map.
    pub fn set_channel(&mut self, index: usize, channel: Channel) -> Result<()> {
        if let Some(other) = self.channel_index(&channel.name) {
            if other != index {
                return Err(LatticeError::Parameter(format!(
                    "a channel named {} exists already",
                    channel.name
                )));
            }
        }
        let layer = self
            .channels
            .get_mut(index)
            .ok_or(LatticeError::NoChannel(index))?;
        layer.channel = channel;
        propagate_full(&self.geometry, layer);
        Ok(())
    }

    /// Replaces a channel's map and propagates it anew.
    pub fn set_source(&mut self, index: usize, source: MapSource) -> Result<()> {
        let name = self.layer(index)?.channel.name.clone();
        let reads = self.reads_for(&name, &source)?;
        let layer = &mut self.channels[index];
        layer.source = source;
        layer.reads = reads;
        propagate_full(&self.geometry, layer);
        Ok(())
    }

    /// Lays the skin's image maps out in `atlas` (a generated texture space) or, with
    /// `None`, in the mesh's own texture coordinates, each channel then painted from
    /// `sources` (one a channel, in order, laid out in the new space) and propagated.
    /// Returns the atlas and the sources it had, to go back; on an error nothing changes.
    pub fn set_paint_space(
        &mut self,
        atlas: Option<crate::Atlas>,
        sources: Vec<MapSource>,
    ) -> Result<(Option<crate::Atlas>, Vec<MapSource>)> {
        if sources.len() != self.channels.len() {
            return Err(LatticeError::Parameter(format!(
                "{} maps for {} channels",
                sources.len(),
                self.channels.len()
            )));
        }
        let before = self.geometry.skin.mesh.atlas.clone();
        self.geometry.set_atlas(atlas)?;
        // every channel's reads first, so that an error leaves the lattice as it was
        let reads: Result<Vec<Reads>> = self
            .channels
            .iter()
            .zip(&sources)
            .map(|(l, s)| self.reads_for(&l.channel.name, s))
            .collect();
        let reads = match reads {
            Ok(r) => r,
            Err(e) => {
                self.geometry
                    .set_atlas(before)
                    .expect("the atlas it had fits");
                return Err(e);
            }
        };
        let mut old = Vec::with_capacity(sources.len());
        for ((layer, source), reads) in self.channels.iter_mut().zip(sources).zip(reads) {
            old.push(std::mem::replace(&mut layer.source, source));
            layer.reads = reads;
            propagate_full(&self.geometry, layer);
        }
        Ok((before, old))
    }

    /// The channel's map source.
    pub fn source(&self, index: usize) -> Result<&MapSource> {
        Ok(&self.layer(index)?.source)
    }

    /// Mutable access to a channel's map; call [`Lattice::update`] with what changed after.
    pub fn source_mut(&mut self, index: usize) -> Result<&mut MapSource> {
        Ok(&mut self
            .channels
            .get_mut(index)
            .ok_or(LatticeError::NoChannel(index))?
            .source)
    }

    fn layer(&self, index: usize) -> Result<&ChannelLayer> {
        self.channels
            .get(index)
            .ok_or(LatticeError::NoChannel(index))
    }

    fn reads_for(&self, name: &str, source: &MapSource) -> Result<Reads> {
        let g = &self.geometry;
        let nb = g.boundary_count();
        match source {
            MapSource::None => Ok(Reads::None),
            MapSource::Image(img) => {
                if !g.skin.mesh.has_paint_uv() {
                    return Err(LatticeError::Map(format!(
                        "channel {name}: the mesh has no texture coordinates (TEXCOORD_0), so an image map cannot be placed on it; paint per-vertex values instead, or unwrap the mesh"
                    )));
                }
                let foot: Vec<Option<Footprint>> = (0..nb)
                    .into_par_iter()
                    .map(|r| img.footprint(g.registration(r).uv))
                    .collect();
                let tiles_x = img.width.div_ceil(TILE);
                let tiles = (tiles_x * img.height.div_ceil(TILE)) as usize;
                let tile_of = |t: u32| {
                    let (x, y) = (t % img.width, t / img.width);
                    (x / TILE + tiles_x * (y / TILE)) as usize
                };
                let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(nb);
                for (r, f) in foot.iter().enumerate() {
                    if let Some(f) = f {
                        let mut ts = f.texels.map(tile_of);
                        ts.sort_unstable();
                        for (i, &t) in ts.iter().enumerate() {
                            if i == 0 || ts[i - 1] != t {
                                pairs.push((t as u32, r as u32));
                            }
                        }
                    }
                }
                let (tile_start, tile_sites) = csr(tiles, &pairs);
                Ok(Reads::Image {
                    foot,
                    tiles_x,
                    tile_start,
                    tile_sites,
                })
            }
            MapSource::Vertex(values) => {
                let nv = g.skin.mesh.positions.len();
                if values.len() != nv {
                    return Err(LatticeError::Map(format!(
                        "channel {name}: {} vertex values for a mesh of {nv} vertices",
                        values.len()
                    )));
                }
                let mut pairs = Vec::with_capacity(nb * 3);
                for r in 0..nb {
                    let reg = g.registration(r);
                    let tri = g.skin.mesh.triangles[reg.hit.triangle as usize];
                    for v in tri {
                        pairs.push((v, r as u32));
                    }
                }
                pairs.sort_unstable();
                pairs.dedup();
                let (vertex_start, vertex_sites) = csr(nv, &pairs);
                Ok(Reads::Vertex {
                    vertex_start,
                    vertex_sites,
                })
            }
        }
    }

    /// The `d_max` in effect (SPEC 7's default: the larger of 2 and the largest distance).
    pub fn d_max(&self) -> u32 {
        self.d_max
            .unwrap_or_else(|| self.geometry.largest_distance().max(2))
    }

    /// Sets `d_max` (`None`: the default). Only the final values change: nothing is recomputed.
    pub fn set_d_max(&mut self, d_max: Option<u32>) -> Result<()> {
        if let Some(d) = d_max {
            if d < 2 {
                return Err(LatticeError::Parameter(format!(
                    "d_max must be at least 2 (got {d})"
                )));
            }
        }
        self.d_max = d_max;
        Ok(())
    }

    /// Whether `d_max` was set explicitly.
    pub fn d_max_setting(&self) -> Option<u32> {
        self.d_max
    }

    /// Propagated value at a rank in the channel's unit, `None` where undefined.
    pub fn propagated(&self, channel: usize, rank: usize) -> Option<f64> {
        let l = &self.channels[channel];
        let p = l.p[rank] as f64;
        (!p.is_nan()).then(|| l.channel.from_work(p))
    }

    /// Propagated value at a rank in the working space (NaN where undefined).
    pub fn propagated_work(&self, channel: usize, rank: usize) -> f64 {
        self.channels[channel].p[rank] as f64
    }

    /// Every rank's propagated value in the working space (NaN where undefined), by rank:
    /// [`Lattice::propagated_work`] for readers of many sites.
    pub fn propagated_work_all(&self, channel: usize) -> &[f32] {
        &self.channels[channel].p
    }

    /// Final channel value at a rank (SPEC 7), in the channel's unit.
    pub fn value(&self, channel: usize, rank: usize) -> f64 {
        let l = &self.channels[channel];
        l.channel.from_work(self.value_work(channel, rank))
    }

    /// Final channel value at a rank in the working space.
    pub fn value_work(&self, channel: usize, rank: usize) -> f64 {
        let def = self.channels[channel].channel.default_work();
        self.value_work_given(channel, rank, def)
    }

    /// [`Lattice::value_work`] with the channel's default in the working space given (`def`,
    /// `default_work()`), for callers that read many sites and work it out once.
    pub fn value_work_given(&self, channel: usize, rank: usize, def: f64) -> f64 {
        let p = self.channels[channel].p[rank] as f64;
        if p.is_nan() {
            def
        } else {
            blend(
                def,
                depth_weight(self.geometry.distance(rank), self.d_max()),
                p,
            )
        }
    }

    /// Recomputes a channel from scratch (what an incremental update must equal).
    pub fn propagate_full(&mut self, channel: usize) -> Result<()> {
        let layer = self
            .channels
            .get_mut(channel)
            .ok_or(LatticeError::NoChannel(channel))?;
        propagate_full(&self.geometry, layer);
        Ok(())
    }

    /// Incremental update after the texels or vertex values in `dirty` changed in the
    /// channel's map: re-samples the boundary sites whose footprint touches them and
    /// recomputes everything downstream of those that changed, and nothing else.
    pub fn update(&mut self, channel: usize, dirty: &Dirty) -> Result<UpdateReport> {
        let g = &self.geometry;
        let layer = self
            .channels
            .get_mut(channel)
            .ok_or(LatticeError::NoChannel(channel))?;
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        let gen = self.generation;
        let stamp = &mut self.stamp;
        let mut touched: Vec<u32> = Vec::new();
        match (&layer.reads, &layer.source, dirty) {
            (
                Reads::Image {
                    foot,
                    tiles_x,
                    tile_start,
                    tile_sites,
                },
                MapSource::Image(img),
                Dirty::Rect { x0, y0, x1, y1 },
            ) => {
                let (x1, y1) = ((*x1).min(img.width), (*y1).min(img.height));
                if *x0 < x1 && *y0 < y1 {
                    for ty in y0 / TILE..=(y1 - 1) / TILE {
                        for tx in x0 / TILE..=(x1 - 1) / TILE {
                            let t = (tx + tiles_x * ty) as usize;
                            for &r in &tile_sites[tile_start[t] as usize..tile_start[t + 1] as usize]
                            {
                                if stamp[r as usize] == gen {
                                    continue;
                                }
                                let f = foot[r as usize].as_ref().expect("indexed sites have footprints");
                                let hit = f.xs.iter().any(|&x| x >= *x0 && x < x1)
                                    && f.ys.iter().any(|&y| y >= *y0 && y < y1);
                                if hit {
                                    stamp[r as usize] = gen;
                                    touched.push(r);
                                }
                            }
                        }
                    }
                }
            }
            (
                Reads::Image {
                    foot,
                    tiles_x,
                    tile_start,
                    tile_sites,
                },
                MapSource::Image(img),
                Dirty::Texels(set),
            ) => {
                // the changed texels as bits over their bounding rectangle, and the tiles that
                // hold one (a dab's few thousand texels were sorted, their tiles sorted, and
                // each footprint texel binary-searched)
                let (w, n) = (img.width, img.width * img.height);
                let inside = || set.iter().copied().filter(|&i| i < n);
                let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
                for i in inside() {
                    let (x, y) = (i % w, i / w);
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                }
                if x0 < x1 {
                    let bw = (x1 - x0) as usize;
                    let mut bits = vec![0u64; (bw * (y1 - y0) as usize).div_ceil(64)];
                    let (tx0, ty0) = (x0 / TILE, y0 / TILE);
                    let tw = ((x1 - 1) / TILE - tx0 + 1) as usize;
                    let mut tile_hit = vec![false; tw * ((y1 - 1) / TILE - ty0 + 1) as usize];
                    for i in inside() {
                        let (x, y) = (i % w, i / w);
                        let b = (y - y0) as usize * bw + (x - x0) as usize;
                        bits[b / 64] |= 1 << (b % 64);
                        tile_hit[((y / TILE - ty0) as usize) * tw + (x / TILE - tx0) as usize] = true;
                    }
                    let changed = |i: u32| {
                        let (x, y) = (i % w, i / w);
                        let b = (y.wrapping_sub(y0) as usize) * bw + x.wrapping_sub(x0) as usize;
                        i < n && x >= x0 && x < x1 && y >= y0 && y < y1 && bits[b / 64] >> (b % 64) & 1 == 1
                    };
                    // the tiles in increasing index, as before
                    for ty in ty0..=(y1 - 1) / TILE {
                        for tx in tx0..=(x1 - 1) / TILE {
                            if !tile_hit[((ty - ty0) as usize) * tw + (tx - tx0) as usize] {
                                continue;
                            }
                            let t = (tx + tiles_x * ty) as usize;
                            for &r in &tile_sites[tile_start[t] as usize..tile_start[t + 1] as usize] {
                                if stamp[r as usize] == gen {
                                    continue;
                                }
                                let f = foot[r as usize].as_ref().expect("indexed sites have footprints");
                                if f.texels.iter().any(|&i| changed(i)) {
                                    stamp[r as usize] = gen;
                                    touched.push(r);
                                }
                            }
                        }
                    }
                }
            }
            (
                Reads::Vertex {
                    vertex_start,
                    vertex_sites,
                },
                MapSource::Vertex(_),
                Dirty::Vertices(vs),
            ) => {
                for &v in vs {
                    let v = v as usize;
                    if v + 1 >= vertex_start.len() {
                        continue;
                    }
                    for &r in &vertex_sites[vertex_start[v] as usize..vertex_start[v + 1] as usize] {
                        if stamp[r as usize] != gen {
                            stamp[r as usize] = gen;
                            touched.push(r);
                        }
                    }
                }
            }
            (Reads::None, MapSource::None, _) => {}
            _ => {
                return Err(LatticeError::Map(format!(
                    "channel {}: the change does not match its map (texels for an image, vertices for a per-vertex map)",
                    layer.channel.name
                )))
            }
        }
        let mut report = UpdateReport {
            touched_boundary: touched.len(),
            ..Default::default()
        };
        // new surface values; only those that changed carry on
        let mut frontier: Vec<u32> = Vec::with_capacity(touched.len());
        for &r in &touched {
            let v = surface_value(g, layer, r as usize) as f32;
            if v.to_bits() != layer.p[r as usize].to_bits() {
                layer.p[r as usize] = v;
                frontier.push(r);
            }
        }
        // downstream, layer by layer: the consumers of the sites that changed, once each
        // (a bit set of the lattice's ranks, a few hundred KiB, stays in cache)
        let mark = &mut self.mark;
        // the consumer slots looked up once, not once a site
        let down = g.reverse();
        let mut changed = frontier.clone();
        let mut next: Vec<u32> = Vec::new();
        while !frontier.is_empty() {
            next.clear();
            for &s in &frontier {
                for u in crate::lattice::slot_consumers(&down[s as usize]) {
                    let (word, bit) = (u as usize / 64, 1u64 << (u % 64));
                    if mark[word] & bit == 0 {
                        mark[word] |= bit;
                        next.push(u);
                    }
                }
            }
            frontier.clear();
            for &u in &next {
                mark[u as usize / 64] = 0;
                // every consumer has sources, so its value is defined
                let v = weighted_sum(g, &layer.p, u as usize) as f32;
                let old = &mut layer.p[u as usize];
                if v.to_bits() != old.to_bits() {
                    *old = v;
                    frontier.push(u);
                }
            }
            changed.extend_from_slice(&frontier);
        }
        report.changed = changed;
        Ok(report)
    }
}

fn csr(n: usize, pairs: &[(u32, u32)]) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for &(k, _) in pairs {
        start[k as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut items = vec![0u32; pairs.len()];
    for &(k, v) in pairs {
        items[fill[k as usize] as usize] = v;
        fill[k as usize] += 1;
    }
    (start, items)
}

/// Surface value of a boundary rank in the working space (SPEC 5).
fn surface_value(g: &Geometry, layer: &ChannelLayer, r: usize) -> f64 {
    let ch = &layer.channel;
    let t = match (&layer.source, &layer.reads) {
        (MapSource::Image(img), Reads::Image { foot, .. }) => {
            foot[r].as_ref().map(|f| img.sample_footprint(f))
        }
        (MapSource::Vertex(vals), _) => {
            let reg = g.registration(r);
            let tri = g.skin.mesh.triangles[reg.hit.triangle as usize];
            let mut t = 0.0;
            for c in 0..3 {
                t += reg.hit.bary[c] * vals[tri[c] as usize] as f64;
            }
            t.is_finite().then_some(t)
        }
        _ => None,
    };
    match t {
        Some(t) => ch.t_to_work(t.clamp(0.0, 1.0)),
        None => ch.default_work(),
    }
}

#[inline]
fn weighted_sum(g: &Geometry, p: &[f32], r: usize) -> f64 {
    let mut v = 0.0;
    for &(s, w) in &g.flow[g.flow_start[r] as usize..g.flow_start[r + 1] as usize] {
        v += w as f64 * p[s as usize] as f64;
    }
    v
}

#[inline]
fn interior_value(g: &Geometry, p: &[f32], r: usize) -> f32 {
    if g.defined[r] {
        weighted_sum(g, p, r) as f32
    } else {
        f32::NAN
    }
}

fn propagate_full(g: &Geometry, layer: &mut ChannelLayer) {
    let nb = g.boundary_count();
    let mut p = std::mem::take(&mut layer.p);
    p.resize(g.site_count(), f32::NAN);
    p[..nb]
        .par_iter_mut()
        .enumerate()
        .for_each(|(r, out)| *out = surface_value(g, layer, r) as f32);
    for d in 2..=g.largest_distance() {
        let range = g.layer(d);
        let (below, rest) = p.split_at_mut(range.start);
        let below = &*below;
        rest[..range.len()]
            .par_iter_mut()
            .with_min_len(1024)
            .enumerate()
            .for_each(|(off, out)| *out = interior_value(g, below, range.start + off));
    }
    layer.p = p;
}

impl ChannelLayer {
    /// The channel's map source.
    pub fn source(&self) -> &MapSource {
        &self.source
    }
}

//! The 3D brush: a dab paints every texel whose surface point lies within the radius of the
//! brush centre (so it works across UV seams; it is not a screen-space decal), with a
//! falloff, a strength and a mode.

use std::collections::HashMap;

use marrow_lattice::{Bvh, MapImage, Skin};

/// How the weight falls off from the centre (d = distance / radius in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Falloff {
    /// Smoothstep.
    Smooth,
    /// 1 - d.
    Linear,
    /// 1 everywhere in the disc.
    Constant,
    /// (1 - d)^2: a sharp peak.
    Sharp,
}

impl Falloff {
    /// All, in the order the UI lists them.
    pub const ALL: [Falloff; 4] = [
        Falloff::Smooth,
        Falloff::Linear,
        Falloff::Constant,
        Falloff::Sharp,
    ];

    /// The weight at normalised distance `d`.
    pub fn weight(self, d: f64) -> f64 {
        let x = (1.0 - d).clamp(0.0, 1.0);
        match self {
            Falloff::Smooth => x * x * (3.0 - 2.0 * x),
            Falloff::Linear => x,
            Falloff::Constant => 1.0,
            Falloff::Sharp => x * x,
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Falloff::Smooth => "smooth",
            Falloff::Linear => "linear",
            Falloff::Constant => "constant",
            Falloff::Sharp => "sharp",
        }
    }
}

/// What a dab does to the map's value t.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Raise t (by up to 0.25 per dab at full strength).
    Add,
    /// Lower t.
    Subtract,
    /// Blend towards the brush value.
    Set,
    /// Blend towards the average of the four neighbouring texels.
    Smooth,
    /// Blend back towards the channel's default.
    Erase,
}

impl Mode {
    /// All, in the order the UI lists them.
    pub const ALL: [Mode; 5] = [
        Mode::Add,
        Mode::Subtract,
        Mode::Set,
        Mode::Smooth,
        Mode::Erase,
    ];

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Add => "add",
            Mode::Subtract => "subtract",
            Mode::Set => "set",
            Mode::Smooth => "smooth",
            Mode::Erase => "erase to default",
        }
    }
}

/// Brush settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brush {
    /// Radius in world units.
    pub radius: f64,
    /// 0..1.
    pub strength: f64,
    /// Falloff.
    pub falloff: Falloff,
    /// Mode.
    pub mode: Mode,
    /// The value t that Set paints.
    pub value: f64,
    /// Mirror every dab across the plane x = 0, y = 0 or z = 0 of the skin's centre.
    pub mirror: Option<usize>,
}

impl Default for Brush {
    fn default() -> Self {
        Brush {
            radius: 0.05,
            strength: 0.5,
            falloff: Falloff::Smooth,
            mode: Mode::Set,
            value: 1.0,
            mirror: None,
        }
    }
}

/// Texels a dab changed: index -> value before.
pub type Before = HashMap<u32, f32, TexelHash>;

/// Texel maps hash their u32 keys with one multiplication (Fibonacci hashing): a dab inserts
/// thousands of texels, and SipHash's cost showed in the dab's profile.
pub type TexelHash = std::hash::BuildHasherDefault<TexelHasher>;

/// The hasher of [`TexelHash`].
#[derive(Default, Clone, Copy)]
pub struct TexelHasher(u64);

impl std::hash::Hasher for TexelHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u32(&mut self, i: u32) {
        self.0 = (self.0 ^ i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// Applies one dab centred at `centre` (world) with pressure `pressure` (1 without a pen).
/// `default_t` is the channel's default as a map value (for Erase). Returns the texels it
/// changed with their values before the dab.
pub fn dab(
    skin: &Skin,
    bvh: &Bvh,
    map: &mut MapImage,
    brush: &Brush,
    centre: [f64; 3],
    pressure: f64,
    default_t: f64,
) -> Before {
    let mut centres = vec![centre];
    if let Some(axis) = brush.mirror {
        let mid = 0.5 * (skin.lo[axis] + skin.hi[axis]);
        let mut m = centre;
        m[axis] = 2.0 * mid - centre[axis];
        centres.push(m);
    }
    let (weights, _) = collect_weights(skin, bvh, map, brush, &centres, true);
    apply(map, brush, weights.iter().copied(), pressure, default_t)
}

/// A dab in texture space: the texels within `radius` texels of `centre` (texel
/// coordinates, x right, y down), with the brush's falloff, strength and mode.
pub fn dab_texture(
    map: &mut MapImage,
    brush: &Brush,
    centre: [f64; 2],
    radius: f64,
    pressure: f64,
    default_t: f64,
) -> Before {
    let (w, h) = (map.width as i64, map.height as i64);
    let r = radius.max(0.5);
    // at most the disc's square of texels, and never more than the map; each texel is
    // visited once, so no map is needed to keep them apart
    let side = (2.0 * r + 2.0) as usize;
    let mut weights: Vec<(u32, f64)> =
        Vec::with_capacity(side.saturating_mul(side).min((w * h) as usize));
    for y in (centre[1] - r).floor() as i64..=(centre[1] + r).ceil() as i64 {
        for x in (centre[0] - r).floor() as i64..=(centre[0] + r).ceil() as i64 {
            let d = ((x as f64 + 0.5 - centre[0]).powi(2) + (y as f64 + 0.5 - centre[1]).powi(2))
                .sqrt();
            if d <= r && (0..w).contains(&x) && (0..h).contains(&y) {
                weights.push(((x + w * y) as u32, brush.falloff.weight(d / r)));
            }
        }
    }
    apply(map, brush, weights.iter().copied(), pressure, default_t)
}

/// Applies weighted changes to the map (each texel once); returns the texels changed with
/// their old values.
fn apply(
    map: &mut MapImage,
    brush: &Brush,
    weights: impl ExactSizeIterator<Item = (u32, f64)>,
    pressure: f64,
    default_t: f64,
) -> Before {
    let mut before = Before::with_capacity_and_hasher(weights.len(), TexelHash::default());
    let (w, h) = (map.width as i64, map.height as i64);
    let mut updates = Vec::with_capacity(weights.len());
    for (i, wt) in weights {
        let wt = (wt * brush.strength * pressure).clamp(0.0, 1.0);
        // every new value is computed from the map before the dab (applied below)
        let t = map.texels[i as usize] as f64;
        let new = match brush.mode {
            Mode::Add => t + 0.25 * wt,
            Mode::Subtract => t - 0.25 * wt,
            Mode::Set => t + wt * (brush.value - t),
            Mode::Erase => t + wt * (default_t - t),
            Mode::Smooth => {
                let (x, y) = (i as i64 % w, i as i64 / w);
                let at = |x: i64, y: i64| {
                    map.texels[(x.rem_euclid(w) + w * y.rem_euclid(h)) as usize] as f64
                };
                let avg = 0.25 * (at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1));
                t + wt * (avg - t)
            }
        }
        .clamp(0.0, 1.0) as f32;
        updates.push((i, new));
    }
    for (i, new) in updates {
        let slot = &mut map.texels[i as usize];
        if new.to_bits() != slot.to_bits() {
            // each texel once: the weights' keys are distinct
            before.insert(i, *slot);
            *slot = new;
        }
    }
    before
}

/// The weight of every texel whose surface point lies within the brush of one of
/// `centres` (the largest where several triangles or centres reach it), each texel once.
///
/// Where the texels the dab's triangles can reach lie in a rectangle of the map not much
/// larger than their own boxes (one UV island, or a few close together), the weights are
/// kept over that rectangle in a buffer kept from dab to dab, and read back in row order;
/// elsewhere (far-apart islands, a mirrored dab) in a hash map, a lookup a texel. (`dense_allowed`:
/// false for the map alone, what the tests compare against; the second value says whether
/// the buffer was used.)
fn collect_weights(
    skin: &Skin,
    bvh: &Bvh,
    map: &MapImage,
    brush: &Brush,
    centres: &[[f64; 3]],
    dense_allowed: bool,
) -> (Vec<(u32, f64)>, bool) {
    if !skin.mesh.has_paint_uv() {
        return (Vec::new(), false);
    }
    // a generated atlas's charts are painted past their borders (its gutters)
    let border = skin.mesh.atlas.as_ref().map(|a| &a.border[..]);
    let extra = if border.is_some() {
        marrow_lattice::atlas::MARGIN.ceil() as i64
    } else {
        0
    };
    let (w, h) = (map.width as i64, map.height as i64);
    let tris: Vec<(u32, usize)> = centres
        .iter()
        .enumerate()
        .flat_map(|(c, &p)| {
            bvh.triangles_within(p, brush.radius)
                .into_iter()
                .map(move |t| (t, c))
        })
        .collect();
    // each triangle's texel box as raster_triangle walks it (unwrapped texel coordinates),
    // and the rectangle around them all
    let mut rect = [i64::MAX, i64::MAX, i64::MIN, i64::MIN];
    let mut boxes = 0i64;
    for &(t, _) in &tris {
        let Some(uv) = skin.mesh.paint_uv(t as usize) else {
            continue;
        };
        let Some(b) = marrow_lattice::raster_box(map.width, map.height, uv) else {
            continue;
        };
        let b = [b[0] - extra, b[1] - extra, b[2] + extra, b[3] + extra];
        boxes += (b[2] - b[0] + 1) * (b[3] - b[1] + 1);
        rect = [
            rect[0].min(b[0]),
            rect[1].min(b[1]),
            rect[2].max(b[2]),
            rect[3].max(b[3]),
        ];
    }
    let (rw, rh) = (rect[2] - rect[0] + 1, rect[3] - rect[1] + 1);
    // the rectangle in wrapped texels must not meet itself (at most the map's size), and is
    // worth clearing only where it is not much more than the boxes
    let dense =
        dense_allowed && !tris.is_empty() && rw <= w && rh <= h && rw * rh <= 4 * boxes + 4096;
    let r = brush.radius;
    // no sqrt where the point is clearly outside: the comparison stays `d <= r` itself
    let outside = r * r * (1.0 + 1e-9);
    let weight = |s: [f64; 3], c: [f64; 3]| -> Option<f64> {
        let d2 = (s[0] - c[0]).powi(2) + (s[1] - c[1]).powi(2) + (s[2] - c[2]).powi(2);
        if d2 > outside {
            return None;
        }
        let d = d2.sqrt();
        (d <= r).then(|| brush.falloff.weight(d / r))
    };
    // every texel the triangles reach with its weight, each triangle's texels to `each`
    // (generic, so the call a texel is inlined)
    fn raster(
        tris: &[(u32, usize)],
        skin: &Skin,
        border: Option<&[u8]>,
        map: &MapImage,
        centres: &[[f64; 3]],
        weight: &impl Fn([f64; 3], [f64; 3]) -> Option<f64>,
        mut each: impl FnMut(u32, f64),
    ) {
        let laid = tris.iter().filter_map(|&(t, c)| {
            let p = skin.mesh.triangles[t as usize].map(|v| skin.mesh.positions[v as usize]);
            Some((t as usize, c, skin.mesh.paint_uv(t as usize)?, p))
        });
        // the mesh's own coordinates: the plain raster (the dab's inner loop); a generated
        // atlas: its charts' margins too
        match border {
            None => {
                for (_, c, uv, p) in laid {
                    marrow_lattice::raster_triangle(map.width, map.height, uv, p, |idx, s| {
                        if let Some(wt) = weight(s, centres[c]) {
                            each(idx, wt)
                        }
                    });
                }
            }
            Some(border) => raster_atlas(laid, map, border, centres, weight, each),
        }
    }
    // (out of line: the plain raster's loop stays as it was)
    #[inline(never)]
    fn raster_atlas(
        laid: impl Iterator<Item = (usize, usize, [[f64; 2]; 3], [[f64; 3]; 3])>,
        map: &MapImage,
        border: &[u8],
        centres: &[[f64; 3]],
        weight: &impl Fn([f64; 3], [f64; 3]) -> Option<f64>,
        mut each: impl FnMut(u32, f64),
    ) {
        let margin = marrow_lattice::atlas::MARGIN;
        for (t, c, uv, p) in laid {
            let (w, h, b) = (map.width, map.height, border[t]);
            marrow_lattice::raster_triangle_margin(w, h, uv, p, b, margin, |idx, s| {
                if let Some(wt) = weight(s, centres[c]) {
                    each(idx, wt)
                }
            });
        }
    }
    if !dense {
        let mut out: HashMap<u32, f64, TexelHash> =
            HashMap::with_capacity_and_hasher(4096, TexelHash::default());
        raster(&tris, skin, border, map, centres, &weight, |idx, wt| {
            let e = out.entry(idx).or_insert(0.0);
            *e = e.max(wt);
        });
        return (out.into_iter().collect(), false);
    }
    thread_local! {
        /// Every entry is NONE between dabs.
        static SCRATCH: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    const NONE: f64 = -1.0;
    SCRATCH.with_borrow_mut(|cells| {
        let n = (rw * rh) as usize;
        if cells.len() < n {
            cells.resize(n, NONE);
        }
        let cells = &mut cells[..n];
        raster(&tris, skin, border, map, centres, &weight, |idx, wt| {
            let (x, y) = (idx as i64 % w, idx as i64 / w);
            let at = ((x - rect[0]).rem_euclid(w) + rw * (y - rect[1]).rem_euclid(h)) as usize;
            let c = &mut cells[at];
            // (a first weight replaces NONE: every weight is at least 0)
            *c = c.max(wt);
        });
        let mut out = Vec::with_capacity(boxes as usize / 2);
        for (ry, row) in cells.chunks_exact_mut(rw as usize).enumerate() {
            let y = (rect[1] + ry as i64).rem_euclid(h);
            for (rx, c) in row.iter_mut().enumerate() {
                if *c != NONE {
                    let x = (rect[0] + rx as i64).rem_euclid(w);
                    out.push(((x + w * y) as u32, *c));
                    *c = NONE;
                }
            }
        }
        (out, true)
    })
}

/// The bounding rectangle `[x0, y0, x1, y1)` of a set of texels.
pub fn bounds(map: &MapImage, texels: impl IntoIterator<Item = u32>) -> Option<[u32; 4]> {
    let mut r: Option<[u32; 4]> = None;
    for i in texels {
        let (x, y) = (i % map.width, i / map.width);
        r = Some(match r {
            None => [x, y, x + 1, y + 1],
            Some([a, b, c, d]) => [a.min(x), b.min(y), c.max(x + 1), d.max(y + 1)],
        });
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use marrow_lattice::shapes::cuboid;

    #[test]
    fn a_dab_paints_the_texels_within_its_radius_and_nothing_else() {
        let skin = cuboid([0.0; 3], [1.0, 1.0, 1.0]).prepare().unwrap();
        let bvh = Bvh::new(&skin);
        let mut map = MapImage::filled(64, 64, 0.0);
        let brush = Brush {
            radius: 0.2,
            strength: 1.0,
            falloff: Falloff::Constant,
            mode: Mode::Set,
            value: 1.0,
            mirror: None,
        };
        // the centre of the +z face; every face maps to the whole texture, so the texels
        // painted are those of the +z face within 0.2 of the centre, plus nothing from the
        // other faces (all farther than 0.2)
        let before = dab(&skin, &bvh, &mut map, &brush, [0.5, 0.5, 1.0], 1.0, 0.0);
        assert!(!before.is_empty());
        for (i, t) in map.texels.iter().enumerate() {
            let (x, y) = ((i % 64) as f64 + 0.5, (i / 64) as f64 + 0.5);
            let d = ((x / 64.0 - 0.5).powi(2) + (y / 64.0 - 0.5).powi(2)).sqrt();
            if d < 0.19 {
                assert_eq!(*t, 1.0, "texel {i} inside");
            } else if d > 0.21 {
                assert_eq!(*t, 0.0, "texel {i} outside");
            }
        }
        assert!(before.values().all(|&v| v == 0.0));
    }

    /// The weights kept over a rectangle are the hash map's, texel for texel and bit for
    /// bit: dabs of three sizes on the humanoid (seams and islands) with a 1024² map, with
    /// and without a mirror, the buffer reused from dab to dab; most take the rectangle.
    #[test]
    fn dense_weights_equal_the_hashed_ones() {
        let skin = marrow_lattice::shapes::humanoid().prepare().unwrap();
        let bvh = Bvh::new(&skin);
        let map = MapImage::filled(1024, 1024, 0.0);
        let n = skin.mesh.positions.len();
        let (mut dense, mut all) = (0, 0);
        for (k, radius) in [0.01, 0.04, 0.1].into_iter().enumerate() {
            for mirror in [None, Some(0)] {
                let brush = Brush {
                    radius: radius * skin.diagonal,
                    mirror,
                    ..Default::default()
                };
                for i in 0..12 {
                    let centre = skin.mesh.positions[(i * 7919 + k * 31) % n];
                    let mut centres = vec![centre];
                    if let Some(axis) = mirror {
                        let mid = 0.5 * (skin.lo[axis] + skin.hi[axis]);
                        centres.push(centre);
                        centres[1][axis] = 2.0 * mid - centre[axis];
                    }
                    let (mut a, used) = collect_weights(&skin, &bvh, &map, &brush, &centres, true);
                    let (mut b, _) = collect_weights(&skin, &bvh, &map, &brush, &centres, false);
                    a.sort_by_key(|e| e.0);
                    b.sort_by_key(|e| e.0);
                    assert!(!b.is_empty());
                    let bits = |v: &[(u32, f64)]| -> Vec<(u32, u64)> {
                        v.iter().map(|&(i, w)| (i, w.to_bits())).collect()
                    };
                    assert_eq!(
                        bits(&a),
                        bits(&b),
                        "radius {radius}, mirror {mirror:?}, dab {i}"
                    );
                    dense += used as usize;
                    all += 1;
                }
            }
        }
        assert!(dense * 2 > all, "{dense} of {all} dabs took the rectangle");
    }

    #[test]
    fn a_dab_on_an_edge_paints_both_faces() {
        let skin = cuboid([0.0; 3], [1.0, 1.0, 1.0]).prepare().unwrap();
        let bvh = Bvh::new(&skin);
        let mut map = MapImage::filled(32, 32, 0.5);
        let brush = Brush {
            radius: 0.1,
            falloff: Falloff::Constant,
            mode: Mode::Add,
            strength: 1.0,
            ..Default::default()
        };
        // on the edge between the +x and +z faces: texels of both faces' UV squares change
        let before = dab(&skin, &bvh, &mut map, &brush, [1.0, 0.5, 1.0], 1.0, 0.0);
        let touched: Vec<u32> = before.keys().copied().collect();
        assert!(touched.len() > 10);
        assert!(map.texels.iter().all(|&t| t == 0.5 || t == 0.75));
        let b = bounds(&map, touched).unwrap();
        assert!(b[2] - b[0] < 32);
    }

    #[test]
    fn a_texture_space_dab_paints_a_disc_of_texels() {
        let mut map = MapImage::filled(32, 32, 0.0);
        let brush = Brush {
            falloff: Falloff::Constant,
            strength: 1.0,
            mode: Mode::Set,
            value: 1.0,
            ..Default::default()
        };
        let before = dab_texture(&mut map, &brush, [16.0, 16.0], 4.0, 1.0, 0.0);
        for y in 0..32 {
            for x in 0..32 {
                let d = ((x as f64 + 0.5 - 16.0).powi(2) + (y as f64 + 0.5 - 16.0).powi(2)).sqrt();
                assert_eq!(map.texels[x + 32 * y] == 1.0, d <= 4.0, "({x}, {y})");
            }
        }
        assert_eq!(
            before.len(),
            map.texels.iter().filter(|&&t| t == 1.0).count()
        );
    }

    #[test]
    fn falloffs() {
        for f in Falloff::ALL {
            assert!((f.weight(0.0) - 1.0).abs() < 1e-12);
            assert!(f.weight(1.0) == 0.0 || f == Falloff::Constant);
        }
        assert_eq!(Falloff::Linear.weight(0.25), 0.75);
    }
}

//! Material maps: images sampled bilinearly in texture space, or per-vertex values (SPEC 5).

use crate::error::{LatticeError, Result};

/// glTF wrap modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// REPEAT (glTF's default).
    #[default]
    Repeat,
    /// CLAMP_TO_EDGE.
    Clamp,
    /// MIRRORED_REPEAT.
    Mirror,
}

impl Wrap {
    #[inline]
    fn apply(self, i: i64, n: i64) -> i64 {
        match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m >= n {
                    2 * n - 1 - m
                } else {
                    m
                }
            }
        }
    }
}

/// A map image: `t` in [0, 1] per texel, row 0 at the top (glTF's v = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct MapImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `t` per texel, row-major from the top row.
    pub texels: Vec<f32>,
    /// Wrap modes along u (S) and v (T).
    pub wrap: [Wrap; 2],
}

/// The four texels (and the weights) a bilinear sample reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Texel indices (row-major) of (x0, y0), (x1, y0), (x0, y1), (x1, y1).
    pub texels: [u32; 4],
    /// Columns (x0, x1) and rows (y0, y1) of those texels, after wrapping.
    pub xs: [u32; 2],
    /// See `xs`.
    pub ys: [u32; 2],
    /// Fraction towards x1.
    pub fx: f64,
    /// Fraction towards y1.
    pub fy: f64,
}

impl MapImage {
    /// A map of the given size and texels; `t` outside [0, 1] is clamped, NaN refused.
    pub fn new(width: u32, height: u32, mut texels: Vec<f32>) -> Result<MapImage> {
        if width == 0 || height == 0 {
            return Err(LatticeError::Map("a map needs at least one texel".into()));
        }
        if texels.len() != width as usize * height as usize {
            return Err(LatticeError::Map(format!(
                "a {width}x{height} map needs {} texels, got {}",
                width as usize * height as usize,
                texels.len()
            )));
        }
        for t in &mut texels {
            if t.is_nan() {
                return Err(LatticeError::Map(
                    "the map holds NaN texels; replace them with numbers in [0, 1]".into(),
                ));
            }
            *t = t.clamp(0.0, 1.0);
        }
        Ok(MapImage {
            width,
            height,
            texels,
            wrap: [Wrap::Repeat; 2],
        })
    }

    /// A map of one value everywhere.
    pub fn filled(width: u32, height: u32, t: f32) -> MapImage {
        MapImage::new(width, height, vec![t; width as usize * height as usize]).expect("valid size")
    }

    /// The footprint of a bilinear sample at texture coordinate `uv` (texel centres at
    /// `(i + 0.5) / width`), or `None` where `uv` is not finite.
    #[inline]
    pub fn footprint(&self, uv: [f64; 2]) -> Option<Footprint> {
        if !(uv[0].is_finite() && uv[1].is_finite()) {
            return None;
        }
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv[0] * w as f64 - 0.5;
        let y = uv[1] * h as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let xa = self.wrap[0].apply(x0, w);
        let xb = self.wrap[0].apply(x0 + 1, w);
        let ya = self.wrap[1].apply(y0, h);
        let yb = self.wrap[1].apply(y0 + 1, h);
        let idx = |x: i64, y: i64| (x + w * y) as u32;
        Some(Footprint {
            texels: [idx(xa, ya), idx(xb, ya), idx(xa, yb), idx(xb, yb)],
            xs: [xa as u32, xb as u32],
            ys: [ya as u32, yb as u32],
            fx,
            fy,
        })
    }

    /// The bilinear sample over a footprint.
    #[inline]
    pub fn sample_footprint(&self, f: &Footprint) -> f64 {
        let t = |i: usize| self.texels[f.texels[i] as usize] as f64;
        (1.0 - f.fx) * (1.0 - f.fy) * t(0)
            + f.fx * (1.0 - f.fy) * t(1)
            + (1.0 - f.fx) * f.fy * t(2)
            + f.fx * f.fy * t(3)
    }

    /// Bilinear sample at `uv`; NaN where `uv` is not finite.
    pub fn sample(&self, uv: [f64; 2]) -> f64 {
        self.footprint(uv)
            .map_or(f64::NAN, |f| self.sample_footprint(&f))
    }
}

/// The texels `[x0, y0, x1, y1]` (inclusive, in texel coordinates before they repeat past
/// the map's edges) that [`raster_triangle`] walks for a triangle with texture coordinates
/// `uv`: its box in the map, a texel wider on each side. None where a coordinate is not
/// finite.
pub fn raster_box(width: u32, height: u32, uv: [[f64; 2]; 3]) -> Option<[i64; 4]> {
    if uv.iter().any(|u| !u[0].is_finite() || !u[1].is_finite()) {
        return None;
    }
    let q = uv.map(|u| [u[0] * width as f64, u[1] * height as f64]);
    let lo = |a: usize| q.iter().map(|c| c[a]).fold(f64::INFINITY, f64::min).floor() as i64 - 1;
    let hi = |a: usize| {
        q.iter()
            .map(|c| c[a])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as i64
            + 1
    };
    Some([lo(0), lo(1), hi(0), hi(1)])
}

/// Calls `f(texel, point)` for every texel of a `width` x `height` map whose centre lies in
/// the triangle with texture coordinates `uv` (glTF's, v down) and corners `p`: `point` is the
/// place on the triangle under that centre (barycentric). Texel indices repeat past the
/// map's edges (as REPEAT); a triangle degenerate in texture space, with a coordinate that
/// is not finite, or covering more than four times the map, visits nothing.
pub fn raster_triangle(
    width: u32,
    height: u32,
    uv: [[f64; 2]; 3],
    p: [[f64; 3]; 3],
    f: impl FnMut(u32, [f64; 3]),
) {
    raster::<false>(width, height, uv, p, 0, 0.0, f)
}

/// [`raster_triangle`], and also the texels whose centre lies outside the triangle, within
/// `margin` texels of one of its edges flagged in `border` (bit k: the edge from corner k to
/// corner k + 1) and beyond no other edge: `point` is then the closest place on those
/// border edges. A generated atlas's charts are dilated so: a bilinear sample anywhere on a
/// chart reads only texels painted from the chart.
pub fn raster_triangle_margin(
    width: u32,
    height: u32,
    uv: [[f64; 2]; 3],
    p: [[f64; 3]; 3],
    border: u8,
    margin: f64,
    f: impl FnMut(u32, [f64; 3]),
) {
    if border != 0 && margin > 0.0 {
        raster::<true>(width, height, uv, p, border, margin, f)
    } else {
        raster::<false>(width, height, uv, p, 0, 0.0, f)
    }
}

/// The two rasters' one body: `MARGIN` false visits the triangle alone (a brush dab's
/// inner loop, kept free of the margin's branch).
#[inline(always)]
fn raster<const MARGIN: bool>(
    width: u32,
    height: u32,
    uv: [[f64; 2]; 3],
    p: [[f64; 3]; 3],
    border: u8,
    margin: f64,
    mut f: impl FnMut(u32, [f64; 3]),
) {
    if uv.iter().any(|u| !u[0].is_finite() || !u[1].is_finite()) {
        return;
    }
    let (w, h) = (width as f64, height as f64);
    // texel coordinates of the corners; texel (x, y) has its centre at (x + 0.5, y + 0.5)
    let q = uv.map(|u| [u[0] * w, u[1] * h]);
    let area =
        (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]);
    if area.abs() < 1e-12 {
        return;
    }
    let Some([x0, y0, x1, y1]) = raster_box(width, height, uv) else {
        return;
    };
    let extra = margin.ceil() as i64;
    let [x0, y0, x1, y1] = [x0 - extra, y0 - extra, x1 + extra, y1 + extra];
    if (x1 - x0) * (y1 - y0) > 4 * (width as i64 * height as i64) {
        return;
    }
    // the barycentric coordinates of a centre c, l1 = a1 (c - q1) and l2 = a2 (c - q2), with
    // the division by the area done once (two divisions a texel were the hottest
    // instructions of a brush dab's profile); the point is p2 + l1 (p0 - p2) + l2 (p1 - p2)
    let a1 = [-(q[2][1] - q[1][1]) / area, (q[2][0] - q[1][0]) / area];
    let a2 = [-(q[0][1] - q[2][1]) / area, (q[0][0] - q[2][0]) / area];
    let e0 = [0, 1, 2].map(|a| p[0][a] - p[2][a]);
    let e1 = [0, 1, 2].map(|a| p[1][a] - p[2][a]);
    let (wi, hi) = (width as i64, height as i64);
    let m2 = margin * margin;
    for y in y0..=y1 {
        let cy = y as f64 + 0.5;
        let (r1, r2) = (a1[1] * (cy - q[1][1]), a2[1] * (cy - q[2][1]));
        let row = wi * y.rem_euclid(hi);
        for x in x0..=x1 {
            let cx = x as f64 + 0.5;
            let l1 = a1[0] * (cx - q[1][0]) + r1;
            let l2 = a2[0] * (cx - q[2][0]) + r2;
            let l3 = 1.0 - l1 - l2;
            if !(l1 < -1e-9 || l2 < -1e-9 || l3 < -1e-9) {
                let s = [0, 1, 2].map(|a| p[2][a] + l1 * e0[a] + l2 * e1[a]);
                f((x.rem_euclid(wi) + row) as u32, s);
                continue;
            }
            if !MARGIN {
                continue;
            }
            let idx = (x.rem_euclid(wi) + row) as u32;
            // outside: only across border edges (corner i's coordinate is negative beyond
            // the edge opposite it, edge i + 1)
            let l = [l1, l2, l3];
            if (0..3).any(|i| l[i] < -1e-9 && border & (1 << ((i + 1) % 3)) == 0) {
                continue;
            }
            let mut best: Option<(f64, usize, f64)> = None;
            for k in 0..3 {
                if border & (1 << k) == 0 {
                    continue;
                }
                let (a, b) = (q[k], q[(k + 1) % 3]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let len2 = d[0] * d[0] + d[1] * d[1];
                let s = (((cx - a[0]) * d[0] + (cy - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
                let dist2 = (a[0] + s * d[0] - cx).powi(2) + (a[1] + s * d[1] - cy).powi(2);
                if dist2 <= m2 && best.is_none_or(|b| dist2 < b.0) {
                    best = Some((dist2, k, s));
                }
            }
            if let Some((_, k, s)) = best {
                let (a, b) = (p[k], p[(k + 1) % 3]);
                f(idx, [0, 1, 2].map(|i| a[i] + s * (b[i] - a[i])));
            }
        }
    }
}

/// Where a channel's surface values come from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum MapSource {
    /// Unpainted: every boundary site takes the channel's default.
    #[default]
    None,
    /// An image in texture space (TEXCOORD_0).
    Image(MapImage),
    /// `t` per mesh vertex, interpolated barycentrically.
    Vertex(Vec<f32>),
}

/// What changed in a channel's map since the last update.
#[derive(Debug, Clone, PartialEq)]
pub enum Dirty {
    /// Texels `x0..x1` by `y0..y1` (half-open) of an image map.
    Rect {
        /// First column.
        x0: u32,
        /// First row.
        y0: u32,
        /// One past the last column.
        x1: u32,
        /// One past the last row.
        y1: u32,
    },
    /// A set of texel indices (row-major) of an image map.
    Texels(Vec<u32>),
    /// A set of vertex indices of a per-vertex map.
    Vertices(Vec<u32>),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_at_texel_centres_and_between() {
        let m = MapImage::new(2, 2, vec![0.0, 1.0, 0.5, 0.25]).unwrap();
        assert_eq!(m.sample([0.25, 0.25]), 0.0);
        assert_eq!(m.sample([0.75, 0.25]), 1.0);
        assert_eq!(m.sample([0.25, 0.75]), 0.5);
        assert!((m.sample([0.5, 0.25]) - 0.5).abs() < 1e-12);
        // repeat: u = 0 lies halfway between the last and the first column
        assert!((m.sample([0.0, 0.25]) - 0.5).abs() < 1e-12);
        assert!(m.sample([f64::NAN, 0.0]).is_nan());
    }

    #[test]
    fn a_triangle_visits_the_texels_whose_centres_it_covers() {
        // the lower-left half of a 4x4 map: centres with x + 0.5 <= y + 0.5, that is x <= y
        let mut seen = Vec::new();
        let uv = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        let p = [[0.0, 0.0, 0.0], [0.0, 4.0, 0.0], [4.0, 4.0, 0.0]];
        raster_triangle(4, 4, uv, p, |i, s| seen.push((i, s)));
        let mut texels: Vec<u32> = seen.iter().map(|s| s.0).collect();
        texels.sort();
        let expected: Vec<u32> = (0..16).filter(|i| i % 4 <= i / 4).collect();
        assert_eq!(texels, expected);
        // the point under texel (1, 2)'s centre is (1.5, 2.5) on this triangle
        let (_, s) = seen.iter().find(|s| s.0 == 1 + 4 * 2).unwrap();
        assert!(
            (s[0] - 1.5).abs() < 1e-12 && (s[1] - 2.5).abs() < 1e-12,
            "{s:?}"
        );
        let mut none = 0;
        raster_triangle(4, 4, [[0.0; 2], [0.5, 0.5], [1.0, 1.0]], p, |_, _| {
            none += 1
        });
        raster_triangle(
            4,
            4,
            [[f64::NAN, 0.0], [0.0, 1.0], [1.0, 1.0]],
            p,
            |_, _| none += 1,
        );
        assert_eq!(none, 0);
    }

    #[test]
    fn wrap_modes() {
        let mut m = MapImage::new(4, 1, vec![0.0, 0.25, 0.5, 1.0]).unwrap();
        m.wrap = [Wrap::Clamp; 2];
        assert_eq!(m.sample([-3.0, 0.5]), 0.0);
        assert_eq!(m.sample([7.0, 0.5]), 1.0);
        m.wrap = [Wrap::Mirror; 2];
        // mirrored: texel -1 is texel 0, texel 4 is texel 3
        assert_eq!(m.sample([1.0 + 0.125, 0.5]), 1.0);
        assert_eq!(Wrap::Mirror.apply(-1, 4), 0);
        assert_eq!(Wrap::Mirror.apply(5, 4), 2);
        assert_eq!(Wrap::Repeat.apply(-1, 4), 3);
    }
}

//! The colormaps, as lookup tables shared by the shaders and the CPU: viridis (matplotlib's
//! 256 colours, from the `colorous` crate) and Moreland's cool-warm diverging map (generated
//! once by his Msh interpolation, "Diverging Color Maps for Scientific Visualization", 2009).
//!
//! Both are 256 entries in display (gamma) values. A value t in [0, 1] reads between
//! entries `floor(255 t)` and the next, linearly, in `common.wgsl` as here, so the GPU and
//! [`colormap_u8`] agree to rounding.

use std::f64::consts::PI;
use std::sync::OnceLock;

/// Entries per table.
pub const LUT_SIZE: usize = 256;

/// Both tables, viridis first, as the frame uniform carries them (rgb, w unused).
pub fn tables() -> &'static [[f32; 4]; 2 * LUT_SIZE] {
    static TABLES: OnceLock<[[f32; 4]; 2 * LUT_SIZE]> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut t = [[0.0f32; 4]; 2 * LUT_SIZE];
        for i in 0..LUT_SIZE {
            let v = colorous::VIRIDIS.eval_rational(i, LUT_SIZE);
            t[i] = rgba([v.r, v.g, v.b].map(|c| c as f32 / 255.0));
            let x = i as f64 / (LUT_SIZE - 1) as f64;
            t[LUT_SIZE + i] = rgba(cool_warm(x).map(|c| c as f32));
        }
        t
    })
}

fn rgba(c: [f32; 3]) -> [f32; 4] {
    [c[0], c[1], c[2], 1.0]
}

/// The colour at `t` of table 0 (viridis) or 1 (cool-warm), as the shaders read it.
pub fn sample(table: usize, t: f32) -> [f32; 3] {
    let lut = &tables()[table * LUT_SIZE..(table + 1) * LUT_SIZE];
    let x = t.clamp(0.0, 1.0) * (LUT_SIZE - 1) as f32;
    let i = (x.floor() as usize).min(LUT_SIZE - 1);
    let j = (i + 1).min(LUT_SIZE - 1);
    let f = x - i as f32;
    [0, 1, 2].map(|k| lut[i][k] + (lut[j][k] - lut[i][k]) * f)
}

/// The colormap views use (viridis, or the diverging one), on the CPU, as 8-bit RGB.
pub fn colormap_u8(t: f32, diverging: bool) -> [u8; 3] {
    sample(diverging as usize, t).map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Viridis at `t` as 8-bit RGB.
pub fn viridis_u8(t: f32) -> [u8; 3] {
    colormap_u8(t, false)
}

/// The diverging (cool-warm) colormap at `t` as 8-bit RGB.
pub fn diverging_u8(t: f32) -> [u8; 3] {
    colormap_u8(t, true)
}

// ---- Moreland's cool-warm: sRGB <-> CIELAB (D65) <-> Msh ----

const COOL: [f64; 3] = [0.230, 0.299, 0.754];
const WARM: [f64; 3] = [0.706, 0.016, 0.150];
const WHITE: [f64; 3] = [0.95047, 1.0, 1.08883];

fn to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn to_gamma(c: f64) -> f64 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

fn msh_of(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(to_linear);
    let xyz = [
        0.4124 * r + 0.3576 * g + 0.1805 * b,
        0.2126 * r + 0.7152 * g + 0.0722 * b,
        0.0193 * r + 0.1192 * g + 0.9505 * b,
    ];
    let f = |t: f64| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let [fx, fy, fz] = [0, 1, 2].map(|k| f(xyz[k] / WHITE[k]));
    let (l, a, bb) = (116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz));
    let m = (l * l + a * a + bb * bb).sqrt();
    let s = if m > 1e-3 { (l / m).acos() } else { 0.0 };
    let h = if s > 1e-3 { bb.atan2(a) } else { 0.0 };
    [m, s, h]
}

fn rgb_of(msh: [f64; 3]) -> [f64; 3] {
    let [m, s, h] = msh;
    let (l, a, bb) = (m * s.cos(), m * s.sin() * h.cos(), m * s.sin() * h.sin());
    let fy = (l + 16.0) / 116.0;
    let fx = a / 500.0 + fy;
    let fz = fy - bb / 200.0;
    let inv = |f: f64| {
        if f * f * f > 0.008856 {
            f * f * f
        } else {
            (f - 16.0 / 116.0) / 7.787
        }
    };
    let [x, y, z] = [0, 1, 2].map(|k| inv([fx, fy, fz][k]) * WHITE[k]);
    [
        3.2406 * x - 1.5372 * y - 0.4986 * z,
        -0.9689 * x + 1.8758 * y + 0.0415 * z,
        0.0557 * x - 0.2040 * y + 1.0570 * z,
    ]
    .map(|c| to_gamma(c.max(0.0)).clamp(0.0, 1.0))
}

/// The hue that an unsaturated colour of magnitude `m` takes next to the saturated `sat`,
/// so the interpolation does not bend through another hue (Moreland, section 4.3).
fn adjust_hue(sat: [f64; 3], m: f64) -> f64 {
    let [ms, s, h] = sat;
    if ms >= m {
        return h;
    }
    let spin = s * (m * m - ms * ms).sqrt() / (ms * s.sin());
    if h > -PI / 3.0 {
        h + spin
    } else {
        h - spin
    }
}

/// Moreland's cool-warm map at `x` in [0, 1]: through white (Msh magnitude 88) at 0.5.
fn cool_warm(x: f64) -> [f64; 3] {
    let (mut a, mut b) = (msh_of(COOL), msh_of(WARM));
    let mut t = x;
    // both ends saturated and far apart in hue: through an unsaturated white in the middle
    let mid = a[0].max(b[0]).max(88.0);
    if t < 0.5 {
        b = [mid, 0.0, 0.0];
        t *= 2.0;
    } else {
        a = [mid, 0.0, 0.0];
        t = 2.0 * t - 1.0;
    }
    if a[1] < 0.05 && b[1] > 0.05 {
        a[2] = adjust_hue(b, a[0]);
    } else if b[1] < 0.05 && a[1] > 0.05 {
        b[2] = adjust_hue(a, b[0]);
    }
    rgb_of([0, 1, 2].map(|k| (1.0 - t) * a[k] + t * b[k]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_is_matplotlibs_table() {
        // matplotlib's _viridis_data: first, middle (index 128) and last entries
        assert_eq!(viridis_u8(0.0), [0x44, 0x01, 0x54]);
        // every entry comes back exactly where the sampling puts it
        for i in 0..LUT_SIZE {
            let c = colorous::VIRIDIS.eval_rational(i, LUT_SIZE);
            assert_eq!(viridis_u8(i as f32 / 255.0), [c.r, c.g, c.b], "entry {i}");
        }
        assert_eq!(viridis_u8(1.0), [0xfd, 0xe7, 0x25]);
        // between two entries, linear
        let (a, b) = (sample(0, 10.0 / 255.0), sample(0, 11.0 / 255.0));
        let m = sample(0, 10.5 / 255.0);
        for k in 0..3 {
            assert!((m[k] - 0.5 * (a[k] + b[k])).abs() < 1e-6);
        }
    }

    #[test]
    fn cool_warm_is_morelands() {
        // his endpoints, and the grey of magnitude 88 at the middle (221 of 255)
        assert_eq!(diverging_u8(0.0), [59, 76, 192]);
        assert_eq!(diverging_u8(1.0), [180, 4, 38]);
        assert_eq!(diverging_u8(0.5), [221, 221, 221]);
        // the round trip through Msh is exact
        for c in [COOL, WARM, [0.5, 0.5, 0.5]] {
            let back = rgb_of(msh_of(c));
            for k in 0..3 {
                assert!((back[k] - c[k]).abs() < 1e-3, "{c:?} -> {back:?}");
            }
        }
        // lightness rises to the middle and falls after it, and the hue stays on its side
        let l = |x: f64| msh_of(cool_warm(x))[0] * msh_of(cool_warm(x))[1].cos();
        for i in 0..16 {
            let (x0, x1) = (i as f64 / 32.0, (i + 1) as f64 / 32.0);
            assert!(l(x1) > l(x0), "lightness at {x0}");
            assert!(l(1.0 - x1) > l(1.0 - x0), "lightness at {}", 1.0 - x0);
            let (c, w) = (cool_warm(x0), cool_warm(1.0 - x0));
            assert!(
                c[2] > c[0] && w[0] > w[2],
                "blue below the middle, red above"
            );
        }
    }
}

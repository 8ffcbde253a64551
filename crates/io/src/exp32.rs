//! `exp(x) as f32` for an f64 `x`, bit for bit what `(x.exp() as f32)` gives, without a call
//! into libm for most values: the exports' channel values on a log scale are stored as f32,
//! and libm's `exp` was about a quarter of the samples of an `.mlat` export's gather.
//!
//! The fast path works `exp(x)` out in f64 to a relative error under 2^-43 (a table of
//! 2^(j/64) and a degree-4 polynomial on |r| <= ln 2 / 128), then rounds it to f32. Rounding
//! to nearest only jumps at the midpoints between two f32 values, so where the f64 result
//! lies further than the two functions' errors together from every midpoint, it and libm's
//! `exp` round to the same f32. Where it lies closer (about one value in 16 000), and outside
//! |x| <= 80 (where f32 overflows, underflows or goes subnormal), libm's `exp` decides.

use std::sync::OnceLock;

/// 2^(j/64), j = 0..64.
fn table() -> &'static [f64; 64] {
    static T: OnceLock<[f64; 64]> = OnceLock::new();
    T.get_or_init(|| std::array::from_fn(|j| (j as f64 / 64.0).exp2()))
}

/// `(x.exp() as f32)`, bit for bit.
#[inline]
pub(crate) fn exp_f32(x: f64) -> f32 {
    match exp_fast(x) {
        Some(y) if clear_of_midpoint(y) => y as f32,
        _ => x.exp() as f32,
    }
}

/// exp(x) to a relative error under 2^-43, for |x| <= 80 (None elsewhere, NaN included).
#[inline(always)]
fn exp_fast(x: f64) -> Option<f64> {
    // (the comparison is false for NaN)
    if !(x.abs() <= 80.0) {
        return None;
    }
    const N_OVER_LN2: f64 = 64.0 / std::f64::consts::LN_2;
    // ln 2 / 64 in two parts: the first has its low 20 bits zero, so k * HI is exact for
    // |k| < 2^20 (here |k| <= 7387)
    const HI: f64 = f64::from_bits((std::f64::consts::LN_2 / 64.0).to_bits() & !0xF_FFFF);
    const LO: f64 = std::f64::consts::LN_2 / 64.0 - HI;
    // round to nearest by the 1.5 * 2^52 trick (f64::round is a call into libm on x86-64's
    // baseline)
    const SHIFT: f64 = 6755399441055744.0;
    let k = (x * N_OVER_LN2 + SHIFT) - SHIFT;
    let r = (x - k * HI) - k * LO;
    let k = k as i64;
    // exp(r) - 1 on |r| <= ln 2 / 128 + a little: Taylor to r^4, remainder under 2^-44.5
    let p = r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0))));
    let t = table()[(k & 63) as usize];
    let scale = f64::from_bits(((1023 + (k >> 6)) as u64) << 52);
    Some((t + t * p) * scale)
}

/// Whether `y` (a normal f64 of an f32's range) is more than the fast path's and libm's
/// errors together away from every midpoint between two neighbouring f32 values: its 29
/// bits below an f32's precision are not within 2^14 of half of them. 2^14 of y's ulps are
/// 2^-38 relative, against errors under 2^-43 + 2^-52.
#[inline(always)]
fn clear_of_midpoint(y: f64) -> bool {
    const LOW: u64 = (1 << 29) - 1;
    let t = y.to_bits() & LOW;
    t.abs_diff(1 << 28) > 1 << 14
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random(n: usize, seed: u64, lo: f64, hi: f64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
            })
            .collect()
    }

    /// The fast path's relative error is under 2^-43 (the bound the midpoint test counts
    /// on), over the whole range it takes and its ends.
    #[test]
    fn the_fast_path_is_within_its_error_bound() {
        let mut xs = random(2_000_000, 7, -80.0, 80.0);
        xs.extend(random(1_000_000, 8, -1.0, 1.0));
        xs.extend([
            0.0,
            -0.0,
            80.0,
            -80.0,
            1e-300,
            -1e-300,
            0.5 * std::f64::consts::LN_2,
        ]);
        let mut worst: f64 = 0.0;
        for x in xs {
            let want = x.exp();
            let got = exp_fast(x).unwrap();
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < (2.0f64).powi(-43), "relative error {worst:e}");
        for x in [
            80.001,
            -80.001,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            700.0,
        ] {
            assert_eq!(exp_fast(x), None, "{x}");
        }
    }

    /// The f32 is libm's, bit for bit: over random arguments across the range the channels
    /// use and beyond, near every f32 midpoint found by construction (x = ln of a midpoint
    /// and its f64 neighbours), and at the edges (overflow, underflow, subnormals, NaN).
    #[test]
    fn rounds_as_libm_does() {
        let same = |x: f64| {
            let (got, want) = (exp_f32(x), x.exp() as f32);
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "exp({x:e}): {got:e} against {want:e}"
            );
        };
        for x in random(3_000_000, 1, -20.0, 20.0) {
            same(x);
        }
        for x in random(500_000, 2, -110.0, 110.0) {
            same(x);
        }
        // midpoints of f32 neighbours, over several binades
        for m in random(200_000, 3, 1e-6, 1e6) {
            let f = m as f32;
            let mid = (f as f64 + f32::from_bits(f.to_bits() + 1) as f64) / 2.0;
            let x = mid.ln();
            let mut y = x;
            for _ in 0..4 {
                same(y);
                y = f64::from_bits(y.to_bits() + 1);
            }
            let mut y = x;
            for _ in 0..4 {
                same(y);
                y = f64::from_bits(y.to_bits() - 1);
            }
        }
        for x in [
            0.0,
            -0.0,
            80.0,
            -80.0,
            88.72,
            88.73,
            -87.3,
            -103.0,
            -104.0,
            -746.0,
            710.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            same(x);
        }
    }
}

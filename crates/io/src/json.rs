//! The JSON export: the layout of SPEC's checking tools (`format: marrow-lattice`).

use std::io::Write;
use std::path::Path;

use crate::atomic::write_atomic;
use crate::chunks::{Fill, Segment};
use crate::error::Result;
use crate::sites::{ChannelArrays, Quantity, SiteArrays, Sites};

/// Appends a comma before every item but the array's first.
#[inline]
fn comma(i: usize, b: &mut Vec<u8>) {
    if i > 0 {
        b.push(b',');
    }
}

/// The items of a JSON array (without its brackets) whose values are taken a chunk at a
/// time: `take(a, end, out)` appends items `a..end`'s values, `per` of them an item, and
/// `item` prints one item's, a comma before each but the array's first. Each chunk has its
/// own [`Recent`]. (One call a chunk, compiled for the lattice, where a dynamic call a site
/// and value was a tenth of the time.)
fn taken<'a, T: Send + 'a>(
    per: usize,
    take: impl Fn(usize, usize, &mut Vec<T>) + Sync + 'a,
    item: impl Fn(&[T], &mut Vec<u8>, &mut Recent) + Sync + 'a,
) -> Fill<'a> {
    Box::new(move |a, end, b| {
        let mut recent = Recent::new();
        let mut values = Vec::with_capacity((end - a) * per);
        take(a, end, &mut values);
        for (i, x) in (a..end).zip(values.chunks_exact(per)) {
            comma(i, b);
            item(x, b, &mut recent);
        }
    })
}

/// Quantity `q` of every site as JSON array items, from its `size` bytes a site as
/// [`Sites::put`] lays them.
fn put_items<'a>(
    s: &'a dyn Sites,
    q: Quantity,
    size: usize,
    item: impl Fn(&[u8], &mut Vec<u8>, &mut Recent) + Sync + 'a,
) -> Fill<'a> {
    taken(size, move |a, end, out| s.put(q, a, end, out), item)
}

/// Channel c's final (`last`) or propagated values as JSON array items
/// ([`Sites::channel_values`]).
fn channel_items(s: &dyn Sites, c: usize, last: bool) -> Fill<'_> {
    let take = move |a, end, out: &mut Vec<f64>| s.channel_values(c, last, a, end, out);
    taken(1, take, |v, b, recent| recent.float(v[0], b))
}

/// The `u32` of four little-endian bytes (an `f32`'s bits, for the floats).
fn u32_at(x: &[u8]) -> u32 {
    u32::from_le_bytes(x[..4].try_into().expect("four bytes"))
}

/// The texts of numbers printed lately, by their bits (a direct-mapped table): a field that
/// takes few values (the depth weight, one per surface distance; most normals' components;
/// a channel painted flat) is printed once a chunk and copied after. Where few numbers come
/// back (a channel painted with detail), the table is left aside for the rest of the chunk.
struct Recent {
    slots: Vec<(u64, u8, [u8; Recent::LONGEST])>,
    /// Numbers looked up, and found.
    asked: u32,
    found: u32,
}

impl Recent {
    /// Texts longer than this are not kept (17 digits, a sign, a point and up to 5 zeros
    /// after it fit).
    const LONGEST: usize = 30;
    const SLOTS: usize = 256;
    /// After this many numbers, a table that found fewer than a quarter of them is no
    /// longer used (keeping a text costs a copy of its own length).
    const TRIAL: u32 = 1024;

    fn new() -> Recent {
        // length 0 marks an empty slot (no number prints as nothing)
        Recent {
            slots: vec![(0, 0, [0; Self::LONGEST]); Self::SLOTS],
            asked: 0,
            found: 0,
        }
    }

    /// Appends x as [`float`] prints it.
    #[inline]
    fn float(&mut self, x: f64, b: &mut Vec<u8>) {
        self.print(x.to_bits(), b, |b| float(x, b))
    }

    /// Appends x as [`float32`] prints it (a table holds either kind, never both).
    #[inline]
    fn float32(&mut self, x: f32, b: &mut Vec<u8>) {
        self.print(x.to_bits() as u64, b, |b| float32(x, b))
    }

    #[inline]
    fn print(&mut self, bits: u64, b: &mut Vec<u8>, print: impl FnOnce(&mut Vec<u8>)) {
        if self.asked >= Self::TRIAL && self.found < Self::TRIAL / 4 {
            return print(b);
        }
        self.asked += 1;
        let at = (bits.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as usize;
        let (key, len, text) = &mut self.slots[at];
        if *len > 0 && *key == bits {
            self.found += 1;
            // the whole slot, then cut to the text: a copy of fixed size (inlined), where one
            // of the text's own length was a call to memmove for a few bytes
            let at = b.len();
            b.extend_from_slice(text);
            b.truncate(at + *len as usize);
            return;
        }
        let start = b.len();
        print(b);
        let t = &b[start..];
        if t.len() <= Self::LONGEST {
            *key = bits;
            *len = t.len() as u8;
            text[..t.len()].copy_from_slice(t);
        }
    }
}

/// A number as Rust's `Display` prints it (the shortest digits that read back the same, never
/// an exponent), `null` where it is not finite: the digits from zmij (several times faster
/// than `Display`; they read back to the same number, and differ from `Display`'s only in
/// the last of 17 digits, where two texts both read back), laid out as `Display` lays them;
/// whole numbers (many normals' components, the depth weight's ends) by `itoa`.
fn float(x: f64, b: &mut Vec<u8>) {
    shortest(x, 1e15, b)
}

/// A 32-bit number as `Display` prints an `f32`: the shortest digits that read back to the
/// same `f32` (the stored value exactly, in about half the characters of its widening to
/// `f64`), `null` where it is not finite.
fn float32(x: f32, b: &mut Vec<u8>) {
    shortest(x, 16_777_216.0, b)
}

/// [`float`] and [`float32`]: `whole_below` is where whole numbers stop being printed by
/// [`whole`].
#[inline]
fn shortest<F: zmij::Float + Into<f64> + Copy>(x: F, whole_below: f64, b: &mut Vec<u8>) {
    let wide: f64 = x.into();
    if !wide.is_finite() {
        b.extend_from_slice(b"null");
    } else if !whole(wide, whole_below, b) {
        display_like(zmij::Buffer::new().format_finite(x), b);
    }
}

/// Appends x as `Display` prints it where it is a whole number below `below` in size (`-0`
/// for minus zero), and says whether it was. Below 1e15 for an `f64` and 2^24 for an `f32`,
/// every digit of a whole number is needed to read it back, so its shortest digits are the
/// number itself.
#[inline]
fn whole(x: f64, below: f64, b: &mut Vec<u8>) -> bool {
    // (the cast, not `trunc`: that is a call into libm without SSE 4.1)
    if x.abs() >= below || (x as i64) as f64 != x {
        return false;
    }
    if x.is_sign_negative() {
        b.push(b'-');
    }
    b.extend_from_slice(itoa::Buffer::new().format(x.abs() as u64).as_bytes());
    true
}

/// Rewrites a number printed as `[-]digits[.digits][e[-]exp]` the way `Display` prints it:
/// no exponent, no trailing `.0`.
fn display_like(t: &str, b: &mut Vec<u8>) {
    let t = t.as_bytes();
    // most numbers are laid out alike already: no exponent (at most "e-324", so within the
    // last five characters), no `.0` to drop (the shortest digits have no other trailing
    // zero after the point)
    if !t.ends_with(b".0") && !t[t.len().saturating_sub(5)..].contains(&b'e') {
        b.extend_from_slice(t);
        return;
    }
    let (neg, t) = match t.first() {
        Some(b'-') => (true, &t[1..]),
        _ => (false, t),
    };
    // all the digits (at most 17 significant, with a leading "0" of "0.x"), and where the
    // point goes among them
    let mut digits = [0u8; 40];
    let (mut n, mut point, mut seen_point) = (0usize, 0i32, false);
    let mut k = 0;
    while k < t.len() {
        match t[k] {
            b'.' => seen_point = true,
            b'e' | b'E' => break,
            c => {
                if n < digits.len() {
                    digits[n] = c;
                    n += 1;
                }
                if !seen_point {
                    point += 1;
                }
            }
        }
        k += 1;
    }
    if k < t.len() {
        let e = std::str::from_utf8(&t[k + 1..])
            .ok()
            .and_then(|e| e.parse::<i32>().ok())
            .unwrap_or(0);
        point += e;
    }
    let lead = digits[..n].iter().take_while(|&&c| c == b'0').count();
    let mut digits = &digits[lead..n];
    point -= lead as i32;
    while let [rest @ .., b'0'] = digits {
        digits = rest;
    }
    if neg {
        b.push(b'-');
    }
    if digits.is_empty() {
        b.push(b'0');
    } else if point <= 0 {
        b.extend_from_slice(b"0.");
        b.extend(std::iter::repeat_n(b'0', (-point) as usize));
        b.extend_from_slice(digits);
    } else if point as usize >= digits.len() {
        b.extend_from_slice(digits);
        b.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    } else {
        b.extend_from_slice(&digits[..point as usize]);
        b.push(b'.');
        b.extend_from_slice(&digits[point as usize..]);
    }
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialize")
}

/// Writes the JSON export (the layout in README.md and the checking tools' README).
pub fn write_json(path: &Path, s: &dyn Sites) -> Result<()> {
    write_atomic(path, |w| json_body(w, s))
}

fn json_body(w: &mut (dyn Write + Send), s: &dyn Sites) -> std::io::Result<()> {
    let g = s.grid();
    let m = s.count();
    // every array in one run of chunks (`write_segments`), the text between two arrays at
    // the head of the second, so that no array's tail is written with the other cores idle
    let mut before = Vec::new();
    write!(
        before,
        "{{\"format\":\"marrow-lattice\",\"version\":1,\"grid\":{{\"origin\":[{},{},{}],\"cell_size\":{},\"dims\":[{},{},{}]}},",
        g.origin[0], g.origin[1], g.origin[2], g.cell_size, g.dims[0], g.dims[1], g.dims[2]
    )?;
    write!(
        before,
        "\"params\":{{\"resolution\":{},\"d_max\":{},\"tau\":{},\"normals\":{}}},",
        s.resolution(),
        s.d_max(),
        s.tau(),
        json_str(s.normals())
    )?;
    write!(before, "\"sites\":{{\"count\":{m},\"index\":[")?;
    let mut arrays: Vec<(Vec<u8>, Fill)> = Vec::new();
    let mut push = |before: &mut Vec<u8>, fill| arrays.push((std::mem::take(before), fill));
    let int = |x: &[u8], b: &mut Vec<u8>, _: &mut Recent| {
        b.extend_from_slice(itoa::Buffer::new().format(u32_at(x)).as_bytes())
    };
    push(&mut before, put_items(s, Quantity::Index, 4, int));
    before.extend_from_slice(b"],\"distance\":[");
    push(&mut before, put_items(s, Quantity::Distance, 4, int));
    before.extend_from_slice(b"],\"normal\":[");
    // a site's three components as one item
    let normal = |x: &[u8], b: &mut Vec<u8>, recent: &mut Recent| {
        recent.float32(f32::from_bits(u32_at(x)), b);
        b.push(b',');
        recent.float32(f32::from_bits(u32_at(&x[4..])), b);
        b.push(b',');
        recent.float32(f32::from_bits(u32_at(&x[8..])), b);
    };
    push(&mut before, put_items(s, Quantity::Normal, 12, normal));
    before.extend_from_slice(b"],\"depth_weight\":[");
    // at full precision (what `put` gives is the binary formats' f32)
    let weights = move |a, end, out: &mut Vec<f64>| s.depth_weights(a, end, out);
    push(
        &mut before,
        taken(1, weights, |v, b, recent| recent.float(v[0], b)),
    );
    before.extend_from_slice(b"],\"influence\":[");
    let influence = |x: &[u8], b: &mut Vec<u8>, recent: &mut Recent| {
        recent.float32(f32::from_bits(u32_at(x)), b)
    };
    push(&mut before, put_items(s, Quantity::Influence, 4, influence));
    before.extend_from_slice(b"]},\"channels\":[");
    for c in 0..s.channel_count() {
        if c > 0 {
            before.push(b',');
        }
        let d = s.channel(c);
        let map = s.map(c).map_or("null".to_string(), json_str);
        write!(
            before,
            "{{\"name\":{},\"unit\":{},\"default\":{},\"range\":[{},{}],\"scale\":\"{}\",\"map\":{},\"propagated\":[",
            json_str(&d.name),
            json_str(&d.unit),
            d.default,
            d.min,
            d.max,
            d.scale.name(),
            map
        )?;
        push(&mut before, channel_items(s, c, false));
        before.extend_from_slice(b"],\"values\":[");
        push(&mut before, channel_items(s, c, true));
        before.extend_from_slice(b"]}");
    }
    let segments: Vec<Segment> = arrays
        .iter()
        .map(|(before, fill)| Segment {
            before,
            count: m,
            fill,
        })
        .collect();
    crate::chunks::write_segments(w, &segments)?;
    // what follows the last array (the end of the last channel, or the empty channel list's
    // head), then the channel list's end and the document's
    w.write_all(&before)?;
    w.write_all(b"]}")
}

/// Reads a JSON export back.
pub fn read_json(path: &Path) -> Result<SiteArrays> {
    let text = crate::error::read_file(path)?;
    let bad = |m: &str| crate::error::malformed(path, m);
    let j: serde_json::Value = serde_json::from_slice(&text).map_err(|e| bad(&e.to_string()))?;
    if j["format"] != "marrow-lattice" {
        return Err(bad("not a marrow-lattice export"));
    }
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
            .unwrap_or_default()
    };
    let st = &j["sites"];
    let normal = nums(&st["normal"]);
    let mut channels = Vec::new();
    for c in j["channels"].as_array().cloned().unwrap_or_default() {
        channels.push(ChannelArrays {
            channel: crate::header::parse_channel(&c).ok_or_else(|| bad("bad channel"))?,
            map: c["map"].as_str().map(str::to_string),
            propagated: nums(&c["propagated"]),
            values: nums(&c["values"]),
        });
    }
    Ok(SiteArrays {
        grid: crate::header::parse_grid(&j).ok_or_else(|| bad("bad grid"))?,
        resolution: j["params"]["resolution"].as_u64().unwrap_or(0) as u32,
        d_max: j["params"]["d_max"].as_u64().unwrap_or(0) as u32,
        tau: j["params"]["tau"].as_f64().unwrap_or(0.0),
        normals: j["params"]["normals"].as_str().unwrap_or("").to_string(),
        index: nums(&st["index"]).iter().map(|&x| x as u32).collect(),
        distance: nums(&st["distance"]).iter().map(|&x| x as u32).collect(),
        normal: normal
            .chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect(),
        depth_weight: nums(&st["depth_weight"]),
        influence: nums(&st["influence"]).iter().map(|&x| x as f32).collect(),
        channels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each finite value of `values`, printed by `print`, reads back to the same bits, has
    /// `Display`'s length and layout (no exponent, no trailing `.0`), and is `Display`'s
    /// text for at least 99% of them (the digits differ only where two shortest texts both
    /// read back, and `Display` takes the nearer).
    fn assert_prints_as_display<T>(values: Vec<T>, print: fn(T, &mut Vec<u8>))
    where
        T: Copy + std::fmt::Display + std::str::FromStr + Into<f64>,
        <T as std::str::FromStr>::Err: std::fmt::Debug,
    {
        let finite: Vec<T> = values
            .into_iter()
            .filter(|&v| v.into().is_finite())
            .collect();
        let bits = |v: T| {
            let w: f64 = v.into();
            // the widening is exact, so equal bits of it are equal bits of v
            w.to_bits()
        };
        let mut same = 0;
        for &v in &finite {
            let mut b = Vec::new();
            print(v, &mut b);
            let t = String::from_utf8(b).unwrap();
            assert_eq!(bits(t.parse::<T>().unwrap()), bits(v), "{t}");
            let d = format!("{v}");
            assert_eq!(t.len(), d.len(), "{t} against {d}");
            assert!(!t.contains('e') && !t.ends_with(".0"), "{t}");
            same += (t == d) as usize;
        }
        assert!(
            same * 100 >= finite.len() * 99,
            "{same} of {}",
            finite.len()
        );
    }

    /// The export's numbers read back exactly and look as `Display` prints them, for
    /// hand-picked values and two million random bit patterns (every exponent, subnormals
    /// included, and f32 values widened to f64).
    #[test]
    fn numbers_print_as_display_prints_them() {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut values: Vec<f64> = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1e16,
            1e-7,
            123.456,
            1e300,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            0.30000000000000004,
            1000.0,
            2.5e-5,
            // whole numbers either side of where `whole` stops
            -7.0,
            123456789012345.0,
            999999999999999.0,
            1e15,
            4503599627370496.0,
        ];
        for _ in 0..1_000_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            values.push(f64::from_bits(x));
            values.push(f32::from_bits(x as u32) as f64);
        }
        assert_prints_as_display(values, float);
    }

    /// The 32-bit numbers read back to the same `f32` and look as `Display` prints an `f32`,
    /// over a million random bit patterns and hand-picked values.
    #[test]
    fn f32_numbers_print_as_display_prints_them() {
        let mut x: u32 = 0x9E37_79B9;
        let mut values: Vec<f32> = vec![
            0.0,
            -0.0,
            1.0,
            -5.0,
            0.1,
            0.70710677,
            1e-45,
            f32::MAX,
            1e10,
            16777215.0,
            16777216.0,
            3.4e14,
        ];
        for _ in 0..1_000_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            values.push(f32::from_bits(x));
        }
        assert_prints_as_display(values, float32);
        let mut b = Vec::new();
        float32(f32::NAN, &mut b);
        assert_eq!(b, b"null");
    }

    /// What [`Recent`] copies is what [`float`] prints, for values that repeat (kept and
    /// copied), that collide in the table, and that are too long to keep (1e300, 5e-324),
    /// NaN (null) included.
    #[test]
    fn recent_numbers_are_copied_exactly() {
        let mut values = vec![5e-324, 1e300, f64::NAN, 0.0, -0.0];
        for k in 0..2000u32 {
            values.push(1.0 - (k % 57) as f64 / 56.0);
            values.push(f64::from_bits(0x3FF0_0000_0000_0000 + (k as u64) * 7919));
        }
        let mut recent = Recent::new();
        for round in 0..2 {
            for &v in &values {
                let (mut plain, mut copied) = (Vec::new(), Vec::new());
                float(v, &mut plain);
                recent.float(v, &mut copied);
                assert_eq!(plain, copied, "{v} in round {round}");
            }
        }
    }

    /// Arrays of more than one chunk read back as written, with no channel, one or two (the
    /// text between two arrays, and after the last, in its place) and with no sites; every
    /// document is valid JSON.
    #[test]
    fn an_export_reads_back_with_any_number_of_channels() {
        use marrow_lattice::{Channel, Grid, Scale};
        let dir = std::env::temp_dir().join(format!("marrow-json-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.json");
        // NaN (undefined, written null) compares unequal to itself: compare bits, any NaN alike
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
        };
        for (m, channel_count) in [(40_000usize, 0usize), (40_000, 1), (40_000, 2), (0, 2)] {
            let e = 0..m as u32;
            let channels: Vec<ChannelArrays> = (0..channel_count)
                .map(|c| ChannelArrays {
                    channel: Channel::new(format!("c{c}"), "kPa", 10.0, 1.0, 1000.0, Scale::Log)
                        .unwrap(),
                    map: (c == 0).then(|| "paint.png".to_string()),
                    propagated: e
                        .clone()
                        .map(|e| if e % 5 == 0 { f64::NAN } else { e as f64 / 7.0 })
                        .collect(),
                    values: e.clone().map(|e| 1.0 + e as f64 / 3.0 + c as f64).collect(),
                })
                .collect();
            let s = SiteArrays {
                grid: Grid {
                    origin: [0.5, -1.0, 2.0],
                    cell_size: 0.25,
                    dims: [100, 100, 10],
                },
                resolution: 100,
                d_max: 9,
                tau: 0.5,
                normals: "lattice".into(),
                index: e.clone().map(|e| 2 * e).collect(),
                distance: e.clone().map(|e| 1 + e % 9).collect(),
                normal: e
                    .clone()
                    .map(|e| [e as f32 / 3e4, -1.0, (e % 3) as f32 * 0.1])
                    .collect(),
                depth_weight: e.clone().map(|e| 1.0 / (1 + e % 9) as f64).collect(),
                influence: e.clone().map(|e| (e % 11) as f32 / 11.0).collect(),
                channels,
            };
            write_json(&path, &s).unwrap();
            let text = std::fs::read(&path).unwrap();
            let doc: serde_json::Value = serde_json::from_slice(&text).unwrap();
            assert_eq!(doc["channels"].as_array().unwrap().len(), channel_count);
            let back = read_json(&path).unwrap();
            let what = format!("{m} sites, {channel_count} channels");
            assert_eq!(
                (
                    back.grid,
                    back.resolution,
                    back.d_max,
                    back.tau,
                    &back.normals
                ),
                (s.grid, s.resolution, s.d_max, s.tau, &s.normals),
                "{what}"
            );
            assert!(
                back.index == s.index && back.distance == s.distance,
                "{what}"
            );
            assert!(
                back.normal == s.normal && back.influence == s.influence,
                "{what}"
            );
            assert!(same(&back.depth_weight, &s.depth_weight), "{what}");
            assert_eq!(back.channels.len(), channel_count, "{what}");
            for (b, c) in back.channels.iter().zip(&s.channels) {
                assert_eq!((&b.channel, &b.map), (&c.channel, &c.map), "{what}");
                assert!(same(&b.propagated, &c.propagated), "{what}");
                assert!(same(&b.values, &c.values), "{what}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

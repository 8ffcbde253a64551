//! The JSON export: the layout of SPEC's checking tools (`format: marrow-lattice`).

use std::io::Write;
use std::path::Path;

use crate::atomic::write_atomic;
use crate::error::Result;
use crate::sites::{ChannelArrays, SiteArrays, Sites};

/// A JSON array of `count` items, `item(i, out)` appending item i's text: formatted chunk by
/// chunk in parallel and written in order (as the binary format's fields).
fn array(
    w: &mut (dyn Write + Send),
    count: usize,
    item: impl Fn(usize, &mut Vec<u8>) + Sync,
) -> std::io::Result<()> {
    w.write_all(b"[")?;
    crate::sites::write_field(w, count, &|a, end, b| {
        for i in a..end {
            if i > 0 {
                b.push(b',');
            }
            item(i, b);
        }
    })?;
    w.write_all(b"]")
}

/// A number as Rust's `Display` prints it (the shortest digits that read back the same, never
/// an exponent), `null` where it is not finite: the digits from zmij (several times faster
/// than `Display`; they read back to the same number, and differ from `Display`'s only in
/// the last of 17 digits, where two texts both read back), laid out as `Display` lays them.
fn float(x: f64, b: &mut Vec<u8>) {
    if !x.is_finite() {
        b.extend_from_slice(b"null");
        return;
    }
    let mut buf = zmij::Buffer::new();
    display_like(buf.format_finite(x), b);
}

/// Rewrites a number printed as `[-]digits[.digits][e[-]exp]` the way `Display` prints it:
/// no exponent, no trailing `.0`.
fn display_like(t: &str, b: &mut Vec<u8>) {
    let t = t.as_bytes();
    // most numbers are laid out alike already: no exponent, no `.0` to drop (the shortest
    // digits have no other trailing zero after the point)
    if !t.ends_with(b".0") && !t.iter().any(|&c| c == b'e' || c == b'E') {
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

/// The arrays' helpers take their items as generic closures, so that a chunk's loop calls
/// them inline (a number costs tens of nanoseconds: a dynamic call or two per number
/// showed).
fn floats(
    w: &mut (dyn Write + Send),
    count: usize,
    f: impl Fn(usize) -> f64 + Sync,
) -> std::io::Result<()> {
    array(w, count, |i, b| float(f(i), b))
}

/// Integers, as `Display` prints them (by `itoa`, without the formatting machinery).
fn ints(
    w: &mut (dyn Write + Send),
    count: usize,
    f: impl Fn(usize) -> u64 + Sync,
) -> std::io::Result<()> {
    array(w, count, |i, b| {
        b.extend_from_slice(itoa::Buffer::new().format(f(i)).as_bytes())
    })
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
    write!(
        w,
        "{{\"format\":\"marrow-lattice\",\"version\":1,\"grid\":{{\"origin\":[{},{},{}],\"cell_size\":{},\"dims\":[{},{},{}]}},",
        g.origin[0], g.origin[1], g.origin[2], g.cell_size, g.dims[0], g.dims[1], g.dims[2]
    )?;
    write!(
        w,
        "\"params\":{{\"resolution\":{},\"d_max\":{},\"tau\":{},\"normals\":{}}},",
        s.resolution(),
        s.d_max(),
        s.tau(),
        json_str(s.normals())
    )?;
    write!(w, "\"sites\":{{\"count\":{m},\"index\":")?;
    ints(w, m, |e| s.index(e) as u64)?;
    w.write_all(b",\"distance\":")?;
    ints(w, m, |e| s.distance(e) as u64)?;
    w.write_all(b",\"normal\":")?;
    // a site's three components as one item (one call for the normal, not three)
    array(w, m, |e, b| {
        let [x, y, z] = s.normal(e);
        float(x as f64, b);
        b.push(b',');
        float(y as f64, b);
        b.push(b',');
        float(z as f64, b);
    })?;
    w.write_all(b",\"depth_weight\":")?;
    floats(w, m, |e| s.depth_weight(e))?;
    w.write_all(b",\"influence\":")?;
    floats(w, m, |e| s.influence(e) as f64)?;
    w.write_all(b"},\"channels\":[")?;
    for c in 0..s.channel_count() {
        if c > 0 {
            w.write_all(b",")?;
        }
        let d = s.channel(c);
        let map = s.map(c).map_or("null".to_string(), json_str);
        write!(
            w,
            "{{\"name\":{},\"unit\":{},\"default\":{},\"range\":[{},{}],\"scale\":\"{}\",\"map\":{},\"propagated\":",
            json_str(&d.name),
            json_str(&d.unit),
            d.default,
            d.min,
            d.max,
            d.scale.name(),
            map
        )?;
        floats(w, m, |e| s.propagated(c, e))?;
        w.write_all(b",\"values\":")?;
        floats(w, m, |e| s.value(c, e))?;
        w.write_all(b"}")?;
    }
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

    /// The export's numbers read back exactly and look as `Display` prints them, for
    /// hand-picked values and two million random bit patterns (every exponent, subnormals
    /// included, and f32 values widened as the exports widen them).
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
        ];
        for _ in 0..1_000_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            values.push(f64::from_bits(x));
            values.push(f32::from_bits(x as u32) as f64);
        }
        let mut same = 0;
        let finite: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
        for &v in &finite {
            let mut b = Vec::new();
            float(v, &mut b);
            let t = String::from_utf8(b).unwrap();
            // reads back to the same number, laid out as Display lays it out
            assert_eq!(t.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{t}");
            let d = format!("{v}");
            assert_eq!(t.len(), d.len(), "{t} against {d}");
            assert!(!t.contains('e') && !t.ends_with(".0"), "{t}");
            same += (t == d) as usize;
        }
        // the digits differ only where two 17-digit texts both read back (Display takes
        // the nearer)
        assert!(
            same * 100 >= finite.len() * 99,
            "{same} of {}",
            finite.len()
        );
    }
}

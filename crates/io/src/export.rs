//! Lattice exports. JSON: the layout of SPEC's checking tools (`format: marrow-lattice`).

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use marrow_lattice::Lattice;

use crate::error::{IoError, Result};

/// What an export records besides the lattice.
#[derive(Debug, Clone, Default)]
pub struct ExportParams {
    /// Map file per channel (by channel index), recorded as given.
    pub maps: Vec<Option<String>>,
}

/// Writes `path` atomically: into a temporary file beside it, then renamed over it, so a
/// failure leaves no partial file and an existing file untouched.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let werr = |source| IoError::Write {
        path: path.to_owned(),
        source,
    };
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut b = BufWriter::with_capacity(1 << 20, f);
        write(&mut b)?;
        b.flush()?;
        b.get_ref().sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(werr(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
}

struct Floats<'a, I: Iterator<Item = f64>>(&'a mut dyn Write, I);

impl<I: Iterator<Item = f64>> Floats<'_, I> {
    fn write(self) -> std::io::Result<()> {
        let Floats(w, it) = self;
        w.write_all(b"[")?;
        for (i, x) in it.enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            if x.is_finite() {
                write!(w, "{x}")?;
            } else {
                w.write_all(b"null")?;
            }
        }
        w.write_all(b"]")
    }
}

fn floats(w: &mut dyn Write, it: impl Iterator<Item = f64>) -> std::io::Result<()> {
    Floats(w, it).write()
}

fn ints(w: &mut dyn Write, it: impl Iterator<Item = u64>) -> std::io::Result<()> {
    w.write_all(b"[")?;
    for (i, x) in it.enumerate() {
        if i > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{x}")?;
    }
    w.write_all(b"]")
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialize")
}

/// Writes the JSON export (the layout in ARCHITECTURE.md and the checking tools' README).
pub fn write_json(path: &Path, lattice: &Lattice, params: &ExportParams) -> Result<()> {
    write_atomic(path, |w| json_body(w, lattice, params))
}

fn json_body(w: &mut dyn Write, lat: &Lattice, params: &ExportParams) -> std::io::Result<()> {
    let g = &lat.geometry;
    let grid = &g.grid;
    let order = g.ranks_by_linear();
    let s = &g.settings;
    write!(
        w,
        "{{\"format\":\"marrow-lattice\",\"version\":1,\"grid\":{{\"origin\":[{},{},{}],\"cell_size\":{},\"dims\":[{},{},{}]}},",
        grid.origin[0], grid.origin[1], grid.origin[2], grid.cell_size, grid.dims[0], grid.dims[1], grid.dims[2]
    )?;
    write!(
        w,
        "\"params\":{{\"resolution\":{},\"d_max\":{},\"tau\":{},\"normals\":\"{}\"}},",
        s.resolution,
        lat.d_max(),
        s.tau,
        s.normals.name()
    )?;
    write!(w, "\"sites\":{{\"count\":{},\"index\":", order.len())?;
    ints(w, order.iter().map(|&r| g.linear(r as usize) as u64))?;
    w.write_all(b",\"distance\":")?;
    ints(w, order.iter().map(|&r| g.distance(r as usize) as u64))?;
    w.write_all(b",\"normal\":")?;
    floats(
        w,
        order
            .iter()
            .flat_map(|&r| g.normal(r as usize).map(|x| x as f64)),
    )?;
    w.write_all(b",\"depth_weight\":")?;
    let d_max = lat.d_max();
    floats(w, order.iter().map(|&r| g.depth_weight(r as usize, d_max)))?;
    w.write_all(b",\"influence\":")?;
    floats(w, order.iter().map(|&r| g.influence(r as usize) as f64))?;
    w.write_all(b"},\"channels\":[")?;
    for (c, layer) in lat.channels().iter().enumerate() {
        let ch = &layer.channel;
        if c > 0 {
            w.write_all(b",")?;
        }
        let map = params
            .maps
            .get(c)
            .cloned()
            .flatten()
            .map_or("null".to_string(), |m| json_str(&m));
        write!(
            w,
            "{{\"name\":{},\"unit\":{},\"default\":{},\"range\":[{},{}],\"scale\":\"{}\",\"map\":{},\"propagated\":",
            json_str(&ch.name),
            json_str(&ch.unit),
            ch.default,
            ch.min,
            ch.max,
            ch.scale.name(),
            map
        )?;
        floats(
            w,
            order
                .iter()
                .map(|&r| lat.propagated(c, r as usize).unwrap_or(f64::NAN)),
        )?;
        w.write_all(b",\"values\":")?;
        floats(w, order.iter().map(|&r| lat.value(c, r as usize)))?;
        w.write_all(b"}")?;
    }
    w.write_all(b"]}")
}

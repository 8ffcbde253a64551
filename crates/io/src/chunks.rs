//! Writing an export's arrays chunk by chunk: a few chunks made in parallel while a thread
//! of its own writes the ones before, so no array of a whole field is ever in memory; the
//! per-site fields every array format writes ([`fields`]), and the dense per-cell form of
//! one ([`write_dense_field`]).

use crate::sites::{Quantity, Sites};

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
    write_chunks(w, count, fill)
}

/// Writes `count` items chunk by chunk, `chunk(start, end, out)` appending the bytes of
/// items `start..end` to an empty `out`. A thread of its own writes the chunks in order
/// while the pool makes the next group of them, so the kernel's copy into the page cache
/// and the making share the cores (a join of the two left the writer's core idle whenever
/// one finished first); the written buffers come back to be filled again (a fresh one a
/// chunk was a page fault every 4 KiB).
fn write_chunks(
    w: &mut (dyn std::io::Write + Send),
    count: usize,
    chunk: &(dyn Fn(usize, usize, &mut Vec<u8>) + Sync),
) -> std::io::Result<()> {
    use rayon::prelude::*;
    use std::sync::mpsc;
    let per_group = 2 * rayon::current_num_threads().max(1);
    let group = CHUNK * per_group;
    std::thread::scope(|scope| {
        // two groups in flight: one being written while the next is made
        let (full, to_write) = mpsc::sync_channel::<Vec<Vec<u8>>>(1);
        let (give_back, written) = mpsc::channel::<Vec<Vec<u8>>>();
        let writer = std::thread::Builder::new()
            .name("marrow-export-writer".into())
            .spawn_scoped(scope, move || -> std::io::Result<()> {
                for mut bufs in to_write {
                    for b in &bufs {
                        w.write_all(b)?;
                    }
                    bufs.iter_mut().for_each(Vec::clear);
                    // the maker may have stopped taking them back: nothing to do then
                    let _ = give_back.send(bufs);
                }
                Ok(())
            })?;
        for start in (0..count).step_by(group) {
            let end = (start + group).min(count);
            let mut bufs = written.try_recv().unwrap_or_default();
            let n = (end - start).div_ceil(CHUNK);
            bufs.resize_with(n, Vec::new);
            bufs.par_iter_mut().enumerate().for_each(|(i, out)| {
                let a = start + i * CHUNK;
                chunk(a, (a + CHUNK).min(end), out)
            });
            if full.send(bufs).is_err() {
                // the writer stopped on an error, which its join returns
                break;
            }
        }
        drop(full);
        writer.join().expect("the export's writer thread panicked")
    })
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
    write_chunks(w, cells, &|a, b_end, b| {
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
            fill(e0 + run, e0 + e, b);
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sites::SiteArrays;
    use marrow_lattice::Grid;

    /// Chunks are written in order, whole, from a writer thread: a field of 300 000 items
    /// (ten chunks, groups of several) reads back as it was made, and a writer that fails
    /// partway stops the making and returns its error, with nothing past the failure
    /// written.
    #[test]
    fn chunks_are_written_in_order_and_a_failed_write_stops_them() {
        let count = 300_000;
        let fill = |a: usize, b: usize, out: &mut Vec<u8>| {
            (a..b).for_each(|e| out.extend_from_slice(&(e as u32 * 7).to_le_bytes()))
        };
        let mut got = Vec::new();
        write_field(&mut got, count, &fill).unwrap();
        let want: Vec<u8> = (0..count as u32)
            .flat_map(|e| (e * 7).to_le_bytes())
            .collect();
        assert!(got == want);

        /// Takes `left` bytes, then fails.
        struct Full {
            left: usize,
            taken: usize,
        }
        impl std::io::Write for Full {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                if self.left == 0 {
                    return Err(std::io::Error::other("disk full"));
                }
                let n = b.len().min(self.left);
                self.left -= n;
                self.taken += n;
                Ok(n)
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let mut full = Full {
            left: 200_000,
            taken: 0,
        };
        let e = write_field(&mut full, count, &fill).unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(full.taken, 200_000);
    }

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
}

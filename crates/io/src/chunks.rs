//! Writing an export's arrays chunk by chunk ([`write_segments`]: the pool's threads make
//! the chunks and write them in order), so no array of a whole field is ever in memory; the
//! per-site fields every array format writes ([`fields`]), and the dense per-cell form of
//! one ([`dense_fill`]).

use crate::sites::{Quantity, Sites};

/// Sites a chunk of [`write_field`] holds.
pub(crate) const CHUNK: usize = 1 << 15;
// a chunk of four-byte values passes the atomic writer's buffer without a copy
const _: () = assert!(CHUNK * 4 >= crate::atomic::BUFFER);

/// Writes one field of every site as little-endian bytes, `fill(a, b, out)` appending sites
/// a..b's: chunk by chunk, as [`write_segments`].
pub(crate) fn write_field(
    w: &mut (dyn std::io::Write + Send),
    count: usize,
    fill: &FillFn<'_>,
) -> std::io::Result<()> {
    write_segments(
        w,
        &[Segment {
            before: &[],
            count,
            fill,
        }],
    )
}

/// One array of a [`write_segments`] run: the bytes written before it (padding, a header),
/// then `count` items, `fill(a, b, out)` appending the bytes of items `a..b`.
pub(crate) struct Segment<'a> {
    pub before: &'a [u8],
    pub count: usize,
    pub fill: &'a FillFn<'a>,
}

/// Every chunk of `segments` as (segment, first item, end): a segment of no items is one
/// chunk (its `before` bytes).
fn chunk_list(segments: &[Segment]) -> Vec<(usize, usize, usize)> {
    segments
        .iter()
        .enumerate()
        .flat_map(|(s, seg)| {
            (0..seg.count.max(1))
                .step_by(CHUNK)
                .map(move |a| (s, a, (a + CHUNK).min(seg.count)))
        })
        .collect()
}

/// Writes arrays one after the other, each chunk by chunk (its `before` bytes at the head
/// of its first chunk), in order. Each pool thread takes the next chunk and makes
/// it into a buffer (reused: a fresh one a chunk was a page fault every 4 KiB); a made
/// chunk waits for its turn, and whichever thread finds the next chunk ready writes it, so
/// the making shares the cores and no thread waits for the writing unless the chunks made
/// ahead fill their quota. The chunks run on across the arrays, so no array's tail is
/// written with the other cores idle.
///
/// With one thread in the pool the chunks are made and written in turn on the calling
/// thread: one thread asked for is one core used.
///
/// The fills run inside a `rayon::broadcast` whose threads wait for one another's chunks,
/// so a fill must not itself use the pool (none does: each is a loop over its sites). A
/// thread waiting in a nested join could otherwise start its broadcast share on top of a
/// chunk that the others wait for.
pub(crate) fn write_segments(
    w: &mut (dyn std::io::Write + Send),
    segments: &[Segment],
) -> std::io::Result<()> {
    let chunks = chunk_list(segments);
    let make = |&(s, a, b): &(usize, usize, usize), out: &mut Vec<u8>| {
        let seg = &segments[s];
        if a == 0 {
            out.extend_from_slice(seg.before);
        }
        if a < b {
            (seg.fill)(a, b, out)
        }
    };
    if rayon::current_num_threads() == 1 {
        let mut out = Vec::new();
        for c in &chunks {
            out.clear();
            make(c, &mut out);
            w.write_all(&out)?;
        }
        return Ok(());
    }
    // every pool thread takes the next chunk and makes it; the made chunks wait in order
    // for their turn, and whichever thread finds the next one ready writes it (and those
    // after it that are ready too), while the others go on making. No thread waits for
    // the writing unless the chunks made ahead fill their quota, and none is kept for it
    // (a writer thread of its own was a third thread on two cores, and the making stalled
    // whenever it was not running; a turn that each maker waited for left cores idle).
    struct Order<'w> {
        /// The chunk to be written next.
        next: usize,
        /// Made chunks waiting for their turn.
        ready: std::collections::BTreeMap<usize, Vec<u8>>,
        /// Written buffers, to be filled again.
        spare: Vec<Vec<u8>>,
        /// The output; None while a thread writes to it.
        w: Option<&'w mut (dyn std::io::Write + Send)>,
        /// A write failed (or a thread panicked): the others stop.
        stopped: bool,
        error: Option<std::io::Error>,
    }
    let order = std::sync::Mutex::new(Order {
        next: 0,
        ready: Default::default(),
        spare: Vec::new(),
        w: Some(w),
        stopped: false,
        error: None,
    });
    let turn = std::sync::Condvar::new();
    let claimed = std::sync::atomic::AtomicUsize::new(0);
    // made chunks that may wait for their turn: a few a thread bound the memory
    let ahead = 2 * rayon::current_num_threads();
    /// Stops the others where a thread unwinds (they could wait for it for ever).
    struct OnPanic<'a, 'w>(&'a std::sync::Mutex<Order<'w>>, &'a std::sync::Condvar);
    impl Drop for OnPanic<'_, '_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                if let Ok(mut o) = self.0.lock() {
                    o.stopped = true;
                }
                self.1.notify_all();
            }
        }
    }
    let lock = || order.lock().expect("an export thread panicked");
    rayon::broadcast(|_| {
        let _guard = OnPanic(&order, &turn);
        loop {
            let mut out = {
                let mut o = lock();
                while o.ready.len() >= ahead && !o.stopped {
                    o = turn.wait(o).expect("an export thread panicked");
                }
                if o.stopped {
                    break;
                }
                o.spare.pop().unwrap_or_default()
            };
            let k = claimed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if k >= chunks.len() {
                break;
            }
            out.clear();
            make(&chunks[k], &mut out);
            let mut o = lock();
            o.ready.insert(k, out);
            // write what is in turn, unless another thread is writing (it will find it)
            while !o.stopped {
                let Some(w) = o.w.take() else { break };
                let next = o.next;
                let Some(b) = o.ready.remove(&next) else {
                    o.w = Some(w);
                    break;
                };
                drop(o);
                let written = w.write_all(&b);
                o = lock();
                o.w = Some(w);
                match written {
                    Ok(()) => {
                        o.next += 1;
                        o.spare.push(b);
                    }
                    Err(e) => {
                        o.error = Some(e);
                        o.stopped = true;
                    }
                }
                turn.notify_all();
            }
        }
    });
    let o = order.into_inner().expect("an export thread panicked");
    match o.error {
        Some(e) => Err(e),
        None if o.next != chunks.len() => Err(std::io::Error::other(format!(
            "the export wrote {} of its {} chunks: a bug in Marrow, please report it",
            o.next,
            chunks.len()
        ))),
        None => Ok(()),
    }
}

/// What appends the bytes of items a..b of an array to a buffer.
pub(crate) type FillFn<'a> = dyn Fn(usize, usize, &mut Vec<u8>) + Sync + 'a;

/// Appends the bytes of items a..b of an array to a buffer (a call per chunk, not per item).
pub(crate) type Fill<'a> = Box<FillFn<'a>>;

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

/// The [`FillFn`] of one field over every cell of the grid in linear order (a dense array):
/// cells a..b's bytes, `empty` for the cells outside and `fill(a, b, out)` for each run a..b
/// of sites on consecutive cells, each cell `empty.len()` bytes.
pub(crate) fn dense_fill<'a>(
    s: &'a dyn Sites,
    empty: &'a [u8],
    fill: &'a FillFn<'a>,
) -> impl Fn(usize, usize, &mut Vec<u8>) + Sync + 'a {
    // runs of empty cells are copied from a run of empties made once
    const EMPTIES: usize = 4096;
    let empties = empty.repeat(EMPTIES);
    move |a, b_end, b| {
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sites::SiteArrays;
    use marrow_lattice::Grid;

    /// Chunks are written in order, whole, by the pool's threads or (a pool of one thread)
    /// in turn on the caller's: a field of 300 000 items (ten chunks) reads back as it was
    /// made, a writer that fails partway stops the making and returns its error, with
    /// nothing past the failure written, and a fill that panics stops the others.
    #[test]
    fn chunks_are_written_in_order_and_a_failed_write_stops_them() {
        let count = 300_000;
        let fill = |a: usize, b: usize, out: &mut Vec<u8>| {
            (a..b).for_each(|e| out.extend_from_slice(&(e as u32 * 7).to_le_bytes()))
        };
        let want: Vec<u8> = (0..count as u32)
            .flat_map(|e| (e * 7).to_le_bytes())
            .collect();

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
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut got = Vec::new();
                write_field(&mut got, count, &fill).unwrap();
                assert!(got == want, "{threads} threads");
                let mut full = Full {
                    left: 200_000,
                    taken: 0,
                };
                let e = write_field(&mut full, count, &fill).unwrap_err();
                assert_eq!(e.to_string(), "disk full");
                assert_eq!(full.taken, 200_000);
                // a maker that panics: the panic comes through, and no thread is left
                // waiting for its chunk's turn
                let panics = |a: usize, b: usize, out: &mut Vec<u8>| {
                    assert!(a != 2 * CHUNK, "made to fail");
                    fill(a, b, out)
                };
                let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    write_field(&mut Vec::new(), count, &panics)
                }));
                assert!(caught.is_err(), "{threads} threads");
            });
        }
    }

    /// Arrays written in one run: each behind its own bytes, in order, an empty one's bytes
    /// too, and arrays whose last chunk is short.
    #[test]
    fn segments_follow_one_another_each_behind_its_bytes() {
        let fill = |k: u32| {
            move |a: usize, b: usize, out: &mut Vec<u8>| {
                (a..b).for_each(|e| out.extend_from_slice(&(e as u32 * 3 + k).to_le_bytes()))
            }
        };
        let (f0, f1, f2) = (fill(0), fill(1), fill(2));
        // 40 000 items: two chunks, the second short
        let counts = [40_000, 0, CHUNK * 3 + 5];
        let befores: [&[u8]; 3] = [b"head", b"", b"pad"];
        let fills: [&FillFn<'_>; 3] = [&f0, &f1, &f2];
        let segments: Vec<Segment> = (0..3)
            .map(|s| Segment {
                before: befores[s],
                count: counts[s],
                fill: fills[s],
            })
            .collect();
        let mut want = Vec::new();
        for s in 0..3 {
            want.extend_from_slice(befores[s]);
            for e in 0..counts[s] as u32 {
                want.extend_from_slice(&(e * 3 + s as u32).to_le_bytes());
            }
        }
        for threads in [1, 2, 5] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut got = Vec::new();
            pool.install(|| write_segments(&mut got, &segments))
                .unwrap();
            assert!(got == want, "{threads} threads");
        }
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
        let distance = |a, b, out: &mut Vec<u8>| s.put(Quantity::Distance, a, b, out);
        write_field(&mut got, cells, &dense_fill(&s, &empty, &distance)).unwrap();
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

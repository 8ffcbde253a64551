//! Packing charts by shape: each chart is a row interval per column (gutters included),
//! and each column of the map keeps the intervals taken so far. Charts go in largest
//! first, each in the quarter turn and at the free place where its top is lowest, holes
//! under earlier charts included, so concave outlines interlock where boxes would leave
//! gaps. Several map widths are tried and the smallest map is kept.

use rayon::prelude::*;

use super::FlatChart;

/// Where the charts went.
pub(crate) struct Placed {
    /// Each chart's origin (texels), in the charts' order.
    pub(crate) origin: Vec<[u32; 2]>,
    /// Each chart's quarter turns ([`super::turn`]).
    pub(crate) turn: Vec<u8>,
    /// The map's size in texels.
    pub(crate) size: [u32; 2],
}

pub(crate) fn pack(charts: &[FlatChart]) -> Placed {
    let total: f64 = charts
        .iter()
        .map(|c| {
            c.area
                .max((c.shapes[0].size[0] * c.shapes[0].size[1]) as f64 * 0.25)
        })
        .sum();
    // the width every chart fits in its narrower orientation, and the longest side, where
    // the longest chart lies flat
    let (widest, longest) = charts.iter().fold((1, 1), |(w, l), c| {
        let (a, b) = (c.shapes[0].size[0], c.shapes[1].size[0]);
        (w.max(a.min(b)), l.max(a.max(b)))
    });
    let mut order: Vec<usize> = (0..charts.len()).collect();
    order.sort_by(|&a, &b| {
        let (ca, cb) = (&charts[a], &charts[b]);
        cb.shapes[0].size[1]
            .cmp(&ca.shapes[0].size[1])
            .then(cb.area.total_cmp(&ca.area))
            .then(a.cmp(&b))
    });
    // a few widths, the one giving the smallest map kept: with few charts, the last row's
    // emptiness depends on the width more than on anything else
    // (more of them for fewer charts: each layout costs less and the width matters more)
    let tries = if charts.len() > 4000 {
        4
    } else if charts.len() > 500 {
        12
    } else {
        20
    };
    let fills: Vec<f64> = (0..tries)
        .map(|i| 0.45 + 0.5 * i as f64 / (tries - 1) as f64)
        .collect();
    let mut widths: Vec<u32> = fills
        .iter()
        .map(|&fill| (total / fill).sqrt().ceil() as u32)
        .chain([4, 5, 6, 8].map(|k| longest * k / 4))
        .map(|w| w.max(widest).next_multiple_of(8))
        .collect();
    widths.sort_unstable();
    widths.dedup();
    widths
        .par_iter()
        .map(|&width| place(charts, &order, width))
        .min_by_key(|p| {
            (
                p.size[0] as u64 * p.size[1] as u64,
                p.size[0].max(p.size[1]),
            )
        })
        .expect("at least one width")
}

/// The charts in `order` placed one by one, each at the lowest free place it fits (then
/// the leftmost), holes under charts placed before included: each column keeps the row
/// intervals taken so far.
fn place(charts: &[FlatChart], order: &[usize], width: u32) -> Placed {
    let mut taken: Vec<Vec<[u32; 2]>> = vec![Vec::new(); width as usize];
    let mut origin = vec![[0u32; 2]; charts.len()];
    let mut turn = vec![0u8; charts.len()];
    for &i in order {
        // the place with the lowest top over every quarter turn (then the lowest, the leftmost)
        let mut best: Option<((u32, u32), usize, u8)> = None;
        for k in 0..4u8 {
            let shape = &charts[i].shapes[k as usize];
            let w = shape.size[0] as usize;
            if w > width as usize {
                continue;
            }
            let top = |y: u32| y + shape.size[1];
            for x in 0..=(width as usize - w) {
                // a place whose top is above the best's cannot win
                let limit = best.map_or(u32::MAX, |b| (b.0 .0 + 1).saturating_sub(shape.size[1]));
                if let Some(y) = lowest_fit(&taken[x..x + w], &shape.rows, limit) {
                    if best.is_none_or(|b| (top(y), y) < b.0) {
                        best = Some(((top(y), y), x, k));
                    }
                }
            }
        }
        let ((_, y), x, k) = best.expect("the width fits every chart");
        for (col, r) in charts[i].shapes[k as usize].rows.iter().enumerate() {
            if r[1] > r[0] {
                insert(&mut taken[x + col], [y + r[0], y + r[1]]);
            }
        }
        origin[i] = [x as u32, y];
        turn[i] = k;
    }
    let height = taken
        .iter()
        .filter_map(|t| t.last().map(|r| r[1]))
        .max()
        .unwrap_or(1)
        .max(1)
        .next_multiple_of(8);
    Placed {
        origin,
        turn,
        size: [width, height],
    }
}

/// The lowest offset y below `limit` at which every column's rows `[y + lo, y + hi)` miss
/// the intervals taken in that column, or None.
fn lowest_fit(taken: &[Vec<[u32; 2]>], rows: &[[u32; 2]], limit: u32) -> Option<u32> {
    let mut y = 0u32;
    loop {
        let mut moved = false;
        for (t, r) in taken.iter().zip(rows) {
            if r[1] <= r[0] {
                continue;
            }
            let (a, b) = (y + r[0], y + r[1]);
            // the first interval ending after a
            let k = t.partition_point(|iv| iv[1] <= a);
            if k < t.len() && t[k][0] < b {
                y = t[k][1] - r[0];
                moved = true;
                if y >= limit {
                    return None;
                }
            }
        }
        if !moved {
            return Some(y);
        }
    }
}

/// Adds `iv` to a column's sorted, disjoint intervals, merging those it touches.
fn insert(t: &mut Vec<[u32; 2]>, iv: [u32; 2]) {
    let k = t.partition_point(|x| x[1] < iv[0]);
    let mut m = iv;
    let mut j = k;
    while j < t.len() && t[j][0] <= m[1] {
        m = [m[0].min(t[j][0]), m[1].max(t[j][1])];
        j += 1;
    }
    t.splice(k..j, [m]);
}

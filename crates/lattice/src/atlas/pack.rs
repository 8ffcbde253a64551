//! Packing charts by shape: each chart's columns (the rows it takes, gutters included) are
//! dropped onto a skyline of the rows taken so far, at the column where it comes to rest
//! lowest, largest charts first. Concave outlines interlock where boxes would leave gaps.

use rayon::prelude::*;

use super::FlatChart;

/// Where the charts went.
pub(crate) struct Placed {
    /// Each chart's origin (texels), in the charts' order.
    pub(crate) origin: Vec<[u32; 2]>,
    /// The map's size in texels.
    pub(crate) size: [u32; 2],
}

/// The share of the layout's width times height the charts are expected to fill, for the
/// width the packing aims at.
const EXPECTED_FILL: f64 = 0.75;

pub(crate) fn pack(charts: &[FlatChart]) -> Placed {
    let total: f64 = charts
        .iter()
        .map(|c| c.area.max((c.size[0] * c.size[1]) as f64 * 0.25))
        .sum();
    let widest = charts.iter().map(|c| c.size[0]).max().unwrap_or(1);
    let mut order: Vec<usize> = (0..charts.len()).collect();
    order.sort_by(|&a, &b| {
        let (ca, cb) = (&charts[a], &charts[b]);
        cb.size[1]
            .cmp(&ca.size[1])
            .then(cb.area.total_cmp(&ca.area))
            .then(a.cmp(&b))
    });
    // a few widths, the one giving the smallest map kept: with few charts, the last row's
    // emptiness depends on the width more than on anything else
    let fills: &[f64] = if charts.len() > 4000 {
        &[0.65, 0.75, 0.85]
    } else {
        &[0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95]
    };
    fills
        .par_iter()
        .map(|&fill| {
            let width = ((total / fill).sqrt().ceil() as u32)
                .max(widest)
                .next_multiple_of(8);
            skyline(charts, &order, width)
        })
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
fn skyline(charts: &[FlatChart], order: &[usize], width: u32) -> Placed {
    let mut taken: Vec<Vec<[u32; 2]>> = vec![Vec::new(); width as usize];
    let mut origin = vec![[0u32; 2]; charts.len()];
    for &i in order {
        let c = &charts[i];
        let w = c.size[0] as usize;
        let (mut best_y, mut best_x) = (u32::MAX, 0usize);
        for x in 0..=(width as usize - w) {
            if let Some(y) = lowest_fit(&taken[x..x + w], &c.rows, best_y) {
                if y < best_y {
                    best_y = y;
                    best_x = x;
                    if y == 0 {
                        break;
                    }
                }
            }
        }
        for (col, r) in c.rows.iter().enumerate() {
            if r[1] > r[0] {
                insert(&mut taken[best_x + col], [best_y + r[0], best_y + r[1]]);
            }
        }
        origin[i] = [best_x as u32, best_y];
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

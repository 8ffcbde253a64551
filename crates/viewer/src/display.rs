//! What is larger than the GPU allows, drawn coarser: a lattice past the adapter's 3D
//! texture limit (or [`FIELD_TEXEL_BUDGET`]) at every k-th site, a map past its 2D limit at
//! every k-th texel. Adapters cap textures (lavapipe: 16,384 texels a side in 2D, 2,048 in
//! 3D); the data and the exports stay whole, only what is drawn is coarser.

use marrow_lattice::{Grid, MapImage};

/// Texels of the lattice's field texture at most (16 bytes each: 1 GiB).
pub const FIELD_TEXEL_BUDGET: u64 = 1 << 26;

/// The stride at which a grid of `dims` is shown so that every axis fits in `max_dim`
/// texels and the whole in `budget` texels: 1 where it fits, else k (every k-th site or
/// texel along each axis, starting at 0).
pub fn display_step(dims: &[usize], max_dim: u32, budget: u64) -> usize {
    let fits = |k: usize| {
        let d: Vec<u64> = dims.iter().map(|&n| n.div_ceil(k) as u64).collect();
        d.iter().all(|&n| n <= u64::from(max_dim.max(1))) && d.iter().product::<u64>() <= budget
    };
    (1..)
        .find(|&k| fits(k))
        .expect("a large enough stride fits")
}

/// The grid a field texture holding every `step`-th site of `grid` covers: same origin,
/// cells `step` times larger.
pub fn shown_grid(grid: &Grid, step: usize) -> Grid {
    Grid {
        origin: grid.origin,
        cell_size: grid.cell_size * step as f64,
        dims: grid.dims.map(|n| n.div_ceil(step)),
    }
}

/// The stride at which `map` fits in textures of `max_side` texels a side.
pub fn map_step(map: &MapImage, max_side: u32) -> u32 {
    display_step(
        &[map.width as usize, map.height as usize],
        max_side,
        u64::MAX,
    ) as u32
}

/// The size of the drawn texture of `map` at `step`.
pub fn drawn_size(map: &MapImage, step: u32) -> [u32; 2] {
    [map.width.div_ceil(step), map.height.div_ceil(step)]
}

/// The drawn texels `[x0, y0, x1, y1)` whose map texels (x step, y step) lie in the map's
/// rectangle `rect` (clipped to the map); None where none does.
pub fn drawn_rect(map: &MapImage, rect: [u32; 4], step: u32) -> Option<[u32; 4]> {
    let r = [
        rect[0],
        rect[1],
        rect[2].min(map.width),
        rect[3].min(map.height),
    ]
    .map(|v| v.div_ceil(step));
    (r[0] < r[2] && r[1] < r[3]).then_some(r)
}

/// The texels `rect = [x0, y0, x1, y1)` of the drawn texture of `map` at `step`, rows in
/// order: texel (x, y) is the map's (x step, y step).
pub fn map_texels_strided(map: &MapImage, step: u32, rect: [u32; 4]) -> Vec<f32> {
    let mut out = Vec::with_capacity(((rect[2] - rect[0]) * (rect[3] - rect[1])) as usize);
    for y in rect[1]..rect[3] {
        let row = (y * step * map.width) as usize;
        if step == 1 {
            out.extend_from_slice(&map.texels[row + rect[0] as usize..row + rect[2] as usize]);
        } else {
            out.extend((rect[0]..rect[2]).map(|x| map.texels[row + (x * step) as usize]));
        }
    }
    out
}

/// "2nd", "3rd", "4th", ...
pub(crate) fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (1, x) if x != 11 => "st",
        (2, x) if x != 12 => "nd",
        (3, x) if x != 13 => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strides_fit_the_limits_and_rectangles_map_to_the_texels_they_hold() {
        assert_eq!(display_step(&[42, 30, 12], 16, u64::MAX), 3);
        assert_eq!(display_step(&[16, 16], 16, u64::MAX), 1);
        // the budget alone: 100 x 100 texels in at most 2,500
        assert_eq!(display_step(&[100, 100], 1000, 2500), 2);
        let g = Grid {
            origin: [1.0, 2.0, 3.0],
            cell_size: 0.5,
            dims: [42, 30, 12],
        };
        let s = shown_grid(&g, 3);
        assert_eq!(
            (s.origin, s.cell_size, s.dims),
            ([1.0, 2.0, 3.0], 1.5, [14, 10, 4])
        );
        // a 7 x 3 map at stride 2: drawn 4 x 2, texel (x, y) = map (2x, 2y)
        let map = MapImage::new(7, 3, (0..21).map(|i| i as f32 / 20.0).collect()).unwrap();
        assert_eq!(drawn_size(&map, 2), [4, 2]);
        let t = map_texels_strided(&map, 2, [0, 0, 4, 2]);
        let want: Vec<f32> = [0, 2, 4, 6, 14, 16, 18, 20]
            .iter()
            .map(|&i| i as f32 / 20.0)
            .collect();
        assert_eq!(t, want);
        assert_eq!(
            map_texels_strided(&map, 1, [2, 1, 4, 3]),
            [9, 10, 16, 17].map(|i| i as f32 / 20.0)
        );
        // map texels 3..6 of row 1 hold drawn column 2 (map 4); rows 0..2 hold row 0
        assert_eq!(drawn_rect(&map, [3, 0, 6, 2], 2), Some([2, 0, 3, 1]));
        // map texel 3 alone holds no drawn texel; past the map is clipped
        assert_eq!(drawn_rect(&map, [3, 0, 4, 3], 2), None);
        assert_eq!(drawn_rect(&map, [5, 0, 99, 99], 2), Some([3, 0, 4, 2]));
        assert_eq!(ordinal(2), "2nd");
        assert_eq!(ordinal(11), "11th");
        assert_eq!(ordinal(23), "23rd");
    }
}

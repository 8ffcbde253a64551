//! SPEC section 1: where the lattice lies.

use crate::error::{LatticeError, Result};

/// The small term of SPEC 1 that keeps rounding from adding a cell on the longest axis.
pub const CEIL_EPS: f64 = 1e-6;

/// A regular lattice: `dims` sites, site `(i, j, k)` centred at
/// `origin + cell_size * (i + 0.5, j + 0.5, k + 0.5)`, linear index `i + nx * (j + ny * k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Corner of site (0, 0, 0), world units.
    pub origin: [f64; 3],
    /// Edge length of one cell, world units.
    pub cell_size: f64,
    /// Number of sites per axis.
    pub dims: [usize; 3],
}

/// The resolution to suggest for a skin of bounding box `[lo, hi]`: enough cells that its
/// thinnest axis gets about 24 (limbs a few sites deep), within 48 to 256.
pub fn suggested_resolution(lo: [f64; 3], hi: [f64; 3]) -> u32 {
    let ext = [0, 1, 2].map(|i| hi[i] - lo[i]);
    let longest = ext.iter().cloned().fold(0.0, f64::max);
    let shortest = ext
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min)
        .max(longest * 1e-3);
    let n = 24.0 * longest / shortest;
    if n.is_finite() {
        (n.ceil() as u32).clamp(48, 256)
    } else {
        48
    }
}

impl Grid {
    /// A grid of unit cells from the origin, for tests.
    #[cfg(test)]
    pub(crate) fn unit(dims: [usize; 3]) -> Grid {
        Grid {
            origin: [0.0; 3],
            cell_size: 1.0,
            dims,
        }
    }

    /// SPEC 1 placement for the bounding box `[lo, hi]` at resolution `n`
    /// (cells along the longest axis), with one empty cell of padding on every side.
    pub fn place(lo: [f64; 3], hi: [f64; 3], n: u32) -> Result<Grid> {
        if !(2..=crate::MAX_RESOLUTION).contains(&n) {
            return Err(LatticeError::Resolution(n));
        }
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let longest = ext[0].max(ext[1]).max(ext[2]);
        if !(longest > 0.0) {
            return Err(LatticeError::ZeroExtent);
        }
        let h = longest / n as f64;
        let mut dims = [0usize; 3];
        for a in 0..3 {
            let cells = (ext[a] / h - CEIL_EPS).ceil().max(1.0) as usize;
            dims[a] = cells + 2;
        }
        Ok(Grid {
            origin: [lo[0] - h, lo[1] - h, lo[2] - h],
            cell_size: h,
            dims,
        })
    }

    /// Number of sites.
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Whether the grid has no sites (never, for a placed grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Linear index of site `(i, j, k)`.
    #[inline]
    pub fn linear(&self, ijk: [usize; 3]) -> usize {
        ijk[0] + self.dims[0] * (ijk[1] + self.dims[1] * ijk[2])
    }

    /// `(i, j, k)` of a linear index.
    #[inline]
    pub fn ijk(&self, lin: usize) -> [usize; 3] {
        let nx = self.dims[0];
        let ny = self.dims[1];
        [lin % nx, (lin / nx) % ny, lin / (nx * ny)]
    }

    /// Centre of site `(i, j, k)` in world space.
    #[inline]
    pub fn site_centre(&self, ijk: [usize; 3]) -> [f64; 3] {
        [
            self.centre_along(0, ijk[0]),
            self.centre_along(1, ijk[1]),
            self.centre_along(2, ijk[2]),
        ]
    }

    /// Coordinate of the centres of sites with index `i` along `axis`.
    #[inline]
    pub fn centre_along(&self, axis: usize, i: usize) -> f64 {
        self.origin[axis] + self.cell_size * (i as f64 + 0.5)
    }

    /// Linear-index steps of the six face neighbours, in SPEC 4's order -x, +x, -y, +y, -z, +z.
    pub fn neighbour_steps(&self) -> [isize; 6] {
        let sx = 1isize;
        let sy = self.dims[0] as isize;
        let sz = (self.dims[0] * self.dims[1]) as isize;
        [-sx, sx, -sy, sy, -sz, sz]
    }

    /// Linear indices of the six face neighbours of `lin` (SPEC 4's order), `None` outside the grid.
    #[inline]
    pub fn neighbours(&self, lin: usize) -> [Option<usize>; 6] {
        let [i, j, k] = self.ijk(lin);
        let [nx, ny, nz] = self.dims;
        let s = self.neighbour_steps();
        let ok = [i > 0, i + 1 < nx, j > 0, j + 1 < ny, k > 0, k + 1 < nz];
        let mut out = [None; 6];
        for d in 0..6 {
            if ok[d] {
                out[d] = Some((lin as isize + s[d]) as usize);
            }
        }
        out
    }
}

/// Unit offsets of SPEC 4's neighbour order -x, +x, -y, +y, -z, +z.
pub const AXES: [[f64; 3]; 6] = [
    [-1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, -1.0],
    [0.0, 0.0, 1.0],
];

#[cfg(test)]
mod tests {
    #[test]
    fn the_suggested_resolution_gives_the_thinnest_axis_24_cells() {
        assert_eq!(suggested_resolution([0.0; 3], [1.0, 1.0, 1.0]), 48);
        assert_eq!(suggested_resolution([0.0; 3], [10.0, 1.0, 5.0]), 240);
        assert_eq!(suggested_resolution([0.0; 3], [100.0, 1.0, 5.0]), 256);
        assert_eq!(suggested_resolution([0.0; 3], [0.0; 3]), 48);
    }

    use super::*;

    #[test]
    fn longest_axis_has_n_plus_two_sites() {
        let g = Grid::place([0.0, 0.0, 0.0], [1.0, 0.5, 0.3], 10).unwrap();
        assert_eq!(g.dims, [12, 7, 5]);
        assert!((g.cell_size - 0.1).abs() < 1e-15);
        assert!((g.origin[0] + 0.1).abs() < 1e-15);
        // the centre of site (1, 1, 1) is half a cell inside lo
        let c = g.site_centre([1, 1, 1]);
        assert!((c[0] - 0.05).abs() < 1e-15 && (c[2] - 0.05).abs() < 1e-15);
    }

    #[test]
    fn flat_axis_still_has_three_sites() {
        let g = Grid::place([0.0, 0.0, 0.0], [2.0, 2.0, 0.0], 4).unwrap();
        assert_eq!(g.dims, [6, 6, 3]);
    }

    #[test]
    fn rejects_bad_resolution_and_extent() {
        assert_eq!(
            Grid::place([0.0; 3], [1.0; 3], 1),
            Err(LatticeError::Resolution(1))
        );
        assert_eq!(
            Grid::place([1.0; 3], [1.0; 3], 8),
            Err(LatticeError::ZeroExtent)
        );
    }

    #[test]
    fn linear_and_ijk_agree() {
        let g = Grid::place([0.0; 3], [3.0, 2.0, 1.0], 3).unwrap();
        for lin in 0..g.len() {
            assert_eq!(g.linear(g.ijk(lin)), lin);
        }
        let n = g.neighbours(g.linear([0, 1, 1]));
        assert_eq!(n[0], None);
        assert_eq!(n[1], Some(g.linear([1, 1, 1])));
    }
}

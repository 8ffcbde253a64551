//! The memory a bake takes, estimated before it allocates, and the refusals past the
//! budget.

use crate::error::{LatticeError, Result};
use crate::grid::Grid;
use crate::occupancy::occupancy;

/// Default memory budget of a bake: 8 GiB.
pub const DEFAULT_MEMORY_BUDGET: u64 = 8 << 30;

/// Bytes per grid cell while building, as a bound: the occupancy (1 B) and the dense
/// distance (4 B), over which the rank index (4 B) is then written; it keeps the 9 B of when
/// the index was a buffer of its own, 4 B a cell to spare.
pub const BYTES_PER_CELL: u64 = 9;
/// Bytes per occupied site while building and exporting (peak, one channel); see
/// ARCHITECTURE.md (measured: spot_dense at N = 512, 19.0 M sites in 73.9 M cells, peaks at
/// 1.73 GiB, which 9 B a cell and 95 B a site bound by 2.30 GiB; `marrow bake` now peaks at
/// 1.18 GiB, since it does not make the 24 B a site of the reverse index, which the app
/// makes, so the bound stays the app's).
pub const BYTES_PER_SITE: u64 = 95;

/// Refuses a bake whose estimate (cells, and `sites` where known, else every cell a site)
/// exceeds `budget`.
pub(crate) fn check_budget(grid: &Grid, sites: Option<usize>, budget: u64) -> Result<()> {
    let cells = grid.len() as u64;
    let s = sites.unwrap_or(0) as u64;
    let estimate = cells * BYTES_PER_CELL + s * BYTES_PER_SITE;
    if estimate > budget {
        return Err(LatticeError::OverBudget {
            dims: grid.dims,
            sites: sites.unwrap_or(grid.len()),
            estimate,
            budget,
        });
    }
    Ok(())
}

/// Refuses, before the occupancy allocates anything of the grid's size, a bake whose sites
/// would not fit: where even a full grid might exceed the budget, the fraction of the
/// bounding box inside the skin is measured on a 48-cell grid (milliseconds) and the sites
/// expected at full resolution weighed; only a clear excess (the estimate 20% over the
/// budget) is refused, so a bake that fits is never turned away on a guess.
pub(crate) fn check_expected_sites(
    skin: &crate::mesh::Skin,
    grid: &Grid,
    budget: u64,
) -> Result<()> {
    let cells = grid.len() as u64;
    if cells * (BYTES_PER_CELL + BYTES_PER_SITE) <= budget {
        return Ok(());
    }
    let coarse = Grid::place(skin.lo, skin.hi, 48)?;
    let (occ, _) = occupancy(skin, &coarse);
    let inside = occ.iter().filter(|&&o| o != 0).count() as f64 / occ.len().max(1) as f64;
    let sites = (inside * cells as f64) as u64;
    let estimate = cells * BYTES_PER_CELL + sites * BYTES_PER_SITE;
    if estimate as f64 > 1.2 * budget as f64 {
        return Err(LatticeError::OverBudget {
            dims: grid.dims,
            sites: sites as usize,
            estimate,
            budget,
        });
    }
    Ok(())
}

/// Estimated peak bytes of a bake of `mesh`'s bounding box at `resolution`, before knowing
/// how many sites are inside (assumes half the grid is).
pub fn estimate_bytes(grid: &Grid) -> u64 {
    grid.len() as u64 * BYTES_PER_CELL + grid.len() as u64 / 2 * BYTES_PER_SITE
}

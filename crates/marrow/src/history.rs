//! Undo and redo: the document changes the app can take back, and the tiles a paint stroke
//! touched.
//!
//! A paint stroke keeps, for every [`TILE`] x [`TILE`] tile of the map it changed, the tile's
//! texels as they were before the stroke (as Krita and Substance Painter do): a dab that
//! touches a tile the stroke has not touched yet copies that tile once. Undo swaps the stored
//! tiles with the map's, so the same record then redoes the stroke.

use std::collections::{BTreeMap, HashMap, HashSet};

use marrow_lattice::{Channel, MapImage, MapSource, Settings};

/// Side of an undo tile, in texels.
pub const TILE: u32 = 32;

/// The texels of one map tile, row by row (clipped at the map's right and bottom edges).
type Tile = Vec<f32>;

/// One paint stroke: the tiles of a channel's map it changed, with their texels before.
#[derive(Debug, Clone)]
pub struct Stroke {
    /// The channel painted.
    pub channel: usize,
    /// Tile index (row-major over the map's tiles) to the tile's texels.
    tiles: BTreeMap<u32, Tile>,
}

/// The texel rectangle `[x0, y0, x1, y1)` of tile `id` of `map`.
fn tile_rect(map: &MapImage, id: u32) -> [u32; 4] {
    let across = map.width.div_ceil(TILE);
    let (x0, y0) = ((id % across) * TILE, (id / across) * TILE);
    [
        x0,
        y0,
        (x0 + TILE).min(map.width),
        (y0 + TILE).min(map.height),
    ]
}

fn tile_of(map: &MapImage, texel: u32) -> u32 {
    let (x, y) = (texel % map.width, texel / map.width);
    (y / TILE) * map.width.div_ceil(TILE) + x / TILE
}

fn copy_tile(map: &MapImage, id: u32) -> Tile {
    let [x0, y0, x1, y1] = tile_rect(map, id);
    let mut t = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for y in y0..y1 {
        let row = (y * map.width) as usize;
        t.extend_from_slice(&map.texels[row + x0 as usize..row + x1 as usize]);
    }
    t
}

impl Stroke {
    /// An empty stroke on `channel`.
    pub fn new(channel: usize) -> Stroke {
        Stroke {
            channel,
            tiles: BTreeMap::new(),
        }
    }

    /// Whether the stroke changed nothing.
    pub fn is_empty(&self) -> bool {
        self.tiles.is_empty()
    }

    /// How many tiles it keeps.
    pub fn tile_count(&self) -> usize {
        self.tiles.len()
    }

    /// Records a dab that has just written `map`: `before` holds the texels it changed with
    /// their values before. Tiles this stroke already keeps are left as they are (they hold
    /// the values from before the stroke); a tile touched for the first time is copied, with
    /// the dab's texels put back to their values before.
    pub fn record(&mut self, map: &MapImage, before: &HashMap<u32, f32>) {
        let mut fresh = HashSet::new();
        for &texel in before.keys() {
            let id = tile_of(map, texel);
            if let std::collections::btree_map::Entry::Vacant(e) = self.tiles.entry(id) {
                e.insert(copy_tile(map, id));
                fresh.insert(id);
            }
        }
        if fresh.is_empty() {
            return;
        }
        for (&texel, &v) in before {
            let id = tile_of(map, texel);
            if fresh.contains(&id) {
                let [x0, y0, x1, _] = tile_rect(map, id);
                let (x, y) = (texel % map.width, texel / map.width);
                let tile = self.tiles.get_mut(&id).expect("copied above");
                tile[((y - y0) * (x1 - x0) + (x - x0)) as usize] = v;
            }
        }
    }

    /// Swaps the kept tiles with the map's (undo, and then redo, of the stroke); returns the
    /// texels whose value changed.
    pub fn swap(&mut self, map: &mut MapImage) -> Vec<u32> {
        let mut changed = Vec::new();
        for (&id, tile) in self.tiles.iter_mut() {
            let [x0, y0, x1, y1] = tile_rect(map, id);
            let mut k = 0;
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = y * map.width + x;
                    let t = &mut map.texels[i as usize];
                    if t.to_bits() != tile[k].to_bits() {
                        std::mem::swap(t, &mut tile[k]);
                        changed.push(i);
                    }
                    k += 1;
                }
            }
        }
        changed
    }
}

/// One undoable change of the document. Undoing applies it and gives back its inverse (which
/// redo applies), so every variant holds the state to go back to.
#[derive(Debug, Clone)]
pub enum Action {
    /// A paint stroke, a flood fill or a same-size map import.
    Paint(Stroke),
    /// Lattice settings (resolution, tau, normals): going back rebakes.
    Settings(Settings),
    /// The d_max setting (`None`: the lattice's depth).
    DMax(Option<u32>),
    /// A channel's definition (name, unit, range, default, scale).
    Channel {
        /// Which channel.
        index: usize,
        /// Its definition to restore.
        channel: Channel,
    },
    /// Put a removed channel back.
    Insert {
        /// Where it was.
        index: usize,
        /// Its definition.
        channel: Channel,
        /// Its map.
        source: MapSource,
    },
    /// Remove an added channel.
    Remove {
        /// Which channel.
        index: usize,
    },
    /// A channel's whole map (an import of another size).
    Source {
        /// Which channel.
        index: usize,
        /// The map to restore.
        source: MapSource,
    },
}

impl Action {
    /// What the Edit menu calls it.
    pub fn name(&self) -> &'static str {
        match self {
            Action::Paint(_) => "paint stroke",
            Action::Settings(_) => "lattice settings",
            Action::DMax(_) => "d_max",
            Action::Channel { .. } => "channel settings",
            Action::Insert { .. } => "channel removal",
            Action::Remove { .. } => "new channel",
            Action::Source { .. } => "map import",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dab(map: &mut MapImage, texels: &[u32], value: f32) -> HashMap<u32, f32> {
        let mut before = HashMap::new();
        for &i in texels {
            before.insert(i, map.texels[i as usize]);
            map.texels[i as usize] = value;
        }
        before
    }

    #[test]
    fn a_stroke_keeps_only_the_tiles_it_touched_and_swaps_back_exactly() {
        // 70 x 40 texels: 3 x 2 tiles, the last column and row clipped
        let mut map = MapImage::filled(70, 40, 0.0);
        for (i, t) in map.texels.iter_mut().enumerate() {
            *t = i as f32 * 0.001;
        }
        let original = map.texels.clone();
        let mut s = Stroke::new(0);
        // texel (5, 5) in tile 0, (69, 39) in tile 5 (clipped); then tile 0 again
        let b = dab(&mut map, &[5 * 70 + 5, 39 * 70 + 69], 9.0);
        s.record(&map, &b);
        let b = dab(&mut map, &[5 * 70 + 5, 6 * 70 + 6], 7.0);
        s.record(&map, &b);
        assert_eq!(s.tile_count(), 2);
        let painted = map.texels.clone();
        // undo: exactly the original, and the changed texels reported
        let mut changed = s.swap(&mut map);
        changed.sort();
        assert_eq!(map.texels, original);
        assert_eq!(changed, vec![5 * 70 + 5, 6 * 70 + 6, 39 * 70 + 69]);
        // redo: exactly the painted map
        s.swap(&mut map);
        assert_eq!(map.texels, painted);
    }
}

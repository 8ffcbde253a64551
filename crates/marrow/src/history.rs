//! Undo and redo: the document changes the app can take back, and the tiles a paint stroke
//! touched.
//!
//! A paint stroke keeps, for every [`TILE`] x [`TILE`] tile of the map it changed, the tile's
//! texels as they were before the stroke (as Krita and Substance Painter do): a dab that
//! touches a tile the stroke has not touched yet copies that tile once. Undo swaps the stored
//! tiles with the map's, so the same record then redoes the stroke.

use std::collections::BTreeMap;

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
    pub fn record(&mut self, map: &MapImage, before: &crate::brush::Before) {
        // the dab's tiles, each once (a dab has thousands of texels in a few tiles)
        let mut ids: Vec<u32> = Vec::new();
        for &t in before.keys() {
            let id = tile_of(map, t);
            if !ids.contains(&id) {
                ids.push(id);
            }
        }
        // the tiles the stroke has not kept yet, copied, then given the dab's old values
        // (found among these few, not hashed and looked up in the tree once a texel)
        let mut fresh: Vec<(u32, Tile)> = ids
            .into_iter()
            .filter(|id| !self.tiles.contains_key(id))
            .map(|id| (id, copy_tile(map, id)))
            .collect();
        if fresh.is_empty() {
            return;
        }
        for (&texel, &v) in before {
            let id = tile_of(map, texel);
            if let Some((_, tile)) = fresh.iter_mut().find(|f| f.0 == id) {
                let [x0, y0, x1, _] = tile_rect(map, id);
                let (x, y) = (texel % map.width, texel / map.width);
                tile[((y - y0) * (x1 - x0) + (x - x0)) as usize] = v;
            }
        }
        self.tiles.extend(fresh);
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
    /// The texture space the maps are painted in (a generated atlas laid on or taken
    /// off), with every channel's map as it was laid out there.
    PaintSpace {
        /// The atlas to restore (None: the mesh's own texture coordinates).
        atlas: Option<marrow_lattice::Atlas>,
        /// Every channel's source, in order.
        sources: Vec<MapSource>,
    },
    /// A channel's whole map (an import of another size).
    Source {
        /// Which channel.
        index: usize,
        /// The map to restore.
        source: MapSource,
    },
}

fn source_bytes(s: &MapSource) -> usize {
    match s {
        MapSource::Image(m) => m.texels.len() * 4,
        MapSource::Vertex(v) => v.len() * 4,
        MapSource::None => 0,
    }
}

impl Action {
    /// About how many bytes it keeps (the undo list's memory bound weighs these).
    pub fn bytes(&self) -> usize {
        64 + match self {
            Action::Paint(s) => s.tiles.values().map(|t| t.len() * 4 + 32).sum(),
            Action::Insert { source, .. } | Action::Source { source, .. } => source_bytes(source),
            Action::PaintSpace { atlas, sources } => {
                sources.iter().map(source_bytes).sum::<usize>()
                    + atlas
                        .as_ref()
                        .map_or(0, |a| a.uv.len() * 20 + a.triangles.len() * 13)
            }
            _ => 0,
        }
    }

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
            Action::PaintSpace { .. } => "generated atlas",
        }
    }
}

/// How many changes undo keeps.
pub const UNDO_DEPTH: usize = 200;

/// The most memory the undo list keeps (1 GiB): past it the oldest changes go, and the
/// status bar says so.
pub const UNDO_BUDGET: usize = 1 << 30;

/// A change pushed before its effect is known (a rebake): committed when it succeeds (the
/// entry stays), aborted when it fails or is cancelled (the entry goes, wherever it is now).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[must_use = "a transaction is committed or aborted"]
pub struct Transaction(u64);

/// The undo and redo stacks, each change with the id of the document state it leads to, and
/// which state was last saved.
#[derive(Debug)]
pub struct History {
    undo: Vec<(u64, Action)>,
    redo: Vec<(u64, Action)>,
    /// The id the next change gets.
    next_id: u64,
    /// The id of the state last saved or opened (0: the state with no change).
    saved_id: u64,
    /// The memory the undo list may keep, bytes.
    pub budget: usize,
    /// Changes dropped from the oldest end to stay within [`UNDO_DEPTH`] and the budget.
    pub dropped: usize,
    /// The state at the bottom of the undo list: the one the last dropped change led to (0:
    /// nothing dropped, the document as opened).
    floor: u64,
}

impl Default for History {
    fn default() -> History {
        History::new()
    }
}

impl History {
    /// An empty history of a document as it was opened.
    pub fn new() -> History {
        History {
            undo: Vec::new(),
            redo: Vec::new(),
            next_id: 1,
            saved_id: 0,
            budget: UNDO_BUDGET,
            dropped: 0,
            floor: 0,
        }
    }

    /// Adds a change (the redo list is dropped, as in every editor).
    pub fn push(&mut self, a: Action) {
        let _ = self.push_id(a);
    }

    fn push_id(&mut self, a: Action) -> u64 {
        let id = self.next_id;
        self.undo.push((id, a));
        self.next_id += 1;
        self.redo.clear();
        // the newest change always stays, however large
        let mut bytes: usize = self.undo.iter().map(|(_, a)| a.bytes()).sum();
        while self.undo.len() > 1 && (self.undo.len() > UNDO_DEPTH || bytes > self.budget) {
            bytes -= self.undo[0].1.bytes();
            let (gone, _) = self.undo.remove(0);
            self.floor = gone;
            self.dropped += 1;
        }
        id
    }

    /// Adds a change whose effect is still under way.
    pub fn begin(&mut self, a: Action) -> Transaction {
        Transaction(self.push_id(a))
    }

    /// The change under way succeeded: it stays in the history.
    pub fn commit(&mut self, _t: Transaction) {}

    /// The change under way failed or was cancelled: its entry leaves the history (whatever
    /// was done after it stays), as if it had not been asked for.
    pub fn abort(&mut self, t: Transaction) {
        self.undo.retain(|(id, _)| *id != t.0);
        self.redo.retain(|(id, _)| *id != t.0);
    }

    /// Whether the last change is one `same` recognises (for merging a slider drag into one
    /// step).
    pub fn last_is(&self, same: impl Fn(&Action) -> bool) -> bool {
        self.undo.last().is_some_and(|(_, a)| same(a))
    }

    /// Takes the last change out for undoing.
    pub fn take_undo(&mut self) -> Option<(u64, Action)> {
        self.undo.pop()
    }

    /// Puts an undone change's inverse on the redo list.
    pub fn undone(&mut self, id: u64, inverse: Action) {
        self.redo.push((id, inverse));
    }

    /// Takes the last undone change out for redoing.
    pub fn take_redo(&mut self) -> Option<(u64, Action)> {
        self.redo.pop()
    }

    /// Puts a redone change's inverse back on the undo list.
    pub fn redone(&mut self, id: u64, inverse: Action) {
        self.undo.push((id, inverse));
    }

    /// The id of the document's state: the last change's (0: none).
    fn state_id(&self) -> u64 {
        self.undo.last().map_or(self.floor, |e| e.0)
    }

    /// Notes that the document was saved (or opened) in its current state.
    pub fn mark_saved(&mut self) {
        self.saved_id = self.state_id();
    }

    /// Notes that the document has no saved state (recovered work).
    pub fn mark_unsaved(&mut self) {
        self.saved_id = u64::MAX;
    }

    /// Whether the document differs from what was last saved or opened (undoing back to the
    /// saved state makes it clean again).
    pub fn is_modified(&self) -> bool {
        self.state_id() != self.saved_id
    }

    /// What undo would take back, if anything.
    pub fn undo_name(&self) -> Option<&'static str> {
        self.undo.last().map(|e| e.1.name())
    }

    /// What redo would bring back, if anything.
    pub fn redo_name(&self) -> Option<&'static str> {
        self.redo.last().map(|e| e.1.name())
    }

    /// The memory the undo list keeps now, bytes.
    pub fn undo_bytes(&self) -> usize {
        self.undo.iter().map(|(_, a)| a.bytes()).sum()
    }

    /// How many changes undo can take back.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    /// Whether redo has anything to bring back.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_undo_list_stays_within_its_memory_and_says_what_it_dropped() {
        let map = MapImage::filled(256, 256, 0.5);
        // a stroke over one 32 x 32 tile keeps 4 KiB of texels
        let stroke = |tile_x: u32| {
            let mut s = Stroke::new(0);
            let texel = tile_x * TILE;
            s.record(&map, &std::iter::once((texel, 0.5f32)).collect());
            s
        };
        let one = Action::Paint(stroke(0)).bytes();
        assert!(one > 4096 && one < 4096 + 256, "{one}");
        let mut h = History::new();
        h.budget = 5 * one;
        for k in 0..8 {
            h.push(Action::Paint(stroke(k % 8)));
        }
        assert_eq!(h.undo_len(), 5, "the oldest went");
        assert_eq!(h.dropped, 3);
        assert!(h.undo_bytes() <= h.budget);
        // undoing all that is left does not reach the document as opened
        while h.take_undo().is_some() {}
        assert!(h.is_modified(), "three changes are still applied");
        // a single change over the budget is kept (the newest always is)
        let mut h = History::new();
        h.budget = 10;
        h.push(Action::Paint(stroke(1)));
        assert_eq!(h.undo_len(), 1);
        assert_eq!(h.dropped, 0);
    }

    use super::*;

    fn dab(map: &mut MapImage, texels: &[u32], value: f32) -> crate::brush::Before {
        let mut before = crate::brush::Before::default();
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

    #[test]
    fn an_aborted_change_leaves_the_history_even_after_later_changes() {
        let mut h = History::new();
        assert!(!h.is_modified());
        let t = h.begin(Action::DMax(None));
        // paint during the change under way
        h.push(Action::Paint(Stroke::new(0)));
        h.abort(t);
        assert_eq!(h.undo_len(), 1);
        assert_eq!(h.undo_name(), Some("paint stroke"));
        // undo back to the saved state makes the document clean again; redo dirties it
        let (id, a) = h.take_undo().unwrap();
        assert!(!h.is_modified());
        h.undone(id, a);
        let (id, a) = h.take_redo().unwrap();
        h.redone(id, a);
        assert!(h.is_modified());
        h.mark_saved();
        assert!(!h.is_modified());
        // a committed change stays
        let t = h.begin(Action::DMax(Some(3)));
        h.commit(t);
        assert_eq!(h.undo_name(), Some("d_max"));
        h.mark_unsaved();
        assert!(h.is_modified());
    }
}

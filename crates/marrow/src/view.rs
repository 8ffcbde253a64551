//! What the window shows and how: the camera, the cross-section, the field and colormap, the
//! slices, the map view's window, the layout, and what lies under the pointer. Nothing here
//! changes the document.

use marrow_lattice::Lattice;
use marrow_viewer::{Camera, Cursor, Cut, Field, Pick, Picker, View, ViewPreset};

/// The whole map, in texture coordinates.
pub const FULL_UV: egui::Rect = egui::Rect {
    min: egui::pos2(0.0, 0.0),
    max: egui::pos2(1.0, 1.0),
};

/// A square window on the map kept inside it.
pub fn clamp_uv_view(v: egui::Rect) -> egui::Rect {
    let size = v.width().clamp(1.0 / 64.0, 1.0);
    let min = egui::pos2(
        v.min.x.clamp(0.0, 1.0 - size),
        v.min.y.clamp(0.0, 1.0 - size),
    );
    egui::Rect::from_min_size(min, egui::vec2(size, size))
}

/// What the middle of the window shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The 3D view (the map is in the side panel).
    Model,
    /// The 3D view and a large map side by side.
    Split,
    /// A large map.
    Map,
}

/// The UV layout image for a view window and pixel size.
pub type UvOverlay = ((egui::Rect, [usize; 2]), egui::TextureHandle);

/// The view state.
pub struct ViewState {
    /// The channel painted and shown.
    pub channel: usize,
    /// Picking on the skin.
    pub picker: Picker,
    /// The 3D view's camera.
    pub camera: Camera,
    /// Cross-section on.
    pub cut_on: bool,
    /// Axis of the cut plane.
    pub cut_axis: usize,
    /// Where the cut plane lies across the skin, in [0, 1].
    pub cut_fraction: f32,
    /// What the cut face and the slices show.
    pub field: Field,
    /// The diverging colormap instead of viridis.
    pub diverging: bool,
    /// Triangle edges over the skin.
    pub wireframe: bool,
    /// The skinning-only pose as a ghost wireframe while the simulation plays.
    pub ghost: bool,
    /// The skin shows the secondary motion instead of the map.
    pub skin_values: bool,
    /// The skin as drawn while the simulation moves it (None: at rest): picking and the
    /// brush cursor follow it, dabs paint the rest skin under it.
    pub moved: Option<Vec<[f32; 3]>>,
    /// The timeline's generation `moved` was taken at (it is refreshed only when a pick
    /// needs it: the drawn copy is deformed on the GPU).
    pub moved_generation: Option<u64>,
    /// The site index of each slice.
    pub slice: [usize; 3],
    /// What the middle of the window shows.
    pub layout: Layout,
    /// The part of the map the texture view shows (texture coordinates).
    pub tex_view: egui::Rect,
    /// Where the texture view was drawn last (screen points).
    pub tex_rect: Option<egui::Rect>,
    /// The UV layout drawn for a view window and pixel size.
    pub uv_overlay: Option<UvOverlay>,
    /// The map view's texture (None: to be made from the map).
    pub map_texture: Option<egui::TextureHandle>,
    /// The texture holds every `map_step`-th texel of the map (1 unless the map is wider
    /// than the GPU's largest texture).
    pub map_step: u32,
    /// The skin under the pointer in the 3D view.
    pub hover: Option<Pick>,
    /// The texture coordinates under the pointer in the texture view.
    pub texture_hover: Option<[f64; 2]>,
    /// What lies under the pointer in a slice view: (axis, site).
    pub slice_hover: Option<(usize, [usize; 3])>,
}

impl ViewState {
    /// The view of a freshly opened `lattice`.
    pub fn new(lattice: &Lattice) -> ViewState {
        let skin = &lattice.geometry.skin;
        let dims = lattice.geometry.grid.dims;
        ViewState {
            channel: 0,
            picker: Picker::new(skin),
            camera: Camera::framing(skin.lo, skin.hi, ViewPreset::Front),
            cut_on: false,
            cut_axis: 2,
            cut_fraction: 0.5,
            field: Field::Value(0),
            diverging: false,
            wireframe: false,
            ghost: false,
            skin_values: false,
            moved: None,
            moved_generation: None,
            slice: [dims[0] / 2, dims[1] / 2, dims[2] / 2],
            layout: Layout::Model,
            tex_view: FULL_UV,
            tex_rect: None,
            uv_overlay: None,
            map_texture: None,
            map_step: 1,
            hover: None,
            texture_hover: None,
            slice_hover: None,
        }
    }

    /// After the lattice was replaced (a rebake): picking and slices follow it.
    pub fn follow(&mut self, lattice: &Lattice) {
        self.picker = Picker::new(&lattice.geometry.skin);
        let dims = lattice.geometry.grid.dims;
        self.slice = [dims[0] / 2, dims[1] / 2, dims[2] / 2];
    }

    /// A new document: everything as for a fresh window but the layout, the colormap and
    /// the cross-section's settings.
    pub fn reset(&mut self, lattice: &Lattice) {
        *self = ViewState {
            layout: self.layout,
            diverging: self.diverging,
            wireframe: self.wireframe,
            cut_on: self.cut_on,
            cut_axis: self.cut_axis,
            cut_fraction: self.cut_fraction,
            ..ViewState::new(lattice)
        };
    }

    /// The cross-section, when it is on.
    pub fn cut(&self, lattice: &Lattice) -> Option<Cut> {
        let (lo, hi) = (lattice.geometry.skin.lo, lattice.geometry.skin.hi);
        let a = self.cut_axis;
        self.cut_on.then(|| Cut {
            axis: a,
            position: (lo[a] + self.cut_fraction as f64 * (hi[a] - lo[a])) as f32,
            above: true,
        })
    }

    /// The renderers' view at `size` pixels, the brush cursor of `radius` at the hovered
    /// point.
    pub fn view(&self, lattice: &Lattice, size: [u32; 2], show_map: bool, radius: f64) -> View {
        let mut v = View::new(self.camera, size);
        v.cut = self.cut(lattice);
        v.show_map = show_map;
        v.diverging = self.diverging;
        v.wireframe = self.wireframe;
        v.ghost = self.ghost;
        v.skin_values = self.skin_values;
        v.cursor = self.hover.map(|p| Cursor {
            centre: self.shown(lattice, &p).map(|x| x as f32),
            normal: p.normal.map(|x| x as f32),
            radius: radius as f32,
        });
        v
    }

    /// Brings [`ViewState::moved`] up to the timeline's pose, where it changed since.
    pub fn refresh_moved(&mut self, playback: &crate::playback::Playback) {
        if self.moved_generation != Some(playback.generation) {
            self.moved = playback.moved_positions();
            self.moved_generation = Some(playback.generation);
        }
    }

    /// The skin under `pixel` of a view `px` pixels large, unless the cut face hides it (no
    /// painting through the cross-section).
    pub fn pick_surface(&self, lattice: &Lattice, pixel: [f32; 2], px: [u32; 2]) -> Option<Pick> {
        let cut = self.cut(lattice);
        let skin = &lattice.geometry.skin;
        let hit = match &self.moved {
            Some(m) => self
                .picker
                .pick_moved(skin, m, &self.camera, pixel, px, cut)?,
            None => self.picker.pick(skin, &self.camera, pixel, px, cut)?,
        };
        if let Some(cut) = cut {
            let (o, d) = self.camera.ray(pixel, px);
            let a = cut.axis;
            if d[a].abs() > 1e-12 {
                let t = (cut.position as f64 - o[a]) / d[a];
                let q = [0, 1, 2].map(|k| o[k] + t * d[k]);
                let g = &lattice.geometry;
                let ijk = [0, 1, 2].map(|k| ((q[k] - g.grid.origin[k]) / g.grid.cell_size).floor());
                let in_grid = ijk
                    .iter()
                    .zip(g.grid.dims)
                    .all(|(&c, n)| c >= 0.0 && (c as usize) < n);
                let inside = in_grid && g.rank_at(g.grid.linear(ijk.map(|c| c as usize))).is_some();
                if t > 0.0 && t < crate::tools::distance(self.shown(lattice, &hit), o) && inside {
                    return None;
                }
            }
        }
        Some(hit)
    }

    /// Where a pick lies on the skin as drawn (moved by the simulation, or at rest).
    pub fn shown(&self, lattice: &Lattice, hit: &Pick) -> [f64; 3] {
        let Some(m) = &self.moved else {
            return hit.world;
        };
        let tri = lattice.geometry.skin.mesh.triangles[hit.triangle as usize];
        let mut p = [0.0; 3];
        for c in 0..3 {
            for a in 0..3 {
                p[a] += hit.bary[c] * m[tri[c] as usize][a] as f64;
            }
        }
        p
    }
}

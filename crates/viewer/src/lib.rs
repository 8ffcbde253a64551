//! # marrow-viewer
//!
//! Marrow's renderer, on wgpu: the skin lit with its material map through a colormap, an
//! axis-aligned cross-section whose cut face shows a lattice field as crisp cells, 2D slice
//! images for the slice panels, a wireframe overlay and the brush cursor; picking from a
//! pixel to the skin. It depends on wgpu and the lattice crate, not on egui or winit (a test
//! checks it): the shell hosts [`SceneRenderer::draw`] in an egui paint callback, and the
//! same renderer draws offscreen for tests and `marrow render`.
//!
//! WGSL lives in `shaders/` (one file per pass, plus `common.wgsl` prepended to each);
//! `gpu_data.rs` mirrors its structs.

mod camera;
mod colormap;
mod deform;
mod display;
mod field;
mod gpu;
mod gpu_data;
mod pick;
mod pipeline;
mod pose;
mod scene;
mod slice;
mod view;

pub use camera::{Camera, ViewPreset};
pub use colormap::{colormap_u8, diverging_u8, viridis_u8, LUT_SIZE};
pub use deform::{Deformation, Shown, SkinBinding};
pub use display::{
    display_step, drawn_rect, drawn_size, map_step, map_texels_strided, shown_grid,
    FIELD_TEXEL_BUDGET,
};
pub use field::{legend, texel, texels_in_box, texels_strided, Field, Legend};
pub use gpu::{read_texture, Gpu, Offscreen, DEPTH_FORMAT, OFFSCREEN_FORMAT};
pub use gpu_data::{FrameUniform, SliceUniform, Vertex};
pub use pick::{Pick, Picker};
pub use pipeline::shader_source;
pub use pose::moved_vertices;
pub use scene::SceneRenderer;
pub use slice::SliceRenderer;
pub use view::{Cursor, Cut, View};

/// The WGSL of every pass, prelude included, by file name (for validation).
pub fn all_shaders() -> Vec<(&'static str, String)> {
    vec![
        ("mesh.wgsl", shader_source(pipeline::MESH)),
        ("cut.wgsl", shader_source(pipeline::CUT)),
        ("lines.wgsl", shader_source(pipeline::LINES)),
        ("slice.wgsl", shader_source(pipeline::SLICE)),
        // compute passes, standalone (no frame uniform)
        ("deform.wgsl", deform::DEFORM.to_string()),
        ("normals.wgsl", deform::NORMALS.to_string()),
    ]
}

/// What can go wrong in the viewer.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No GPU adapter (not even lavapipe).
    #[error("no graphics adapter found ({0}); install Mesa's Vulkan drivers (Debian: mesa-vulkan-drivers)")]
    NoAdapter(String),
}

/// Renders a view offscreen and returns its RGBA8 pixels (rows top to bottom).
pub fn render_to_pixels(gpu: &Gpu, scene: &SceneRenderer, view: &View) -> Vec<u8> {
    let target = Offscreen::new(gpu, view.size);
    scene.render(gpu, &target.color_view, &target.depth_view, view);
    target.read(gpu)
}

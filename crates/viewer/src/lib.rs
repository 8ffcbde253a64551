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

/// The diverging (cool-warm) colormap of `common.wgsl`, evaluated on the CPU, as 8-bit RGB.
pub fn diverging_u8(t: f32) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0);
    let (cold, mid, warm) = (
        [0.230f32, 0.299, 0.754],
        [0.865f32, 0.865, 0.865],
        [0.706f32, 0.016, 0.150],
    );
    let mix = |a: [f32; 3], b: [f32; 3], s: f32| [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * s);
    let c = if x < 0.5 {
        mix(cold, mid, x * 2.0)
    } else {
        mix(mid, warm, (x - 0.5) * 2.0)
    };
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// The colormap views use (viridis, or the diverging one), on the CPU, as 8-bit RGB.
pub fn colormap_u8(t: f32, diverging: bool) -> [u8; 3] {
    if diverging {
        diverging_u8(t)
    } else {
        viridis_u8(t)
    }
}

/// The viridis colormap of `common.wgsl`, evaluated on the CPU, as 8-bit RGB.
pub fn viridis_u8(t: f32) -> [u8; 3] {
    let c: [[f32; 3]; 7] = [
        [0.277_727_33, 0.005_407_344_5, 0.334_099_8],
        [0.105_093_04, 1.404_613_5, 1.384_590_2],
        [-0.330_861_83, 0.214_847_56, 0.095_095_16],
        [-4.634_230_6, -5.799_101, -19.332_441],
        [6.228_27, 14.179_933, 56.690_55],
        [4.776_385, -13.745_146, -65.353_03],
        [-5.435_456, 4.645_852_6, 26.312_435],
    ];
    let x = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|k| {
        let v = c[0][k]
            + x * (c[1][k]
                + x * (c[2][k] + x * (c[3][k] + x * (c[4][k] + x * (c[5][k] + x * c[6][k])))));
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    })
}

/// Renders a view offscreen and returns its RGBA8 pixels (rows top to bottom).
pub fn render_to_pixels(gpu: &Gpu, scene: &SceneRenderer, view: &View) -> Vec<u8> {
    let target = Offscreen::new(gpu, view.size);
    scene.render(gpu, &target.color_view, &target.depth_view, view);
    target.read(gpu)
}

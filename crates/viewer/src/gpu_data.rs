//! GPU-side structs, mirroring the WGSL in `shaders/common.wgsl` (keep in sync).

use bytemuck::{Pod, Zeroable};

/// Per-frame uniforms (`Frame` in common.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct FrameUniform {
    /// World to clip space.
    pub clip_from_world: [[f32; 4]; 4],
    /// Eye position (world), w unused.
    pub eye_world: [f32; 4],
    /// Direction towards the light (world), w: ambient term.
    pub light: [f32; 4],
    /// Axis (negative: no cut), plane position (world), side cut away (+1: above), unused.
    pub cut: [f32; 4],
    /// Colormap, field is rgb, skin shows the map, wireframe.
    pub display: [f32; 4],
    /// Corner of site (0, 0, 0) (world), cell size.
    pub grid_origin: [f32; 4],
    /// Lattice dimensions, w unused.
    pub grid_dims: [u32; 4],
    /// Skin colour where no map is shown.
    pub base_color: [f32; 4],
    /// Brush centre (world), radius (0: none).
    pub cursor: [f32; 4],
    /// Surface normal at the brush centre.
    pub cursor_normal: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<FrameUniform>() == 208);

/// The frame uniform's buffer: [`FrameUniform`], written every frame, followed by the
/// colormaps' tables (`colormaps` in common.wgsl's `Frame`), written once here.
pub(crate) fn frame_buffer(gpu: &crate::Gpu, label: &str) -> wgpu::Buffer {
    let tables: &[u8] = bytemuck::cast_slice(&crate::colormap::tables()[..]);
    let per_frame = std::mem::size_of::<FrameUniform>() as u64;
    let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: per_frame + tables.len() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    gpu.queue.write_buffer(&buf, per_frame, tables);
    buf
}

/// One skin vertex (`VertexIn` in mesh.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Vertex {
    /// World position.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// TEXCOORD_0 (NaN where the part has none).
    pub uv: [f32; 2],
}

const _: () = assert!(std::mem::size_of::<Vertex>() == 32);

/// The slice pass's uniform (`Slice` in slice.wgsl).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct SliceUniform {
    /// Axis, site index along it, unused, unused.
    pub axis_index: [u32; 4],
}

//! The passes' WGSL and how a render pipeline is built from it (shared by the 3D view and
//! the slices).

use crate::gpu::{Gpu, DEPTH_FORMAT};

pub(crate) const COMMON: &str = include_str!("../../../shaders/common.wgsl");
pub(crate) const MESH: &str = include_str!("../../../shaders/mesh.wgsl");
pub(crate) const CUT: &str = include_str!("../../../shaders/cut.wgsl");
pub(crate) const LINES: &str = include_str!("../../../shaders/lines.wgsl");
pub(crate) const SLICE: &str = include_str!("../../../shaders/slice.wgsl");

/// A pass's WGSL: the shared prelude, then the pass's own file.
pub fn shader_source(pass: &str) -> String {
    format!("{COMMON}\n{pass}")
}

/// A bind group layout: the frame uniform (binding 0), and where `texture` is given a float
/// texture of that dimension (binding 1) for the fragment stage.
pub(crate) fn bind_layout(
    gpu: &Gpu,
    label: &str,
    texture: Option<wgpu::TextureViewDimension>,
) -> wgpu::BindGroupLayout {
    let mut entries = vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }];
    if let Some(dim) = texture {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: 1,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: dim,
                multisampled: false,
            },
            count: None,
        });
    }
    gpu.device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &entries,
        })
}

pub(crate) struct PipelineSpec<'a> {
    pub label: &'a str,
    pub source: &'a str,
    pub layout: &'a wgpu::BindGroupLayout,
    pub vs: &'a str,
    pub buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    pub topology: wgpu::PrimitiveTopology,
    pub depth_write: bool,
    pub depth_compare: wgpu::CompareFunction,
    pub blend: Option<wgpu::BlendState>,
    pub format: wgpu::TextureFormat,
    pub depth: bool,
}

pub(crate) fn pipeline(gpu: &Gpu, s: PipelineSpec) -> wgpu::RenderPipeline {
    let module = gpu
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(s.label),
            source: wgpu::ShaderSource::Wgsl(shader_source(s.source).into()),
        });
    let layout = gpu
        .device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(s.label),
            bind_group_layouts: &[Some(s.layout)],
            immediate_size: 0,
        });
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(s.label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some(s.vs),
                compilation_options: Default::default(),
                buffers: s.buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: s.topology,
                ..Default::default()
            },
            depth_stencil: s.depth.then_some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(s.depth_write),
                depth_compare: Some(s.depth_compare),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    // see `finish` in common.wgsl
                    constants: &[("SRGB_TARGET", f64::from(u8::from(s.format.is_srgb())))],
                    ..Default::default()
                },
                targets: &[Some(wgpu::ColorTargetState {
                    format: s.format,
                    blend: s.blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
}

//! 2D images of lattice slices (the shell's slice panels, as in 3D Slicer): one pixel block
//! per site, nearest, the image's x along the next axis after the slice's and its y (upwards)
//! along the one after that.

use wgpu::util::DeviceExt;

use crate::gpu::{Gpu, Offscreen};
use crate::gpu_data::SliceUniform;
use crate::pipeline::{pipeline, PipelineSpec, SLICE};
use crate::scene::SceneRenderer;
use crate::view::View;

/// Renders slices of a [`SceneRenderer`]'s field texture.
pub struct SliceRenderer {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    frame_buf: wgpu::Buffer,
    slice_buf: wgpu::Buffer,
    bind_group: Option<wgpu::BindGroup>,
}

impl SliceRenderer {
    /// Pipelines for targets of `format`.
    pub fn new(gpu: &Gpu, format: wgpu::TextureFormat) -> SliceRenderer {
        SliceRenderer::for_pass(gpu, format, false)
    }

    /// For a pass with a depth attachment (`depth`: an egui pass with a depth buffer), which
    /// the slice neither tests nor writes.
    pub fn for_pass(gpu: &Gpu, format: wgpu::TextureFormat, depth: bool) -> SliceRenderer {
        let uniform = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("slice"),
                entries: &[
                    uniform(0),
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D3,
                            multisampled: false,
                        },
                        count: None,
                    },
                    uniform(2),
                ],
            });
        let pipeline = pipeline(
            gpu,
            PipelineSpec {
                label: "slice",
                source: SLICE,
                layout: &layout,
                vs: "vs_main",
                buffers: &[],
                topology: wgpu::PrimitiveTopology::TriangleList,
                depth_write: false,
                depth_compare: wgpu::CompareFunction::Always,
                blend: None,
                format,
                depth,
            },
        );
        let frame_buf = crate::gpu_data::frame_buffer(gpu, "slice frame");
        let slice_buf = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("slice"),
                contents: bytemuck::bytes_of(&SliceUniform { axis_index: [0; 4] }),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
        SliceRenderer {
            pipeline,
            layout,
            frame_buf,
            slice_buf,
            bind_group: None,
        }
    }

    /// Size in sites (width, height) of a slice across `axis`.
    pub fn slice_dims(scene: &SceneRenderer, axis: usize) -> [u32; 2] {
        let d = scene.grid_dims();
        [d[(axis + 1) % 3] as u32, d[(axis + 2) % 3] as u32]
    }

    /// Writes the uniforms of slice `index` across `axis` (before [`SliceRenderer::draw`]).
    pub fn prepare(
        &mut self,
        gpu: &Gpu,
        scene: &SceneRenderer,
        view: &View,
        axis: usize,
        index: usize,
    ) {
        gpu.queue.write_buffer(
            &self.frame_buf,
            0,
            bytemuck::bytes_of(&scene.frame_uniform(view)),
        );
        gpu.queue.write_buffer(
            &self.slice_buf,
            0,
            bytemuck::bytes_of(&SliceUniform {
                // the lattice's slice `index` in the texture's grid
                axis_index: [axis as u32, (index / scene.display_steps().0) as u32, 0, 0],
            }),
        );
        self.bind_group = Some(gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("slice"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.frame_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&scene.field_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.slice_buf.as_entire_binding(),
                },
            ],
        }));
    }

    /// Draws the prepared slice over the pass's viewport.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if let Some(bg) = &self.bind_group {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..3, 0..1);
        }
    }

    /// Draws slice `index` across `axis` into `target` (clearing it).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        scene: &SceneRenderer,
        view: &View,
        axis: usize,
        index: usize,
        target: &wgpu::TextureView,
    ) {
        self.prepare(gpu, scene, view, axis, index);
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("slice"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.draw(&mut pass);
        }
        gpu.queue.submit([enc.finish()]);
    }

    /// Renders slice `index` across `axis` at `pixels_per_site` and reads it back (RGBA8).
    pub fn render_to_pixels(
        &mut self,
        gpu: &Gpu,
        scene: &SceneRenderer,
        view: &View,
        axis: usize,
        index: usize,
        pixels_per_site: u32,
    ) -> (Vec<u8>, [u32; 2]) {
        let d = Self::slice_dims(scene, axis);
        let size = [d[0] * pixels_per_site, d[1] * pixels_per_site];
        let target = Offscreen::new(gpu, size);
        self.render(gpu, scene, view, axis, index, &target.color_view);
        (target.read(gpu), size)
    }
}

impl SceneRenderer {
    /// Dimensions of the grid the field texture holds (the lattice's unless it exceeds the
    /// adapter: [`SceneRenderer::display_steps`]).
    pub fn grid_dims(&self) -> [usize; 3] {
        self.shown_grid().dims
    }
}

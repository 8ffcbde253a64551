//! The 3D view: the skin (lit, with the material map through a colormap), the
//! cross-section's cut face showing a lattice field, the wireframe and the brush cursor.
//! Long-lived: it owns its pipelines and GPU copies of the mesh, the map and the lattice
//! field; per frame it takes a plain [`View`].

use glam::Vec3;
use marrow_lattice::{Lattice, MapImage};
use wgpu::util::DeviceExt;

use crate::display::{self, ordinal, FIELD_TEXEL_BUDGET};
use crate::field::{self, Field, Legend};
use crate::gpu::Gpu;
use crate::gpu_data::{FrameUniform, Vertex};
use crate::pipeline::{bind_layout, pipeline, PipelineSpec, CUT, LINES, MESH};
use crate::view::View;

mod skin;

pub(crate) use skin::DrawnSkin;

/// The map's drawn size, texels and stride within the adapter's 2D limit.
fn map_texels(map: Option<&MapImage>, max_2d: u32) -> (u32, u32, Vec<f32>, u32) {
    match map {
        Some(m) => {
            let step = display::map_step(m, max_2d);
            let [w, h] = display::drawn_size(m, step);
            (
                w,
                h,
                display::map_texels_strided(m, step, [0, 0, w, h]),
                step,
            )
        }
        None => (1, 1, vec![0.0], 1),
    }
}

/// The 3D view's renderer.
pub struct SceneRenderer {
    frame_buf: wgpu::Buffer,
    mesh_pipeline: wgpu::RenderPipeline,
    cut_pipeline: wgpu::RenderPipeline,
    wire_pipeline: wgpu::RenderPipeline,
    cursor_pipeline: wgpu::RenderPipeline,
    mesh_layout: wgpu::BindGroupLayout,
    mesh_bg: wgpu::BindGroup,
    field_bg: wgpu::BindGroup,
    lines_bg: wgpu::BindGroup,
    vertex_buf: wgpu::Buffer,
    /// The skin as drawn at rest (what [`SceneRenderer::set_pose`] moves), its vertices
    /// split where a generated atlas's charts meet.
    drawn: skin::DrawnSkin,
    /// The skinning-only pose drawn as a ghost wireframe (made on first use), and whether
    /// the pose set last has one.
    ghost_buf: Option<wgpu::Buffer>,
    ghost_shown: bool,
    /// The GPU deformer of the moving skin, once a binding is given, and the caller's
    /// number for that binding.
    deformer: Option<(crate::deform::Deformer, u64)>,
    index_buf: wgpu::Buffer,
    index_count: u32,
    edge_buf: wgpu::Buffer,
    edge_count: u32,
    map_tex: wgpu::Texture,
    map_size: [u32; 2],
    /// The map is drawn at every `map_step`-th texel (1 unless it exceeds the adapter).
    map_step: u32,
    pub(crate) field_tex: wgpu::Texture,
    pub(crate) field_view: wgpu::TextureView,
    field: Field,
    grid: marrow_lattice::Grid,
    /// The field texture holds every `field_step`-th site (1 unless the lattice exceeds the
    /// adapter's 3D texture limit: [`display::display_step`]).
    field_step: usize,
    /// The skin's bounding box (world).
    pub bounds: ([f64; 3], [f64; 3]),
    /// Bytes uploaded since creation (tests check that partial updates stay partial).
    pub uploaded_bytes: u64,
}

impl SceneRenderer {
    /// Uploads the lattice's skin, the map of `map_channel` (if it has an image map) and
    /// `field`, and builds the pipelines for targets of `format`.
    pub fn new(
        gpu: &Gpu,
        format: wgpu::TextureFormat,
        lat: &Lattice,
        map_channel: Option<usize>,
        field: Field,
    ) -> SceneRenderer {
        let map = map_channel.and_then(|c| match lat.source(c) {
            Ok(marrow_lattice::MapSource::Image(img)) => Some(img),
            _ => None,
        });
        SceneRenderer::with_map(gpu, format, lat, map, field)
    }

    /// [`SceneRenderer::new`] with the map given directly.
    pub fn with_map(
        gpu: &Gpu,
        format: wgpu::TextureFormat,
        lat: &Lattice,
        map: Option<&MapImage>,
        field: Field,
    ) -> SceneRenderer {
        let limits = gpu.device.limits();
        let skin = &lat.geometry.skin;
        let drawn = skin::DrawnSkin::new(skin);
        let (vertices, indices) = (drawn.vertices(), drawn.indices());
        let mut edges: Vec<[u32; 2]> = indices
            .chunks_exact(3)
            .flat_map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]];
                [
                    [a.min(b), a.max(b)],
                    [b.min(c), b.max(c)],
                    [c.min(a), c.max(a)],
                ]
            })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let dev = &gpu.device;
        let vertex_buf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("skin vertices"),
            contents: bytemuck::cast_slice(vertices),
            // storage: the deformer writes it; copy source: tests read back what is drawn
            usage: wgpu::BufferUsages::VERTEX
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC,
        });
        let index_buf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("skin triangles"),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let edge_buf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("skin edges"),
            contents: bytemuck::cast_slice(&edges),
            usage: wgpu::BufferUsages::INDEX,
        });
        let frame_buf = crate::gpu_data::frame_buffer(gpu, "frame");
        let grid = lat.geometry.grid;
        let field_step = display::display_step(
            &grid.dims,
            limits.max_texture_dimension_3d,
            FIELD_TEXEL_BUDGET,
        );
        let shown = display::shown_grid(&grid, field_step);
        let field_tex = dev.create_texture(&wgpu::TextureDescriptor {
            label: Some("lattice field"),
            size: wgpu::Extent3d {
                width: shown.dims[0] as u32,
                height: shown.dims[1] as u32,
                depth_or_array_layers: shown.dims[2] as u32,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let field_view = field_tex.create_view(&Default::default());
        let mesh_layout = bind_layout(gpu, "mesh", Some(wgpu::TextureViewDimension::D2));
        let field_layout = bind_layout(gpu, "field", Some(wgpu::TextureViewDimension::D3));
        let lines_layout = bind_layout(gpu, "lines", None);
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
        };
        let position_only = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        };
        let spec =
            |label, source, layout, vs, buffers, topology, depth_write, depth_compare, blend| {
                PipelineSpec {
                    label,
                    source,
                    layout,
                    vs,
                    buffers,
                    topology,
                    depth_write,
                    depth_compare,
                    blend,
                    format,
                    depth: true,
                }
            };
        use wgpu::{CompareFunction as C, PrimitiveTopology as T};
        let vertex_layouts = [Some(vertex_layout)];
        let position_layouts = [Some(position_only)];
        let mesh_pipeline = pipeline(
            gpu,
            spec(
                "skin",
                MESH,
                &mesh_layout,
                "vs_main",
                &vertex_layouts,
                T::TriangleList,
                true,
                C::Less,
                None,
            ),
        );
        let cut_pipeline = pipeline(
            gpu,
            spec(
                "cut face",
                CUT,
                &field_layout,
                "vs_main",
                &[],
                T::TriangleList,
                true,
                C::Less,
                None,
            ),
        );
        let alpha = Some(wgpu::BlendState::ALPHA_BLENDING);
        let wire_pipeline = pipeline(
            gpu,
            spec(
                "wireframe",
                LINES,
                &lines_layout,
                "vs_wire",
                &position_layouts,
                T::LineList,
                false,
                C::LessEqual,
                alpha,
            ),
        );
        let cursor_pipeline = pipeline(
            gpu,
            spec(
                "brush cursor",
                LINES,
                &lines_layout,
                "vs_cursor",
                &[],
                T::LineStrip,
                false,
                C::Always,
                None,
            ),
        );
        let (mw, mh, texels, map_step) = map_texels(map, limits.max_texture_dimension_2d);
        let (map_tex, mesh_bg) = Self::make_map(gpu, &mesh_layout, &frame_buf, mw, mh);
        let field_bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("field"),
            layout: &field_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&field_view),
                },
            ],
        });
        let lines_bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lines"),
            layout: &lines_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buf.as_entire_binding(),
            }],
        });
        let mut s = SceneRenderer {
            frame_buf,
            mesh_pipeline,
            cut_pipeline,
            wire_pipeline,
            cursor_pipeline,
            mesh_layout,
            mesh_bg,
            field_bg,
            lines_bg,
            vertex_buf,
            index_count: indices.len() as u32,
            drawn,
            ghost_buf: None,
            ghost_shown: false,
            deformer: None,
            index_buf,
            edge_buf,
            edge_count: (edges.len() * 2) as u32,
            map_tex,
            map_size: [mw, mh],
            map_step,
            field_tex,
            field_view,
            field,
            grid,
            field_step,
            bounds: (skin.lo, skin.hi),
            uploaded_bytes: 0,
        };
        s.write_map_rect(gpu, &texels, mw, [0, 0, mw, mh]);
        s.set_field(gpu, lat, field);
        s
    }

    fn make_map(
        gpu: &Gpu,
        layout: &wgpu::BindGroupLayout,
        frame_buf: &wgpu::Buffer,
        w: u32,
        h: u32,
    ) -> (wgpu::Texture, wgpu::BindGroup) {
        let tex = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("material map"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = tex.create_view(&Default::default());
        let bg = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mesh"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
            ],
        });
        (tex, bg)
    }

    /// Replaces the map shown on the skin (a new texture where the size changes).
    pub fn set_map(&mut self, gpu: &Gpu, map: Option<&MapImage>) {
        let max_2d = gpu.device.limits().max_texture_dimension_2d;
        let (w, h, texels, step) = map_texels(map, max_2d);
        self.map_step = step;
        if [w, h] != self.map_size {
            let (tex, bg) = Self::make_map(gpu, &self.mesh_layout, &self.frame_buf, w, h);
            self.map_tex = tex;
            self.mesh_bg = bg;
            self.map_size = [w, h];
        }
        self.write_map_rect(gpu, &texels, w, [0, 0, w, h]);
    }

    /// Uploads the texels `x0..x1` by `y0..y1` of `map` in place (a brush dab's dirty rectangle).
    pub fn update_map_rect(&mut self, gpu: &Gpu, map: &MapImage, rect: [u32; 4]) {
        if let Some(r) = display::drawn_rect(map, rect, self.map_step) {
            let sub = display::map_texels_strided(map, self.map_step, r);
            self.write_map_rect(gpu, &sub, r[2] - r[0], r);
        }
    }

    fn write_map_rect(&mut self, gpu: &Gpu, texels: &[f32], row_len: u32, rect: [u32; 4]) {
        let bytes: &[u8] = bytemuck::cast_slice(texels);
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.map_tex,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: rect[0],
                    y: rect[1],
                    z: 0,
                },
                aspect: wgpu::TextureAspect::All,
            },
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_len * 4),
                rows_per_image: Some(rect[3] - rect[1]),
            },
            wgpu::Extent3d {
                width: rect[2] - rect[0],
                height: rect[3] - rect[1],
                depth_or_array_layers: 1,
            },
        );
        self.uploaded_bytes += bytes.len() as u64;
    }

    /// Shows `field` (uploads the whole lattice) and returns its legend.
    pub fn set_field(&mut self, gpu: &Gpu, lat: &Lattice, field: Field) -> Legend {
        self.field = field;
        let d = self.grid.dims;
        self.update_field_box(gpu, lat, [0, 0, 0], [d[0] - 1, d[1] - 1, d[2] - 1]);
        field::legend(lat, field)
    }

    /// Every how many sites the field texture holds one (1 unless the lattice exceeds the
    /// adapter's 3D texture limit or [`FIELD_TEXEL_BUDGET`]), and likewise for the map's
    /// texels: what is drawn is that much coarser.
    pub fn display_steps(&self) -> (usize, u32) {
        (self.field_step, self.map_step)
    }

    /// A line saying what is drawn coarser than it is and why (None when nothing is).
    pub fn display_note(&self, gpu: &Gpu) -> Option<String> {
        let l = gpu.device.limits();
        let mut parts = Vec::new();
        if self.field_step > 1 {
            parts.push(format!(
                "the lattice is drawn at every {} site (this GPU's 3D textures stop at {} texels a side)",
                ordinal(self.field_step),
                l.max_texture_dimension_3d
            ));
        }
        if self.map_step > 1 {
            parts.push(format!(
                "the map is drawn at every {} texel (this GPU's textures stop at {} texels a side)",
                ordinal(self.map_step as usize),
                l.max_texture_dimension_2d
            ));
        }
        (!parts.is_empty())
            .then(|| format!("{}; the data and exports keep every one", parts.join(", ")))
    }

    /// The grid the field texture holds (the lattice's where `display_steps().0` is 1).
    pub fn shown_grid(&self) -> marrow_lattice::Grid {
        display::shown_grid(&self.grid, self.field_step)
    }

    /// The lattice grid.
    pub fn grid(&self) -> &marrow_lattice::Grid {
        &self.grid
    }

    /// The field shown.
    pub fn field(&self) -> Field {
        self.field
    }

    /// Uploads the sites in the box `lo..=hi` (site coordinates) in place, after an
    /// incremental update changed them (`UpdateReport::bounds`).
    pub fn update_field_box(&mut self, gpu: &Gpu, lat: &Lattice, lo: [usize; 3], hi: [usize; 3]) {
        // the texels whose sites (i step, j step, k step) lie in the box
        let k = self.field_step;
        let lo = lo.map(|v| v.div_ceil(k));
        let hi = hi.map(|v| v / k);
        if (0..3).any(|a| lo[a] > hi[a]) {
            return;
        }
        let texels = field::texels_strided(lat, self.field, lo, hi, k);
        let bytes: &[u8] = bytemuck::cast_slice(&texels);
        let w = (hi[0] - lo[0] + 1) as u32;
        let h = (hi[1] - lo[1] + 1) as u32;
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.field_tex,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: lo[0] as u32,
                    y: lo[1] as u32,
                    z: lo[2] as u32,
                },
                aspect: wgpu::TextureAspect::All,
            },
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 16),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: (hi[2] - lo[2] + 1) as u32,
            },
        );
        self.uploaded_bytes += bytes.len() as u64;
    }

    /// The uniforms of a view.
    pub fn frame_uniform(&self, view: &View) -> FrameUniform {
        let cam = &view.camera;
        let eye = cam.eye();
        // a headlight from above the eye's shoulder, as a modelling tool's default
        let light: Vec3 = (cam.back() + 0.35 * Vec3::Y).normalize();
        let g = &self.shown_grid();
        let (cut, above) = view.cut.map_or(([-1.0, 0.0, 1.0, 0.0], true), |c| {
            (
                [
                    c.axis as f32,
                    c.position,
                    if c.above { 1.0 } else { -1.0 },
                    0.0,
                ],
                c.above,
            )
        });
        let _ = above;
        FrameUniform {
            clip_from_world: cam
                .clip_from_world(view.size[0] as f32 / view.size[1] as f32)
                .to_cols_array_2d(),
            eye_world: [eye.x, eye.y, eye.z, 1.0],
            light: [light.x, light.y, light.z, 0.3],
            cut,
            display: [
                view.diverging as u8 as f32,
                self.field.is_rgb() as u8 as f32,
                if view.skin_values {
                    2.0
                } else {
                    view.show_map as u8 as f32
                },
                view.wireframe as u8 as f32,
            ],
            grid_origin: [
                g.origin[0] as f32,
                g.origin[1] as f32,
                g.origin[2] as f32,
                g.cell_size as f32,
            ],
            grid_dims: [g.dims[0] as u32, g.dims[1] as u32, g.dims[2] as u32, 0],
            base_color: [0.8, 0.78, 0.74, 1.0],
            cursor: view.cursor.map_or([0.0; 4], |c| {
                [c.centre[0], c.centre[1], c.centre[2], c.radius]
            }),
            cursor_normal: view.cursor.map_or([0.0, 1.0, 0.0, 0.0], |c| {
                [c.normal[0], c.normal[1], c.normal[2], 0.0]
            }),
        }
    }

    /// Writes the view's uniforms (call before encoding its pass).
    pub fn prepare(&self, gpu: &Gpu, view: &View) {
        gpu.queue.write_buffer(
            &self.frame_buf,
            0,
            bytemuck::bytes_of(&self.frame_uniform(view)),
        );
    }

    /// Draws into a pass already begun on a colour and a depth target (an egui paint
    /// callback's pass, or [`SceneRenderer::render`]'s own).
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, view: &View) {
        pass.set_pipeline(&self.mesh_pipeline);
        pass.set_bind_group(0, &self.mesh_bg, &[]);
        pass.set_vertex_buffer(0, self.vertex_buf.slice(..));
        pass.set_index_buffer(self.index_buf.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
        if view.cut.is_some() {
            pass.set_pipeline(&self.cut_pipeline);
            pass.set_bind_group(0, &self.field_bg, &[]);
            pass.draw(0..6, 0..1);
        }
        let ghost = self
            .ghost_buf
            .as_ref()
            .filter(|_| view.ghost && self.ghost_shown);
        for buf in [view.wireframe.then_some(&self.vertex_buf), ghost]
            .into_iter()
            .flatten()
        {
            pass.set_pipeline(&self.wire_pipeline);
            pass.set_bind_group(0, &self.lines_bg, &[]);
            pass.set_vertex_buffer(0, buf.slice(..));
            pass.set_index_buffer(self.edge_buf.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.edge_count, 0, 0..1);
        }
        if view.cursor.is_some() {
            pass.set_pipeline(&self.cursor_pipeline);
            pass.set_bind_group(0, &self.lines_bg, &[]);
            pass.draw(0..65, 0..1);
        }
    }

    /// Renders a view into colour and depth targets (clearing them).
    pub fn render(
        &self,
        gpu: &Gpu,
        color: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        view: &View,
    ) {
        self.prepare(gpu, view);
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let b = view.background;
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("3d view"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: b[0],
                            g: b[1],
                            b: b[2],
                            a: b[3],
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.draw(&mut pass, view);
        }
        gpu.queue.submit([enc.finish()]);
    }
}

//! The moving skin deformed on the GPU (`shaders/deform.wgsl`, `shaders/normals.wgsl`):
//! per frame only the skinning palette and the simulation lattice's node deviations are
//! uploaded (a few kilobytes); the vertices, their normals and the ghost are computed
//! where they are drawn.

use crate::gpu::Gpu;

pub(crate) const DEFORM: &str = include_str!("../../../shaders/deform.wgsl");
pub(crate) const NORMALS: &str = include_str!("../../../shaders/normals.wgsl");

/// What binds the skin to its drivers, fixed while a simulation lives: per vertex its
/// position before skinning and four (palette entry, weight) influences, and its simulation
/// element's eight corner nodes with their trilinear weights.
#[derive(Clone, Debug, Default)]
pub struct SkinBinding {
    /// Position before skinning (mesh units).
    pub local: Vec<[f32; 3]>,
    /// Palette entries and weights.
    pub influences: Vec<[(u32, f32); 4]>,
    /// Element corner nodes and weights.
    pub embedding: Vec<([u32; 8], [f32; 8])>,
    /// Nodes of the simulation lattice (the deviations' count).
    pub node_count: usize,
    /// Entries of the palette.
    pub palette_len: usize,
}

/// What the moving skin shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shown {
    /// The simulated skin.
    Simulated,
    /// The skinning-only (or pinned-only) pose.
    Skinned,
    /// The simulated skin, and the skinning-only pose in the ghost buffer.
    Both,
    /// The simulated skin carrying the secondary motion's size in u, times this scale and
    /// clamped to 1 (see `View::skin_values`).
    Motion(f32),
}

/// One frame of the moving skin.
pub struct Deformation<'a> {
    /// Column-major skinning matrices, [`SkinBinding::palette_len`] of them.
    pub palette: &'a [[f32; 16]],
    /// Each node's deviation from its kinematic target, mesh units.
    pub deviation: &'a [[f32; 3]],
    /// What to show.
    pub shown: Shown,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    count: u32,
    mode: u32,
    motion_scale: f32,
    row: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Bind {
    local: [f32; 4],
    joints: [u32; 4],
    joint_weights: [f32; 4],
    nodes: [u32; 8],
    weights: [f32; 8],
}

/// Workgroups of 64 vertices, at most 65535 a row.
const GROUP: u32 = 64;
const ROW_GROUPS: u32 = 65_535;

/// The deformer's GPU state, made by [`Deformer::new`] for one binding.
pub(crate) struct Deformer {
    positions: wgpu::ComputePipeline,
    normals: wgpu::ComputePipeline,
    params_buf: wgpu::Buffer,
    palette_buf: wgpu::Buffer,
    deviation_buf: wgpu::Buffer,
    positions_bg: wgpu::BindGroup,
    normals_bg: wgpu::BindGroup,
    count: u32,
    palette_len: usize,
    node_count: usize,
}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn compute(
    gpu: &Gpu,
    label: &str,
    source: &str,
    entry: &str,
    entries: &[wgpu::BindGroupLayoutEntry],
) -> (wgpu::ComputePipeline, wgpu::BindGroupLayout) {
    let dev = &gpu.device;
    let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries,
    });
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline_layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    (pipeline, layout)
}

fn buffer(gpu: &Gpu, label: &str, contents: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    // wgpu refuses empty bindings: at least one 16-byte element
    let padded;
    let contents = if contents.len() < 16 {
        padded = [contents, &[0u8; 16][contents.len()..]].concat();
        &padded[..]
    } else {
        contents
    };
    gpu.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
}

fn entry(binding: u32, buf: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buf.as_entire_binding(),
    }
}

impl Deformer {
    /// Uploads `binding` (in mesh vertex order), the drawn skin's rest vertices and
    /// triangles, to deform into `skin` and `ghost` (vertex buffers with storage usage, as
    /// large as the drawn skin).
    pub(crate) fn new(
        gpu: &Gpu,
        binding: &SkinBinding,
        drawn: &crate::scene::DrawnSkin,
        skin: &wgpu::Buffer,
        ghost: &wgpu::Buffer,
    ) -> Deformer {
        use wgpu::BufferUsages as U;
        let (rest, indices) = (drawn.vertices(), drawn.indices());
        let n = rest.len();
        // a drawn vertex's mesh vertex: its binding, and the triangles its normal sums
        let source = drawn.source();
        let mesh_of = |v: usize| source.map_or(v, |s| s[v] as usize);
        let binds: Vec<Bind> = (0..n)
            .map(|r| {
                let v = mesh_of(r);
                let l = binding.local.get(v).copied().unwrap_or(rest[r].position);
                let inf = binding.influences.get(v).copied().unwrap_or([
                    (0, 1.0),
                    (0, 0.0),
                    (0, 0.0),
                    (0, 0.0),
                ]);
                let (nodes, weights) = binding
                    .embedding
                    .get(v)
                    .copied()
                    .unwrap_or(([0; 8], [0.0; 8]));
                Bind {
                    local: [l[0], l[1], l[2], 1.0],
                    joints: inf.map(|(j, _)| j.min(binding.palette_len.max(1) as u32 - 1)),
                    joint_weights: inf.map(|(_, w)| w),
                    nodes: nodes.map(|i| i.min(binding.node_count.max(1) as u32 - 1)),
                    weights,
                }
            })
            .collect();
        // the triangles around each drawn vertex's mesh vertex (so normals stay smooth
        // where charts meet), as a compressed row list
        let nm = drawn.mesh_vertices.len();
        let mut mesh_start = vec![0u32; nm + 1];
        for &i in indices {
            mesh_start[mesh_of(i as usize) + 1] += 1;
        }
        for v in 0..nm {
            mesh_start[v + 1] += mesh_start[v];
        }
        let mut fill = mesh_start.clone();
        let mut mesh_around = vec![0u32; indices.len()];
        for (k, &i) in indices.iter().enumerate() {
            let v = mesh_of(i as usize);
            mesh_around[fill[v] as usize] = (k / 3) as u32;
            fill[v] += 1;
        }
        let (start, around) = if source.is_none() {
            (mesh_start, mesh_around)
        } else {
            let mut start = vec![0u32; n + 1];
            let mut around = Vec::with_capacity(indices.len());
            for r in 0..n {
                let v = mesh_of(r);
                around.extend_from_slice(
                    &mesh_around[mesh_start[v] as usize..mesh_start[v + 1] as usize],
                );
                start[r + 1] = around.len() as u32;
            }
            (start, around)
        };
        let params_buf = buffer(gpu, "deform params", &[0; 16], U::UNIFORM | U::COPY_DST);
        let binds_buf = buffer(
            gpu,
            "skin binding",
            bytemuck::cast_slice(&binds),
            U::STORAGE,
        );
        let palette_buf = buffer(
            gpu,
            "skin palette",
            &vec![0; 64 * binding.palette_len.max(1)],
            U::STORAGE | U::COPY_DST,
        );
        let deviation_buf = buffer(
            gpu,
            "node deviations",
            &vec![0; 16 * binding.node_count.max(1)],
            U::STORAGE | U::COPY_DST,
        );
        let rest_buf = buffer(gpu, "rest skin", bytemuck::cast_slice(rest), U::STORAGE);
        let start_buf = buffer(
            gpu,
            "triangles around",
            bytemuck::cast_slice(&start),
            U::STORAGE,
        );
        let around_buf = buffer(
            gpu,
            "triangle ids",
            bytemuck::cast_slice(&around),
            U::STORAGE,
        );
        let tri_buf = buffer(gpu, "triangles", bytemuck::cast_slice(indices), U::STORAGE);
        let (positions, p_layout) = compute(
            gpu,
            "deform",
            DEFORM,
            "positions",
            &[
                uniform(0),
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, true),
                storage(5, false),
                storage(6, false),
            ],
        );
        let (normals, n_layout) = compute(
            gpu,
            "normals",
            NORMALS,
            "normals",
            &[
                uniform(0),
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, true),
                storage(5, false),
            ],
        );
        let dev = &gpu.device;
        let positions_bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("deform"),
            layout: &p_layout,
            entries: &[
                entry(0, &params_buf),
                entry(1, &binds_buf),
                entry(2, &palette_buf),
                entry(3, &deviation_buf),
                entry(4, &rest_buf),
                entry(5, skin),
                entry(6, ghost),
            ],
        });
        let normals_bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("normals"),
            layout: &n_layout,
            entries: &[
                entry(0, &params_buf),
                entry(1, &start_buf),
                entry(2, &around_buf),
                entry(3, &tri_buf),
                entry(4, &rest_buf),
                entry(5, skin),
            ],
        });
        Deformer {
            positions,
            normals,
            params_buf,
            palette_buf,
            deviation_buf,
            positions_bg,
            normals_bg,
            count: n as u32,
            palette_len: binding.palette_len.max(1),
            node_count: binding.node_count.max(1),
        }
    }

    /// Uploads one frame's palette and deviations and deforms the skin (and the ghost).
    /// Returns the bytes uploaded.
    pub(crate) fn deform(&self, gpu: &Gpu, frame: &Deformation) -> u64 {
        let (mode, scale) = match frame.shown {
            Shown::Simulated => (0, 0.0),
            Shown::Skinned => (1, 0.0),
            Shown::Both => (2, 0.0),
            Shown::Motion(s) => (3, s),
        };
        let groups = self.count.div_ceil(GROUP).max(1);
        let (x, y) = (groups.min(ROW_GROUPS), groups.div_ceil(ROW_GROUPS));
        let params = Params {
            count: self.count,
            mode,
            motion_scale: scale,
            row: ROW_GROUPS * GROUP,
        };
        let q = &gpu.queue;
        q.write_buffer(&self.params_buf, 0, bytemuck::bytes_of(&params));
        let palette = &frame.palette[..frame.palette.len().min(self.palette_len)];
        q.write_buffer(&self.palette_buf, 0, bytemuck::cast_slice(palette));
        let deviation: Vec<[f32; 4]> = frame.deviation
            [..frame.deviation.len().min(self.node_count)]
            .iter()
            .map(|d| [d[0], d[1], d[2], 0.0])
            .collect();
        q.write_buffer(&self.deviation_buf, 0, bytemuck::cast_slice(&deviation));
        let mut enc = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("deform"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("deform"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.positions);
            pass.set_bind_group(0, &self.positions_bg, &[]);
            pass.dispatch_workgroups(x, y, 1);
            // the normals read the moved positions of the neighbours: a second dispatch,
            // which wgpu orders after the first
            pass.set_pipeline(&self.normals);
            pass.set_bind_group(0, &self.normals_bg, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        q.submit([enc.finish()]);
        (16 + palette.len() * 64 + deviation.len() * 16) as u64
    }
}

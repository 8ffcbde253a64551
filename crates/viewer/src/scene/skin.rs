//! The moving skin of the 3D view: positions from the CPU ([`SceneRenderer::set_pose`]) or
//! deformed by the compute passes ([`SceneRenderer::deform`]), the ghost wireframe, and the
//! skin read back for tests.

use super::SceneRenderer;
use crate::gpu::Gpu;
use crate::gpu_data::Vertex;

/// The skin's vertices as the 3D view draws them: the mesh's own, or, where a generated
/// atlas lays the maps out, the atlas's (a mesh vertex on a chart border is drawn once in
/// each chart, with that chart's texture coordinates).
pub(crate) struct DrawnSkin {
    /// The mesh's own vertices at rest and kept triangles: what is drawn without an atlas,
    /// and what moved normals are summed over (so they stay smooth across charts).
    pub(crate) mesh_vertices: Vec<Vertex>,
    pub(crate) mesh_indices: Vec<u32>,
    /// With an atlas: the drawn vertices, their triangles and each one's mesh vertex.
    split: Option<Split>,
}

struct Split {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    source: Vec<u32>,
}

impl DrawnSkin {
    pub(crate) fn new(skin: &marrow_lattice::Skin) -> DrawnSkin {
        let mesh = &skin.mesh;
        let mesh_vertices: Vec<Vertex> = (0..mesh.positions.len())
            .map(|v| Vertex {
                position: mesh.positions[v].map(|x| x as f32),
                normal: skin.vertex_normals[v].map(|x| x as f32),
                uv: mesh
                    .texcoords
                    .as_ref()
                    .map_or([f32::NAN; 2], |t| t[v].map(|x| x as f32)),
            })
            .collect();
        let mesh_indices: Vec<u32> = skin
            .kept
            .iter()
            .flat_map(|&t| mesh.triangles[t as usize])
            .collect();
        let split = mesh.atlas.as_ref().map(|a| Split {
            vertices: a
                .vertex
                .iter()
                .zip(&a.uv)
                .map(|(&v, uv)| Vertex {
                    uv: uv.map(|x| x as f32),
                    ..mesh_vertices[v as usize]
                })
                .collect(),
            indices: skin
                .kept
                .iter()
                .flat_map(|&t| a.triangles[t as usize])
                .collect(),
            source: a.vertex.clone(),
        });
        DrawnSkin {
            mesh_vertices,
            mesh_indices,
            split,
        }
    }

    /// The drawn vertices at rest.
    pub(crate) fn vertices(&self) -> &[Vertex] {
        self.split
            .as_ref()
            .map_or(&self.mesh_vertices, |s| &s.vertices)
    }

    /// Their kept triangles, three indices each.
    pub(crate) fn indices(&self) -> &[u32] {
        self.split
            .as_ref()
            .map_or(&self.mesh_indices, |s| &s.indices)
    }

    /// The mesh vertex of each drawn vertex (None: the mesh's own, one for one).
    pub(crate) fn source(&self) -> Option<&[u32]> {
        self.split.as_ref().map(|s| &s.source[..])
    }

    /// Per-mesh-vertex items in drawn vertex order.
    pub(crate) fn expand<T: Copy>(&self, per_mesh_vertex: &[T]) -> Vec<T> {
        match self.source() {
            None => per_mesh_vertex.to_vec(),
            Some(s) => s.iter().map(|&v| per_mesh_vertex[v as usize]).collect(),
        }
    }

    /// The drawn vertices moved to `positions` (mesh vertex order), normals from the mesh's
    /// moved triangles.
    fn moved(&self, positions: &[[f32; 3]]) -> Vec<Vertex> {
        let moved = crate::pose::moved_vertices(&self.mesh_vertices, &self.mesh_indices, positions);
        match &self.split {
            None => moved,
            Some(s) => s
                .source
                .iter()
                .zip(&s.vertices)
                .map(|(&v, d)| Vertex {
                    uv: d.uv,
                    ..moved[v as usize]
                })
                .collect(),
        }
    }
}

impl SceneRenderer {
    /// Moves the skin to `positions` (mesh vertex order, world), normals recomputed, or
    /// back to rest (None); `ghost`, where given, is drawn as a wireframe when the view asks
    /// for it (the skinning-only pose beside the simulated one); `values`, where given, are
    /// shown on the skin through the colormap when the view asks for them. The CPU path;
    /// a playing simulation uses [`SceneRenderer::deform`].
    pub fn set_pose(
        &mut self,
        gpu: &Gpu,
        positions: Option<&[[f32; 3]]>,
        ghost: Option<&[[f32; 3]]>,
        values: Option<&[f32]>,
    ) {
        let moved = |p: &[[f32; 3]]| self.drawn.moved(p);
        let mut skin = positions.map_or_else(|| self.drawn.vertices().to_vec(), moved);
        if let Some(v) = values {
            let v = self.drawn.expand(v);
            // a value per vertex rides in u (see `View::skin_values`)
            for (x, t) in skin.iter_mut().zip(&v) {
                x.uv = [*t, 0.0];
            }
        }
        gpu.queue
            .write_buffer(&self.vertex_buf, 0, bytemuck::cast_slice(&skin));
        self.uploaded_bytes += (skin.len() * std::mem::size_of::<Vertex>()) as u64;
        self.ghost_shown = ghost.is_some();
        if let Some(g) = ghost {
            let v = moved(g);
            let bytes: &[u8] = bytemuck::cast_slice(&v);
            let buf = self.ghost_buffer(gpu);
            gpu.queue.write_buffer(buf, 0, bytes);
            self.uploaded_bytes += bytes.len() as u64;
        }
    }

    fn ghost_buffer(&mut self, gpu: &Gpu) -> &wgpu::Buffer {
        let size = (self.drawn.vertices().len().max(1) * std::mem::size_of::<Vertex>()) as u64;
        self.ghost_buf.get_or_insert_with(|| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ghost skin"),
                size,
                usage: wgpu::BufferUsages::VERTEX
                    | wgpu::BufferUsages::COPY_DST
                    | wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        })
    }

    /// Binds the skin to a simulation's drivers for [`SceneRenderer::deform`] (once per
    /// simulation built; the binding's arrays are in mesh vertex order); `id` is the
    /// caller's number for it ([`SceneRenderer::bound`]).
    pub fn bind_skin(&mut self, gpu: &Gpu, id: u64, binding: &crate::deform::SkinBinding) {
        self.ghost_buffer(gpu);
        let ghost = self.ghost_buf.as_ref().expect("made above");
        let d = crate::deform::Deformer::new(gpu, binding, &self.drawn, &self.vertex_buf, ghost);
        self.deformer = Some((d, id));
    }

    /// The number of the binding [`SceneRenderer::bind_skin`] took last.
    pub fn bound(&self) -> Option<u64> {
        self.deformer.as_ref().map(|d| d.1)
    }

    /// Deforms the skin on the GPU for one frame (after [`SceneRenderer::bind_skin`]; no
    /// binding: nothing happens and false is returned).
    pub fn deform(&mut self, gpu: &Gpu, frame: &crate::deform::Deformation) -> bool {
        let Some((d, _)) = &self.deformer else {
            return false;
        };
        self.uploaded_bytes += d.deform(gpu, frame);
        self.ghost_shown = frame.shown == crate::deform::Shown::Both;
        true
    }

    /// The skin's vertices as drawn now, read back from the GPU (for tests: it waits).
    pub fn read_skin(&self, gpu: &Gpu) -> Vec<Vertex> {
        let size = std::mem::size_of_val(self.drawn.vertices()) as u64;
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("skin readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.copy_buffer_to_buffer(&self.vertex_buf, 0, &staging, 0, size);
        gpu.queue.submit([enc.finish()]);
        crate::gpu::read_mapped(gpu, &staging, |data| bytemuck::cast_slice(data).to_vec())
    }
}

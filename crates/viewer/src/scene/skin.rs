//! The moving skin of the 3D view: positions from the CPU ([`SceneRenderer::set_pose`]) or
//! deformed by the compute passes ([`SceneRenderer::deform`]), the ghost wireframe, and the
//! skin read back for tests.

use super::SceneRenderer;
use crate::gpu::Gpu;
use crate::gpu_data::Vertex;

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
        let moved =
            |p: &[[f32; 3]]| crate::pose::moved_vertices(&self.rest_vertices, &self.indices, p);
        let mut skin = positions.map_or_else(|| self.rest_vertices.clone(), moved);
        if let Some(v) = values {
            // a value per vertex rides in u (see `View::skin_values`)
            for (x, t) in skin.iter_mut().zip(v) {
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
        let size = (self.rest_vertices.len().max(1) * std::mem::size_of::<Vertex>()) as u64;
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
        let d = crate::deform::Deformer::new(
            gpu,
            binding,
            &self.rest_vertices,
            &self.indices,
            &self.vertex_buf,
            ghost,
        );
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
        let size = (self.rest_vertices.len() * std::mem::size_of::<Vertex>()) as u64;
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

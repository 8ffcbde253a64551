//! The GPU context, and offscreen targets read back to the CPU (tests, `marrow render`).

use crate::ViewerError;

/// A device and its queue (cheap to clone: wgpu's handles are shared).
#[derive(Clone)]
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is (lavapipe in CI).
    pub adapter_info: wgpu::AdapterInfo,
}

impl Gpu {
    /// A headless device on the first Vulkan adapter (lavapipe where there is no GPU), or on
    /// OpenGL where there is no Vulkan, with the adapter's own limits (the defaults cap
    /// buffers at 256 MiB).
    pub fn headless() -> Result<Gpu, ViewerError> {
        Gpu::headless_with_limits(|_| {})
    }

    /// [`Gpu::headless`] with the adapter's limits changed by `limit` first (tests use it to
    /// stand in for a smaller GPU).
    pub fn headless_with_limits(limit: impl FnOnce(&mut wgpu::Limits)) -> Result<Gpu, ViewerError> {
        // Vulkan first (lavapipe where there is no GPU), then OpenGL where Vulkan is missing;
        // WGPU_BACKEND (vulkan, gl, ...) chooses one instead
        let order = match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::VULKAN, wgpu::Backends::GL],
        };
        let mut failures = Vec::new();
        let mut found = None;
        for backends in order {
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                backends,
                ..wgpu::InstanceDescriptor::new_without_display_handle()
            });
            match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                ..Default::default()
            })) {
                Ok(a) => {
                    found = Some(a);
                    break;
                }
                Err(e) => failures.push(format!("{backends:?}: {e}")),
            }
        }
        let adapter = found.ok_or_else(|| ViewerError::NoAdapter(failures.join("; ")))?;
        let adapter_info = adapter.get_info();
        let mut limits = adapter.limits();
        limit(&mut limits);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("marrow headless"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| ViewerError::NoAdapter(e.to_string()))?;
        Ok(Gpu {
            device,
            queue,
            adapter_info,
        })
    }
}

/// Colour and depth targets of a fixed size.
pub struct Offscreen {
    /// Colour target.
    pub color: wgpu::Texture,
    /// Its view.
    pub color_view: wgpu::TextureView,
    /// Depth target.
    pub depth_view: wgpu::TextureView,
    /// Width and height in pixels.
    pub size: [u32; 2],
}

/// The offscreen colour format (tests and `marrow render` write its bytes as PNG).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The depth format of every pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

impl Offscreen {
    /// Targets of `size` pixels.
    pub fn new(gpu: &Gpu, size: [u32; 2]) -> Offscreen {
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let color = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen colour"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let depth = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen depth"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        Offscreen {
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            color,
            size,
        }
    }

    /// Copies the colour target to the CPU: RGBA8, rows top to bottom, no padding.
    pub fn read(&self, gpu: &Gpu) -> Vec<u8> {
        read_texture(gpu, &self.color, self.size)
    }
}

/// Reads back an RGBA8 texture (rows padded to 256 bytes for the copy, unpadded after).
pub fn read_texture(gpu: &Gpu, texture: &wgpu::Texture, size: [u32; 2]) -> Vec<u8> {
    let row = size[0] * 4;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (padded * size[1]) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(size[1]),
            },
        },
        wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        },
    );
    gpu.queue.submit([enc.finish()]);
    read_mapped(gpu, &buffer, |data| {
        let mut out = Vec::with_capacity((row * size[1]) as usize);
        for y in 0..size[1] as usize {
            out.extend_from_slice(&data[y * padded as usize..y * padded as usize + row as usize]);
        }
        out
    })
}

/// Maps `buffer` (MAP_READ, its copy already submitted), waits for it, and hands its bytes
/// to `read`.
pub(crate) fn read_mapped<T>(gpu: &Gpu, buffer: &wgpu::Buffer, read: impl FnOnce(&[u8]) -> T) -> T {
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.expect("readback maps"));
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("the device finishes the readback");
    let data = slice
        .get_mapped_range()
        .expect("the readback buffer is mapped");
    let out = read(&data);
    drop(data);
    buffer.unmap();
    out
}

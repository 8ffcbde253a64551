//! The GPU side of the window: the renderers and the offscreen targets egui shows as
//! textures (the 3D view and the three slices are rendered offscreen and composited by egui,
//! which keeps the passes independent of egui's own: its format, depth buffer and sample
//! count). Panels ask for a target's texture while they lay out; what each target shows is
//! rendered once at the end of the frame, after the frame's edits, and only when it changed.

use marrow_lattice::{Lattice, MapImage};
use marrow_viewer::{Field, Gpu, SceneRenderer, SliceRenderer, View};

use crate::document::Upload;

/// What a target's image depends on: the view (the 3D view) or the slice index and colormap
/// (a slice), and the scene's data.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DrawKey {
    View(View, u64, u64),
    Slice(usize, [u32; 2], bool, u64),
}

/// A target a panel showed this frame and what it must show.
#[derive(Debug, Clone, Copy)]
pub enum Draw {
    /// The 3D view.
    Scene(View),
    /// Slice `index` across `axis` (the view gives the colormap and the field).
    Slice {
        /// Axis across which the slice lies.
        axis: usize,
        /// Its site index along the axis.
        index: usize,
        /// The view whose colormap it uses.
        view: View,
    },
}

/// The renderers, the targets and the device.
pub struct GpuBridge {
    gpu: Gpu,
    scene: SceneRenderer,
    slices: [SliceRenderer; 3],
    /// 3D view and slice targets with their egui texture ids.
    targets: [Option<(marrow_viewer::Offscreen, egui::TextureId)>; 4],
    renderer: std::sync::Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    /// Bumped whenever the scene's data change (a dab, a field, a new lattice).
    generation: u64,
    /// Bumped whenever the skin moves (the 3D view only: the slices show the rest lattice).
    pose: u64,
    /// What each target shows now: a target is rendered again only when this changes.
    drawn: [Option<DrawKey>; 4],
    /// Targets shown this frame, rendered at its end.
    wanted: [Option<(Draw, [u32; 2])>; 4],
    /// How many times each target was rendered (the tests check that idle frames render
    /// nothing).
    pub renders: [u64; 4],
    /// Whether the moving skin is deformed on the GPU (see [`skin_on_gpu`]).
    pub skin_on_gpu: bool,
}

/// Where the moving skin is deformed: on the GPU (two compute passes, only the palette and
/// the node deviations uploaded) unless the adapter is a software rasterizer (lavapipe,
/// llvmpipe, SwiftShader, WARP). There the compute passes are CPU code that gathers every
/// storage access lane by lane: CesiumMan's 3,273 vertices took 3.3 ms a frame of them, the
/// built-in character's 9,537 took 8.8 ms, against 0.1 and 0.3 ms for the same deformation
/// on the CPU (`cargo bench -p marrow --bench play`). The simulation's thread computes the
/// moved positions anyway (picking needs them), so on a software adapter the window uploads
/// those with their normals. `MARROW_SKIN=gpu` or `cpu` overrides the choice.
pub fn skin_on_gpu(device: wgpu::DeviceType, setting: Option<&str>) -> bool {
    match setting {
        Some("gpu") => true,
        Some("cpu") => false,
        _ => device != wgpu::DeviceType::Cpu,
    }
}

impl GpuBridge {
    /// The bridge on eframe's wgpu render state, with `lattice` uploaded.
    pub fn new(
        rs: &egui_wgpu::RenderState,
        lattice: &Lattice,
        channel: usize,
        field: Field,
    ) -> GpuBridge {
        let gpu = Gpu {
            device: rs.device.clone(),
            queue: rs.queue.clone(),
            adapter_info: rs.adapter.get_info(),
        };
        let format = marrow_viewer::OFFSCREEN_FORMAT;
        let scene = SceneRenderer::new(&gpu, format, lattice, Some(channel), field);
        let slices = [0, 1, 2].map(|_| SliceRenderer::new(&gpu, format));
        GpuBridge {
            gpu,
            scene,
            slices,
            targets: [None, None, None, None],
            renderer: rs.renderer.clone(),
            generation: 0,
            pose: 0,
            drawn: [None; 4],
            wanted: [None; 4],
            renders: [0; 4],
            skin_on_gpu: skin_on_gpu(
                rs.adapter.get_info().device_type,
                std::env::var("MARROW_SKIN").ok().as_deref(),
            ),
        }
    }

    /// The texture of target `slot` (0: the 3D view, 1 + axis: a slice) at `size` pixels,
    /// (re)created as needed; `draw` is rendered into it at the end of the frame.
    pub fn show(&mut self, slot: usize, size: [u32; 2], draw: Draw) -> egui::TextureId {
        let stale = self.targets[slot]
            .as_ref()
            .is_none_or(|(t, _)| t.size != size);
        if stale {
            let t = marrow_viewer::Offscreen::new(&self.gpu, size);
            let mut r = self.renderer.write();
            let id = match &self.targets[slot] {
                Some((_, id)) => {
                    r.update_egui_texture_from_wgpu_texture(
                        &self.gpu.device,
                        &t.color_view,
                        wgpu::FilterMode::Nearest,
                        *id,
                    );
                    *id
                }
                None => r.register_native_texture(
                    &self.gpu.device,
                    &t.color_view,
                    wgpu::FilterMode::Nearest,
                ),
            };
            self.targets[slot] = Some((t, id));
            self.drawn[slot] = None;
        }
        self.wanted[slot] = Some((draw, size));
        self.targets[slot].as_ref().expect("created above").1
    }

    /// Renders the targets shown this frame whose image changed.
    pub fn render_frame(&mut self) {
        for slot in 0..4 {
            let Some((draw, size)) = self.wanted[slot].take() else {
                continue;
            };
            let key = match draw {
                Draw::Scene(v) => DrawKey::View(v, self.generation, self.pose),
                Draw::Slice { index, view, .. } => {
                    DrawKey::Slice(index, size, view.diverging, self.generation)
                }
            };
            if self.drawn[slot] == Some(key) {
                continue;
            }
            self.drawn[slot] = Some(key);
            self.renders[slot] += 1;
            let Some((t, _)) = &self.targets[slot] else {
                continue;
            };
            match draw {
                Draw::Scene(v) => self
                    .scene
                    .render(&self.gpu, &t.color_view, &t.depth_view, &v),
                Draw::Slice { axis, index, view } => self.slices[axis].render(
                    &self.gpu,
                    &self.scene,
                    &view,
                    axis,
                    index,
                    &t.color_view,
                ),
            }
        }
    }

    /// Uploads a whole new lattice.
    pub fn new_scene(&mut self, lattice: &Lattice, channel: usize, field: Field) {
        self.scene = SceneRenderer::new(
            &self.gpu,
            marrow_viewer::OFFSCREEN_FORMAT,
            lattice,
            Some(channel),
            field,
        );
        self.generation += 1;
    }

    /// Shows another field on the cut face and the slices.
    pub fn set_field(&mut self, lattice: &Lattice, field: Field) {
        self.scene.set_field(&self.gpu, lattice, field);
        self.generation += 1;
    }

    /// Shows another channel's map on the skin, and its field.
    pub fn set_channel(&mut self, lattice: &Lattice, map: Option<&MapImage>, field: Field) {
        self.scene.set_map(&self.gpu, map);
        self.scene.set_field(&self.gpu, lattice, field);
        self.generation += 1;
    }

    /// What is drawn coarser than it is because of the adapter's limits (None: nothing).
    pub fn display_note(&self) -> Option<String> {
        self.scene.display_note(&self.gpu)
    }

    /// The adapter the window renders with (name and backend).
    pub fn adapter(&self) -> String {
        let i = &self.gpu.adapter_info;
        format!("{} ({:?})", i.name, i.backend)
    }

    /// Draws the skin at `skin` (None: at rest), with `ghost` as the skinning-only pose and
    /// `values` on it (see [`SceneRenderer::set_pose`]).
    pub fn set_pose(
        &mut self,
        skin: Option<&[[f32; 3]]>,
        ghost: Option<&[[f32; 3]]>,
        values: Option<&[f32]>,
    ) {
        self.scene.set_pose(&self.gpu, skin, ghost, values);
        self.pose += 1;
    }

    /// Deforms the skin on the GPU for one frame of `playback` (binding the skin to its
    /// simulation first when that was rebuilt, or the scene was).
    pub fn deform(&mut self, playback: &crate::playback::Playback, frame: crate::playback::Frame) {
        if self.scene.bound() != Some(playback.built) {
            if let Some((id, binding)) = playback.skin_binding() {
                self.scene.bind_skin(&self.gpu, id, binding);
            }
        }
        let (palette, deviation, shown) = frame;
        let d = marrow_viewer::Deformation {
            palette: &palette,
            deviation: &deviation,
            shown,
        };
        self.scene.deform(&self.gpu, &d);
        self.pose += 1;
    }

    /// The skin's vertex positions as drawn now, read back from the GPU (tests).
    pub fn drawn_positions(&self) -> Vec<[f32; 3]> {
        self.scene
            .read_skin(&self.gpu)
            .iter()
            .map(|v| v.position)
            .collect()
    }

    /// Uploads what a dab changed (see [`upload`]).
    pub fn upload(&mut self, lattice: &Lattice, up: &Upload, shown: usize) {
        upload(&self.gpu, &mut self.scene, lattice, up, shown);
        self.generation += 1;
    }
}

/// Uploads what a change of the lattice asks for to `scene`: the map rectangle where the
/// channel is the one `shown`, the box of the field. (The app and the dab benchmark share
/// it.)
pub fn upload(gpu: &Gpu, scene: &mut SceneRenderer, lattice: &Lattice, up: &Upload, shown: usize) {
    if up.channel == shown {
        if let (Ok(marrow_lattice::MapSource::Image(map)), Some(r)) =
            (lattice.source(up.channel), up.rect)
        {
            scene.update_map_rect(gpu, map, r);
        }
    }
    if let Some((lo, hi)) = up.field_box {
        scene.update_field_box(gpu, lattice, lo, hi);
    }
}

#[cfg(test)]
mod tests {
    use super::skin_on_gpu;

    #[test]
    fn software_adapters_deform_the_skin_on_the_cpu_unless_told() {
        let (cpu, discrete) = (wgpu::DeviceType::Cpu, wgpu::DeviceType::DiscreteGpu);
        assert!(!skin_on_gpu(cpu, None));
        assert!(skin_on_gpu(discrete, None));
        assert!(skin_on_gpu(wgpu::DeviceType::IntegratedGpu, None));
        assert!(skin_on_gpu(cpu, Some("gpu")));
        assert!(!skin_on_gpu(discrete, Some("cpu")));
        // anything else keeps the adapter's choice
        assert!(!skin_on_gpu(cpu, Some("fast")));
    }
}

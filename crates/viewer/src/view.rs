//! What a frame of the 3D view shows: the camera, the cross-section, the brush cursor and
//! the display switches, a plain value the renderers take per frame.

use crate::camera::Camera;

/// An axis-aligned cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cut {
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
    /// Position of the plane (world).
    pub position: f32,
    /// Cut away the side above the plane (true) or below.
    pub above: bool,
}

impl Cut {
    /// Whether a world point is in the part cut away.
    pub fn removes(&self, p: [f64; 3]) -> bool {
        let d = p[self.axis] - self.position as f64;
        if self.above {
            d > 0.0
        } else {
            d < 0.0
        }
    }
}

/// The brush cursor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cursor {
    /// Centre on the skin (world).
    pub centre: [f32; 3],
    /// Surface normal there.
    pub normal: [f32; 3],
    /// Radius (world units).
    pub radius: f32,
}

/// Everything a frame of the 3D view depends on besides the scene's data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// Target size in pixels.
    pub size: [u32; 2],
    /// Cross-section, if any.
    pub cut: Option<Cut>,
    /// The skin shows the material map (through the colormap) or a plain colour.
    pub show_map: bool,
    /// Mesh edges over the skin.
    pub wireframe: bool,
    /// The skinning-only pose as a ghost wireframe (where one was set, see
    /// [`SceneRenderer::set_pose`]).
    pub ghost: bool,
    /// The skin shows the values given to [`SceneRenderer::set_pose`] (in [0, 1], through
    /// the colormap) instead of the map.
    pub skin_values: bool,
    /// Diverging colormap instead of viridis.
    pub diverging: bool,
    /// The brush cursor.
    pub cursor: Option<Cursor>,
    /// Background colour (linear RGBA).
    pub background: [f64; 4],
}

impl View {
    /// A default view of `camera` at `size`.
    pub fn new(camera: Camera, size: [u32; 2]) -> View {
        View {
            camera,
            size,
            cut: None,
            show_map: true,
            wireframe: false,
            ghost: false,
            skin_values: false,
            diverging: false,
            cursor: None,
            background: [0.17, 0.17, 0.18, 1.0],
        }
    }
}

//! Turntable camera: orbit, pan, dolly and frame-to-fit, as in Blender and Maya.

use glam::{Mat4, Vec3, Vec4};

/// Right-handed view matrix looking from `eye` at `target`.
fn look_at_rh(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// Right-handed perspective projection with wgpu's depth range 0..1.
fn perspective_rh(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let h = 1.0 / (0.5 * fov_y).tan();
    let w = h / aspect;
    let r = far / (near - far);
    Mat4::from_cols(
        Vec4::new(w, 0.0, 0.0, 0.0),
        Vec4::new(0.0, h, 0.0, 0.0),
        Vec4::new(0.0, 0.0, r, -1.0),
        Vec4::new(0.0, 0.0, r * near, 0.0),
    )
}

/// Named viewpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewPreset {
    /// Looking along -z (the glTF front), y up.
    Front,
    /// Looking along -x.
    Side,
    /// Looking down -y.
    Top,
    /// Front-right and a little above.
    ThreeQuarter,
}

/// A camera orbiting `target` at `distance`, y up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The point orbited (world).
    pub target: Vec3,
    /// Turn about +y, radians (0: the camera on +z).
    pub yaw: f32,
    /// Elevation, radians, within +-89.9 degrees.
    pub pitch: f32,
    /// From the target to the eye (world units).
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Radius of the scene (world units), for the clip planes.
    pub scene_radius: f32,
}

const MAX_PITCH: f32 = 89.9 * std::f32::consts::PI / 180.0;

impl Camera {
    /// A camera that frames the box `[lo, hi]` from `preset`.
    pub fn framing(lo: [f64; 3], hi: [f64; 3], preset: ViewPreset) -> Camera {
        let (yaw, pitch) = match preset {
            ViewPreset::Front => (0.0, 0.0),
            ViewPreset::Side => (90f32.to_radians(), 0.0),
            ViewPreset::Top => (0.0, MAX_PITCH),
            ViewPreset::ThreeQuarter => (35f32.to_radians(), 20f32.to_radians()),
        };
        let mut c = Camera {
            target: Vec3::ZERO,
            yaw,
            pitch,
            distance: 1.0,
            fov_y: 35f32.to_radians(),
            scene_radius: 1.0,
        };
        c.frame(lo, hi);
        c
    }

    /// Frame-to-fit: centre on the box and back off until its bounding sphere fits.
    pub fn frame(&mut self, lo: [f64; 3], hi: [f64; 3]) {
        let lo = Vec3::new(lo[0] as f32, lo[1] as f32, lo[2] as f32);
        let hi = Vec3::new(hi[0] as f32, hi[1] as f32, hi[2] as f32);
        self.target = (lo + hi) * 0.5;
        let r = ((hi - lo).length() * 0.5).max(1e-6);
        self.scene_radius = r;
        self.distance = r / (self.fov_y * 0.5).sin() * 1.05;
    }

    /// Unit vector from the target to the eye.
    pub fn back(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        self.target + self.back() * self.distance
    }

    /// World to view space.
    pub fn view_from_world(&self) -> Mat4 {
        look_at_rh(self.eye(), self.target, Vec3::Y)
    }

    /// World to clip space (depth 0..1) for a viewport of `aspect` = width / height.
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let near = (self.distance - 2.0 * self.scene_radius).max(self.distance * 1e-3);
        let far = self.distance + 2.0 * self.scene_radius;
        perspective_rh(self.fov_y, aspect, near, far) * self.view_from_world()
    }

    /// Turntable orbit by angles in radians.
    pub fn orbit(&mut self, d_yaw: f32, d_pitch: f32) {
        self.yaw = (self.yaw + d_yaw).rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + d_pitch).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Pan by a drag of (dx, dy) pixels in a viewport `height` pixels tall: the point under
    /// the cursor at the target's depth follows the cursor.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let per_pixel = 2.0 * self.distance * (self.fov_y * 0.5).tan() / height.max(1.0);
        let view = self.view_from_world().inverse();
        let right = view.x_axis.truncate();
        let up = view.y_axis.truncate();
        self.target += (-dx * right + dy * up) * per_pixel;
    }

    /// Dolly towards the target (factor < 1) or away (> 1).
    pub fn dolly(&mut self, factor: f32) {
        self.distance =
            (self.distance * factor).clamp(self.scene_radius * 1e-3, self.scene_radius * 1e3);
    }

    /// The ray through pixel `(x, y)` (top-left origin, pixel centres at +0.5) of a viewport of
    /// `size`: origin at the eye, unit direction (world, f64 for picking).
    pub fn ray(&self, pixel: [f32; 2], size: [u32; 2]) -> ([f64; 3], [f64; 3]) {
        let aspect = size[0] as f32 / size[1] as f32;
        let ndc = glam::Vec2::new(
            2.0 * pixel[0] / size[0] as f32 - 1.0,
            1.0 - 2.0 * pixel[1] / size[1] as f32,
        );
        let inv = self.clip_from_world(aspect).inverse();
        let near = inv.project_point3(ndc.extend(0.0));
        let far = inv.project_point3(ndc.extend(1.0));
        let d = (far - near).normalize();
        let o = self.eye();
        (
            [o.x as f64, o.y as f64, o.z as f64],
            [d.x as f64, d.y as f64, d.z as f64],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_centres_and_fits() {
        let c = Camera::framing([-1.0, 0.0, -1.0], [1.0, 2.0, 1.0], ViewPreset::Front);
        assert!((c.target - Vec3::new(0.0, 1.0, 0.0)).length() < 1e-6);
        assert!(c.eye().z > 2.0 && c.eye().x.abs() < 1e-5);
        // the target projects to the viewport centre
        let p = c.clip_from_world(1.5).project_point3(c.target);
        assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5 && p.z > 0.0 && p.z < 1.0);
        let (o, d) = c.ray([50.0, 50.0], [100, 100]);
        // the centre pixel's ray passes through the target
        let t = (c.target.z as f64 - o[2]) / d[2];
        assert!((o[1] + t * d[1] - 1.0).abs() < 1e-3);
    }

    #[test]
    fn orbit_pan_dolly() {
        let mut c = Camera::framing([0.0; 3], [1.0; 3], ViewPreset::ThreeQuarter);
        let d = c.distance;
        c.orbit(0.0, 10.0);
        assert!(c.pitch <= MAX_PITCH);
        c.dolly(0.5);
        assert!((c.distance - d * 0.5).abs() < 1e-6);
        let before = c.target;
        c.pan(10.0, 0.0, 100.0);
        assert!((c.target - before).length() > 0.0);
        assert!((c.eye() - c.target).length() - c.distance < 1e-4);
    }
}

//! The orbit camera: a point on a sphere around the origin, z up, looking at the origin.

use glam::{DVec3, Mat4, Vec3};

/// An orbit camera around the origin (z up). Angles in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct OrbitCamera {
    /// Azimuth of the eye, from +x towards +y.
    pub yaw: f32,
    /// Elevation of the eye above the x–y plane, in (−π/2, π/2).
    pub pitch: f32,
    /// Distance of the eye from the origin.
    pub distance: f32,
    /// Vertical field of view.
    pub fov_y: f32,
}

/// A ray in world space: `origin + t·dir`, `dir` unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Ray {
    /// Start point.
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            yaw: (-60f32).to_radians(),
            pitch: 25f32.to_radians(),
            distance: 4.6,
            fov_y: 35f32.to_radians(),
        }
    }
}

const PITCH_LIMIT: f32 = 1.54;

impl OrbitCamera {
    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.distance * Vec3::new(cp * cy, cp * sy, sp)
    }

    /// The clip-from-world matrix for a viewport of `aspect` = width / height (wgpu depth
    /// range 0..1).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let view = glam::camera::rh::view::look_at_mat4(self.eye(), Vec3::ZERO, Vec3::Z);
        // wgpu's clip space: depth 0..1, y up (the "directx" convention).
        // In a view taller than wide, widen the vertical angle so that the horizontal one is
        // `fov_y`: the scene fits either way.
        let aspect = aspect.max(1e-3);
        let fov = if aspect < 1.0 {
            2.0 * ((self.fov_y * 0.5).tan() / aspect).atan()
        } else {
            self.fov_y
        };
        let proj = glam::camera::rh::proj::directx::perspective(fov, aspect, 0.05, 100.0);
        proj * view
    }

    /// Turns the camera by a drag of `dx`, `dy` points in a view `height` points tall.
    pub fn orbit(&mut self, dx: f32, dy: f32, height: f32) {
        let k = std::f32::consts::PI / height.max(1.0);
        self.yaw -= dx * k;
        self.pitch = (self.pitch + dy * k).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Moves the eye closer (`steps` > 0) or farther.
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (-steps * 0.1).exp()).clamp(1.5, 20.0);
    }

    /// Where world point `p` lands in a viewport `rect` (points), or `None` behind the eye.
    pub fn project(&self, p: DVec3, rect: egui::Rect) -> Option<egui::Pos2> {
        let m = self.clip_from_world(rect.aspect_ratio());
        let c = m * p.as_vec3().extend(1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        Some(egui::pos2(
            rect.left() + (ndc.x + 1.0) * 0.5 * rect.width(),
            rect.top() + (1.0 - ndc.y) * 0.5 * rect.height(),
        ))
    }

    /// The ray through screen point `pos` of viewport `rect`.
    pub fn ray(&self, pos: egui::Pos2, rect: egui::Rect) -> Ray {
        let m = self.clip_from_world(rect.aspect_ratio()).as_dmat4();
        let inv = m.inverse();
        let x = 2.0 * (pos.x - rect.left()) as f64 / rect.width() as f64 - 1.0;
        let y = 1.0 - 2.0 * (pos.y - rect.top()) as f64 / rect.height() as f64;
        let near = inv.project_point3(DVec3::new(x, y, 0.0));
        let far = inv.project_point3(DVec3::new(x, y, 1.0));
        Ray {
            origin: near,
            dir: (far - near).normalize(),
        }
    }
}

impl Ray {
    /// The nearest `t ≥ 0` where the ray meets the sphere of radius `r` about the origin.
    pub fn hit_sphere(&self, r: f64) -> Option<f64> {
        let b = self.origin.dot(self.dir);
        let c = self.origin.length_squared() - r * r;
        let disc = b * b - c;
        if disc < 0.0 {
            return None;
        }
        let s = disc.sqrt();
        [-b - s, -b + s].into_iter().find(|&t| t >= 0.0)
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.dir
    }

    /// The parameter of the point of the ray closest to the origin (≥ 0).
    pub fn closest_to_origin(&self) -> f64 {
        (-self.origin.dot(self.dir)).max(0.0)
    }
}

//! The views the passes draw from: the scene's camera, a cube face of a curved mirror's
//! pre-pass, and a flat mirror's mirrored camera. Reversed Z everywhere (near maps to depth 1).

use crate::scene::Scene;
use glam::{Mat4, Vec3, Vec4};

/// A view: world to view space, the projection, and the eye (lighting and fog read it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub view: Mat4,
    pub proj: Mat4,
    pub eye: Vec3,
    /// The view is mirrored (a cube face or a flat mirror): the winding flips, which
    /// two-sided lighting reads.
    pub mirrored: bool,
    /// The projection whose pixel rays the sky pass reconstructs (a flat mirror's without its
    /// oblique near plane, whose far plane can lie behind the eye); `proj` elsewhere.
    pub ray_proj: Mat4,
}

impl View {
    /// The scene's camera.
    pub fn camera(scene: &Scene) -> Self {
        let c = &scene.camera;
        let view = Mat4::look_at_rh(
            Vec3::from(c.position),
            Vec3::from(c.look_at),
            Vec3::from(c.up),
        );
        let aspect = scene.output.width as f32 / scene.output.height as f32;
        // glam's perspective_rh maps z_near to 0 and z_far to 1: swapping them reverses Z.
        let proj = Mat4::perspective_rh(c.fov_y.to_radians(), aspect, c.far, c.near);
        View {
            view,
            proj,
            eye: Vec3::from(c.position),
            mirrored: false,
            ray_proj: proj,
        }
    }

    /// Cube face `face` seen from `eye` (Vulkan's face table, drawn with the shading passes'
    /// y-flipped viewport; the view is mirrored, so front faces flip).
    pub fn cube_face(eye: Vec3, face: u32, near: f32, far: f32) -> Self {
        let (r, u, fwd) = match face {
            0 => (Vec3::new(0.0, 0.0, -1.0), Vec3::Y, Vec3::X),
            1 => (Vec3::Z, Vec3::Y, -Vec3::X),
            2 => (Vec3::X, Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
            3 => (Vec3::X, Vec3::Z, -Vec3::Y),
            4 => (Vec3::X, Vec3::Y, Vec3::Z),
            _ => (-Vec3::X, Vec3::Y, -Vec3::Z),
        };
        let rot = Mat4::from_cols(
            Vec4::new(r.x, u.x, -fwd.x, 0.0),
            Vec4::new(r.y, u.y, -fwd.y, 0.0),
            Vec4::new(r.z, u.z, -fwd.z, 0.0),
            Vec4::W,
        );
        let view = rot * Mat4::from_translation(-eye);
        let proj = Mat4::perspective_rh(std::f32::consts::FRAC_PI_2, 1.0, far, near);
        View {
            view,
            proj,
            eye,
            mirrored: true,
            ray_proj: proj,
        }
    }

    pub fn view_proj(&self) -> Mat4 {
        self.proj * self.view
    }
}

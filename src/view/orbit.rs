//! Orbit, pan and zoom around the camera's `look_at` (pure: the window only feeds it mouse
//! deltas), and the camera as TOML to paste back into the scene.

use crate::scene::Camera;
use glam::Vec3;

/// The camera as a distance and two angles about `look_at` (yaw about +Y, pitch above the
/// horizontal plane), so orbiting never rolls it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub target: Vec3,
    pub distance: f32,
    pub yaw: f32,
    pub pitch: f32,
}

const MAX_PITCH: f32 = 1.55; // just short of straight up or down, where `up` is parallel

impl Orbit {
    pub fn of(c: &Camera) -> Orbit {
        let target = Vec3::from(c.look_at);
        let d = Vec3::from(c.position) - target;
        let distance = d.length().max(1e-4);
        Orbit {
            target,
            distance,
            yaw: d.x.atan2(d.z),
            pitch: (d.y / distance).clamp(-1.0, 1.0).asin(),
        }
    }

    pub fn position(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Drag by (dx, dy) pixels: a full window width turns about 180 degrees.
    pub fn rotate(&mut self, dx: f32, dy: f32, width: f32) {
        let k = std::f32::consts::PI / width.max(1.0);
        self.yaw -= dx * k;
        self.pitch = (self.pitch + dy * k).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Move the target (and the camera with it) in the view plane: the point under the
    /// cursor at the target's depth follows it, for a vertical field of view `fov_y` degrees.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32, fov_y: f32) {
        let fwd = (self.target - self.position()).normalize();
        let right = fwd.cross(Vec3::Y).normalize();
        let up = right.cross(fwd);
        let per_pixel = 2.0 * self.distance * (fov_y.to_radians() / 2.0).tan() / height.max(1.0);
        self.target += (-dx * right + dy * up) * per_pixel;
    }

    /// Wheel `steps` (positive: closer); each step is 10% of the distance.
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * 0.9f32.powf(steps)).max(1e-3);
    }

    /// `c` with this orbit's position and target.
    pub fn apply(&self, c: &mut Camera) {
        c.position = self.position().into();
        c.look_at = self.target.into();
    }
}

/// The `[camera]` table of `c`, to paste into a scene file.
pub fn camera_toml(c: &Camera) -> String {
    let v = |a: [f32; 3]| format!("[{:.4}, {:.4}, {:.4}]", a[0], a[1], a[2]);
    format!(
        "[camera]\nposition = {}\nlook_at = {}\nup = {}\nfov_y = {}\n",
        v(c.position),
        v(c.look_at),
        v(c.up),
        c.fov_y
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        crate::scene::parse_str(
            "[camera]\nposition = [1.0, 2.0, 5.0]\nlook_at = [0.0, 0.5, 0.0]\n",
            std::path::Path::new("t.toml"),
        )
        .unwrap()
        .camera
    }

    #[test]
    fn orbit_round_trips_the_camera() {
        let c = camera();
        let o = Orbit::of(&c);
        assert!((o.position() - Vec3::from(c.position)).length() < 1e-5);
    }

    #[test]
    fn rotate_keeps_distance_and_pan_moves_both() {
        let mut o = Orbit::of(&camera());
        let d0 = o.distance;
        o.rotate(200.0, -50.0, 800.0);
        assert!(((o.position() - o.target).length() - d0).abs() < 1e-4);
        // A half-width drag is a quarter turn about +Y.
        let mut q = Orbit::of(&camera());
        let y0 = q.yaw;
        q.rotate(400.0, 0.0, 800.0);
        assert!((y0 - q.yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-5);
        let before = (o.position(), o.target);
        o.pan(10.0, 0.0, 600.0, 45.0);
        let moved = o.target - before.1;
        assert!(moved.length() > 0.0);
        assert!(
            ((o.position() - before.0) - moved).length() < 1e-4,
            "camera moves with it"
        );
        o.zoom(1.0);
        assert!((o.distance - 0.9 * d0).abs() < 1e-4);
    }

    #[test]
    fn camera_toml_parses_back() {
        let c = camera();
        let s = crate::scene::parse_str(&camera_toml(&c), std::path::Path::new("t.toml")).unwrap();
        for k in 0..3 {
            assert!((s.camera.position[k] - c.position[k]).abs() < 1e-3);
            assert!((s.camera.look_at[k] - c.look_at[k]).abs() < 1e-3);
        }
        assert_eq!(s.camera.fov_y, c.fov_y);
    }
}

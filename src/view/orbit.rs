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
    /// The camera's `focus_distance` and the distance it was made at: zooming scales the
    /// focus distance with the distance, so what was in focus (the target, when the camera
    /// focused on its `look_at`) stays in focus.
    pub focus: (f32, f32),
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
            focus: (c.focus_distance, distance),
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

    /// The focus distance at this orbit's distance: the camera's own until the distance
    /// changes (orbiting and panning keep it), then in proportion to the distance, so the
    /// focal plane stays where it was relative to the target (on it, where it was on it).
    pub fn focus_distance(&self) -> f32 {
        let (f, d) = self.focus;
        if self.distance == d {
            f
        } else {
            f * self.distance / d
        }
    }

    /// `c` with this orbit's position, target and focus distance.
    pub fn apply(&self, c: &mut Camera) {
        c.position = self.position().into();
        c.look_at = self.target.into();
        c.focus_distance = self.focus_distance();
    }
}

/// Every `[camera]` key of `c` as `key=value` overrides (`camera.position=[...]`, ...), each
/// number written so that it reads back as the same f32.
pub fn camera_sets(c: &Camera) -> Vec<String> {
    camera_keys(c)
        .into_iter()
        .map(|(k, v)| format!("camera.{k}={v}"))
        .collect()
}

fn camera_keys(c: &Camera) -> Vec<(&'static str, String)> {
    // `{:?}` of an f32 is the shortest text that reads back as it, and always TOML (1.0, 0.1,
    // 1e-5); the camera's values are finite (validated).
    let n = |x: f32| format!("{x:?}");
    let v = |a: &[f32]| {
        let parts: Vec<String> = a.iter().map(|&x| n(x)).collect();
        format!("[{}]", parts.join(", "))
    };
    vec![
        ("position", v(&c.position)),
        ("look_at", v(&c.look_at)),
        ("up", v(&c.up)),
        ("fov_y", n(c.fov_y)),
        ("near", n(c.near)),
        ("far", n(c.far)),
        ("aperture", n(c.aperture)),
        ("focus_distance", n(c.focus_distance)),
        ("shutter", v(&c.shutter)),
    ]
}

/// The `[camera]` table of `c`, every key of it, to paste into a scene file: the pasted
/// table gives the same camera, bit for bit.
pub fn camera_toml(c: &Camera) -> String {
    let mut t = String::from("[camera]\n");
    for (k, v) in camera_keys(c) {
        t += &format!("{k} = {v}\n");
    }
    t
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
    fn camera_toml_gives_every_key_back_exactly() {
        let c = crate::scene::parse_str(
            "[camera]\nposition = [1.1, 2.0, 5.3]\nlook_at = [0.0, 0.5, 0.1]\nup = [0.0, 1.0, 0.2]\nfov_y = 33.3\nnear = 0.37\nfar = 71.0\naperture = 0.045\nfocus_distance = 4.2\nshutter = [0.25, 0.75]\n",
            std::path::Path::new("t.toml"),
        )
        .unwrap()
        .camera;
        let text = camera_toml(&c);
        let back = crate::scene::parse_str(&text, std::path::Path::new("t.toml")).unwrap();
        assert_eq!(back.camera, c, "{text}");
        for k in [
            "aperture",
            "focus_distance",
            "near",
            "far",
            "shutter",
            "up",
            "fov_y",
        ] {
            assert!(text.contains(&format!("\n{k} = ")), "{k} in {text}");
        }
    }

    #[test]
    fn zoom_keeps_the_focal_plane_on_the_target() {
        // A camera focused on its look_at (distance 5).
        let c = crate::scene::parse_str(
            "[camera]\nposition = [0.0, 0.5, 5.0]\nlook_at = [0.0, 0.5, 0.0]\naperture = 0.1\nfocus_distance = 5.0\n",
            std::path::Path::new("t.toml"),
        )
        .unwrap()
        .camera;
        let mut o = Orbit::of(&c);
        let mut same = c.clone();
        o.apply(&mut same);
        assert_eq!(
            same.focus_distance, 5.0,
            "an unmoved orbit keeps the camera's"
        );
        o.zoom(3.0);
        o.rotate(120.0, 30.0, 800.0);
        let mut z = c.clone();
        o.apply(&mut z);
        let to_target = (Vec3::from(z.look_at) - Vec3::from(z.position)).length();
        assert!(
            (z.focus_distance - to_target).abs() < 1e-4 * to_target,
            "focus {} at a target {to_target} away",
            z.focus_distance
        );
        // Focused short of the target by a fifth: still a fifth short after zooming.
        let mut near = c.clone();
        near.focus_distance = 4.0;
        let mut o = Orbit::of(&near);
        o.zoom(-2.0);
        o.apply(&mut near);
        assert!((near.focus_distance / o.distance - 0.8).abs() < 1e-5);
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

//! Object and camera transforms.
//!
//! A point p of an object goes to `translate + Rz * Ry * Rx * (scale * p)`
//! (degrees about the fixed X, then Y, then Z axes). With `motion`, at time t:
//! `(translate + t * motion.translate) + R(t * motion.rotate) * Rz Ry Rx (scale * p)`,
//! where `R(a) = Rz(a.z) Ry(a.y) Rx(a.x)`: the motion's turn is about the
//! object's own origin (its translated position), after its own rotation.

use glam::{Mat3, Mat4, Vec3};

use crate::scene::types::{Camera, Object};

/// `Rz(z) * Ry(y) * Rx(x)` for angles in degrees: X first, then Y, then Z,
/// about the fixed axes.
pub fn rotation_xyz(degrees: [f32; 3]) -> Mat3 {
    let [x, y, z] = degrees.map(f32::to_radians);
    Mat3::from_rotation_z(z) * Mat3::from_rotation_y(y) * Mat3::from_rotation_x(x)
}

impl Object {
    /// The linear part and translation at `time` (see the module docs).
    fn affine_at(&self, time: f32) -> (Mat3, Vec3) {
        let mut linear = rotation_xyz(self.rotate) * Mat3::from_diagonal(Vec3::from(self.scale));
        let mut translate = Vec3::from(self.translate);
        if let Some(m) = &self.motion {
            linear = rotation_xyz(m.rotate.map(|a| a * time)) * linear;
            translate += Vec3::from(m.translate) * time;
        }
        (linear, translate)
    }

    /// Object space -> world space at `time` (time is ignored for a static object).
    pub fn model_matrix(&self, time: f32) -> Mat4 {
        let (linear, translate) = self.affine_at(time);
        Mat4::from_cols(
            linear.x_axis.extend(0.0),
            linear.y_axis.extend(0.0),
            linear.z_axis.extend(0.0),
            translate.extend(1.0),
        )
    }

    /// The inverse transpose of the model matrix's linear part: object-space
    /// normals -> world space (renormalise after).
    pub fn normal_matrix(&self, time: f32) -> Mat3 {
        self.affine_at(time).0.inverse().transpose()
    }
}

impl Camera {
    /// Unit vector from `position` towards `look_at`.
    pub fn forward(&self) -> Vec3 {
        (Vec3::from(self.look_at) - Vec3::from(self.position)).normalize()
    }

    /// World -> eye space (right-handed, the camera looking down its -Z, +Y up).
    pub fn view_matrix(&self) -> Mat4 {
        Mat4::look_at_rh(
            Vec3::from(self.position),
            Vec3::from(self.look_at),
            Vec3::from(self.up),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::types::{Motion, Shape};
    use crate::scene::MeshKind;

    fn object() -> Object {
        Object {
            shape: Shape::Builtin(MeshKind::Cube),
            material: None,
            translate: [0.0; 3],
            rotate: [0.0; 3],
            scale: [1.0; 3],
            motion: None,
            subdivide: 1,
        }
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn rotation_order_is_x_then_y_then_z() {
        // Rx(90): +Y -> +Z; then Ry(90): +Z -> +X.
        let r = rotation_xyz([90.0, 90.0, 0.0]);
        assert!(close(r * Vec3::Y, Vec3::X));
        // Ry(90) then Rz(90): +Z -> +X -> +Y.
        let r = rotation_xyz([0.0, 90.0, 90.0]);
        assert!(close(r * Vec3::Z, Vec3::Y));
    }

    #[test]
    fn model_matrix_scales_then_rotates_then_translates() {
        let mut o = object();
        o.translate = [1.0, 2.0, 3.0];
        o.rotate = [0.0, 0.0, 90.0];
        o.scale = [2.0, 1.0, 1.0];
        // (1,0,0) -> scale (2,0,0) -> Rz(90) (0,2,0) -> + t.
        let p = o.model_matrix(0.0).transform_point3(Vec3::X);
        assert!(close(p, Vec3::new(1.0, 4.0, 3.0)), "{p}");
    }

    #[test]
    fn motion_turns_about_the_objects_own_origin() {
        let mut o = object();
        o.translate = [5.0, 0.0, 0.0];
        o.motion = Some(Motion {
            translate: [0.0, 1.0, 0.0],
            rotate: [0.0, 90.0, 0.0],
        });
        let m = o.model_matrix(1.0);
        // Ry(90) (1,0,0) = (0,0,-1), about (5,0,0), then moved up by 1.
        assert!(close(
            m.transform_point3(Vec3::X),
            Vec3::new(5.0, 1.0, -1.0)
        ));
        assert!(close(
            m.transform_point3(Vec3::ZERO),
            Vec3::new(5.0, 1.0, 0.0)
        ));
        // Half the time, half the turn.
        let h = o.model_matrix(0.5).transform_point3(Vec3::X);
        let s = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(h, Vec3::new(5.0 + s, 0.5, -s)), "{h}");
        assert!(close(
            o.model_matrix(0.0).transform_point3(Vec3::X),
            Vec3::new(6.0, 0.0, 0.0)
        ));
    }

    #[test]
    fn normal_matrix_keeps_normals_perpendicular() {
        let mut o = object();
        o.scale = [3.0, 1.0, 0.5];
        o.rotate = [10.0, 20.0, 30.0];
        let m = o.model_matrix(0.0);
        let n = o.normal_matrix(0.0);
        // A surface with tangent t and normal nrm, t . nrm = 0.
        let t = Vec3::new(1.0, -1.0, 0.0);
        let nrm = Vec3::new(1.0, 1.0, 2.0);
        assert!((m.transform_vector3(t).dot(n * nrm)).abs() < 1e-5);
    }

    #[test]
    fn camera_looks_down_its_minus_z() {
        let cam = Camera {
            position: [0.0, 0.0, 5.0],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y: 45.0,
            near: 0.1,
            far: 100.0,
            aperture: 0.0,
            focus_distance: 5.0,
            shutter: [0.0, 1.0],
        };
        let v = cam.view_matrix().transform_point3(Vec3::ZERO);
        assert!(close(v, Vec3::new(0.0, 0.0, -5.0)));
        assert!(close(cam.forward(), -Vec3::Z));
    }
}

//! Mirrors: which objects get a pre-pass, how large it is, and a flat mirror's view (the
//! camera mirrored in its plane, with an oblique near plane on the mirror).

use crate::camera::View;
use crate::scene::{self, Scene};

/// The cube face size of object `i`'s mirror pre-pass, when it is a curved mirror: the
/// material's `mirror_size`, else twice its radius on screen in pixels, rounded up to a power
/// of two, within [16, 512].
pub fn mirror_face_size(scene: &Scene, i: usize) -> Option<u32> {
    let o = &scene.objects[i];
    let m = &scene.materials[o.material?];
    if m.reflect != scene::Reflect::Mirror || m.reflectivity <= 0.0 {
        return None;
    }
    if matches!(
        o.shape,
        scene::Shape::Builtin(scene::MeshKind::Plane | scene::MeshKind::Quad)
    ) {
        return None;
    }
    if m.mirror_size > 0 {
        return Some(m.mirror_size);
    }
    let model = o.model_matrix(0.0);
    let centre = model.transform_point3(glam::Vec3::ZERO);
    let radius = (0..3)
        .map(|k| model.col(k).truncate().length())
        .fold(0.0f32, f32::max);
    let dist = (centre - glam::Vec3::from(scene.camera.position))
        .length()
        .max(radius * 1.01);
    let half = (scene.camera.fov_y.to_radians() / 2.0).tan();
    let px = (radius / dist) / half * scene.output.height as f32 / 2.0;
    Some(
        ((2.0 * px).ceil().max(1.0) as u32)
            .next_power_of_two()
            .clamp(16, 512),
    )
}

/// The limits of a flat mirror's pre-pass image, per side (and never above the output's).
pub const FLAT_MIRROR_SIZE: (u32, u32) = (16, 2048);

/// A flat mirror's pre-pass: the camera mirrored in the object's plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatMirrorView {
    /// The camera's view composed with the reflection in the plane (it flips the winding).
    pub view: glam::Mat4,
    /// The camera's projection, its near plane moved onto the mirror (oblique, so nothing
    /// behind the mirror is drawn) and cropped to the mirror's rectangle on screen.
    pub proj: glam::Mat4,
    /// `proj` without the oblique near plane: the same pixel rays, for the sky pass, which
    /// reconstructs them from depths 1 and 0 (the oblique far plane can lie behind the eye).
    pub ray_proj: glam::Mat4,
    /// The mirrored eye (lighting and fog see the reflected ray's whole length from it).
    pub eye: glam::Vec3,
    pub width: u32,
    pub height: u32,
}

/// The pre-pass view of object `i` when it is a flat mirror (`plane` or `quad` with
/// `reflect = "mirror"`): its image covers the mirror's bounding rectangle on screen at the
/// output's resolution, each side within [`FLAT_MIRROR_SIZE`] and the output's.
pub fn flat_mirror_view(scene: &Scene, i: usize) -> Option<FlatMirrorView> {
    use glam::{Mat4, Vec3, Vec4};
    let o = &scene.objects[i];
    let m = &scene.materials[o.material?];
    if m.reflect != scene::Reflect::Mirror || m.reflectivity <= 0.0 {
        return None;
    }
    let (normal, corners) = match o.shape {
        scene::Shape::Builtin(scene::MeshKind::Plane) => (
            Vec3::Y,
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, z)| Vec3::new(x, 0.0, z)),
        ),
        scene::Shape::Builtin(scene::MeshKind::Quad) => (
            Vec3::Z,
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, y)| Vec3::new(x, y, 0.0)),
        ),
        _ => return None,
    };
    let model = o.model_matrix(0.0);
    let p0 = model.transform_point3(Vec3::ZERO);
    let eye = Vec3::from(scene.camera.position);
    let mut n = (o.normal_matrix(0.0) * normal).normalize();
    if n.dot(eye - p0) < 0.0 {
        n = -n; // seen from its back: the reflection is of the side the camera is on
    }
    // p -> p - 2 (n . (p - p0)) n
    let reflect = Mat4::from_cols(
        (Vec3::X - 2.0 * n.x * n).extend(0.0),
        (Vec3::Y - 2.0 * n.y * n).extend(0.0),
        (Vec3::Z - 2.0 * n.z * n).extend(0.0),
        (2.0 * n.dot(p0) * n).extend(1.0),
    );
    let View {
        view: cam_view,
        proj: cam_proj,
        ..
    } = View::camera(scene);
    let view = cam_view * reflect;
    let mut proj = oblique_near(cam_proj, view, n.extend(-n.dot(p0)), scene);
    // The mirror's rectangle in normalised device coordinates (points on the plane project
    // alike from both cameras); the whole view where a corner is behind the camera.
    let vp = cam_proj * cam_view;
    let mut lo = glam::Vec2::splat(1.0);
    let mut hi = glam::Vec2::splat(-1.0);
    let mut whole = false;
    for c in corners {
        let clip = vp * model.transform_point3(c).extend(1.0);
        if clip.w <= 1e-6 {
            whole = true;
            break;
        }
        let ndc = clip.truncate().truncate() / clip.w;
        lo = lo.min(ndc);
        hi = hi.max(ndc);
    }
    lo = lo.max(glam::Vec2::splat(-1.0));
    hi = hi.min(glam::Vec2::splat(1.0));
    // Off screen: nothing reads the image, so it gets the smallest size.
    let off_screen = !whole && (hi.x <= lo.x || hi.y <= lo.y);
    if whole || off_screen {
        (lo, hi) = (glam::Vec2::splat(-1.0), glam::Vec2::splat(1.0));
    }
    let (c, s) = ((lo + hi) / 2.0, 2.0 / (hi - lo));
    let crop = Mat4::from_cols(
        Vec4::new(s.x, 0.0, 0.0, 0.0),
        Vec4::new(0.0, s.y, 0.0, 0.0),
        Vec4::Z,
        Vec4::new(-s.x * c.x, -s.y * c.y, 0.0, 1.0),
    );
    proj = crop * proj;
    let ray_proj = crop * cam_proj;
    let side = |extent: f32, out: u32| {
        let (min, max) = FLAT_MIRROR_SIZE;
        let max = max.min(out);
        let px = if off_screen {
            0.0
        } else {
            extent / 2.0 * out as f32
        };
        (px.ceil() as u32).clamp(min.min(max), max)
    };
    let (mut width, mut height) = (
        side(hi.x - lo.x, scene.output.width),
        side(hi.y - lo.y, scene.output.height),
    );
    if m.mirror_size > 0 {
        // The scene's size for the longer side, the rectangle's aspect kept.
        let k = m.mirror_size as f32 / width.max(height) as f32;
        width = ((width as f32 * k).round() as u32).max(1);
        height = ((height as f32 * k).round() as u32).max(1);
    }
    Some(FlatMirrorView {
        view,
        proj,
        ray_proj,
        eye: reflect.transform_point3(eye),
        width,
        height,
    })
}

/// `proj` (reversed Z) with its near plane on the world plane `plane` (visible where
/// plane . p >= 0) seen through `view`, Lengyel's oblique frustum: depth 1 on the plane, more
/// behind it (clipped), and the far plane through the far corner on the visible side.
fn oblique_near(
    proj: glam::Mat4,
    view: glam::Mat4,
    plane: glam::Vec4,
    scene: &Scene,
) -> glam::Mat4 {
    use glam::Vec4;
    let c = view.inverse().transpose() * plane;
    let ty = (scene.camera.fov_y.to_radians() / 2.0).tan();
    let tx = ty * scene.output.width as f32 / scene.output.height as f32;
    let far = scene.camera.far;
    let q = Vec4::new(c.x.signum() * far * tx, c.y.signum() * far * ty, -far, 1.0);
    let t = proj.transpose();
    let cq = c.dot(q);
    if cq <= 0.0 {
        return proj; // nothing of the far plane is in front of the mirror: keep the frustum
    }
    // clip z = w - a (c . p): 0 <= z <= w keeps c . p >= 0, up to the far plane through q.
    let a = t.w_axis.dot(q) / cq;
    let mut t = t;
    t.z_axis = t.w_axis - a * c;
    t.transpose()
}

impl FlatMirrorView {
    /// The pre-pass's view: the mirrored camera.
    pub fn view(&self) -> View {
        View {
            view: self.view,
            proj: self.proj,
            eye: self.eye,
            mirrored: true,
            ray_proj: self.ray_proj,
        }
    }
}

/// The centre of object `i` in world space (a curved mirror's pre-pass is seen from it).
pub fn object_centre(scene: &Scene, i: usize) -> glam::Vec3 {
    scene.objects[i]
        .model_matrix(0.0)
        .transform_point3(glam::Vec3::ZERO)
}

#[cfg(test)]
mod tests {

    use super::*;
    use std::path::Path;

    #[test]
    fn flat_mirror_view_clips_at_the_plane_and_mirrors_the_eye() {
        let scene = crate::scene::parse_str(
            "[camera]\nposition = [0.5, 2.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"m\"\nreflect = \"mirror\"\nreflectivity = 1.0\n[[objects]]\nmesh = \"plane\"\nmaterial = \"m\"\nscale = 2.0\n",
            Path::new("inline.toml"),
        )
        .unwrap();
        let v = flat_mirror_view(&scene, 0).expect("a flat mirror");
        assert!((v.eye - glam::Vec3::new(0.5, -2.0, 4.0)).length() < 1e-5);
        assert!(
            v.view.determinant() < 0.0,
            "a mirrored view flips the winding"
        );
        let depth = |p: glam::Vec3| {
            let c = v.proj * v.view * p.extend(1.0);
            c.z / c.w
        };
        // Reversed Z: on the plane depth 1 (the near plane), above it in [0, 1), below it
        // past the near plane (clipped).
        assert!((depth(glam::Vec3::new(0.3, 0.0, -0.5)) - 1.0).abs() < 1e-4);
        for y in [0.1, 1.0, 5.0] {
            let d = depth(glam::Vec3::new(0.0, y, 0.0));
            assert!((0.0..1.0).contains(&d), "y = {y}: {d}");
        }
        assert!(depth(glam::Vec3::new(0.0, -0.2, 0.0)) > 1.0);
        // Points on the mirror project inside the cropped image.
        for p in [
            glam::Vec3::new(-2.0, 0.0, -2.0),
            glam::Vec3::new(2.0, 0.0, 2.0),
        ] {
            let c = v.proj * v.view * p.extend(1.0);
            assert!(
                c.x.abs() <= c.w * 1.0001 && c.y.abs() <= c.w * 1.0001,
                "{c}"
            );
        }
        assert!(v.width >= 16 && v.width <= scene.output.width);
        assert!(v.height >= 16 && v.height <= scene.output.height);
        // In front of the camera but far to its right: off screen, the smallest image.
        let mut away = scene.clone();
        away.objects[0].translate = [30.0, 0.0, -20.0];
        let v = flat_mirror_view(&away, 0).expect("a flat mirror");
        assert_eq!((v.width, v.height), (16, 16));
    }
}

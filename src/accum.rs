//! What the accumulation buffer needs for a scene, and each sample's camera and time (pure).
//!
//! A sample varies along up to three dimensions: the sub-pixel position (`antialias`), the
//! lens position (`camera.aperture > 0`) and the time (`camera.shutter`, when something moves).
//! Samples that vary along none are all the same image, so the frame renders one
//! ("only what the scene needs"): the plan is then exactly the single-sample plan.

use crate::sampling::{self, concentric_disk, Sample};
use crate::scene::Scene;
use glam::{Mat4, Vec3, Vec4};

/// Which dimensions the scene's samples vary along.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Jitter {
    pub pixel: bool,
    pub lens: bool,
    pub time: bool,
}

impl Jitter {
    pub fn of(scene: &Scene) -> Self {
        let many = scene.output.samples > 1;
        Jitter {
            pixel: many && scene.output.antialias,
            lens: many && scene.camera.aperture > 0.0,
            time: many && scene.has_motion() && scene.camera.shutter[0] < scene.camera.shutter[1],
        }
    }

    pub fn any(&self) -> bool {
        self.pixel || self.lens || self.time
    }
}

/// The number of sub-frames the frame renders and adds: 1 when nothing varies.
pub fn sample_count(scene: &Scene) -> u32 {
    if Jitter::of(scene).any() {
        scene.output.samples
    } else {
        1
    }
}

/// Whether the frame needs the accumulation image and the resolve pass.
pub fn needs_accumulation(scene: &Scene) -> bool {
    sample_count(scene) > 1
}

/// One sample's camera and time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSample {
    pub view: Mat4,
    pub proj: Mat4,
    /// The world position of the point on the lens (the eye for this sample).
    pub eye: Vec3,
    /// Scene time for the objects' motion.
    pub time: f32,
}

impl CameraSample {
    pub fn view_proj(&self) -> Mat4 {
        self.proj * self.view
    }
}

/// The sample sequence of the scene's pattern and seed, `sample_count` long.
pub fn scene_samples(scene: &Scene) -> Vec<Sample> {
    let j = Jitter::of(scene);
    sampling::samples_varying(
        scene.output.pattern,
        sample_count(scene) as usize,
        scene.output.seed,
        [j.pixel, j.lens, j.time],
    )
}

/// Sample `s`'s camera. `base` = (view, proj) of the pinhole camera at the pixel centres;
/// a dimension the scene doesn't vary leaves those matrices bit-for-bit as they are.
///
/// Thin lens (pbrt-v4's PerspectiveCamera): the eye moves to `aperture * d` in the lens plane,
/// d = the concentric map of the lens sample; the frustum is sheared so the plane at
/// `focus_distance` along the view axis projects where the pinhole projects it.
pub fn camera_sample(
    scene: &Scene,
    base: (Mat4, Mat4),
    jitter: Jitter,
    s: &Sample,
) -> CameraSample {
    let (mut view, mut proj) = base;
    let mut eye = Vec3::from(scene.camera.position);
    if jitter.lens {
        let d = concentric_disk(s.lens);
        let r = scene.camera.aperture as f64;
        let (lx, ly) = ((d[0] * r) as f32, (d[1] * r) as f32);
        let f = scene.camera.focus_distance;
        // Eye space: move the eye to (lx, ly, 0); x' = x - lx - (lx / f) z keeps z = -f fixed.
        let shift = Mat4::from_translation(Vec3::new(-lx, -ly, 0.0));
        let shear = Mat4::from_cols(
            Vec4::X,
            Vec4::Y,
            Vec4::new(-lx / f, -ly / f, 1.0, 0.0),
            Vec4::W,
        );
        eye = view.inverse().transform_point3(Vec3::new(lx, ly, 0.0));
        view = shift * view;
        proj *= shear;
    }
    if jitter.pixel {
        // Offset in pixels from the centre, as a translation of clip space by w * 2 d / size.
        let (w, h) = (scene.output.width as f64, scene.output.height as f64);
        let dx = (2.0 * (s.pixel[0] - 0.5) / w) as f32;
        let dy = (2.0 * (s.pixel[1] - 0.5) / h) as f32;
        let j = Mat4::from_cols(Vec4::X, Vec4::Y, Vec4::Z, Vec4::new(dx, dy, 0.0, 1.0));
        proj = j * proj;
    }
    let time = if jitter.time {
        let [t0, t1] = scene.camera.shutter;
        (t0 as f64 + s.time * (t1 as f64 - t0 as f64)) as f32
    } else {
        0.0
    };
    CameraSample {
        view,
        proj,
        eye,
        time,
    }
}

/// Circle of confusion radius in pixels for a point at eye depth `z` (> 0) with the thin
/// lens of `scene`: the lens radius scaled by |z - f| / z, projected at the image plane.
pub fn blur_radius_px(scene: &Scene, z: f64) -> f64 {
    let f = scene.camera.focus_distance as f64;
    let a = scene.camera.aperture as f64;
    let half_h = (scene.camera.fov_y as f64).to_radians() * 0.5;
    // World units at depth z spanned by one pixel: 2 z tan(fov/2) / height.
    let px_per_unit = scene.output.height as f64 / (2.0 * z * half_h.tan());
    a * (z - f).abs() / f * px_per_unit
}

/// The glAccum operations, on the CPU in f64: the reference the GPU passes are tested against.
pub mod reference {
    /// `GL_ACCUM`: acc += scale * src.
    pub fn accumulate(acc: &mut [[f64; 4]], src: &[[f64; 4]], scale: f64) {
        for (a, s) in acc.iter_mut().zip(src) {
            for c in 0..4 {
                a[c] += scale * s[c];
            }
        }
    }
    /// `GL_LOAD`: acc = scale * src.
    pub fn load(acc: &mut [[f64; 4]], src: &[[f64; 4]], scale: f64) {
        for (a, s) in acc.iter_mut().zip(src) {
            for c in 0..4 {
                a[c] = scale * s[c];
            }
        }
    }
    /// `GL_MULT`: acc *= scale.
    pub fn multiply(acc: &mut [[f64; 4]], scale: f64) {
        for a in acc.iter_mut() {
            for v in a.iter_mut() {
                *v *= scale;
            }
        }
    }
    /// `GL_ADD`: acc += value.
    pub fn add(acc: &mut [[f64; 4]], value: [f64; 4]) {
        for a in acc.iter_mut() {
            for c in 0..4 {
                a[c] += value[c];
            }
        }
    }
    /// `GL_RETURN`: out = scale * acc.
    pub fn ret(acc: &[[f64; 4]], scale: f64) -> Vec<[f64; 4]> {
        acc.iter().map(|a| a.map(|v| v * scale)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(src: &str) -> Scene {
        crate::scene::parse_str(src, std::path::Path::new("t.toml")).unwrap()
    }

    #[test]
    fn nothing_to_vary_renders_one_sample() {
        let s = scene("[output]\nsamples = 16\nantialias = false\n");
        assert_eq!(sample_count(&s), 1);
        assert!(!needs_accumulation(&s));
        let s = scene("[output]\nsamples = 16\n");
        assert_eq!(sample_count(&s), 16);
        let s = scene("[output]\nsamples = 1\n[camera]\naperture = 0.2\n");
        assert_eq!(sample_count(&s), 1);
    }

    #[test]
    fn focal_plane_projects_where_the_pinhole_projects_it() {
        let s = scene(
            "[output]\nsamples = 4\nantialias = false\n[camera]\naperture = 0.3\nfocus_distance = 4\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\n",
        );
        let v = crate::camera::View::camera(&s);
        let base = (v.view, v.proj);
        let j = Jitter::of(&s);
        assert!(j.lens && !j.pixel && !j.time);
        let pin = base.1 * base.0;
        for smp in sampling::samples(crate::scene::SamplePattern::Random, 16, 1) {
            let c = camera_sample(&s, base, j, &smp);
            let vp = c.view_proj();
            // In focus: the same pixel. Off focus (z = -8): it moves.
            let p = Vec3::new(0.7, -0.4, -4.0);
            let a = vp.project_point3(p);
            let b = pin.project_point3(p);
            assert!((a - b).length() < 1e-5, "{a} vs {b}");
            let lens = (c.eye - Vec3::ZERO).length();
            assert!(lens <= 0.3 + 1e-6);
        }
    }

    #[test]
    fn unjittered_dimensions_keep_the_matrices_bit_for_bit() {
        let s = scene("[output]\nsamples = 4\nantialias = false\n");
        let v = crate::camera::View::camera(&s);
        let base = (v.view, v.proj);
        let c = camera_sample(
            &s,
            base,
            Jitter::of(&s),
            &sampling::samples(crate::scene::SamplePattern::Random, 1, 0)[0],
        );
        assert_eq!(c.view, base.0);
        assert_eq!(c.proj, base.1);
        assert_eq!(c.time, 0.0);
    }

    #[test]
    fn blur_radius_follows_the_thin_lens() {
        let s = scene(
            "[output]\nheight = 100\n[camera]\naperture = 0.1\nfocus_distance = 5\nfov_y = 90\n",
        );
        assert_eq!(blur_radius_px(&s, 5.0), 0.0);
        // z = 10: lens radius 0.1 * 5/5 = 0.1 units at z = 10 where one unit spans 100/20 = 5 px.
        let r = blur_radius_px(&s, 10.0);
        assert!((r - 0.5).abs() < 1e-6, "{r}");
    }
}

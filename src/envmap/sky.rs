//! The procedural sky of `[environment] sky`. Its gradient is evaluated in f64 per direction
//! and made into a lat-long map on the CPU when the scene loads, so the GPU reads it as any
//! lat-long file. Its sun disc is not in the map: the lookups add it (`env_sun` in
//! shaders/common/envmap.glsl, from [`sun_uniforms`]), its edge filtered over each pixel's
//! footprint, because a disc a few texels across shows the texel grid when magnified.

use super::lookup::latlong_st;
use crate::image_io::Rgba32f;
use crate::scene::Sky;
use glam::DVec3;
use std::f64::consts::PI;

fn v3(c: [f32; 3]) -> DVec3 {
    DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)
}

/// The sky's gradient towards `d` (any length): above the horizon mix(horizon, zenith,
/// sqrt(y)), below it mix(horizon, ground, sqrt(-y)) for the unit direction's y.
pub fn gradient(sky: &Sky, d: DVec3) -> DVec3 {
    let y = d.normalize().y.clamp(-1.0, 1.0);
    let (far, w) = if y >= 0.0 {
        (v3(sky.zenith), y.sqrt())
    } else {
        (v3(sky.ground), (-y).sqrt())
    };
    v3(sky.horizon).lerp(far, w)
}

/// The angle in radians between `d` (any length) and the sun's direction, as the shader takes
/// it: 2 asin(|d - s| / 2), exact near zero.
pub fn sun_angle(sky: &Sky, d: DVec3) -> f64 {
    let sun = v3(sky.sun_direction).normalize();
    2.0 * (0.5 * (d.normalize() - sun).length()).min(1.0).asin()
}

/// Whether `d` is inside the sun's disc: within `sun_size / 2` degrees of its direction.
pub fn in_sun(sky: &Sky, d: DVec3) -> bool {
    sky.sun_size > 0.0 && sun_angle(sky, d) < (sky.sun_size as f64 / 2.0).to_radians()
}

/// The sky's radiance towards `d`: the gradient, plus `sun_color * sun_intensity` inside the
/// disc (a hard edge: the renderer filters it over the pixel, a reference over sub-pixel rays).
pub fn radiance(sky: &Sky, d: DVec3) -> DVec3 {
    let sun = if in_sun(sky, d) {
        v3(sky.sun_color) * sky.sun_intensity as f64
    } else {
        DVec3::ZERO
    };
    gradient(sky, d) + sun
}

/// The sun as the environment's uniforms hold it (envset::EnvUniforms `sun`, `sun_radiance`):
/// None for a sky without one. Its radiance is clamped to the half-float range, as the maps are.
pub fn sun_uniforms(sky: &Sky) -> Option<([f32; 4], [f32; 4])> {
    let c = v3(sky.sun_color) * sky.sun_intensity as f64;
    if sky.sun_size <= 0.0 || c.max_element() <= 0.0 {
        return None;
    }
    let d = v3(sky.sun_direction).normalize().as_vec3();
    let half = (sky.sun_size / 2.0).to_radians();
    let c = c.min(DVec3::splat(crate::range::HALF_MAX.into())).as_vec3();
    Some(([d.x, d.y, d.z, half], [c.x, c.y, c.z, 1.0]))
}

/// The unit direction at lat-long (s, t) in [0, 1]: the inverse of [`latlong_st`]
/// (s = 1/2 - atan2(x, z) / 2 pi, t = acos(y) / pi).
pub fn latlong_dir(s: f64, t: f64) -> DVec3 {
    let phi = (0.5 - s) * 2.0 * PI;
    let theta = t * PI;
    DVec3::new(
        theta.sin() * phi.sin(),
        theta.cos(),
        theta.sin() * phi.cos(),
    )
}

/// The sky's gradient (no sun) as a `resolution` x `resolution / 2` lat-long map, one
/// direction per texel centre (the PNG convention, `EnvAsset::centres` false). Bands of rows
/// are evaluated on every core (a 2048 x 1024 map was a tenth of a showcase render's CPU
/// time on one).
pub fn image(sky: &Sky) -> Rgba32f {
    let w = sky.resolution.max(2);
    let h = (w / 2).max(1);
    let mut pixels = vec![[0.0f32; 4]; (w * h) as usize];
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let rows = (h as usize).div_ceil(threads).max(1);
    std::thread::scope(|scope| {
        for (band, out) in pixels.chunks_mut(rows * w as usize).enumerate() {
            scope.spawn(move || {
                for (i, p) in out.iter_mut().enumerate() {
                    let (x, y) = (i % w as usize, band * rows + i / w as usize);
                    let d = latlong_dir((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                    let c = gradient(sky, d);
                    *p = [c.x as f32, c.y as f32, c.z as f32, 1.0];
                }
            });
        }
    });
    Rgba32f {
        width: w,
        height: h,
        pixels,
    }
}

/// Where [`image`] puts direction `d`: (x, y) in texels.
pub fn texel_of(sky: &Sky, d: DVec3) -> (f64, f64) {
    let w = sky.resolution.max(2) as f64;
    let (s, t) = latlong_st(d);
    (s * w, t * (w / 2.0).floor())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sky() -> Sky {
        Sky {
            zenith: [0.1, 0.2, 0.8],
            horizon: [0.9, 0.9, 1.0],
            ground: [0.3, 0.2, 0.1],
            sun_direction: [0.0, 1.0, -1.0],
            sun_size: 10.0,
            sun_intensity: 5.0,
            sun_color: [1.0, 1.0, 1.0],
            resolution: 256,
        }
    }

    #[test]
    fn latlong_dir_inverts_latlong_st() {
        for (s, t) in [(0.1, 0.2), (0.5, 0.5), (0.9, 0.7), (0.3, 0.95)] {
            let (s2, t2) = latlong_st(latlong_dir(s, t));
            assert!((s - s2).abs() < 1e-12 && (t - t2).abs() < 1e-12, "{s} {t}");
        }
        // +Z at the centre, +X a quarter to the left, +Y at the top.
        assert!((latlong_dir(0.5, 0.5) - DVec3::Z).length() < 1e-12);
        assert!((latlong_dir(0.25, 0.5) - DVec3::X).length() < 1e-12);
        assert!((latlong_dir(0.3, 0.0) - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn gradient_ends_and_sun_disc() {
        let k = sky();
        let at = |d: DVec3| radiance(&k, d);
        assert!((at(DVec3::Y) - v3(k.zenith)).length() < 1e-7);
        assert!((at(DVec3::X) - v3(k.horizon)).length() < 1e-7);
        assert!((at(-DVec3::Y) - v3(k.ground)).length() < 1e-7);
        // Halfway up (y = 1/4 gives sqrt = 1/2): the mean of horizon and zenith.
        let d = DVec3::new(1.0, 0.0, 0.0) * (1.0f64 - 0.0625).sqrt() + DVec3::Y * 0.25;
        let mid = (v3(k.horizon) + v3(k.zenith)) / 2.0;
        assert!((at(d) - mid).length() < 1e-6, "{:?}", at(d));
        // The disc: 5 degrees in radius around (0, 1, -1), a hard edge.
        let sun = DVec3::new(0.0, 1.0, -1.0).normalize();
        let tilt = |deg: f64| {
            let a = (45.0f64 + deg).to_radians();
            DVec3::new(0.0, a.sin(), -a.cos())
        };
        assert!((at(sun).x - 5.0 - gradient(&k, sun).x).abs() < 1e-9);
        for deg in [4.99, -4.99, 0.0] {
            assert!(in_sun(&k, tilt(deg)), "{deg}");
            assert!((at(tilt(deg)).x - 5.0 - gradient(&k, tilt(deg)).x).abs() < 1e-9);
        }
        for deg in [5.01, -5.01, 30.0] {
            assert!(!in_sun(&k, tilt(deg)), "{deg}");
            assert!((at(tilt(deg)) - gradient(&k, tilt(deg))).length() < 1e-12);
        }
        // The stable angle agrees with acos where acos is accurate, and resolves 1e-9 rad.
        for deg in [0.5, 3.0, 60.0, 179.0] {
            let d = tilt(deg);
            let acos = d.dot(sun).clamp(-1.0, 1.0).acos();
            assert!((sun_angle(&k, d) - acos).abs() < 1e-9, "{deg}");
        }
        let tiny = sun + DVec3::new(1e-9, 0.0, 0.0);
        assert!((sun_angle(&k, tiny) - 1e-9).abs() < 1e-12);
        // No sun: no disc, and no uniforms.
        let none = Sky {
            sun_size: 0.0,
            ..k.clone()
        };
        assert!(!in_sun(&none, sun) && sun_uniforms(&none).is_none());
        let (dir, rad) = sun_uniforms(&k).unwrap();
        assert!((dir[3] as f64 - 5f64.to_radians()).abs() < 1e-7 && rad == [5.0, 5.0, 5.0, 1.0]);
    }

    #[test]
    fn image_puts_each_texel_at_its_direction() {
        let k = sky();
        let img = image(&k);
        assert_eq!((img.width, img.height), (256, 128));
        // The top row is the zenith's colour, the middle rows the horizon's.
        let px = |x: u32, y: u32| img.pixels[(y * img.width + x) as usize];
        assert!((px(17, 0)[2] - 0.8).abs() < 0.01);
        let e = radiance(&k, latlong_dir(0.5, 63.5 / 128.0));
        assert!((px(128, 63)[0] as f64 - e.x).abs() < 1e-6);
        // The map holds no sun (the lookups add it): its texel is the gradient.
        let sun = DVec3::new(0.0, 1.0, -1.0);
        let (x, y) = texel_of(&k, sun);
        assert!(px(x as u32, y as u32)[0] < 1.0, "({x}, {y})");
        assert!(
            (y - 32.0).abs() < 1e-9,
            "45 degrees up is a quarter down the map"
        );
    }
}

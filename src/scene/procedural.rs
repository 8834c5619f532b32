//! Texel data of the procedural textures.

use crate::scene::types::TextureSource;

/// A generated image: `size` x `size` RGBA texels, row 0 at the top, values as
/// they would be stored in a file (the texture's `color_space` says how they
/// are read).
#[derive(Clone, Debug, PartialEq)]
pub struct ProceduralImage {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 4]>,
}

/// The texels of a procedural source; `None` for a file.
pub fn generate(source: &TextureSource) -> Option<ProceduralImage> {
    match *source {
        TextureSource::Path(_) => None,
        TextureSource::Checker {
            size,
            cells,
            colors,
        } => Some(checker(size, cells, colors)),
        TextureSource::Dimples { size, cells } => Some(dimples(size, cells)),
    }
}

/// Cell (i, j) of texel (x, y): `cells` cells across `size` texels.
fn cell_of(x: u32, size: u32, cells: u32) -> u32 {
    ((x as u64 * cells as u64) / size as u64) as u32
}

fn checker(size: u32, cells: u32, colors: [[f32; 3]; 2]) -> ProceduralImage {
    let mut texels = Vec::with_capacity(size as usize * size as usize);
    for y in 0..size {
        let cy = cell_of(y, size, cells);
        for x in 0..size {
            let c = colors[((cell_of(x, size, cells) + cy) % 2) as usize];
            texels.push([c[0], c[1], c[2], 1.0]);
        }
    }
    ProceduralImage {
        width: size,
        height: size,
        texels,
    }
}

/// A small deterministic hash -> [0, 1).
fn hash(a: u32, b: u32, salt: u32) -> f32 {
    let mut h =
        a.wrapping_mul(0x9E37_79B1) ^ b.wrapping_mul(0x85EB_CA77) ^ salt.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// One round dimple per cell, its centre and radius jittered a little, inside
/// the cell so the map tiles: h = 1 on the land between, falling smoothly
/// (zero slope at the rim and at the bottom) to 0 at the centre:
/// h = 1 - (1 - r^2)^2 for r = distance / radius < 1.
fn dimples(size: u32, cells: u32) -> ProceduralImage {
    let cell = size as f32 / cells as f32;
    let mut texels = Vec::with_capacity(size as usize * size as usize);
    for y in 0..size {
        let cy = cell_of(y, size, cells);
        for x in 0..size {
            let cx = cell_of(x, size, cells);
            // Within [0.1, 0.9] of the cell: a flat border keeps the map tileable.
            let radius = 0.3 + 0.08 * hash(cx, cy, 1);
            let room = 0.4 - radius;
            let centre = (
                0.5 + room * (2.0 * hash(cx, cy, 2) - 1.0),
                0.5 + room * (2.0 * hash(cx, cy, 3) - 1.0),
            );
            let u = (x as f32 + 0.5) / cell - cx as f32;
            let v = (y as f32 + 0.5) / cell - cy as f32;
            let r = ((u - centre.0).powi(2) + (v - centre.1).powi(2)).sqrt() / radius;
            let h = if r < 1.0 {
                1.0 - (1.0 - r * r).powi(2)
            } else {
                1.0
            };
            texels.push([h, h, h, 1.0]);
        }
    }
    ProceduralImage {
        width: size,
        height: size,
        texels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checker_starts_with_the_first_colour_top_left() {
        let img = generate(&TextureSource::Checker {
            size: 8,
            cells: 2,
            colors: [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        })
        .unwrap();
        assert_eq!(img.texels.len(), 64);
        assert_eq!(img.texels[0], [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(img.texels[3], [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(img.texels[4], [0.0, 0.0, 1.0, 1.0]);
        assert_eq!(img.texels[4 * 8], [0.0, 0.0, 1.0, 1.0]);
        assert_eq!(img.texels[4 * 8 + 4], [1.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn dimples_are_heights_in_unit_range_and_tile() {
        let img = generate(&TextureSource::Dimples { size: 64, cells: 8 }).unwrap();
        let h: Vec<f32> = img.texels.iter().map(|t| t[0]).collect();
        assert!(h.iter().all(|&v| (0.0..=1.0).contains(&v)));
        assert!(h.iter().any(|&v| v < 0.2) && h.contains(&1.0));
        // The edges are flat land, so the map wraps without a step.
        for i in 0..64 {
            assert_eq!(h[i], 1.0);
            assert_eq!(h[i * 64], 1.0);
        }
    }
}

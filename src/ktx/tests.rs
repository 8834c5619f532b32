//! Containers written byte by byte here, read back, and broken every way the reader checks.

use super::*;

fn u32s(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A KTX 1.1 file: `levels` hold each level's faces tightly packed; rows are padded to 4
/// bytes here as GL stores them, `row` bytes per row.
struct K1 {
    gl_type: u32,
    type_size: u32,
    internal: u32,
    w: u32,
    h: u32,
    faces: u32,
    count: u32,
    kvd: Vec<u8>,
    levels: Vec<Vec<u8>>,
    texel: usize,
}

impl K1 {
    fn rgba8(w: u32, h: u32, levels: Vec<Vec<u8>>) -> Self {
        K1 {
            gl_type: 0x1401,
            type_size: 1,
            internal: 0x8058,
            w,
            h,
            faces: 1,
            count: levels.len() as u32,
            kvd: Vec::new(),
            levels,
            texel: 4,
        }
    }

    fn bytes(&self) -> Vec<u8> {
        let mut b = KTX1_MAGIC.to_vec();
        b.extend(u32s(&[
            0x0403_0201,
            self.gl_type,
            self.type_size,
            0x1908,
            self.internal,
            0x1908,
            self.w,
            self.h,
            0,
            0,
            self.faces,
            self.count,
            self.kvd.len() as u32,
        ]));
        b.extend(&self.kvd);
        for (l, data) in self.levels.iter().enumerate() {
            let (w, h) = crate::graph::mip_extent(self.w, self.h, l as u32);
            let row = w as usize * self.texel;
            let pitch = row.div_ceil(4) * 4;
            let face = pitch * h as usize;
            let size = if self.faces == 6 {
                face
            } else {
                face * self.faces as usize
            };
            b.extend(u32s(&[size as u32]));
            for f in data.chunks(row * h as usize) {
                for r in f.chunks(row) {
                    b.extend(r);
                    b.extend(vec![0xEE; pitch - row]);
                }
            }
        }
        b
    }
}

fn ramp(n: usize, seed: u8) -> Vec<u8> {
    (0..n)
        .map(|i| (i as u8).wrapping_mul(37).wrapping_add(seed))
        .collect()
}

#[test]
fn ktx1_rgba8_levels_read_back_as_written() {
    let levels = vec![ramp(5 * 3 * 4, 1), ramp(2 * 4, 2), ramp(4, 3)];
    let c = parse(&K1::rgba8(5, 3, levels.clone()).bytes()).unwrap();
    assert_eq!((c.width, c.height, c.faces), (5, 3, 1));
    assert_eq!(c.format, vk::Format::R8G8B8A8_UNORM);
    assert_eq!(c.levels, levels);
}

#[test]
fn ktx1_rows_padded_to_four_bytes_are_unpadded() {
    // R8, 3x2: each 3-byte row is stored in 4.
    let levels = vec![vec![1, 2, 3, 4, 5, 6], vec![7]];
    let k = K1 {
        gl_type: 0x1401,
        type_size: 1,
        internal: 0x8229,
        texel: 1,
        count: 2,
        ..K1::rgba8(3, 2, levels.clone())
    };
    let c = parse(&k.bytes()).unwrap();
    assert_eq!(c.format, vk::Format::R8_UNORM);
    assert_eq!(c.levels, levels);
}

#[test]
fn ktx1_big_endian_r16_is_swapped() {
    let mut b = K1 {
        gl_type: 0x1403,
        type_size: 2,
        internal: 0x822A,
        texel: 2,
        count: 1,
        ..K1::rgba8(2, 1, vec![vec![0x12, 0x34, 0xAB, 0xCD]])
    }
    .bytes();
    // Rewrite the header and imageSize big-endian (the texels as written: swapped on read).
    for i in (12..64).step_by(4) {
        b[i..i + 4].reverse();
    }
    b[64..68].reverse();
    let c = parse(&b).unwrap();
    assert_eq!(c.format, vk::Format::R16_UNORM);
    assert_eq!(c.levels, vec![vec![0x34, 0x12, 0xCD, 0xAB]]);
}

#[test]
fn ktx1_orientation_up_flips_rows() {
    let mut kvd = Vec::new();
    let entry = b"KTXorientation\0S=r,T=u\0";
    kvd.extend(u32s(&[entry.len() as u32]));
    kvd.extend(entry);
    kvd.resize(kvd.len().div_ceil(4) * 4, 0);
    let k = K1 {
        kvd,
        ..K1::rgba8(1, 2, vec![vec![1, 1, 1, 1, 2, 2, 2, 2]])
    };
    assert_eq!(
        parse(&k.bytes()).unwrap().levels[0],
        vec![2, 2, 2, 2, 1, 1, 1, 1]
    );
}

#[test]
fn ktx1_cube_map_has_six_faces_per_level() {
    let faces: Vec<u8> = (0..6).flat_map(|f| vec![f as u8; 2 * 2 * 4]).collect();
    let small: Vec<u8> = (0..6).flat_map(|f| vec![10 + f as u8; 4]).collect();
    let k = K1 {
        faces: 6,
        ..K1::rgba8(2, 2, vec![faces.clone(), small.clone()])
    };
    let c = parse(&k.bytes()).unwrap();
    assert_eq!(c.faces, 6);
    assert_eq!(c.levels, vec![faces, small]);
}

#[test]
fn ktx1_lies_and_truncations_are_one_line_errors() {
    let good = K1::rgba8(4, 4, vec![ramp(64, 0), ramp(16, 1), ramp(4, 2)]).bytes();
    parse(&good).unwrap();
    // Every truncation fails, none panics.
    for n in 0..good.len() {
        let e = parse(&good[..n]).unwrap_err();
        assert!(!e.contains('\n'), "{e}");
    }
    let expect = |b: Vec<u8>, want: &str| {
        let e = parse(&b).unwrap_err();
        assert!(e.contains(want), "{e:?} lacks {want:?}");
    };
    // A level count the size does not allow.
    let mut b = good.clone();
    b[56..60].copy_from_slice(&4u32.to_le_bytes());
    expect(b, "4 mip levels: a 4x4 image has at most 3");
    // More levels than stored.
    let mut b = good.clone();
    b[56..60].copy_from_slice(&3u32.to_le_bytes());
    b[36..40].copy_from_slice(&5u32.to_le_bytes());
    expect(b, "imageSize 64, a 5x4");
    // A lying imageSize.
    let mut b = good.clone();
    b[64..68].copy_from_slice(&60u32.to_le_bytes());
    expect(b, "level 0: imageSize 60");
    // Unknown format, bad endianness, key/value data past the end, zero size, a 3D texture.
    let mut b = good.clone();
    b[28..32].copy_from_slice(&0x1234u32.to_le_bytes());
    expect(b, "glInternalFormat 0x1234");
    let mut b = good.clone();
    b[12..16].copy_from_slice(&7u32.to_le_bytes());
    expect(b, "endianness");
    let mut b = good.clone();
    b[60..64].copy_from_slice(&u32::MAX.to_le_bytes());
    expect(b, "key/value data");
    let mut b = good.clone();
    b[36..40].copy_from_slice(&0u32.to_le_bytes());
    expect(b, "no pixels");
    let mut b = good.clone();
    b[44..48].copy_from_slice(&2u32.to_le_bytes());
    expect(b, "only 2D");
    let mut b = good.clone();
    b[36..40].copy_from_slice(&100_000u32.to_le_bytes());
    expect(b, "at most 16384");
    // glType 0 says compressed; RGBA8 is not.
    let mut b = good;
    b[16..20].copy_from_slice(&0u32.to_le_bytes());
    expect(b, "do not match");
}

#[test]
fn ktx1_formats_all_have_layouts() {
    assert!(ktx1::every_mapped_format_has_a_layout());
    assert_eq!(
        ktx1::gl_internal_format(vk::Format::ASTC_12X12_SRGB_BLOCK),
        Some(0x93DD)
    );
}

/// A KTX2 file of `levels` (level 0 first), each stored as given, with the crate's DFD.
fn ktx2_file(
    format: vk::Format,
    w: u32,
    h: u32,
    faces: u32,
    scheme: u32,
    levels: &[(Vec<u8>, u64)],
) -> Vec<u8> {
    let f = ::ktx2::Format::new(format.as_raw() as u32).unwrap();
    let (basic, type_size) = ::ktx2::dfd::Basic::from_format(f).unwrap();
    let block = ::ktx2::dfd::Block::Basic(basic).to_vec();
    let mut dfd = u32s(&[4 + block.len() as u32]);
    dfd.extend(block);
    let n = levels.len();
    let dfd_at = 80 + 24 * n;
    let data_at = dfd_at + dfd.len();
    let mut b = KTX2_MAGIC.to_vec();
    b.extend(u32s(&[
        format.as_raw() as u32,
        type_size,
        w,
        h,
        0,
        0,
        faces,
        n as u32,
        scheme,
        dfd_at as u32,
        dfd.len() as u32,
        0,
        0,
    ]));
    b.extend([0u8; 16]); // no supercompression global data
    let mut at = data_at as u64;
    for (data, full) in levels {
        for v in [at, data.len() as u64, *full] {
            b.extend(v.to_le_bytes());
        }
        at += data.len() as u64;
    }
    b.extend(dfd);
    for (data, _) in levels {
        b.extend(data);
    }
    b
}

fn plain(levels: &[Vec<u8>]) -> Vec<(Vec<u8>, u64)> {
    levels.iter().map(|l| (l.clone(), l.len() as u64)).collect()
}

#[test]
fn ktx2_uncompressed_levels_read_back_as_written() {
    let levels = vec![ramp(4 * 2 * 2, 5), ramp(2 * 2, 6), ramp(2, 7)];
    let b = ktx2_file(vk::Format::R16_UNORM, 4, 2, 1, 0, &plain(&levels));
    let c = parse(&b).unwrap();
    assert_eq!((c.width, c.height, c.format), (4, 2, vk::Format::R16_UNORM));
    assert_eq!(c.levels, levels);
    // A cube map of RGBA32F: six faces per level.
    let face: Vec<u8> = (0..6u32)
        .flat_map(|f| [f as f32, 0.5, 0.25, 1.0])
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let b = ktx2_file(
        vk::Format::R32G32B32A32_SFLOAT,
        1,
        1,
        6,
        0,
        &plain(std::slice::from_ref(&face)),
    );
    let c = parse(&b).unwrap();
    assert_eq!((c.faces, c.levels.clone()), (6, vec![face]));
}

#[test]
fn ktx2_block_compressed_levels_are_kept_as_stored() {
    // BC7 8x8: four 16-byte blocks, then one, then one (4x4 and smaller take a whole block).
    let levels = vec![ramp(64, 1), ramp(16, 2), ramp(16, 3), ramp(16, 4)];
    let b = ktx2_file(vk::Format::BC7_SRGB_BLOCK, 8, 8, 1, 0, &plain(&levels));
    let c = parse(&b).unwrap();
    assert_eq!(c.format, vk::Format::BC7_SRGB_BLOCK);
    assert_eq!(c.levels, levels);
}

#[test]
fn ktx2_zstd_and_zlib_levels_are_decoded() {
    use std::io::Write;
    let levels = vec![ramp(4 * 4 * 4, 9), ramp(2 * 2 * 4, 8), ramp(4, 7)];
    let zstd: Vec<(Vec<u8>, u64)> = levels
        .iter()
        .map(|l| {
            let z = ruzstd::encoding::compress_to_vec(
                &l[..],
                ruzstd::encoding::CompressionLevel::Fastest,
            );
            (z, l.len() as u64)
        })
        .collect();
    let b = ktx2_file(vk::Format::R8G8B8A8_UNORM, 4, 4, 1, 2, &zstd);
    assert_eq!(parse(&b).unwrap().levels, levels);
    let zlib: Vec<(Vec<u8>, u64)> = levels
        .iter()
        .map(|l| {
            let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
            e.write_all(l).unwrap();
            (e.finish().unwrap(), l.len() as u64)
        })
        .collect();
    let b = ktx2_file(vk::Format::R8G8B8A8_UNORM, 4, 4, 1, 3, &zlib);
    assert_eq!(parse(&b).unwrap().levels, levels);
    // A stream that inflates to more than its level holds is refused.
    let mut lying = zstd.clone();
    lying[2] = (
        ruzstd::encoding::compress_to_vec(
            &[0u8; 4096][..],
            ruzstd::encoding::CompressionLevel::Fastest,
        ),
        4,
    );
    let b = ktx2_file(vk::Format::R8G8B8A8_UNORM, 4, 4, 1, 2, &lying);
    assert!(parse(&b).unwrap_err().contains("level 2: 5 bytes"));
}

#[test]
fn ktx2_lies_and_truncations_are_one_line_errors() {
    let levels = vec![ramp(16 * 4, 0), ramp(4 * 4, 1), ramp(4, 2)];
    let good = ktx2_file(vk::Format::R8G8B8A8_SRGB, 4, 4, 1, 0, &plain(&levels));
    parse(&good).unwrap();
    for n in 0..good.len() {
        let e = parse(&good[..n]).unwrap_err();
        assert!(!e.contains('\n'), "{e}");
    }
    let expect = |b: Vec<u8>, want: &str| {
        let e = parse(&b).unwrap_err();
        assert!(e.contains(want), "{e:?} lacks {want:?}");
    };
    // A level the size of another.
    let mut wrong = plain(&levels);
    wrong[1] = (ramp(8, 1), 8);
    expect(
        ktx2_file(vk::Format::R8G8B8A8_SRGB, 4, 4, 1, 0, &wrong),
        "level 1: 8 bytes",
    );
    // More levels than the size allows.
    let mut four = plain(&levels);
    four.push((ramp(4, 3), 4));
    expect(
        ktx2_file(vk::Format::R8G8B8A8_SRGB, 4, 4, 1, 0, &four),
        "4 mip levels",
    );
    // A format with no layout, Basis (UNDEFINED), and BasisLZ.
    let mut b = good.clone();
    b[12..16].copy_from_slice(&(vk::Format::R8G8B8_UNORM.as_raw() as u32).to_le_bytes());
    expect(b, "R8G8B8_UNORM is not supported");
    let mut b = good.clone();
    b[12..16].copy_from_slice(&0u32.to_le_bytes());
    expect(b, "Basis Universal");
    let mut b = good.clone();
    b[44..48].copy_from_slice(&1u32.to_le_bytes());
    expect(b, "BasisLZ is not supported");
    // Five faces; a level offset past the end.
    let mut b = good.clone();
    b[36..40].copy_from_slice(&5u32.to_le_bytes());
    expect(b, "5 faces");
    let mut b = good;
    b[80..88].copy_from_slice(&u64::MAX.to_le_bytes());
    expect(b, "KTX2: unexpected end");
}

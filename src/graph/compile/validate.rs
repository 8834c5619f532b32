//! Declaration errors that need no scheduling: image shapes, formats and use ranges.
//! Checked for every pass, culled or not: a bad declaration is a bug either way.

use crate::graph::access::Access;
use crate::graph::compile::GraphError;
use crate::graph::declare::{
    format_texel_bytes, is_depth_format, mip_count, FrameDesc, ImageDesc, Lifetime,
};

pub(super) fn validate(desc: &FrameDesc) -> Result<(), GraphError> {
    for img in &desc.images {
        validate_image(img)?;
    }
    for pass in &desc.passes {
        for u in &pass.uses {
            let Some(img) = desc.images.get(u.image.0 as usize) else {
                return Err(GraphError::UnknownImage {
                    pass: pass.name.clone(),
                    image: u.image.0,
                    count: desc.images.len(),
                });
            };
            let r = u.range;
            if r.mip_count == 0 || r.layer_count == 0 {
                return Err(GraphError::EmptyRange {
                    pass: pass.name.clone(),
                    image: img.name.clone(),
                });
            }
            // Compare in u64: base + count may overflow u32 in a broken declaration.
            let end = |base: u32, count: u32| u64::from(base) + u64::from(count);
            if end(r.base_mip, r.mip_count) > u64::from(img.mip_levels)
                || end(r.base_layer, r.layer_count) > u64::from(img.layers)
            {
                return Err(GraphError::OutOfRange {
                    pass: pass.name.clone(),
                    image: img.name.clone(),
                    mips: r.base_mip..r.mip_end(),
                    layers: r.base_layer..r.layer_end(),
                    mip_levels: img.mip_levels,
                    layer_count: img.layers,
                });
            }
            if u.discard && !u.access.info().write {
                return Err(GraphError::DiscardedRead {
                    pass: pass.name.clone(),
                    image: img.name.clone(),
                    access: u.access,
                });
            }
            if let Some(needs) = aspect_mismatch(img, u.access) {
                return Err(GraphError::WrongAspect {
                    pass: pass.name.clone(),
                    image: img.name.clone(),
                    format: img.format,
                    access: u.access,
                    needs,
                });
            }
        }
    }
    Ok(())
}

fn validate_image(img: &ImageDesc) -> Result<(), GraphError> {
    if format_texel_bytes(img.format).is_none() {
        return Err(GraphError::UnknownFormat {
            image: img.name.clone(),
            format: img.format,
        });
    }
    if img.width == 0 || img.height == 0 || img.mip_levels == 0 || img.layers == 0 {
        return Err(GraphError::ZeroSize {
            image: img.name.clone(),
            width: img.width,
            height: img.height,
            mip_levels: img.mip_levels,
            layers: img.layers,
        });
    }
    let max = mip_count(img.width, img.height);
    if img.mip_levels > max {
        return Err(GraphError::TooManyMips {
            image: img.name.clone(),
            width: img.width,
            height: img.height,
            mip_levels: img.mip_levels,
            max,
        });
    }
    if img.cube {
        if !img.layers.is_multiple_of(6) {
            return Err(GraphError::CubeLayers {
                image: img.name.clone(),
                layers: img.layers,
            });
        }
        if img.width != img.height {
            return Err(GraphError::CubeNotSquare {
                image: img.name.clone(),
                width: img.width,
                height: img.height,
            });
        }
    }
    if img.external && img.lifetime == Lifetime::Transient {
        return Err(GraphError::ExternalTransient {
            image: img.name.clone(),
        });
    }
    if let Lifetime::Imported {
        initial,
        final_access,
    } = &img.lifetime
    {
        for access in initial.iter().chain(final_access) {
            if let Some(needs) = aspect_mismatch(img, *access) {
                return Err(GraphError::StateWrongAspect {
                    image: img.name.clone(),
                    access: *access,
                    needs,
                });
            }
        }
    }
    Ok(())
}

/// Depth accesses need a depth image; attachments and storage of colour need a colour one.
fn aspect_mismatch(img: &ImageDesc, access: Access) -> Option<&'static str> {
    let depth = is_depth_format(img.format);
    if access.is_depth() && !depth {
        Some("depth")
    } else if access.is_color_only() && depth {
        Some("colour")
    } else {
        None
    }
}

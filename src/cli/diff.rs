//! `specula diff`: two images compared (RMSE, PSNR, mean FLIP), optionally a heat map.

use crate::{image_io, metrics, InputError};
use anyhow::Result;
use std::path::Path;

pub fn diff(a: &Path, b: &Path, max_flip: Option<f64>, heatmap: Option<&Path>) -> Result<u8> {
    let ia = image_io::load_linear(a)?;
    let ib = image_io::load_linear(b)?;
    let stats = metrics::compare(&ia, &ib).map_err(|e| InputError(format!("{e}")))?;
    println!(
        "rmse {:.6}  psnr {:.2} dB  flip {:.6}",
        stats.rmse, stats.psnr, stats.mean_flip
    );
    if let Some(h) = heatmap {
        let (_, map) = metrics::flip(&ia, &ib).map_err(|e| InputError(format!("{e}")))?;
        image_io::save(h, &map)?;
    }
    Ok(match max_flip {
        Some(m) if stats.mean_flip > m => 1,
        _ => 0,
    })
}

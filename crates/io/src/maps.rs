//! Material maps from image files: the first channel is the value `t` (no sRGB decoding).

use std::path::Path;

use image::DynamicImage;
use marrow_lattice::MapImage;

use crate::error::{IoError, Result};

/// Reads a map image: `t` = the first channel / (2^bits - 1) for 8- and 16-bit images, the
/// first channel clamped to [0, 1] for float images. Row 0 is the top of the image.
pub fn read_map(path: &Path) -> Result<MapImage> {
    let bytes = crate::error::read_file(path)?;
    let img = image::load_from_memory(&bytes).map_err(|e| match e {
        // a valid image beyond the decoder's memory limit: say so, not "save it as a PNG"
        image::ImageError::Limits(_) => {
            let (width, height) = image::ImageReader::new(std::io::Cursor::new(&bytes))
                .with_guessed_format()
                .ok()
                .and_then(|r| r.into_dimensions().ok())
                .unwrap_or((0, 0));
            IoError::MapTooLarge {
                path: path.to_owned(),
                width,
                height,
            }
        }
        e => IoError::Map {
            path: path.to_owned(),
            message: e.to_string(),
        },
    })?;
    let (w, h) = (img.width(), img.height());
    let texels: Vec<f32> = match img {
        DynamicImage::ImageLuma8(b) => b.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
        DynamicImage::ImageLumaA8(b) => b.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
        DynamicImage::ImageRgb8(b) => b.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
        DynamicImage::ImageRgba8(b) => b.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
        DynamicImage::ImageLuma16(b) => b.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
        DynamicImage::ImageLumaA16(b) => b.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
        DynamicImage::ImageRgb16(b) => b.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
        DynamicImage::ImageRgba16(b) => b.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
        DynamicImage::ImageRgb32F(b) => b.pixels().map(|p| p.0[0].clamp(0.0, 1.0)).collect(),
        DynamicImage::ImageRgba32F(b) => b.pixels().map(|p| p.0[0].clamp(0.0, 1.0)).collect(),
        other => other
            .to_luma32f()
            .pixels()
            .map(|p| p.0[0].clamp(0.0, 1.0))
            .collect(),
    };
    MapImage::new(w, h, texels).map_err(|e| IoError::Map {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

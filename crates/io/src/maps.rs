//! Material maps from image files: the first channel is the value `t` (no sRGB decoding).

use std::path::Path;

use image::DynamicImage;
use marrow_lattice::MapImage;

use crate::error::{IoError, Result};

/// Reads a map image: `t` = the first channel / (2^bits - 1) for 8- and 16-bit images, the
/// first channel clamped to [0, 1] for float images. Row 0 is the top of the image.
pub fn read_map(path: &Path) -> Result<MapImage> {
    let bytes = crate::error::read_file(path)?;
    if bytes.starts_with(&EXR_MAGIC) {
        match read_exr_single_channel(&bytes) {
            Some(Ok(map)) => {
                return MapImage::new(map.0, map.1, map.2).map_err(|e| IoError::Map {
                    path: path.to_owned(),
                    message: e.to_string(),
                })
            }
            Some(Err((width, height))) => {
                return Err(IoError::MapTooLarge {
                    path: path.to_owned(),
                    width,
                    height,
                })
            }
            None => {}
        }
    }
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

/// The first four bytes of every OpenEXR file.
const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// The most bytes of samples a map may decode to: the image crate's default allocation
/// limit, so an EXR map and a PNG one are held to the same.
const MAP_DECODE_LIMIT: u64 = 512 << 20;

/// A single-channel EXR: its width, height and texels, or (Err) its size where its samples
/// would pass [`MAP_DECODE_LIMIT`].
type SingleChannel = Result<(u32, u32, Vec<f32>), (u32, u32)>;

/// An OpenEXR image of one channel (a greyscale `Y` map, as Nuke, Substance and Houdini
/// write them), which the image crate refuses: its samples clamped to [0, 1], row 0 at the
/// top. None for anything else (the image crate reads RGB and RGBA files, and says what is
/// wrong with a broken one). The header is read first: the samples are allocated from its
/// size, so a file that claims terabytes is refused by its claim, before any allocation.
fn read_exr_single_channel(bytes: &[u8]) -> Option<SingleChannel> {
    use exr::prelude::{read, FlatSamples, ReadChannels, ReadLayers};
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).ok()?;
    let header = meta.headers.iter().find(|h| !h.deep)?;
    if header.channels.list.len() != 1 {
        return None;
    }
    let (w, h) = (header.layer_size.width(), header.layer_size.height());
    let clamp = |x: usize| u32::try_from(x).unwrap_or(u32::MAX);
    if (w as u64).saturating_mul(h as u64).saturating_mul(4) > MAP_DECODE_LIMIT {
        return Some(Err((clamp(w), clamp(h))));
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .ok()?;
    let layer = &image.layer_data;
    let [channel] = layer.channel_data.list.as_slice() else {
        return None;
    };
    let texels: Vec<f32> = match &channel.sample_data {
        FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
        FlatSamples::F32(v) => v.clone(),
        FlatSamples::U32(v) => v.iter().map(|&x| x as f32).collect(),
    };
    let texels = texels.into_iter().map(|t| t.clamp(0.0, 1.0)).collect();
    Some(Ok((
        layer.size.width() as u32,
        layer.size.height() as u32,
        texels,
    )))
}

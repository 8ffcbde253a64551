//! `marrow render`: a picture of the skin, its map and a cross-section, offscreen.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use image::ImageEncoder;
use marrow_lattice::MapSource;

use super::{bake_lattice, refuse_overwriting_inputs, usage, LatticeArgs};

#[derive(clap::Args)]
pub(crate) struct RenderArgs {
    #[command(flatten)]
    pub(crate) lattice: LatticeArgs,
    /// Cross-section: AXIS=FRACTION of the bounding box (x, y or z), cutting away the side
    /// above the plane; without it the whole skin is drawn.
    #[arg(long)]
    pub(crate) slice: Option<String>,
    /// Field on the cut face: distance, normal, influence, boundary, value[:CHANNEL] or
    /// propagated[:CHANNEL].
    #[arg(long, default_value = "value")]
    pub(crate) field: String,
    /// Viewpoint.
    #[arg(long, value_enum, default_value_t = ViewArg::ThreeQuarter)]
    pub(crate) view: ViewArg,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x720")]
    pub(crate) size: String,
    /// Draw the mesh's edges.
    #[arg(long)]
    pub(crate) wireframe: bool,
    /// Diverging colormap instead of viridis.
    #[arg(long)]
    pub(crate) diverging: bool,
    /// Output image (.png).
    #[arg(long, short = 'o')]
    pub(crate) out: PathBuf,
}

/// `--view`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ViewArg {
    /// Looking along -z.
    Front,
    /// Looking along -x.
    Side,
    /// Looking down.
    Top,
    /// From the front right and a little above (the app's first view).
    ThreeQuarter,
}

pub(crate) fn run(a: RenderArgs) -> Result<()> {
    let t0 = Instant::now();
    let preset = match a.view {
        ViewArg::Front => marrow_viewer::ViewPreset::Front,
        ViewArg::Side => marrow_viewer::ViewPreset::Side,
        ViewArg::Top => marrow_viewer::ViewPreset::Top,
        ViewArg::ThreeQuarter => marrow_viewer::ViewPreset::ThreeQuarter,
    };
    let size = a
        .size
        .split_once('x')
        .and_then(|(w, h)| Some([w.parse::<u32>().ok()?, h.parse::<u32>().ok()?]))
        .filter(|s| (16..=8192).contains(&s[0]) && (16..=8192).contains(&s[1]))
        .ok_or_else(|| {
            usage(format!(
                "--size {:?}: use WIDTHxHEIGHT, 16 to 8192 each, for example 960x720",
                a.size
            ))
        })?;
    let slice = match &a.slice {
        None => None,
        Some(s) => {
            let parsed = s.split_once('=').and_then(|(ax, f)| {
                let axis = ["x", "y", "z"].iter().position(|&n| n == ax)?;
                let f: f64 = f.parse().ok()?;
                (0.0..=1.0).contains(&f).then_some((axis, f))
            });
            Some(parsed.ok_or_else(|| {
                usage(format!(
                    "--slice {s:?}: use x, y or z = a fraction from 0 to 1, for example z=0.5"
                ))
            })?)
        }
    };
    if a.out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        != Some("png".into())
    {
        return Err(usage(format!(
            "--out {}: name a .png file",
            a.out.display()
        )));
    }
    refuse_overwriting_inputs(&a.out, &a.lattice)?;
    let lat = bake_lattice(&a.lattice, t0)?.lattice;
    let field = marrow_viewer::Field::parse(&a.field, &lat).ok_or_else(|| {
        usage(format!(
            "--field {:?}: use distance, normal, influence, boundary, value[:CHANNEL] or propagated[:CHANNEL] (channels: {})",
            a.field,
            lat.channels().iter().map(|c| c.channel.name.as_str()).collect::<Vec<_>>().join(", ")
        ))
    })?;
    let gpu = marrow_viewer::Gpu::headless()?;
    // the skin shows the map of the channel on the cut face (or the first painted one)
    let map_channel = match field {
        marrow_viewer::Field::Value(c) | marrow_viewer::Field::Propagated(c) => Some(c),
        _ => (0..lat.channels().len()).find(|&c| matches!(lat.source(c), Ok(MapSource::Image(_)))),
    };
    let scene = marrow_viewer::SceneRenderer::new(
        &gpu,
        marrow_viewer::OFFSCREEN_FORMAT,
        &lat,
        map_channel,
        field,
    );
    if let (Some(note), false) = (scene.display_note(&gpu), a.lattice.quiet) {
        eprintln!("note: {note}");
    }
    let (lo, hi) = scene.bounds;
    let camera = marrow_viewer::Camera::framing(lo, hi, preset);
    let mut view = marrow_viewer::View::new(camera, size);
    view.wireframe = a.wireframe;
    view.diverging = a.diverging;
    view.show_map = map_channel.is_some_and(|c| matches!(lat.source(c), Ok(MapSource::Image(_))));
    view.cut = slice.map(|(axis, f)| marrow_viewer::Cut {
        axis,
        position: (lo[axis] + f * (hi[axis] - lo[axis])) as f32,
        above: true,
    });
    let pixels = marrow_viewer::render_to_pixels(&gpu, &scene, &view);
    let png = {
        let mut bytes = Vec::new();
        image::codecs::png::PngEncoder::new(&mut bytes)
            .write_image(&pixels, size[0], size[1], image::ExtendedColorType::Rgba8)
            .context("encoding the PNG")?;
        bytes
    };
    marrow_io::write_atomic(&a.out, |w| w.write_all(&png))?;
    if !a.lattice.quiet {
        let legend = marrow_viewer::legend(&lat, field);
        eprintln!(
            "rendered {}x{} on {} into {} ({} from {} to {}{}{})",
            size[0],
            size[1],
            gpu.adapter_info.name,
            a.out.display(),
            legend.label,
            legend.min,
            legend.max,
            if legend.unit.is_empty() { "" } else { " " },
            legend.unit
        );
    }
    Ok(())
}

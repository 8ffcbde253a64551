//! The `marrow` binary: the painting application (no subcommand) and the command line
//! (`bake`, `info`, `render`). Exit status: 0 on success, 2 on a usage error, 1 on any
//! other error.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use image::ImageEncoder;
use marrow_io::SiteArrays;
use marrow_lattice::{
    Channel, Geometry, Lattice, MapSource, Mesh, NormalMode, Scale, Settings, Wrap, MAX_RESOLUTION,
};

#[derive(Parser)]
#[command(
    name = "marrow",
    version,
    about = "Paint material maps on a skin; Marrow carries them into the lattice inside it."
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// A mesh to open in the painting application (without one: the built-in character).
    file: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Bake a skin's lattice and its channels to a file, without a window.
    Bake(BakeArgs),
    /// Describe a mesh: triangles, parts, texture coordinates, skinning, closedness, size.
    Info(InfoArgs),
    /// Render a picture of the skin, its map and a cross-section of the lattice (PNG).
    Render(RenderArgs),
    /// Simulate the painted lattice (voxel finite elements) driven by the mesh's skeleton
    /// and clip, or by pins, and write the skin's motion (.npz, .pc2 or .glb).
    Simulate(simulate::SimulateArgs),
}

mod simulate;

#[derive(clap::Args)]
struct LatticeArgs {
    /// The skin mesh (.glb, .gltf, .obj); without one, the built-in sample character.
    mesh: Option<PathBuf>,
    /// Cells along the longest axis of the mesh's bounding box (2 to 4096).
    #[arg(long, short = 'r', default_value_t = 64)]
    resolution: u32,
    /// A channel: NAME:UNIT:DEFAULT:MIN:MAX[:linear|log]. Default: stiffness:kPa:10:1:1000:log.
    #[arg(long = "channel", value_name = "SPEC")]
    channels: Vec<String>,
    /// A map for a channel: NAME=IMAGE (PNG or EXR; the first channel is the value), or
    /// NAME=@COLOR_0 for the mesh's per-vertex colour (first channel).
    #[arg(long = "map", value_name = "NAME=FILE")]
    maps: Vec<String>,
    /// Wrap mode of image maps: repeat, clamp or mirror.
    #[arg(long, default_value = "repeat")]
    wrap: String,
    /// Paint reaches this many sites deep (default: the lattice's largest depth).
    #[arg(long)]
    dmax: Option<u32>,
    /// Influence threshold in [0, 1].
    #[arg(long, default_value_t = 0.0)]
    tau: f64,
    /// Boundary normals: lattice (the poster's rule) or mesh (the skin's normals).
    #[arg(long, default_value = "lattice")]
    normals: String,
    /// Refuse bakes estimated to need more memory than this (GiB).
    #[arg(long, default_value_t = 8.0)]
    memory_budget: f64,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    quiet: bool,
}

#[derive(clap::Args)]
struct BakeArgs {
    #[command(flatten)]
    lattice: LatticeArgs,
    /// Output file: .json, .mlat (binary), .vti (ParaView) or .npz (NumPy).
    #[arg(long, short = 'o')]
    out: PathBuf,
}

#[derive(clap::Args)]
struct RenderArgs {
    #[command(flatten)]
    lattice: LatticeArgs,
    /// Cross-section: AXIS=FRACTION of the bounding box (x, y or z), cutting away the side
    /// above the plane; without it the whole skin is drawn.
    #[arg(long)]
    slice: Option<String>,
    /// Field on the cut face: distance, normal, influence, boundary, value[:CHANNEL] or
    /// propagated[:CHANNEL].
    #[arg(long, default_value = "value")]
    field: String,
    /// Viewpoint: front, side, top or three-quarter.
    #[arg(long, default_value = "three-quarter")]
    view: String,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x720")]
    size: String,
    /// Draw the mesh's edges.
    #[arg(long)]
    wireframe: bool,
    /// Diverging colormap instead of viridis.
    #[arg(long)]
    diverging: bool,
    /// Output image (.png).
    #[arg(long, short = 'o')]
    out: PathBuf,
}

#[derive(clap::Args)]
struct InfoArgs {
    /// The mesh (.glb, .gltf, .obj).
    mesh: PathBuf,
}

/// A mistake in the arguments: exit status 2.
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

fn usage(msg: String) -> anyhow::Error {
    Usage(msg).into()
}

fn parse_channel(spec: &str) -> Result<Channel> {
    let parts: Vec<&str> = spec.split(':').collect();
    if !(5..=6).contains(&parts.len()) {
        return Err(usage(format!(
            "--channel {spec:?}: expected NAME:UNIT:DEFAULT:MIN:MAX[:linear|log], for example stiffness:kPa:10:1:1000:log"
        )));
    }
    let num = |i: usize, what: &str| -> Result<f64> {
        parts[i].parse().map_err(|_| {
            usage(format!(
                "--channel {spec:?}: {what} {:?} is not a number",
                parts[i]
            ))
        })
    };
    let scale = match parts.get(5).copied().unwrap_or("linear") {
        "linear" => Scale::Linear,
        "log" => Scale::Log,
        other => {
            return Err(usage(format!(
                "--channel {spec:?}: scale {other:?} must be linear or log"
            )))
        }
    };
    Channel::new(
        parts[0],
        parts[1],
        num(2, "DEFAULT")?,
        num(3, "MIN")?,
        num(4, "MAX")?,
        scale,
    )
    .map_err(|e| usage(format!("--channel {spec:?}: {e}")))
}

/// What a channel is painted from, as given on the command line.
enum MapArg {
    None,
    Image(PathBuf),
    VertexColor,
}

fn load_mesh(path: Option<&Path>, say: &dyn Fn(String)) -> Result<(Mesh, Option<marrow_sim::Rig>)> {
    match path {
        Some(p) => {
            let (m, report, rig) = marrow_io::load_mesh_rig(p)?;
            for w in &report.warnings {
                say(format!("warning: {w}"));
            }
            Ok((m, rig))
        }
        None => Ok((marrow_lattice::shapes::humanoid(), None)),
    }
}

fn spinner(quiet: bool) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::hidden();
    if !quiet {
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {elapsed} {msg}")
                .expect("valid template"),
        );
        // shown only for work that takes more than half a second
        let shown = bar.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(500));
            if !shown.is_finished() {
                shown.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                shown.enable_steady_tick(Duration::from_millis(100));
            }
        });
    }
    bar
}

fn bake(args: BakeArgs) -> Result<()> {
    let t0 = Instant::now();
    let out = args.out;
    marrow_io::Format::of(&out).map_err(|e| usage(format!("--out: {e}")))?;
    let Baked {
        lattice: lat,
        maps,
        mut steps,
        ..
    } = bake_lattice(&args.lattice, t0)?;
    let quiet = args.lattice.quiet;
    let say = |s: String| {
        if !quiet {
            eprintln!("{s}");
        }
    };
    let t = Instant::now();
    let arrays = SiteArrays::from_lattice(&lat, &maps);
    marrow_io::export(&out, &arrays)?;
    steps.push(("export".into(), t.elapsed().as_secs_f64()));
    say(format!(
        "baked a {} into {}",
        lat.geometry.summary(),
        out.display()
    ));
    say(step_summary(&steps, t0));
    Ok(())
}

type Steps = Vec<(String, f64)>;

/// The timing line of a command: each step's seconds and the total since `t0`.
fn step_summary(steps: &Steps, t0: Instant) -> String {
    format!(
        "  {} (total {:.3} s)",
        steps
            .iter()
            .map(|(n, s)| format!("{n} {s:.3} s"))
            .collect::<Vec<_>>()
            .join(", "),
        t0.elapsed().as_secs_f64()
    )
}

/// What [`bake_lattice`] made.
struct Baked {
    lattice: Lattice,
    /// Each channel's map as the export records it.
    maps: Vec<Option<String>>,
    /// Seconds per step so far.
    steps: Steps,
    /// The mesh's rig (glTF files).
    rig: Option<marrow_sim::Rig>,
}

/// Loads the mesh and maps and bakes the lattice with its channels (bake, render and
/// simulate share it); the mesh's rig comes back beside it.
fn bake_lattice(a: &LatticeArgs, t0: Instant) -> Result<Baked> {
    let quiet = a.quiet;
    let say = |s: String| {
        if !quiet {
            eprintln!("{s}");
        }
    };
    // the arguments first: a usage error costs no loading
    if !(2..=MAX_RESOLUTION).contains(&a.resolution) {
        return Err(usage(format!(
            "--resolution {}: use a resolution from 2 to {MAX_RESOLUTION}",
            a.resolution
        )));
    }
    let normals = match a.normals.as_str() {
        "lattice" => NormalMode::Lattice,
        "mesh" => NormalMode::Mesh,
        other => return Err(usage(format!("--normals {other:?}: use lattice or mesh"))),
    };
    let wrap = match a.wrap.as_str() {
        "repeat" => Wrap::Repeat,
        "clamp" => Wrap::Clamp,
        "mirror" => Wrap::Mirror,
        other => {
            return Err(usage(format!(
                "--wrap {other:?}: use repeat, clamp or mirror"
            )))
        }
    };
    if !(0.0..=1.0).contains(&a.tau) {
        return Err(usage(format!(
            "--tau {}: use a threshold from 0 to 1",
            a.tau
        )));
    }
    if a.dmax.is_some_and(|d| d < 2) {
        return Err(usage("--dmax: use a depth of at least 2 sites".into()));
    }
    if !(a.memory_budget > 0.0) {
        return Err(usage(
            "--memory-budget: give a positive number of GiB".into(),
        ));
    }
    let mut channels: Vec<(Channel, MapArg)> = Vec::new();
    for spec in &a.channels {
        let c = parse_channel(spec)?;
        if channels.iter().any(|(o, _)| o.name == c.name) {
            return Err(usage(format!("--channel {}: given twice", c.name)));
        }
        channels.push((c, MapArg::None));
    }
    for spec in &a.maps {
        let Some((name, file)) = spec.split_once('=') else {
            return Err(usage(format!(
                "--map {spec:?}: expected NAME=FILE or NAME=@COLOR_0"
            )));
        };
        let arg = match file {
            "@COLOR_0" => MapArg::VertexColor,
            f if f.starts_with('@') => {
                return Err(usage(format!(
                    "--map {spec:?}: the only vertex attribute read is @COLOR_0"
                )))
            }
            f => MapArg::Image(PathBuf::from(f)),
        };
        match channels.iter_mut().find(|(c, _)| c.name == name) {
            Some(entry) => entry.1 = arg,
            None => channels.push((
                Channel::new(name, "", 0.0, 0.0, 1.0, Scale::Linear)
                    .map_err(|e| usage(format!("--map {spec:?}: {e}")))?,
                arg,
            )),
        }
    }
    if channels.is_empty() {
        channels.push((
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log)?,
            MapArg::None,
        ));
    }

    let bar = spinner(quiet);
    bar.set_message("loading");
    let mut steps: Vec<(String, f64)> = Vec::new();
    let (mesh, rig) = load_mesh(a.mesh.as_deref(), &|s| {
        bar.suspend(|| say(s));
    })?;
    let mut sources = Vec::new();
    let mut maps = Vec::new();
    for (c, arg) in &channels {
        let (src, recorded) = match arg {
            MapArg::None => (MapSource::None, None),
            MapArg::Image(f) => {
                let mut img = marrow_io::read_map(f)?;
                img.wrap = [wrap; 2];
                let shown = std::fs::canonicalize(f).unwrap_or_else(|_| f.clone());
                (MapSource::Image(img), Some(shown.display().to_string()))
            }
            MapArg::VertexColor => match &mesh.vertex_values {
                Some(v) => (MapSource::Vertex(v.clone()), Some("@COLOR_0".to_string())),
                None => anyhow::bail!(
                    "--map {}=@COLOR_0: the mesh has no COLOR_0 vertex colours; paint an image map on its texture coordinates instead",
                    c.name
                ),
            },
        };
        sources.push(src);
        maps.push(recorded);
    }
    steps.push(("load".into(), t0.elapsed().as_secs_f64()));
    let settings = Settings {
        resolution: a.resolution,
        tau: a.tau,
        normals,
        memory_budget: (a.memory_budget * (1u64 << 30) as f64) as u64,
    };
    let geo =
        Geometry::build_with_progress(mesh, settings, &|step| bar.set_message(step.to_string()))?;
    if geo.skin.degenerate > 0 {
        bar.suspend(|| {
            say(format!(
                "warning: {} degenerate (zero-area) triangles were skipped",
                geo.skin.degenerate
            ))
        });
    }
    steps.extend(geo.stats.seconds.iter().map(|(n, s)| (n.to_string(), *s)));
    let mut lat = Lattice::new(geo);
    lat.set_d_max(a.dmax)?;
    bar.set_message("channels");
    let t = Instant::now();
    for ((c, _), src) in channels.into_iter().zip(sources) {
        lat.add_channel(c, src)?;
    }
    steps.push(("channels".into(), t.elapsed().as_secs_f64()));
    bar.finish_and_clear();
    Ok(Baked {
        lattice: lat,
        maps,
        steps,
        rig,
    })
}

fn info(a: InfoArgs) -> Result<()> {
    let (mesh, report) = marrow_io::load_mesh(&a.mesh)?;
    let uv = mesh
        .texcoords
        .as_ref()
        .map_or(0, |t| t.iter().filter(|u| u[0].is_finite()).count());
    let nv = mesh.positions.len();
    let tris = mesh.triangles.len();
    let skin = mesh
        .prepare()
        .with_context(|| format!("{}", a.mesh.display()))?;
    let (open, nonmanifold) = skin.open_edges();
    let ext = [0, 1, 2].map(|i| skin.hi[i] - skin.lo[i]);
    let longest = ext.iter().cloned().fold(0.0, f64::max);
    let shortest = ext
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min)
        .max(longest * 1e-3);
    // enough cells that the thinnest axis gets about 24, within 48..256
    let suggested = ((24.0 * longest / shortest).ceil() as u32).clamp(48, 256);
    let grid = marrow_lattice::Grid::place(skin.lo, skin.hi, suggested)?;
    println!("mesh: {}", a.mesh.display());
    println!(
        "triangles: {tris} ({} degenerate), vertices: {nv}",
        skin.degenerate
    );
    println!("parts (primitives): {}", report.primitives);
    println!(
        "texture coordinates: {}",
        if uv == nv {
            "yes".to_string()
        } else if uv == 0 {
            "no".to_string()
        } else {
            format!("on {uv} of {nv} vertices")
        }
    );
    println!(
        "skinned: {}",
        if report.skinned_instances > 0 {
            format!(
                "yes ({} instances, placed in bind pose)",
                report.skinned_instances
            )
        } else {
            "no".into()
        }
    );
    println!(
        "closed: {}",
        if open == 0 && nonmanifold == 0 {
            "yes".to_string()
        } else {
            format!("no ({open} boundary edges, {nonmanifold} non-manifold)")
        }
    );
    println!(
        "bounding box: [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] (size {:.6} x {:.6} x {:.6})",
        skin.lo[0],
        skin.lo[1],
        skin.lo[2],
        skin.hi[0],
        skin.hi[1],
        skin.hi[2],
        ext[0],
        ext[1],
        ext[2]
    );
    println!(
        "suggested resolution: {suggested} ({} x {} x {} sites, about {} MiB to bake)",
        grid.dims[0],
        grid.dims[1],
        grid.dims[2],
        marrow_lattice::estimate_bytes(&grid) >> 20
    );
    for w in &report.warnings {
        println!("warning: {w}");
    }
    Ok(())
}

fn render(a: RenderArgs) -> Result<()> {
    let t0 = Instant::now();
    let preset = marrow_viewer::ViewPreset::parse(&a.view).ok_or_else(|| {
        usage(format!(
            "--view {:?}: use front, side, top or three-quarter",
            a.view
        ))
    })?;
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

/// Opens the painting application on `file` (a mesh) or the built-in character.
fn run_app(file: Option<PathBuf>) -> Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("Marrow"),
        depth_buffer: 32,
        ..Default::default()
    };
    eframe::run_native(
        "Marrow",
        options,
        Box::new(move |cc| {
            let mut app = marrow::app::MarrowApp::new(cc, marrow::app::default_lattice(), "default character".into());
            app.check_recovery(marrow::autosave::folder());
            if let Some(f) = &file {
                // opened in the background: the window shows at once; a file that cannot be
                // opened leaves the default character, with the reason
                app.open_in_background(f);
            }
            Ok(Box::new(app))
        }),
    )
        .map_err(|e| anyhow::anyhow!("the window could not open ({e}); on Linux install libxkbcommon-x11-0, libxcursor1 and libxi6, and run under X11 or Wayland"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Bake(a)) => bake(a),
        Some(Command::Info(a)) => info(a),
        Some(Command::Render(a)) => render(a),
        Some(Command::Simulate(a)) => simulate::run(a),
        None => run_app(cli.file),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("marrow: error: {e:#}");
            if e.downcast_ref::<Usage>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

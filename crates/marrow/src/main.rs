//! The `marrow` binary. For now the command line: `marrow bake` bakes a skin's lattice
//! without a window (the painting application comes with its own issue).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use marrow_io::ExportParams;
use marrow_lattice::{Channel, Lattice, MapSource, Mesh, NormalMode, Scale, Settings, Wrap};

#[derive(Parser)]
#[command(
    name = "marrow",
    version,
    about = "Paint material maps on a skin; Marrow carries them into the lattice inside it."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bake a skin's lattice and its channels to a file, without a window.
    Bake(BakeArgs),
}

#[derive(clap::Args)]
struct BakeArgs {
    /// The skin mesh (.glb, .gltf); without one, the built-in sample character.
    mesh: Option<PathBuf>,
    /// Cells along the longest axis of the mesh's bounding box.
    #[arg(long, short = 'r', default_value_t = 64)]
    resolution: u32,
    /// A channel: NAME:UNIT:DEFAULT:MIN:MAX[:linear|log]. Default: stiffness:kPa:10:1:1000:log.
    #[arg(long = "channel")]
    channels: Vec<String>,
    /// A map for a channel: NAME=IMAGE (PNG; the first channel is the value).
    #[arg(long = "map")]
    maps: Vec<String>,
    /// Wrap mode of the maps: repeat, clamp or mirror.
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
    /// Output file (.json).
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    quiet: bool,
}

fn parse_channel(spec: &str) -> Result<Channel> {
    let parts: Vec<&str> = spec.split(':').collect();
    if !(5..=6).contains(&parts.len()) {
        bail!("--channel {spec:?}: expected NAME:UNIT:DEFAULT:MIN:MAX[:linear|log]");
    }
    let num = |i: usize, what: &str| -> Result<f64> {
        parts[i]
            .parse()
            .with_context(|| format!("--channel {spec:?}: {what} {:?} is not a number", parts[i]))
    };
    let scale = match parts.get(5).copied().unwrap_or("linear") {
        "linear" => Scale::Linear,
        "log" => Scale::Log,
        other => bail!("--channel {spec:?}: scale {other:?} must be linear or log"),
    };
    Ok(Channel::new(
        parts[0],
        parts[1],
        num(2, "DEFAULT")?,
        num(3, "MIN")?,
        num(4, "MAX")?,
        scale,
    )?)
}

fn bake(a: BakeArgs) -> Result<()> {
    let t0 = Instant::now();
    let say = |s: String| {
        if !a.quiet {
            eprintln!("{s}");
        }
    };
    let normals = match a.normals.as_str() {
        "lattice" => NormalMode::Lattice,
        "mesh" => NormalMode::Mesh,
        other => bail!("--normals {other:?}: use lattice or mesh"),
    };
    let wrap = match a.wrap.as_str() {
        "repeat" => Wrap::Repeat,
        "clamp" => Wrap::Clamp,
        "mirror" => Wrap::Mirror,
        other => bail!("--wrap {other:?}: use repeat, clamp or mirror"),
    };
    let mut channels: Vec<(Channel, Option<String>)> = Vec::new();
    for spec in &a.channels {
        let c = parse_channel(spec)?;
        if channels.iter().any(|(o, _)| o.name == c.name) {
            bail!("--channel {}: given twice", c.name);
        }
        channels.push((c, None));
    }
    for spec in &a.maps {
        let Some((name, file)) = spec.split_once('=') else {
            bail!("--map {spec:?}: expected NAME=IMAGE");
        };
        match channels.iter_mut().find(|(c, _)| c.name == name) {
            Some(entry) => entry.1 = Some(file.to_string()),
            None => channels.push((
                Channel::new(name, "", 0.0, 0.0, 1.0, Scale::Linear)?,
                Some(file.to_string()),
            )),
        }
    }
    if channels.is_empty() {
        channels.push((
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log)?,
            None,
        ));
    }
    let mesh: Mesh = match &a.mesh {
        Some(p) => {
            let (m, report) = marrow_io::load_mesh(p)?;
            for w in &report.warnings {
                say(format!("warning: {w}"));
            }
            m
        }
        None => marrow_lattice::shapes::humanoid(),
    };
    let t_load = t0.elapsed().as_secs_f64();
    let mut sources = Vec::new();
    for (c, file) in &channels {
        sources.push(match file {
            Some(f) => {
                let mut img = marrow_io::read_map(std::path::Path::new(f))?;
                img.wrap = [wrap; 2];
                MapSource::Image(img)
            }
            None => MapSource::None,
        });
        let _ = c;
    }
    let mut lat = Lattice::bake(
        mesh,
        Settings {
            resolution: a.resolution,
            tau: a.tau,
            normals,
            ..Default::default()
        },
    )?;
    lat.set_d_max(a.dmax)?;
    let t_bake = Instant::now();
    let mut maps = Vec::new();
    for ((c, file), src) in channels.into_iter().zip(sources) {
        lat.add_channel(c, src)?;
        maps.push(file.map(|f| {
            std::fs::canonicalize(&f)
                .map(|p| p.display().to_string())
                .unwrap_or(f)
        }));
    }
    let t_prop = t_bake.elapsed().as_secs_f64();
    let t_exp = Instant::now();
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "json" => marrow_io::write_json(&a.out, &lat, &ExportParams { maps })?,
        _ => bail!(
            "--out {}: unknown export format; use a .json file name",
            a.out.display()
        ),
    }
    let g = &lat.geometry;
    let mut steps: Vec<String> = vec![format!("load {t_load:.3}s")];
    steps.extend(g.stats.seconds.iter().map(|(n, s)| format!("{n} {s:.3}s")));
    steps.push(format!("channels {t_prop:.3}s"));
    steps.push(format!("export {:.3}s", t_exp.elapsed().as_secs_f64()));
    say(format!(
        "baked {:?} lattice: {} sites ({} boundary), depth {}, into {}\n  {}",
        g.grid.dims,
        g.site_count(),
        g.boundary_count(),
        g.largest_distance(),
        a.out.display(),
        steps.join(", ")
    ));
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(a) => bake(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("marrow: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

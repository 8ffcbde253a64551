//! The command line's shared parts: the lattice options of `bake`, `render` and `simulate`,
//! usage errors (exit status 2), the progress spinner, and the bake of the lattice they all
//! start from. Each subcommand has its own module.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Result;
use marrow_lattice::{
    Channel, Geometry, Lattice, MapSource, Mesh, NormalMode, Scale, Settings, Wrap, MAX_RESOLUTION,
};

pub(crate) mod app;
pub(crate) mod bake;
pub(crate) mod compare;
pub(crate) mod info;
pub(crate) mod render;
pub(crate) mod simulate;

#[derive(clap::Args)]
pub(crate) struct LatticeArgs {
    /// The skin mesh (.glb, .gltf, .obj) or a project the app saved (.marrow: its mesh,
    /// settings, channels, maps and rig); without one, the built-in sample character.
    pub(crate) mesh: Option<PathBuf>,
    /// Cells along the longest axis of the mesh's bounding box, 2 to 4096 (default: 64, or
    /// the project's).
    #[arg(long, short = 'r',
          value_parser = clap::value_parser!(u32).range(2..=MAX_RESOLUTION as i64))]
    pub(crate) resolution: Option<u32>,
    /// A channel: NAME:UNIT:DEFAULT:MIN:MAX[:linear|log]. Default: stiffness:kPa:10:1:1000:log.
    #[arg(long = "channel", value_name = "SPEC")]
    pub(crate) channels: Vec<String>,
    /// A map for a channel: NAME=IMAGE (PNG or EXR; the first channel is the value), or
    /// NAME=@COLOR_0 for the mesh's per-vertex colour (first channel).
    #[arg(long = "map", value_name = "NAME=FILE")]
    pub(crate) maps: Vec<String>,
    /// Wrap mode of image maps (glTF's samplers; default: repeat).
    #[arg(long, value_enum)]
    pub(crate) wrap: Option<WrapArg>,
    /// Paint reaches this many sites deep, at least 2 (default: the lattice's largest depth,
    /// or the project's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..))]
    pub(crate) dmax: Option<u32>,
    /// Influence threshold, 0 to 1 (default: 0, or the project's).
    #[arg(long, value_parser = fraction)]
    pub(crate) tau: Option<f64>,
    /// Boundary normals (default: lattice, or the project's).
    #[arg(long, value_enum)]
    pub(crate) normals: Option<NormalsArg>,
    /// Refuse bakes estimated to need more memory than this (GiB, above 0).
    #[arg(long, default_value_t = 8.0, value_parser = positive)]
    pub(crate) memory_budget: f64,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub(crate) quiet: bool,
    /// Without a mesh, the window's built-in character (its skeleton, jog clip and default
    /// paint) rather than the sample humanoid (`simulate` sets it: it plays what the window
    /// plays).
    #[arg(skip)]
    pub(crate) character: bool,
}

/// `--wrap`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum WrapArg {
    /// REPEAT (glTF's default).
    Repeat,
    /// CLAMP_TO_EDGE.
    Clamp,
    /// MIRRORED_REPEAT.
    Mirror,
}

impl From<WrapArg> for Wrap {
    fn from(w: WrapArg) -> Wrap {
        match w {
            WrapArg::Repeat => Wrap::Repeat,
            WrapArg::Clamp => Wrap::Clamp,
            WrapArg::Mirror => Wrap::Mirror,
        }
    }
}

/// `--normals`' values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum NormalsArg {
    /// The poster's rule: away from the occupied neighbours.
    Lattice,
    /// The skin's interpolated vertex normal at the closest surface point (smoother).
    Mesh,
}

impl From<NormalsArg> for NormalMode {
    fn from(n: NormalsArg) -> NormalMode {
        match n {
            NormalsArg::Lattice => NormalMode::Lattice,
            NormalsArg::Mesh => NormalMode::Mesh,
        }
    }
}

/// A number from 0 to 1 (clap's parser for fractions).
pub(crate) fn fraction(s: &str) -> std::result::Result<f64, String> {
    in_range(s, 0.0, 1.0)
}

/// A finite number above 0.
pub(crate) fn positive(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{s} must be a number above 0"))
    }
}

/// A number from `lo` to `hi`, both included.
pub(crate) fn in_range(s: &str, lo: f64, hi: f64) -> std::result::Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{s} is not in {lo} to {hi}"))
    }
}

/// A mistake in the arguments: exit status 2.
#[derive(Debug)]
pub(crate) struct Usage(pub(crate) String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

pub(crate) fn usage(msg: String) -> anyhow::Error {
    Usage(msg).into()
}

pub(crate) fn parse_channel(spec: &str) -> Result<Channel> {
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

/// Refuses an output that is one of the command's inputs (the mesh or a map), before any
/// work: no command writes over what it reads.
pub(crate) fn refuse_overwriting_inputs(out: &Path, a: &LatticeArgs) -> Result<()> {
    let Ok(target) = std::fs::canonicalize(out) else {
        return Ok(()); // a file that does not exist yet is no input
    };
    let maps = a
        .maps
        .iter()
        .filter_map(|m| m.split_once('=').map(|(_, f)| PathBuf::from(f)));
    for input in a.mesh.iter().cloned().chain(maps) {
        if std::fs::canonicalize(&input).is_ok_and(|p| p == target) {
            return Err(usage(format!(
                "--out {}: that is an input of this command; write to another file",
                out.display()
            )));
        }
    }
    Ok(())
}

/// What a channel is painted from, as given on the command line.
pub(crate) enum MapArg {
    None,
    /// The built-in character's default stiffness paint.
    CharacterPaint,
    Image(PathBuf),
    VertexColor,
}

pub(crate) fn load_mesh(
    path: Option<&Path>,
    say: &dyn Fn(String),
) -> Result<(Mesh, Option<marrow_sim::Rig>)> {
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

pub(crate) fn spinner(quiet: bool) -> indicatif::ProgressBar {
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

pub(crate) type Steps = Vec<(String, f64)>;

/// The timing line of a command: each step's seconds and the total since `t0`.
pub(crate) fn step_summary(steps: &Steps, t0: Instant) -> String {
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
pub(crate) struct Baked {
    lattice: Lattice,
    /// Each channel's map as the export records it.
    maps: Vec<Option<String>>,
    /// Seconds per step so far.
    steps: Steps,
    /// The mesh's rig (glTF files and projects).
    rig: Option<marrow_sim::Rig>,
    /// A project's simulation settings and clip.
    simulation: Option<(marrow_sim::SimSettings, Option<usize>)>,
}

/// Loads the mesh and maps and bakes the lattice with its channels (bake, render and
/// simulate share it); the mesh's rig comes back beside it.
pub(crate) fn bake_lattice(a: &LatticeArgs, t0: Instant) -> Result<Baked> {
    let quiet = a.quiet;
    let say = |s: String| {
        if !quiet {
            eprintln!("{s}");
        }
    };
    // a project brings its mesh, settings, channels and maps
    if let Some(p) = a
        .mesh
        .as_deref()
        .filter(|p| marrow::document::is_project_path(p))
    {
        return bake_project(a, p, t0);
    }
    // the arguments first (clap checked the ranges and values): a usage error costs no
    // loading
    let normals = a.normals.map_or(NormalMode::Lattice, NormalMode::from);
    let wrap = a.wrap.map_or(Wrap::Repeat, Wrap::from);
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
            "" => {
                return Err(usage(format!(
                    "--map {spec:?}: name the image after the =, for example {name}=map.png"
                )))
            }
            "@COLOR_0" => MapArg::VertexColor,
            f if f.starts_with('@') => {
                return Err(usage(format!(
                    "--map {spec:?}: the only vertex attribute read is @COLOR_0"
                )))
            }
            f => MapArg::Image(PathBuf::from(f)),
        };
        match channels.iter_mut().find(|(c, _)| c.name == name) {
            Some((_, old @ MapArg::None)) => *old = arg,
            Some(_) => {
                return Err(usage(format!(
                    "--map {name}=...: given twice; give each channel one map"
                )))
            }
            None => channels.push((
                Channel::new(name, "", 0.0, 0.0, 1.0, Scale::Linear)
                    .map_err(|e| usage(format!("--map {spec:?}: {e}")))?,
                arg,
            )),
        }
    }
    let character = a.character && a.mesh.is_none();
    if channels.is_empty() {
        channels.push((
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log)?,
            // the built-in character's default paint, as the window opens it
            if character {
                MapArg::CharacterPaint
            } else {
                MapArg::None
            },
        ));
    }

    let bar = spinner(quiet);
    bar.set_message("loading");
    let mut steps: Vec<(String, f64)> = Vec::new();
    let (mesh, rig) = if character {
        (marrow::character::mesh(), Some(marrow::character::rig()))
    } else {
        load_mesh(a.mesh.as_deref(), &|s| {
            bar.suspend(|| say(s));
        })?
    };
    let mut sources = Vec::new();
    let mut maps = Vec::new();
    for (c, arg) in &channels {
        let (src, recorded) = match arg {
            MapArg::None => (MapSource::None, None),
            MapArg::CharacterPaint => (
                MapSource::Image(marrow::character::default_paint(512)),
                Some("the built-in character's default paint".to_string()),
            ),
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
        resolution: a.resolution.unwrap_or(if character {
            marrow::document::DEFAULT_RESOLUTION
        } else {
            64
        }),
        tau: a.tau.unwrap_or(0.0),
        normals,
        memory_budget: budget_bytes(a),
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
    let lat = assemble(
        &bar,
        geo,
        a.dmax,
        channels.into_iter().map(|(c, _)| c).zip(sources),
        &mut steps,
    )?;
    Ok(Baked {
        lattice: lat,
        maps,
        steps,
        rig,
        simulation: None,
    })
}

/// The channels laid on the baked geometry, timed as the "channels" step; the spinner ends.
fn assemble(
    bar: &indicatif::ProgressBar,
    geo: Geometry,
    d_max: Option<u32>,
    channels: impl IntoIterator<Item = (Channel, MapSource)>,
    steps: &mut Steps,
) -> Result<Lattice> {
    bar.set_message("channels");
    let t = Instant::now();
    let lat = Lattice::assemble(geo, d_max, channels)?;
    steps.push(("channels".into(), t.elapsed().as_secs_f64()));
    bar.finish_and_clear();
    Ok(lat)
}

fn budget_bytes(a: &LatticeArgs) -> u64 {
    (a.memory_budget * (1u64 << 30) as f64) as u64
}

/// [`bake_lattice`] of a project the app saved: its mesh, channels, maps, rig and
/// simulation settings as saved; `--resolution`, `--tau`, `--normals` and `--dmax`, where
/// given, replace the project's (the lattice is baked again at them).
fn bake_project(a: &LatticeArgs, path: &Path, t0: Instant) -> Result<Baked> {
    if !a.channels.is_empty() || !a.maps.is_empty() {
        return Err(usage(format!(
            "{}: a project brings its own channels and maps; edit them in the app, or give the \
             mesh instead of the project",
            path.display()
        )));
    }
    if a.wrap.is_some() {
        return Err(usage(format!(
            "--wrap: the maps of {} keep the wrap modes they were saved with",
            path.display()
        )));
    }
    let bar = spinner(a.quiet);
    bar.set_message("loading the project");
    let p = marrow_io::open_project(path)?;
    if p.channels.is_empty() {
        anyhow::bail!(
            "{}: the project has no channel; open it in the app and add one",
            path.display()
        );
    }
    let mut steps: Vec<(String, f64)> = vec![("load".into(), t0.elapsed().as_secs_f64())];
    let settings = Settings {
        resolution: a.resolution.unwrap_or(p.settings.resolution),
        tau: a.tau.unwrap_or(p.settings.tau),
        normals: a.normals.map_or(p.settings.normals, NormalMode::from),
        memory_budget: budget_bytes(a),
    };
    let geo =
        Geometry::build_with_progress(p.mesh, settings, &|step| bar.set_message(step.to_string()))?;
    steps.extend(geo.stats.seconds.iter().map(|(n, s)| (n.to_string(), *s)));
    let maps = p
        .channels
        .iter()
        .map(|(c, src)| match src {
            MapSource::None => None,
            MapSource::Image(_) => Some(format!("{} ({}'s map)", path.display(), c.name)),
            MapSource::Vertex(_) => Some("@COLOR_0".to_string()),
        })
        .collect();
    let lat = assemble(&bar, geo, a.dmax.or(p.d_max), p.channels, &mut steps)?;
    Ok(Baked {
        lattice: lat,
        maps,
        steps,
        rig: p.rig,
        simulation: p.simulation,
    })
}

//! `marrow simulate`: bake the lattice as `bake` does, simulate it with the sim crate and
//! write the skin's motion.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use marrow_sim::{Coarse, Density, Method, Pin, Shake, SimError, SimSettings};

use clap::parser::ValueSource;

use super::{
    bake_lattice, in_range, positive, refuse_overwriting_inputs, spinner, step_summary, usage,
    Baked, LatticeArgs,
};

#[derive(clap::Args)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    lattice: LatticeArgs,
    /// The channel holding Young's modulus (its unit a pressure: Pa, kPa, MPa or GPa).
    #[arg(long, default_value = "stiffness", value_name = "CHANNEL")]
    youngs: String,
    /// Density: kilograms per cubic metre, or a channel in kg/m3.
    #[arg(long, default_value = "1000", value_name = "KG_M3|CHANNEL")]
    density: String,
    /// Poisson's ratio, 0 to 0.49 (flesh is nearly incompressible).
    #[arg(long, default_value_t = 0.45, value_parser = |s: &str| in_range(s, 0.0, 0.49))]
    poisson: f64,
    /// Stiffness-proportional damping, 0 to 1 seconds (a mode of f Hz is damped with ratio
    /// pi f D); 0: none.
    #[arg(long, default_value_t = 0.0, value_parser = |s: &str| in_range(s, 0.0, 1.0))]
    damping: f64,
    /// A channel of attach in [0, 1] (1: follows the skinning exactly), added to what the
    /// bones hold: nodes within 2.5% of the bounding box's longest side (and at least an
    /// element's edge) from a bone follow it with or without the channel.
    #[arg(long, value_name = "CHANNEL")]
    attach: Option<String>,
    /// The clip to play, by name or index (default: the first).
    #[arg(long, value_name = "NAME|INDEX")]
    clip: Option<String>,
    /// Seconds to simulate, up to 3600 (default: the clip's length, or 2 without a clip).
    #[arg(long, value_parser = |s: &str| in_range(s, 1e-6, 3600.0))]
    seconds: Option<f64>,
    /// Output frames a second, 1 to 10000.
    #[arg(long, default_value_t = 60.0, value_parser = |s: &str| in_range(s, 1.0, 10_000.0))]
    fps: f64,
    /// Solver steps per output frame, 1 to 1000.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    substeps: u32,
    /// Gravity, m/s^2, as X,Y,Z (y up, as in glTF).
    #[arg(long, default_value = "0,-9.81,0", allow_hyphen_values = true)]
    gravity: String,
    /// Metres per mesh unit, above 0 (glTF's convention: 1).
    #[arg(long, default_value_t = 1.0, value_parser = positive)]
    meters_per_unit: f64,
    /// Hold the nodes in a fraction of the bounding box: 'AXIS<F' or 'AXIS>F' (meshes
    /// without a skeleton), any number.
    #[arg(long = "pin", value_name = "AXIS<F|AXIS>F")]
    pins: Vec<String>,
    /// Shake the pinned nodes: AXIS:AMPLITUDE:HZ, amplitude in mesh units.
    #[arg(long)]
    shake: Option<String>,
    /// Elements along the longest axis of the simulation lattice (default: the lattice's
    /// resolution), 2 to 4096; coarser runs faster, each element carrying the stiffness,
    /// mass and attach of the sites it covers.
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=4096))]
    sim_resolution: Option<u32>,
    /// What an element of a coarser simulation lattice takes from the painted sites it
    /// covers: their stiffness, mass and attach (sites), or the mean of their material over
    /// its whole cube (mean: the rule before, kept to measure against).
    #[arg(long, value_enum, default_value_t = CoarseArg::Sites)]
    coarse_elements: CoarseArg,
    /// Relative residual of each step's linear solve, between 0 and 1 (the default's motion
    /// cannot be told from a converged solve's: ARCHITECTURE.md, "The solver's speed").
    #[arg(long, default_value_t = 1e-3, value_parser = |s: &str| in_range(s, 1e-15, 0.5))]
    tolerance: f64,
    /// How each step's linear system is solved: matrix-free multigrid, or the assembled
    /// matrix with a hierarchy formed every step (the method before, kept to measure
    /// against).
    #[arg(long, value_enum, default_value_t = SolverArg::MatrixFree)]
    linear_solver: SolverArg,
    /// Play what the window plays by default: its settings (a relative residual of 1e-4,
    /// metres per unit guessed from the size, the feet pinned without a skeleton) and its
    /// resolution rule (the finest simulation lattice whose step keeps real time on this
    /// machine, measured on the body), printed on stderr. Options given here take
    /// precedence, as in the window's panel; --sim-resolution pins the resolution.
    #[arg(long)]
    preview: bool,
    /// Output: .npz (NumPy), .pc2 (point cache) or .glb (glTF with the motion as morph targets).
    #[arg(long, short = 'o')]
    out: PathBuf,
}

/// `--linear-solver`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum SolverArg {
    /// Products element by element and coarse levels kept across steps.
    MatrixFree,
    /// The assembled matrix and a Galerkin hierarchy formed every step.
    Assembled,
}

/// `--coarse-elements`' values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum CoarseArg {
    /// The stiffness, mass and attach of the sites each element covers.
    Sites,
    /// The mean of the sites' material over the element's whole cube.
    Mean,
}

fn sim_error(e: SimError) -> anyhow::Error {
    match e {
        SimError::Empty => anyhow::Error::new(e),
        other => usage(other.to_string()),
    }
}

pub(crate) fn run(mut a: SimulateArgs, m: &clap::ArgMatches) -> Result<()> {
    let t0 = Instant::now();
    // without a mesh, what the window plays: the built-in character
    a.lattice.character = true;
    marrow_io::MotionFormat::of(&a.out).map_err(|e| usage(format!("--out: {e}")))?;
    let pins = a
        .pins
        .iter()
        .map(|p| {
            Pin::parse(p).ok_or_else(|| {
                usage(format!(
                    "--pin {p:?}: use AXIS<F or AXIS>F with AXIS x, y or z and F from 0 to 1, for example 'y<0.05'"
                ))
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let shake = match &a.shake {
        None => None,
        Some(s) => Some(Shake::parse(s).ok_or_else(|| {
            usage(format!(
                "--shake {s:?}: use AXIS:AMPLITUDE:HZ, for example x:0.05:2"
            ))
        })?),
    };
    let gravity: Vec<f64> = a
        .gravity
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .ok()
        .filter(|g: &Vec<f64>| g.len() == 3 && g.iter().all(|x| x.is_finite()))
        .ok_or_else(|| {
            usage(format!(
                "--gravity {:?}: use X,Y,Z in m/s^2, for example 0,-9.81,0",
                a.gravity
            ))
        })?;
    let density = match a.density.parse::<f64>() {
        Ok(v) => Density::Value(v),
        Err(_) => Density::Channel(a.density.clone()),
    };
    refuse_overwriting_inputs(&a.out, &a.lattice)?;
    let quiet = a.lattice.quiet;
    let Baked {
        lattice: lat,
        mut steps,
        rig,
        simulation: saved,
        ..
    } = bake_lattice(&a.lattice, t0)?;
    let clip = match (&rig, &a.clip) {
        (Some(r), Some(c)) => {
            let found = c
                .parse::<usize>()
                .ok()
                .filter(|&i| i < r.clips.len())
                .or_else(|| r.clips.iter().position(|k| &k.name == c));
            Some(found.ok_or_else(|| {
                usage(format!(
                    "--clip {c:?}: no such clip; the mesh has {}",
                    if r.clips.is_empty() {
                        "none".to_string()
                    } else {
                        r.clips
                            .iter()
                            .enumerate()
                            .map(|(i, k)| format!("{i}: {:?} ({:.2} s)", k.name, k.duration()))
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                ))
            })?)
        }
        (None, Some(c)) => {
            return Err(usage(format!(
                "--clip {c:?}: the mesh has no animation clips"
            )))
        }
        // a project's clip as saved (None: the rest pose)
        (Some(_), None) if saved.is_some() => saved.as_ref().and_then(|s| s.1),
        (Some(r), None) if !r.clips.is_empty() => Some(0),
        _ => None,
    };
    let mut settings = SimSettings {
        youngs: a.youngs.clone(),
        density,
        poisson: a.poisson,
        damping: a.damping,
        attach: a.attach.clone(),
        gravity: [gravity[0], gravity[1], gravity[2]],
        meters_per_unit: a.meters_per_unit,
        resolution: a.sim_resolution,
        coarse: match a.coarse_elements {
            CoarseArg::Sites => Coarse::Sites,
            CoarseArg::Mean => Coarse::Mean,
        },
        pins,
        shake,
        tolerance: a.tolerance,
        method: match a.linear_solver {
            SolverArg::MatrixFree => Method::MatrixFree,
            SolverArg::Assembled => Method::Assembled,
        },
        ..SimSettings::default()
    };
    // a project's saved settings, except where a flag is given
    let from_project = saved.is_some();
    if let Some((s, _)) = saved {
        let keep = |id: &str| m.value_source(id) != Some(ValueSource::CommandLine);
        // each setting whose flag was not given comes from the project
        macro_rules! from_project {
            ($($id:literal => $field:ident),* $(,)?) => {
                $(if keep($id) {
                    settings.$field = s.$field;
                })*
            };
        }
        from_project!(
            "youngs" => youngs,
            "density" => density,
            "poisson" => poisson,
            "damping" => damping,
            "attach" => attach,
            "gravity" => gravity,
            "meters_per_unit" => meters_per_unit,
            "sim_resolution" => resolution,
            "pins" => pins,
            "shake" => shake,
        );
        settings.attach_radius = s.attach_radius;
    }
    let bar = spinner(quiet);
    bar.set_message("building the body");
    let t = Instant::now();
    let mut sim = if a.preview {
        let given = |id: &str| m.value_source(id) == Some(ValueSource::CommandLine);
        let (sim, said) = preview(&lat, rig.as_ref(), clip, &settings, from_project, &given)
            .map_err(sim_error)?;
        bar.suspend(|| {
            if !quiet {
                eprintln!("{said}");
            }
        });
        sim
    } else {
        marrow_sim::simulate(&lat, rig, clip, &settings).map_err(sim_error)?
    };
    steps.push(("body".into(), t.elapsed().as_secs_f64()));
    let seconds = a
        .seconds
        .or_else(|| sim.drive.clip_duration().filter(|&d| d > 0.0))
        .unwrap_or(2.0);
    let frames = (seconds * a.fps).round() as usize + 1;
    let t = Instant::now();
    let r = sim
        .record(frames, 1.0 / a.fps, a.substeps as usize, |k| {
            bar.set_message(format!("simulating frame {} of {frames}", k + 1));
            true
        })
        .map_err(|t| {
            anyhow::anyhow!(
                "the simulation became unstable at {t:.3} s; raise --substeps or --damping"
            )
        })?;
    let iterations = r.iterations;
    let sim_seconds = t.elapsed().as_secs_f64();
    steps.push(("simulate".into(), sim_seconds));
    bar.set_message("writing");
    let t = Instant::now();
    let motion = marrow_io::Motion {
        mesh: &lat.geometry.skin.mesh,
        times: r.times,
        positions: r.positions,
        kinematic: r.kinematic,
    };
    marrow_io::write_motion(&a.out, &motion)?;
    steps.push(("write".into(), t.elapsed().as_secs_f64()));
    bar.finish_and_clear();
    if !quiet {
        let per_frame = sim_seconds / (frames - 1).max(1) as f64;
        eprintln!(
            "simulated {frames} frames ({seconds:.2} s at {} fps) of {} elements, {} nodes ({} sites painted) into {}",
            a.fps,
            sim.body.element_count(),
            sim.body.node_count(),
            lat.geometry.site_count(),
            a.out.display()
        );
        eprintln!(
            "  {:.1} ms a frame ({:.2} x real time), {:.1} solver iterations a frame",
            per_frame * 1e3,
            (1.0 / a.fps) / per_frame,
            iterations as f64 / (frames - 1).max(1) as f64
        );
        eprintln!("{}", step_summary(&steps, t0));
    }
    Ok(())
}

/// `--preview`: what the window opens with where no option was given (`given` says which
/// were): a project's saved settings, or the window's defaults; its default hold and its
/// resolution rule (unless `--sim-resolution` or a project pins the resolution); the
/// simulation chosen and what to say of it.
fn preview(
    lat: &marrow_lattice::Lattice,
    rig: Option<&marrow_sim::Rig>,
    clip: Option<usize>,
    settings: &SimSettings,
    from_project: bool,
    given: &dyn Fn(&str) -> bool,
) -> std::result::Result<(marrow_sim::Simulation, String), SimError> {
    use marrow::preview::{choose, time_steps, START_RESOLUTION, STEP_BUDGET};
    let window = marrow::playback::interactive_settings(lat);
    let mut s = settings.clone();
    // a project brings the settings the window saved (its tolerance, units, channel)
    if !from_project {
        if !given("youngs") {
            s.youngs = window.youngs;
        }
        if !given("tolerance") {
            s.tolerance = window.tolerance;
        }
        if !given("meters_per_unit") {
            s.meters_per_unit = window.meters_per_unit;
        }
    }
    let s = marrow::playback::held_by_default(rig, &s);
    let painted = lat.geometry.settings.resolution;
    let build = |s: &SimSettings| marrow_sim::simulate(lat, rig.cloned(), clip, s);
    let ms = |x: f64| format!("{:.1} ms", x * 1e3);
    // pinned by --sim-resolution, or by a project the window saved pinned
    let pinned = settings
        .resolution
        .filter(|_| given("sim_resolution") || from_project);
    let (sim, chosen, rule) = match pinned {
        Some(r) => {
            let s = marrow::preview::at_resolution(&s, r, painted);
            let by = if given("sim_resolution") {
                "--sim-resolution"
            } else {
                "the project"
            };
            (
                build(&s)?,
                s,
                format!("{r} elements along the longest axis (pinned by {by})"),
            )
        }
        None => {
            let (sim, chosen, tried) = choose(&s, painted, START_RESOLUTION, build, |sim| {
                time_steps(sim, 0.0)
            })?;
            let r = chosen.resolution.unwrap_or(painted);
            let steps = tried
                .iter()
                .map(|m| format!("{}: {}", m.resolution, ms(m.step)))
                .collect::<Vec<_>>()
                .join(", ");
            (
                sim,
                chosen,
                format!(
                    "{r} elements along the longest axis{} (the finest whose step fits {} on this machine; tried {steps})",
                    if r >= painted { ", the painted lattice's own" } else { "" },
                    ms(STEP_BUDGET),
                ),
            )
        }
    };
    let said = format!(
        "preview: {rule}\n  {} elements, {} nodes; Young's modulus from '{}', relative residual {:e}, {} metres per unit, attach: {}{}",
        sim.body.element_count(),
        sim.body.node_count(),
        chosen.youngs,
        chosen.tolerance,
        chosen.meters_per_unit,
        chosen.attach.as_deref().unwrap_or("the bones only"),
        if chosen.pins.is_empty() {
            String::new()
        } else {
            format!(", pinned {}", chosen.pins.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(" "))
        },
    );
    Ok((sim, said))
}

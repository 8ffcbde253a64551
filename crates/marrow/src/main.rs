//! The `marrow` binary: the painting application (no subcommand) and the command line
//! (`bake`, `info`, `render`, `simulate`, `compare`, each in its module under `cli/`). Exit status: 0 on
//! success, 2 on a usage error, 1 on any other error. This file only dispatches.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

mod cli;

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
    /// Open playing (the timeline runs from the first frame, as after Space).
    #[arg(long)]
    play: bool,
    /// After --frames frames, save a PNG of the window here, print the frame times and quit
    /// (for looking at the window on a machine without a screen, under Xvfb).
    #[arg(long, value_name = "PNG", hide = true)]
    screenshot: Option<PathBuf>,
    /// Frames before the screenshot.
    #[arg(long, default_value_t = 240, hide = true)]
    frames: u64,
    /// The mesh baked at this many sites along its longest axis, 2 to 4096 (default: the
    /// resolution `marrow info` suggests; a project keeps its own).
    #[arg(short, long, value_parser = clap::value_parser!(u32).range(2..=4096))]
    resolution: Option<u32>,
    /// The window's size in points, WIDTHxHEIGHT (default: as the last run left it, at first
    /// 1280x800).
    #[arg(long, value_name = "WxH", value_parser = window_size)]
    window_size: Option<[f32; 2]>,
}

/// `1280x720` as a window size (each side 320 to 16384 points).
fn window_size(s: &str) -> Result<[f32; 2], String> {
    let bad = || format!("`{s}` is not a window size: write WIDTHxHEIGHT, for example 1280x720");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let side = |t: &str| -> Result<f32, String> {
        let v: u32 = t.trim().parse().map_err(|_| bad())?;
        if (320..=16384).contains(&v) {
            Ok(v as f32)
        } else {
            Err(format!(
                "a window side of {v} points is outside 320 to 16384"
            ))
        }
    };
    Ok([side(w)?, side(h)?])
}

#[derive(Subcommand)]
enum Command {
    /// Bake a skin's lattice and its channels to a file, without a window.
    Bake(cli::bake::BakeArgs),
    /// Describe a mesh: triangles, parts, texture coordinates, skinning, closedness, size.
    Info(cli::info::InfoArgs),
    /// Render a picture of the skin, its map and a cross-section of the lattice (PNG).
    Render(cli::render::RenderArgs),
    /// Simulate the painted lattice (voxel finite elements) driven by the mesh's skeleton
    /// and clip, or by pins, and write the skin's motion (.npz, .pc2 or .glb).
    Simulate(cli::simulate::SimulateArgs),
    /// Compare two `marrow simulate` runs of one skin (.npz): the amplitude ratio of the
    /// secondary motion, where it moves (per-vertex correlation) and the trajectory error.
    Compare(cli::compare::CompareArgs),
    /// Print a shell completion script: `marrow completions bash > ~/.local/share/bash-completion/completions/marrow`
    /// (zsh: into a folder of $fpath as _marrow; fish: ~/.config/fish/completions/marrow.fish).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
}

/// On SIGINT or SIGTERM: delete the temporary file of the export under way (an interrupted
/// export leaves nothing behind and any older output untouched), then die of the signal as
/// the default action would.
#[cfg(unix)]
#[allow(unsafe_code)]
extern "C" fn interrupted(sig: libc::c_int) {
    let tmp = marrow_io::in_flight_temp();
    // SAFETY: unlink, signal and raise are async-signal-safe; the path is a NUL-terminated
    // string that stays allocated while it is marked in flight
    unsafe {
        if !tmp.is_null() {
            libc::unlink(tmp);
        }
        libc::signal(sig, libc::SIG_DFL);
        libc::raise(sig);
    }
}

/// Installs [`interrupted`] for SIGINT and SIGTERM (the only unsafe code in Marrow: libc's
/// signal API has no safe form in std).
#[cfg(unix)]
#[allow(unsafe_code)]
fn clean_up_on_interrupt() {
    // SAFETY: the handler only calls async-signal-safe functions
    unsafe {
        let h = interrupted as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, h);
        libc::signal(libc::SIGTERM, h);
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    clean_up_on_interrupt();
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Some(Command::Bake(a)) => cli::bake::run(a),
        Some(Command::Info(a)) => cli::info::run(a),
        Some(Command::Render(a)) => cli::render::run(a),
        Some(Command::Simulate(a)) => cli::simulate::run(
            a,
            matches
                .subcommand_matches("simulate")
                .expect("the simulate subcommand's matches"),
        ),
        Some(Command::Compare(a)) => cli::compare::run(a),
        Some(Command::Completions { shell }) => {
            clap_complete::generate(shell, &mut Cli::command(), "marrow", &mut std::io::stdout());
            Ok(())
        }
        None => cli::app::run_app(cli::app::AppArgs {
            file: cli.file,
            play: cli.play,
            screenshot: cli.screenshot,
            frames: cli.frames,
            window_size: cli.window_size,
            resolution: cli.resolution,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("marrow: error: {e:#}");
            if e.downcast_ref::<cli::Usage>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

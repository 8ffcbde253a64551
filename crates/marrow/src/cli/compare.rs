//! `marrow compare`: how far one `marrow simulate` run is from another of the same skin
//! (a fast preview against the final run), by the measures of `marrow_sim::fidelity`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use marrow_sim::fidelity::{compare, Comparison, Fidelity};

#[derive(clap::Args)]
pub(crate) struct CompareArgs {
    /// The run measured against (for example at the painted resolution): a .npz that
    /// `marrow simulate` wrote.
    reference: PathBuf,
    /// The run measured (for example `marrow simulate --preview`), of the same skin and clip.
    run: PathBuf,
    /// Print the measures as JSON (for scripts).
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(a: CompareArgs) -> Result<()> {
    let read = |p: &PathBuf| {
        marrow_io::read_motion_npz(p).with_context(|| format!("reading {}", p.display()))
    };
    let (reference, run) = (read(&a.reference)?, read(&a.run)?);
    let c = compare(&reference, &run).map_err(|e| {
        anyhow::anyhow!("{} against {}: {e}", a.run.display(), a.reference.display())
    })?;
    if a.json {
        println!("{}", json(&c));
    } else {
        print!("{}", table(&c));
    }
    Ok(())
}

/// A number as JSON (null where it is not a number: a correlation of a constant motion).
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6}")
    } else {
        "null".into()
    }
}

fn fidelity_json(f: &Fidelity) -> String {
    format!(
        "{{\"amplitude_ratio\": {}, \"correlation\": {}, \"trajectory_error\": {}, \"frames\": {}}}",
        num(f.amplitude_ratio),
        num(f.correlation),
        num(f.trajectory_error),
        f.frames
    )
}

pub(crate) fn json(c: &Comparison) -> String {
    format!(
        "{{\"vertices\": {}, \"start\": {}, \"end\": {}, \"whole\": {}, \"first_second\": {}}}",
        c.vertices,
        num(c.span.0),
        num(c.span.1),
        fidelity_json(&c.whole),
        fidelity_json(&c.first_second)
    )
}

pub(crate) fn table(c: &Comparison) -> String {
    let row = |name: &str, f: fn(&Fidelity) -> f64| {
        format!(
            "{name:<18} {:>10.3} {:>14.3}\n",
            f(&c.whole),
            f(&c.first_second)
        )
    };
    format!(
        "{} vertices, {} shared frames ({:.3} to {:.3} s; {} in the first second)\n{:<18} {:>10} {:>14}\n{}{}{}",
        c.vertices,
        c.whole.frames,
        c.span.0,
        c.span.1,
        c.first_second.frames,
        "",
        "whole run",
        "first second",
        row("amplitude ratio", |f| f.amplitude_ratio),
        row("correlation", |f| f.correlation),
        row("trajectory error", |f| f.trajectory_error),
    )
}

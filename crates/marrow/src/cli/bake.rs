//! `marrow bake`: the lattice and its channels to a file.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use marrow_io::LatticeSites;

use super::{bake_lattice, refuse_overwriting_inputs, step_summary, usage, Baked, LatticeArgs};

#[derive(clap::Args)]
pub(crate) struct BakeArgs {
    #[command(flatten)]
    pub(crate) lattice: LatticeArgs,
    /// Output file: .json, .mlat (binary), .vti (ParaView image), .vtu (hexahedral mesh, for
    /// finite elements), .vdb (OpenVDB, for Houdini, Blender and Maya) or .npz (NumPy).
    #[arg(long, short = 'o')]
    pub(crate) out: PathBuf,
    /// How a .vdb packs its leaves: zip (zlib, what OpenVDB built without Blosc writes,
    /// about a third of the bytes) or none (about twice as fast to write).
    #[arg(long, value_enum, value_name = "PACKING")]
    pub(crate) vdb_compression: Option<VdbPacking>,
}

/// `--vdb-compression`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum VdbPacking {
    Zip,
    None,
}

pub(crate) fn run(args: BakeArgs) -> Result<()> {
    let t0 = Instant::now();
    let out = args.out;
    let format = marrow_io::Format::of(&out).map_err(|e| usage(format!("--out: {e}")))?;
    if args.vdb_compression.is_some() && format != marrow_io::Format::Vdb {
        return Err(usage(format!(
            "--vdb-compression applies to .vdb exports only, and --out is {}; name the \
             output .vdb or leave the option out",
            out.display()
        )));
    }
    refuse_overwriting_inputs(&out, &args.lattice)?;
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
    // the writers read the lattice in place: no copy of it is made
    let vdb = match args.vdb_compression {
        Some(VdbPacking::None) => marrow_io::VdbCompression::None,
        _ => marrow_io::VdbCompression::Zip,
    };
    marrow_io::export_with(&out, &LatticeSites::new(&lat, &maps), vdb)?;
    steps.push(("export".into(), t.elapsed().as_secs_f64()));
    say(format!(
        "baked a {} into {}",
        lat.geometry.summary(),
        out.display()
    ));
    say(step_summary(&steps, t0));
    // the process ends here and its memory with it: freeing the lattice's arrays one by one
    // first would only cost time
    std::mem::forget(lat);
    Ok(())
}

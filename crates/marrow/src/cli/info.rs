//! `marrow info`: what a mesh holds and how it will bake.

use std::path::PathBuf;

use anyhow::{Context, Result};

#[derive(clap::Args)]
pub(crate) struct InfoArgs {
    /// The mesh (.glb, .gltf, .obj), or a project (.marrow: its mesh, and what the project
    /// holds besides).
    pub(crate) mesh: PathBuf,
    /// The same facts as one JSON object on standard output, for pipelines.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn run(a: InfoArgs) -> Result<()> {
    let project = if marrow::document::is_project_path(&a.mesh) {
        Some(marrow_io::open_project(&a.mesh)?)
    } else {
        None
    };
    let (mesh, report) = match &project {
        Some(p) => (p.mesh.clone(), marrow_io::ImportReport::default()),
        None => marrow_io::load_mesh(&a.mesh)?,
    };
    // what a project holds besides its mesh
    let saved = project.as_ref().map(|p| {
        let rig = p.rig.as_ref();
        serde_json::json!({
            "resolution": p.settings.resolution,
            "tau": p.settings.tau,
            "normals": p.settings.normals.name(),
            "d_max": p.d_max,
            "channels": p.channels.iter().map(|(c, src)| serde_json::json!({
                "name": c.name, "unit": c.unit, "default": c.default,
                "range": [c.min, c.max], "scale": c.scale.name(),
                "map": match src {
                    marrow_lattice::MapSource::None => "none".to_string(),
                    marrow_lattice::MapSource::Image(m) => format!("{}x{}", m.width, m.height),
                    marrow_lattice::MapSource::Vertex(_) => "vertex".to_string(),
                },
            })).collect::<Vec<_>>(),
            "skeleton": rig.is_some_and(|r| r.has_skeleton()),
            "clips": rig.map_or(Vec::new(), |r| r.clips.iter().map(|c| c.name.clone()).collect()),
            "simulation_saved": p.simulation.is_some(),
        })
    });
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
    let suggested = marrow_lattice::suggested_resolution(skin.lo, skin.hi);
    let grid = marrow_lattice::Grid::place(skin.lo, skin.hi, suggested)?;
    let overlap = marrow_lattice::atlas::uv_overlap(&skin);
    if a.json {
        let facts = serde_json::json!({
            "mesh": a.mesh.display().to_string(),
            "triangles": tris,
            "degenerate_triangles": skin.degenerate,
            "vertices": nv,
            "primitives": report.primitives,
            "texcoord_vertices": uv,
            "texcoord_overlap": overlap,
            "generated_atlas": uv == 0,
            "skinned_instances": report.skinned_instances,
            "closed": open == 0 && nonmanifold == 0,
            "boundary_edges": open,
            "nonmanifold_edges": nonmanifold,
            "bounds": { "lo": skin.lo, "hi": skin.hi, "size": ext },
            "suggested_resolution": suggested,
            "suggested_dims": grid.dims,
            "bake_bytes_estimate": marrow_lattice::estimate_bytes(&grid),
            "warnings": report.warnings,
            "project": saved,
        });
        println!("{facts:#}");
        return Ok(());
    }
    println!("mesh: {}", a.mesh.display());
    println!(
        "triangles: {tris} ({} degenerate), vertices: {nv}",
        skin.degenerate
    );
    println!("parts (primitives): {}", report.primitives);
    println!(
        "texture coordinates: {}",
        if uv == 0 {
            "no: the window generates a texture atlas to paint in (an image map given with \
             --map needs the mesh's own)"
                .to_string()
        } else {
            let on = if uv == nv {
                "yes".to_string()
            } else {
                format!("on {uv} of {nv} vertices")
            };
            match overlap {
                Some(o) if o >= marrow_lattice::atlas::OVERLAP_REPORTED => format!(
                    "{on}, {:.0}% of the painted surface shares its texels with another part \
                     (mirrored or stacked UVs: a stroke on one lands on both; the window \
                     offers a generated atlas to paint in)",
                    100.0 * o
                ),
                _ => on,
            }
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
    if let Some(j) = &saved {
        let channels: Vec<String> = j["channels"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|c| {
                format!(
                    "{} (map {})",
                    c["name"].as_str().unwrap_or(""),
                    c["map"].as_str().unwrap_or("")
                )
            })
            .collect();
        println!(
            "project: resolution {}, channels: {}; skeleton: {}, clips: {}; simulation settings saved: {}",
            j["resolution"],
            channels.join(", "),
            if j["skeleton"] == true { "yes" } else { "no" },
            j["clips"].as_array().map_or(0, |c| c.len()),
            if j["simulation_saved"] == true { "yes" } else { "no" },
        );
    }
    for w in &report.warnings {
        println!("warning: {w}");
    }
    Ok(())
}

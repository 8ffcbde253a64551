//! Marrow projects (`.marrow`): one file, a zip of stored members (see docs/project-format.md):
//! `project.json` (settings, channels and, from version 2, the simulation's settings and
//! clip), `mesh.bin` (the skin, embedded exactly), `maps/C.exr` (image maps as 32-bit float
//! EXR, lossless) or `maps/C.f32` (per-vertex values), and from version 2 `rig.json` (the
//! skeleton, skin weights and clips, where the mesh has them). Saves are atomic; version 1
//! files still open.

use std::path::Path;

use marrow_lattice::{Channel, MapImage, MapSource, Mesh, NormalMode, Scale, Settings, Wrap};

use crate::error::{IoError, Result};

/// Everything a project holds.
#[derive(Debug, Clone)]
pub struct Project {
    /// The skin.
    pub mesh: Mesh,
    /// Lattice settings.
    pub settings: Settings,
    /// d_max, where set explicitly.
    pub d_max: Option<u32>,
    /// Channels and their maps.
    pub channels: Vec<(Channel, MapSource)>,
    /// The skeleton, skin weights and clips the simulation plays, where the mesh has them.
    pub rig: Option<marrow_sim::Rig>,
    /// The simulation's settings and the clip chosen (None: a version 1 file, the defaults).
    pub simulation: Option<(marrow_sim::SimSettings, Option<usize>)>,
}

/// The newest version [`save_project`] writes (2: the rig and the simulation's settings;
/// 3: a generated texture atlas in `mesh.bin`, written only for a mesh that has one, so
/// projects without stay readable by Marrow versions that read 2).
pub const PROJECT_VERSION: u64 = 3;

/// The version [`save_project`] writes for a mesh without a generated atlas.
pub const PROJECT_VERSION_WITHOUT_ATLAS: u64 = 2;

fn bad(path: &Path, m: impl Into<String>) -> IoError {
    IoError::Export {
        path: path.to_owned(),
        message: m.into(),
    }
}

fn mesh_bytes(m: &Mesh) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend((m.positions.len() as u64).to_le_bytes());
    b.extend((m.triangles.len() as u64).to_le_bytes());
    let flags = (m.texcoords.is_some() as u8)
        | (m.normals.is_some() as u8) << 1
        | (m.vertex_values.is_some() as u8) << 2
        | (m.atlas.is_some() as u8) << 3;
    b.push(flags);
    m.positions
        .iter()
        .flatten()
        .for_each(|x| b.extend(x.to_le_bytes()));
    m.triangles
        .iter()
        .flatten()
        .for_each(|x| b.extend(x.to_le_bytes()));
    if let Some(t) = &m.texcoords {
        t.iter().flatten().for_each(|x| b.extend(x.to_le_bytes()));
    }
    if let Some(n) = &m.normals {
        n.iter().flatten().for_each(|x| b.extend(x.to_le_bytes()));
    }
    if let Some(v) = &m.vertex_values {
        v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    }
    if let Some(a) = &m.atlas {
        b.extend((a.uv.len() as u64).to_le_bytes());
        b.extend((a.charts as u64).to_le_bytes());
        a.size.iter().for_each(|x| b.extend(x.to_le_bytes()));
        a.uv.iter()
            .flatten()
            .for_each(|x| b.extend(x.to_le_bytes()));
        a.vertex.iter().for_each(|x| b.extend(x.to_le_bytes()));
        a.triangles
            .iter()
            .flatten()
            .for_each(|x| b.extend(x.to_le_bytes()));
    }
    b
}

fn mesh_from(path: &Path, b: &[u8]) -> Result<Mesh> {
    let short = || bad(path, "mesh.bin is truncated; the project is damaged");
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8]> {
        let s = b.get(at..at + n).ok_or_else(short)?;
        at += n;
        Ok(s)
    };
    let nv = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
    let nt = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
    if nv > (1 << 32) || nt > (1 << 32) {
        return Err(short());
    }
    let flags = take(1)?[0];
    let f64s = |s: &[u8]| -> Vec<f64> {
        s.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let p = f64s(take(nv * 24)?);
    let t: Vec<u32> = take(nt * 12)?
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let mut m = Mesh {
        positions: p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        triangles: t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        ..Default::default()
    };
    if flags & 1 != 0 {
        m.texcoords = Some(
            f64s(take(nv * 16)?)
                .chunks_exact(2)
                .map(|c| [c[0], c[1]])
                .collect(),
        );
    }
    if flags & 2 != 0 {
        m.normals = Some(
            f64s(take(nv * 24)?)
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
        );
    }
    if flags & 4 != 0 {
        m.vertex_values = Some(
            take(nv * 4)?
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        );
    }
    if flags & 8 != 0 {
        let u64_at = |s: &[u8]| u64::from_le_bytes(s.try_into().unwrap());
        let u32s = |s: &[u8]| -> Vec<u32> {
            s.chunks_exact(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let na = u64_at(take(8)?) as usize;
        let charts = u64_at(take(8)?) as usize;
        if na > (1 << 32) {
            return Err(short());
        }
        let size = u32s(take(8)?);
        let uv = f64s(take(na * 16)?)
            .chunks_exact(2)
            .map(|c| [c[0], c[1]])
            .collect();
        let vertex = u32s(take(na * 4)?);
        let triangles = u32s(take(nt * 12)?)
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        // checked against the mesh where every mesh is: Mesh::prepare
        m.atlas = Some(marrow_lattice::Atlas::from_parts(
            uv,
            vertex,
            triangles,
            [size[0], size[1]],
            charts,
        ));
    }
    Ok(m)
}

fn wrap_name(w: Wrap) -> &'static str {
    match w {
        Wrap::Repeat => "repeat",
        Wrap::Clamp => "clamp",
        Wrap::Mirror => "mirror",
    }
}

fn wrap_of(s: &str) -> Wrap {
    match s {
        "clamp" => Wrap::Clamp,
        "mirror" => Wrap::Mirror,
        _ => Wrap::Repeat,
    }
}

/// Saves a project (atomically: a failure leaves an existing file untouched).
pub fn save_project(path: &Path, p: &Project) -> Result<()> {
    let mut members = vec![("mesh.bin".to_string(), mesh_bytes(&p.mesh))];
    let mut channels = Vec::new();
    for (c, (ch, src)) in p.channels.iter().enumerate() {
        let (map, wrap) = match src {
            MapSource::None => (serde_json::Value::Null, None),
            MapSource::Image(img) => {
                let name = format!("maps/{c}.exr");
                let buf = image::ImageBuffer::<image::Rgba<f32>, _>::from_fn(
                    img.width,
                    img.height,
                    |x, y| {
                        let t = img.texels[(x + img.width * y) as usize];
                        image::Rgba([t, t, t, 1.0])
                    },
                );
                let mut bytes = std::io::Cursor::new(Vec::new());
                image::DynamicImage::ImageRgba32F(buf)
                    .write_to(&mut bytes, image::ImageFormat::OpenExr)
                    .map_err(|e| bad(path, format!("encoding map {c}: {e}")))?;
                members.push((name.clone(), bytes.into_inner()));
                (
                    serde_json::json!(name),
                    Some([wrap_name(img.wrap[0]), wrap_name(img.wrap[1])]),
                )
            }
            MapSource::Vertex(v) => {
                let name = format!("maps/{c}.f32");
                members.push((
                    name.clone(),
                    v.iter().flat_map(|x| x.to_le_bytes()).collect(),
                ));
                (serde_json::json!(name), None)
            }
        };
        channels.push(serde_json::json!({
            "name": ch.name, "unit": ch.unit, "default": ch.default, "min": ch.min, "max": ch.max,
            "scale": ch.scale.name(), "map": map, "wrap": wrap,
        }));
    }
    let rig = p.rig.as_ref().map(|r| {
        members.push((
            "rig.json".into(),
            serde_json::to_vec(&crate::rig_json::rig_to_json(r)).expect("json"),
        ));
        "rig.json"
    });
    // version 3 only where it holds what 2 cannot
    let version = if p.mesh.atlas.is_some() {
        PROJECT_VERSION
    } else {
        PROJECT_VERSION_WITHOUT_ATLAS
    };
    let j = serde_json::json!({
        "format": "marrow-project", "version": version, "mesh": "mesh.bin",
        "texture_space": if p.mesh.atlas.is_some() { "generated atlas" } else { "mesh" },
        "settings": { "resolution": p.settings.resolution, "tau": p.settings.tau,
                      "normals": p.settings.normals.name(), "d_max": p.d_max },
        "channels": channels,
        "rig": rig,
        "simulation": p.simulation.as_ref().map(|(s, c)| crate::rig_json::simulation_to_json(s, *c)),
    });
    members.insert(
        0,
        (
            "project.json".into(),
            serde_json::to_vec_pretty(&j).expect("json"),
        ),
    );
    crate::zip::write_zip(path, &members, crate::zip::Packing::Deflated)
}

/// Opens a project.
pub fn open_project(path: &Path) -> Result<Project> {
    let members = crate::zip::read_zip(path).map_err(|e| match e {
        IoError::Read { .. } => e,
        _ => bad(path, "not a Marrow project (.marrow) or a damaged one; open the mesh instead and paint again"),
    })?;
    let get = |n: &str| members.iter().find(|m| m.0 == n).map(|m| &m.1[..]);
    let j: serde_json::Value = get("project.json")
        .and_then(|b| serde_json::from_slice(b).ok())
        .ok_or_else(|| bad(path, "the project has no readable project.json"))?;
    if j["format"] != "marrow-project" {
        return Err(bad(path, "not a Marrow project"));
    }
    let version = j["version"].as_u64().unwrap_or(0);
    if !(1..=PROJECT_VERSION).contains(&version) {
        return Err(bad(
            path,
            format!(
                "project version {}; this Marrow reads versions 1 to {PROJECT_VERSION} (a newer \
                 Marrow wrote it: update Marrow)",
                j["version"]
            ),
        ));
    }
    let rig = match j["rig"].as_str() {
        None => None,
        Some(name) => {
            let data = get(name).ok_or_else(|| bad(path, format!("the project lacks {name}")))?;
            let v: serde_json::Value = serde_json::from_slice(data)
                .map_err(|e| bad(path, format!("{name} is damaged: {e}")))?;
            Some(crate::rig_json::rig_from_json(&v).ok_or_else(|| {
                bad(
                    path,
                    format!("{name} is not a rig Marrow wrote; the project is damaged"),
                )
            })?)
        }
    };
    let simulation = (!j["simulation"].is_null())
        .then(|| crate::rig_json::simulation_from_json(&j["simulation"]));
    let mesh = mesh_from(
        path,
        get("mesh.bin").ok_or_else(|| bad(path, "the project has no mesh.bin"))?,
    )?;
    let s = &j["settings"];
    let settings = Settings {
        resolution: s["resolution"].as_u64().unwrap_or(64) as u32,
        tau: s["tau"].as_f64().unwrap_or(0.0),
        normals: if s["normals"] == "mesh" {
            NormalMode::Mesh
        } else {
            NormalMode::Lattice
        },
        ..Default::default()
    };
    let mut channels = Vec::new();
    for c in j["channels"].as_array().cloned().unwrap_or_default() {
        let scale = if c["scale"] == "log" {
            Scale::Log
        } else {
            Scale::Linear
        };
        let ch = Channel::new(
            c["name"].as_str().unwrap_or(""),
            c["unit"].as_str().unwrap_or(""),
            c["default"].as_f64().unwrap_or(f64::NAN),
            c["min"].as_f64().unwrap_or(f64::NAN),
            c["max"].as_f64().unwrap_or(f64::NAN),
            scale,
        )?;
        let src = match c["map"].as_str() {
            None => MapSource::None,
            Some(name) => {
                let data =
                    get(name).ok_or_else(|| bad(path, format!("the project lacks {name}")))?;
                if name.ends_with(".f32") {
                    MapSource::Vertex(
                        data.chunks_exact(4)
                            .map(|x| f32::from_le_bytes(x.try_into().unwrap()))
                            .collect(),
                    )
                } else {
                    let img =
                        image::load_from_memory_with_format(data, image::ImageFormat::OpenExr)
                            .map_err(|e| bad(path, format!("{name}: {e}")))?
                            .to_rgba32f();
                    let mut map = MapImage::new(
                        img.width(),
                        img.height(),
                        img.pixels().map(|p| p.0[0]).collect(),
                    )?;
                    if let Some(w) = c["wrap"].as_array() {
                        map.wrap = [
                            wrap_of(w[0].as_str().unwrap_or("")),
                            wrap_of(w.get(1).and_then(|x| x.as_str()).unwrap_or("")),
                        ];
                    }
                    MapSource::Image(map)
                }
            }
        };
        channels.push((ch, src));
    }
    if rig
        .as_ref()
        .is_some_and(|r| r.vertices.len() != mesh.positions.len())
    {
        return Err(bad(
            path,
            "rig.json does not bind the mesh's vertices; the project is damaged",
        ));
    }
    Ok(Project {
        mesh,
        settings,
        d_max: s["d_max"].as_u64().map(|d| d as u32),
        channels,
        rig,
        simulation,
    })
}

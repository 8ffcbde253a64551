//! Marrow projects (`.marrow`): one file, a zip of stored members (see docs/project-format.md):
//! `project.json` (settings and channels), `mesh.bin` (the skin, embedded exactly) and
//! `maps/C.exr` (image maps as 32-bit float EXR, lossless) or `maps/C.f32` (per-vertex
//! values). Saves are atomic.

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
}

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
        | (m.vertex_values.is_some() as u8) << 2;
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
    let j = serde_json::json!({
        "format": "marrow-project", "version": 1, "mesh": "mesh.bin",
        "settings": { "resolution": p.settings.resolution, "tau": p.settings.tau,
                      "normals": p.settings.normals.name(), "d_max": p.d_max },
        "channels": channels,
    });
    members.insert(
        0,
        (
            "project.json".into(),
            serde_json::to_vec_pretty(&j).expect("json"),
        ),
    );
    crate::zip::write_zip(path, &members)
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
    if j["version"] != 1 {
        return Err(bad(
            path,
            format!(
                "project version {}; this Marrow reads version 1",
                j["version"]
            ),
        ));
    }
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
    Ok(Project {
        mesh,
        settings,
        d_max: s["d_max"].as_u64().map(|d| d as u32),
        channels,
    })
}

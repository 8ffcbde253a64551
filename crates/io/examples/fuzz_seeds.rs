//! Writes the fuzzers' seed corpus (crates/io/fuzz/README.md) from the project's generated
//! shapes: glTF (.glb and .gltf with an embedded buffer, indexed, with TEXCOORD_0), OBJ,
//! map images (8- and 16-bit PNG, RGBA EXR), projects and `.mlat` lattices. Small shapes:
//! libFuzzer mutates small inputs fastest.
//!
//! `cargo run -p marrow-io --example fuzz_seeds -- crates/io/fuzz/corpus`

use std::path::Path;

use marrow_io::{save_project, write_binary, Project, SiteArrays};
use marrow_lattice::shapes::{cuboid, ellipsoid};
use marrow_lattice::{Channel, Geometry, Lattice, MapImage, MapSource, Mesh, Scale, Settings};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::env::args()
        .nth(1)
        .unwrap_or("crates/io/fuzz/corpus".into());
    let root = Path::new(&root);
    let dir = |t: &str| -> std::io::Result<std::path::PathBuf> {
        let d = root.join(t);
        std::fs::create_dir_all(&d)?;
        Ok(d)
    };
    let mut box_ = cuboid([0.0; 3], [1.0, 2.0, 0.5]);
    box_.texcoords = Some(box_.positions.iter().map(|p| [p[0], p[1] * 0.5]).collect());
    let shapes = [
        ("box", box_),
        ("ellipsoid", ellipsoid([0.0; 3], [1.0, 0.6, 0.4], 8, 5)),
    ];
    for (name, mesh) in &shapes {
        std::fs::write(dir("gltf")?.join(format!("{name}.glb")), glb(mesh))?;
        std::fs::write(dir("gltf")?.join(format!("{name}.gltf")), gltf(mesh))?;
        std::fs::write(dir("obj")?.join(format!("{name}.obj")), obj(mesh))?;
    }
    let maps = dir("map")?;
    let ramp = |x: u32, y: u32| (x * 37 + y * 11) % 256;
    image::GrayImage::from_fn(16, 8, |x, y| image::Luma([ramp(x, y) as u8]))
        .save(maps.join("gray8.png"))?;
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(8, 8, |x, y| {
        image::Luma([ramp(x, y) as u16 * 257])
    })
    .save(maps.join("gray16.png"))?;
    image::RgbaImage::from_fn(4, 4, |x, y| image::Rgba([ramp(x, y) as u8, 0, 0, 255]))
        .save(maps.join("rgba8.png"))?;
    image::Rgba32FImage::from_fn(4, 4, |x, y| {
        image::Rgba([ramp(x, y) as f32 / 255.0, 0.0, 0.0, 1.0])
    })
    .save(maps.join("rgba.exr"))?;
    let mut project = Project {
        mesh: shapes[0].1.clone(),
        settings: Settings {
            resolution: 8,
            ..Default::default()
        },
        d_max: None,
        channels: vec![(
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log)?,
            MapSource::Image(MapImage::filled(4, 4, 0.25)),
        )],
        rig: None,
        simulation: None,
    };
    save_project(&dir("project")?.join("map.marrow"), &project)?;
    project.channels[0].1 = MapSource::Vertex(vec![0.5; project.mesh.positions.len()]);
    save_project(&dir("project")?.join("vertex.marrow"), &project)?;
    let geo = Geometry::build(
        shapes[1].1.clone(),
        Settings {
            resolution: 8,
            ..Default::default()
        },
    )?;
    let channel = Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log)?;
    let lat = Lattice::assemble(geo, None, [(channel, MapSource::None)])?;
    write_binary(
        &dir("mlat")?.join("ellipsoid.mlat"),
        &SiteArrays::from_lattice(&lat, &[None]),
    )?;
    println!("seeds written under {}", root.display());
    Ok(())
}

/// The mesh's buffer: f32 positions, f32 texture coordinates (where present), u32 indices;
/// and the glTF JSON describing it (`uri` for an embedded buffer, None in a .glb).
fn gltf_parts(m: &Mesh, uri: Option<&str>) -> (String, Vec<u8>) {
    let mut b = Vec::new();
    m.positions
        .iter()
        .flatten()
        .for_each(|x| b.extend((*x as f32).to_le_bytes()));
    let uv_at = b.len();
    if let Some(t) = &m.texcoords {
        t.iter()
            .flatten()
            .for_each(|x| b.extend((*x as f32).to_le_bytes()));
    }
    let idx_at = b.len();
    m.triangles
        .iter()
        .flatten()
        .for_each(|i| b.extend(i.to_le_bytes()));
    let (nv, ni) = (m.positions.len(), m.triangles.len() * 3);
    let (lo, hi) = (0..3).fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), a| {
        for p in &m.positions {
            lo[a] = lo[a].min(p[a] as f32);
            hi[a] = hi[a].max(p[a] as f32);
        }
        (lo, hi)
    });
    let uri = uri.map_or(String::new(), |u| format!(r#","uri":"{u}""#));
    let (uv_attr, uv_view, uv_acc, idx) = if m.texcoords.is_some() {
        (
            r#","TEXCOORD_0":1"#,
            format!(
                r#",{{"buffer":0,"byteOffset":{uv_at},"byteLength":{}}}"#,
                idx_at - uv_at
            ),
            format!(r#",{{"bufferView":1,"componentType":5126,"count":{nv},"type":"VEC2"}}"#),
            2,
        )
    } else {
        ("", String::new(), String::new(), 1)
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0,"translation":[0.5,0,0]}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0{uv_attr}}},"indices":{idx}}}]}}],"buffers":[{{"byteLength":{len}{uri}}}],"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{uv_at}}}{uv_view},{{"buffer":0,"byteOffset":{idx_at},"byteLength":{il}}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":{nv},"type":"VEC3","min":{lo:?},"max":{hi:?}}}{uv_acc},{{"bufferView":{idx},"componentType":5125,"count":{ni},"type":"SCALAR"}}]}}"#,
        len = b.len(),
        il = b.len() - idx_at,
    );
    (json, b)
}

fn glb(m: &Mesh) -> Vec<u8> {
    let (json, bin) = gltf_parts(m, None);
    marrow_testing::glb(&json, &bin)
}

fn gltf(m: &Mesh) -> Vec<u8> {
    let (_, bin) = gltf_parts(m, None);
    gltf_parts(
        m,
        Some(&format!(
            "data:application/octet-stream;base64,{}",
            b64(&bin)
        )),
    )
    .0
    .into_bytes()
}

fn b64(data: &[u8]) -> String {
    marrow_testing::base64(data)
}

fn obj(m: &Mesh) -> String {
    let mut s = String::from("# generated by Marrow's fuzz_seeds\n");
    for p in &m.positions {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    if let Some(t) = &m.texcoords {
        for uv in t {
            s += &format!("vt {} {}\n", uv[0], 1.0 - uv[1]);
        }
    }
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        s += &if m.texcoords.is_some() {
            format!("f {a}/{a} {b}/{b} {c}/{c}\n")
        } else {
            format!("f {a} {b} {c}\n")
        };
    }
    s
}

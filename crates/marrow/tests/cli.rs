//! End-to-end tests of the `marrow` command line.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use marrow_io::{read_binary, read_json, read_npz, SiteArrays};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("marrow-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn marrow() -> Command {
    Command::cargo_bin("marrow").unwrap()
}

/// Nothing but the inputs is left in the folder: no output, no temporary file.
fn assert_no_output(d: &Path, inputs: &[&str]) {
    let left: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| !inputs.contains(&n.as_str()))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

fn stderr_of(cmd: &mut Command, code: i32) -> String {
    let out = cmd.output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(code),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).to_string()
}

const OBJ_TETRA: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

#[test]
fn bakes_the_sample_character_to_every_format_with_identical_arrays() {
    let d = dir("formats");
    for f in ["s.json", "s.mlat", "s.npz", "s.vti"] {
        marrow()
            .args([
                "bake",
                "-r",
                "64",
                "--channel",
                "stiffness:kPa:10:1:1000:log",
                "--channel",
                "density:kg/m3:1000:900:1100",
                "-q",
                "--out",
            ])
            .arg(d.join(f))
            .assert()
            .success();
    }
    let j = read_json(&d.join("s.json")).unwrap();
    let b = read_binary(&d.join("s.mlat")).unwrap();
    assert!(j.count() > 1000);
    assert_eq!(j.grid, b.grid);
    assert_eq!(
        (j.resolution, j.d_max, j.tau, &j.normals),
        (b.resolution, b.d_max, b.tau, &b.normals)
    );
    assert_eq!(j.index, b.index);
    assert_eq!(j.distance, b.distance);
    assert_eq!(j.normal, b.normal);
    assert_eq!(j.influence, b.influence);
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
    let same = |a: &[f32], b: &[f32]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    };
    assert!(same(&f32s(&j.depth_weight), &f32s(&b.depth_weight)));
    assert_eq!(j.channels.len(), 2);
    for (cj, cb) in j.channels.iter().zip(&b.channels) {
        assert_eq!(cj.channel, cb.channel);
        assert!(same(&f32s(&cj.propagated), &f32s(&cb.propagated)));
        assert!(same(&f32s(&cj.values), &f32s(&cb.values)));
    }
    let z = read_npz(&d.join("s.npz")).unwrap();
    assert_eq!(z["index"].u32s(), j.index);
    assert_eq!(z["distance"].u32s(), j.distance);
    assert_eq!(z["normal"].shape, vec![j.count(), 3]);
    // keyed by name: np.load(f)["density"]
    assert!(same(&z["density"].f32s(), &f32s(&j.channels[1].values)));
    assert!(same(
        &z["stiffness_propagated"].f32s(),
        &f32s(&j.channels[0].propagated)
    ));
    let meta: serde_json::Value = serde_json::from_slice(&z["meta_json"].data).unwrap();
    assert_eq!(meta["npz_layout"], 2);
    assert!(!z.keys().any(|k| k.starts_with("channel")));
    assert_eq!(z["grid_origin"].f64s(), j.grid.origin.to_vec());
    let vti = std::fs::read(d.join("s.vti")).unwrap();
    let head = String::from_utf8_lossy(&vti[..2000]).to_string();
    let [nx, ny, nz] = j.grid.dims;
    assert!(
        head.contains(&format!("WholeExtent=\"0 {nx} 0 {ny} 0 {nz}\"")),
        "{head}"
    );
    assert!(head.contains("Name=\"stiffness\"") && head.contains("Name=\"density_propagated\""));
}

#[test]
fn every_reference_mesh_bakes_at_64_on_spec_grid() {
    let Some(meshes) = marrow_testing::reference_meshes() else {
        return;
    };
    let d = dir("refs");
    let noise = meshes.join("../tools/maps/noise.png");
    for path in marrow_testing::reference_mesh_files() {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let out = d.join(format!("{name}.json"));
        let mut cmd = marrow();
        cmd.arg("bake")
            .arg(&path)
            .args(["-r", "64", "-q", "--out"])
            .arg(&out);
        let (mesh, _) = marrow_io::load_mesh(&path).unwrap();
        if mesh.texcoords.is_some() && noise.exists() {
            cmd.args(["--channel", "stiffness:kPa:10:1:1000:log", "--map"])
                .arg(format!("stiffness={}", noise.display()));
        }
        cmd.assert().success();
        let s: SiteArrays = read_json(&out).unwrap();
        let skin = mesh.prepare().unwrap();
        let grid = marrow_lattice::Grid::place(skin.lo, skin.hi, 64).unwrap();
        assert_eq!(s.grid, grid, "{name}");
        assert_eq!(*s.grid.dims.iter().max().unwrap(), 66);
        assert!(s.count() > 1000, "{name}: {} sites", s.count());
        assert!(s.index.windows(2).all(|w| w[0] < w[1]));
    }
}

#[test]
fn info_describes_a_mesh() {
    let d = dir("info");
    let p = d.join("t.obj");
    std::fs::write(&p, OBJ_TETRA).unwrap();
    let out = marrow().arg("info").arg(&p).output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("triangles: 4"), "{s}");
    assert!(s.contains("closed: yes"));
    assert!(s.contains("texture coordinates: no"));
    assert!(s.contains("suggested resolution: 48"));
    // --json: the same facts, one object; an open mesh says so in both
    let json = |p: &std::path::Path| -> serde_json::Value {
        let out = marrow().args(["info", "--json"]).arg(p).output().unwrap();
        assert!(out.status.success());
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let j = json(&p);
    assert_eq!(j["triangles"], 4);
    assert_eq!(j["vertices"], 4);
    assert_eq!(j["closed"], true);
    assert_eq!(j["texcoord_vertices"], 0);
    assert_eq!(j["suggested_resolution"], 48);
    assert_eq!(j["bounds"]["lo"], serde_json::json!([0.0, 0.0, 0.0]));
    assert_eq!(j["bounds"]["size"], serde_json::json!([1.0, 1.0, 1.0]));
    let open = d.join("open.obj");
    std::fs::write(&open, OBJ_TETRA.replace("f 2 3 4\n", "")).unwrap();
    let j = json(&open);
    assert_eq!(
        (j["triangles"].clone(), j["closed"].clone()),
        (3.into(), false.into())
    );
    assert_eq!(j["boundary_edges"], 3);
    let text = marrow().arg("info").arg(&open).output().unwrap();
    assert!(String::from_utf8_lossy(&text.stdout).contains("closed: no (3 boundary edges"));
}

#[test]
fn missing_mesh() {
    let d = dir("missing");
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("nope.glb"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("cannot read") && e.contains("nope.glb"), "{e}");
    assert_no_output(&d, &[]);
}

#[test]
fn not_a_mesh_file() {
    let d = dir("notmesh");
    std::fs::write(d.join("notes.txt"), "hello").unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("notes.txt"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("not a glTF 2.0") && e.contains("OBJ"), "{e}");
    std::fs::write(d.join("fake.glb"), vec![7u8; 300]).unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("fake.glb"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("not a readable glTF"), "{e}");
    assert_no_output(&d, &["notes.txt", "fake.glb"]);
}

#[test]
fn truncated_glb() {
    let Some(meshes) = marrow_testing::reference_meshes() else {
        return;
    };
    let d = dir("truncated");
    let b = std::fs::read(meshes.join("spot.glb")).unwrap();
    std::fs::write(d.join("cut.glb"), &b[..b.len() / 2]).unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("cut.glb"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("cut.glb") && e.contains("glTF"), "{e}");
    assert_no_output(&d, &["cut.glb"]);
}

#[test]
fn mesh_without_triangles_nan_positions_and_degenerate_triangles() {
    let d = dir("geometry");
    std::fs::write(d.join("points.obj"), "v 0 0 0\nv 1 0 0\n").unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("points.obj"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("no triangle"), "{e}");
    std::fs::write(d.join("nan.obj"), OBJ_TETRA.replace("v 1 0 0", "v nan 0 0")).unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("nan.obj"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("non-finite position"), "{e}");
    assert_no_output(&d, &["points.obj", "nan.obj"]);
    // a degenerate triangle is skipped with a warning; the bake succeeds
    std::fs::write(
        d.join("degen.obj"),
        format!("{OBJ_TETRA}v 2 2 2\nf 1 2 5\nf 5 5 5\n"),
    )
    .unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("degen.obj"))
            .args(["-r", "8"])
            .arg("-o")
            .arg(d.join("o.json")),
        0,
    );
    assert!(
        e.contains("1 degenerate (zero-area) triangles were skipped") || e.contains("2 degenerate"),
        "{e}"
    );
    assert!(d.join("o.json").exists());
}

#[test]
fn unreadable_map_and_map_without_texture_coordinates() {
    let d = dir("maps");
    std::fs::write(d.join("t.obj"), OBJ_TETRA).unwrap();
    std::fs::write(d.join("bad.png"), b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .arg("--map")
            .arg(format!("e={}", d.join("bad.png").display()))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("cannot read the map image"), "{e}");
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .arg("--map")
            .arg(format!("e={}", d.join("absent.png").display()))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("cannot read") && e.contains("absent.png"), "{e}");
    // a valid map on a mesh without texture coordinates
    let png = d.join("ok.png");
    write_grey_png(&png);
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .args(["-r", "8", "--map"])
            .arg(format!("e={}", png.display()))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("no texture coordinates"), "{e}");
    assert_no_output(&d, &["t.obj", "bad.png", "ok.png"]);
    // marrow info says the window paints such a mesh in a generated atlas
    let out = marrow().arg("info").arg(d.join("t.obj")).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("texture coordinates: no: the window generates a texture atlas"),
        "{text}"
    );
    let out = marrow()
        .args(["info", "--json"])
        .arg(d.join("t.obj"))
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["generated_atlas"], true);
    assert!(j["texcoord_overlap"].is_null());
}

fn write_grey_png(path: &Path) {
    // a 1x1 8-bit grey PNG (zlib stored block), made by hand
    fn crc(data: &[u8]) -> u32 {
        crc32fast::hash(data)
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let chunk = |png: &mut Vec<u8>, ty: &[u8], data: &[u8]| {
        png.extend((data.len() as u32).to_be_bytes());
        let mut c = ty.to_vec();
        c.extend(data);
        png.extend(&c);
        png.extend(crc(&c).to_be_bytes());
    };
    chunk(&mut png, b"IHDR", &[0, 0, 0, 1, 0, 0, 0, 1, 8, 0, 0, 0, 0]);
    let raw = [0u8, 128];
    let mut z = vec![0x78, 0x01, 1, 2, 0, 0xfd, 0xff];
    z.extend(raw);
    let (mut a, mut b) = (1u32, 0u32);
    for &x in &raw {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    z.extend(((b << 16) | a).to_be_bytes());
    chunk(&mut png, b"IDAT", &z);
    chunk(&mut png, b"IEND", &[]);
    std::fs::write(path, png).unwrap();
}

#[test]
fn usage_errors_exit_2() {
    let d = dir("usage");
    std::fs::write(d.join("t.obj"), OBJ_TETRA).unwrap();
    for (args, needle) in [
        (vec!["-r", "1"], "resolution"),
        (vec!["-r", "5000"], "resolution"),
        (vec!["--channel", "E:kPa:ten:1:2"], "not a number"),
        (vec!["--channel", "E:kPa:10:0:1000:log"], "MIN > 0"),
        (
            vec!["--normals", "smooth"],
            "[possible values: lattice, mesh]",
        ),
        (vec!["--normals", "mseh"], "a similar value exists: 'mesh'"),
        (vec!["--wrap", "clmap"], "a similar value exists: 'clamp'"),
        (vec!["--tau", "2"], "tau"),
        (vec!["--dmax", "1"], "dmax"),
        (vec!["--memory-budget", "0"], "above 0"),
        (vec!["--map", "nofile"], "NAME=FILE"),
        // (the output here is .json)
        (
            vec!["--vdb-compression", "none"],
            "applies to .vdb exports only",
        ),
        (
            vec!["--vdb-compression", "lz4"],
            "[possible values: zip, none]",
        ),
    ] {
        let e = stderr_of(
            marrow()
                .arg("bake")
                .arg(d.join("t.obj"))
                .args(&args)
                .arg("-o")
                .arg(d.join("o.json")),
            2,
        );
        assert!(e.contains(needle), "{args:?}: {e}");
    }
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .arg("-o")
            .arg(d.join("o.xyz")),
        2,
    );
    assert!(e.contains(".mlat"), "{e}");
    // the flags with a fixed set of values list them in --help
    let help = marrow().args(["render", "-h"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for values in [
        "[possible values: repeat, clamp, mirror]",
        "[possible values: lattice, mesh]",
        "[possible values: front, side, top, three-quarter]",
    ] {
        assert!(
            help.contains(values),
            "render --help lacks {values}:\n{help}"
        );
    }
    let e = stderr_of(marrow().args(["bake", "--frobnicate"]), 2);
    assert!(e.contains("frobnicate"), "{e}");
    assert_no_output(&d, &["t.obj"]);
}

#[test]
fn over_the_memory_budget_is_refused_with_the_estimate() {
    let d = dir("budget");
    std::fs::write(d.join("t.obj"), OBJ_TETRA).unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .args(["-r", "1500", "--memory-budget", "0.5"])
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(
        e.contains("MiB") && e.contains("memory budget") && e.contains("lower the resolution"),
        "{e}"
    );
    assert_no_output(&d, &["t.obj"]);
}

#[test]
fn a_failed_bake_leaves_an_existing_output_untouched() {
    let d = dir("keep");
    std::fs::write(d.join("o.json"), "previous").unwrap();
    stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("nope.obj"))
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert_eq!(
        std::fs::read_to_string(d.join("o.json")).unwrap(),
        "previous"
    );
}

#[test]
fn vertex_colour_maps() {
    let d = dir("colours");
    std::fs::write(d.join("t.obj"), OBJ_TETRA).unwrap();
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .args(["-r", "8", "--map", "e=@COLOR_0"])
            .arg("-o")
            .arg(d.join("o.json")),
        1,
    );
    assert!(e.contains("no COLOR_0"), "{e}");
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(d.join("t.obj"))
            .args(["--map", "e=@NORMAL"])
            .arg("-o")
            .arg(d.join("o.json")),
        2,
    );
    assert!(e.contains("@COLOR_0"), "{e}");
    assert_no_output(&d, &["t.obj"]);
}

#[test]
fn render_writes_a_png_of_the_size_asked() {
    let d = dir("render");
    let out = d.join("r.png");
    marrow()
        .args([
            "render", "-r", "32", "--slice", "z=0.5", "--field", "distance", "--view", "front",
            "--size", "80x60", "-q", "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (80, 60));
    // something other than the background is drawn
    assert!(img.pixels().any(|p| p.0 != img.get_pixel(0, 0).0));
    for (args, needle) in [
        (vec!["--slice", "w=0.5"], "--slice"),
        (vec!["--view", "below"], "--view"),
        (vec!["--size", "big"], "--size"),
        (vec!["--field", "temperature"], "--field"),
    ] {
        let e = stderr_of(
            marrow()
                .args(["render", "-r", "8"])
                .args(&args)
                .arg("-o")
                .arg(d.join("x.png")),
            2,
        );
        assert!(e.contains(needle), "{e}");
    }
    assert!(!d.join("x.png").exists());
}

/// A bar of an OBJ file, 0.4 x 0.1 x 0.1, for the simulation tests.
const OBJ_BAR: &str = "v 0 0 0\nv 0.4 0 0\nv 0.4 0.1 0\nv 0 0.1 0\nv 0 0 0.1\nv 0.4 0 0.1\nv 0.4 0.1 0.1\nv 0 0.1 0.1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n";

#[test]
fn simulate_writes_npz_pc2_and_glb_that_read_back() {
    let d = dir("simulate");
    let mesh = d.join("bar.obj");
    std::fs::write(&mesh, OBJ_BAR).unwrap();
    let run = |out: &str| {
        let mut c = marrow();
        c.args(["simulate"])
            .arg(&mesh)
            .args([
                "-r",
                "16",
                "--channel",
                "stiffness:kPa:50:1:1000:log",
                "--pin",
                "x<0.05",
            ])
            .args([
                "--shake",
                "y:0.01:2",
                "--seconds",
                "0.25",
                "--fps",
                "40",
                "--out",
            ])
            .arg(d.join(out));
        let err = stderr_of(&mut c, 0);
        assert!(err.contains("simulated 11 frames"), "{err}");
    };
    run("m.npz");
    run("m.pc2");
    run("m.glb");
    let nv = 8usize;
    let a = read_npz(&d.join("m.npz")).unwrap();
    assert_eq!(a["positions"].shape, vec![11, nv, 3]);
    assert_eq!(a["lbs"].shape, vec![11, nv, 3]);
    assert_eq!(a["rest"].shape, vec![nv, 3]);
    assert_eq!(a["times"].shape, vec![11]);
    let times = a["times"].f64s();
    assert!((times[10] - 0.25).abs() < 1e-9);
    // the first frame is the rest pose; the shake moves the pinned-only motion
    let (p, lbs, rest) = (a["positions"].f32s(), a["lbs"].f32s(), a["rest"].f32s());
    assert_eq!(&p[..3 * nv], &rest[..]);
    let shake = 0.01 * (2.0 * std::f64::consts::PI * 2.0 * 0.25f64).sin();
    assert!((lbs[10 * 3 * nv + 1] - rest[1] - shake as f32).abs() < 1e-6);

    let pc2 = std::fs::read(d.join("m.pc2")).unwrap();
    assert_eq!(&pc2[..12], b"POINTCACHE2\0");
    let int = |o: usize| i32::from_le_bytes(pc2[o..o + 4].try_into().unwrap());
    assert_eq!((int(12), int(16), int(28)), (1, nv as i32, 11));
    assert_eq!(pc2.len(), 32 + 11 * nv * 12);
    let last: Vec<f32> = pc2[32 + 10 * nv * 12..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(last, p[10 * 3 * nv..]);

    let (doc, buffers, _) = gltf::import(d.join("m.glb")).unwrap();
    let anim = doc.animations().next().expect("an animation");
    assert_eq!(anim.name(), Some("simulation"));
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(reader.read_positions().unwrap().count(), nv);
    let targets: Vec<_> = reader.read_morph_targets().collect();
    assert_eq!(targets.len(), 11);
    // rest + target 10 is the last frame
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let delta: Vec<[f32; 3]> = targets[10].0.clone().unwrap().collect();
    for v in 0..nv {
        for a in 0..3 {
            assert!((base[v][a] + delta[v][a] - p[10 * 3 * nv + 3 * v + a]).abs() < 1e-6);
        }
    }
    let ch = anim.channels().next().unwrap();
    let times: Vec<f32> = ch
        .reader(|b| Some(&buffers[b.index()]))
        .read_inputs()
        .unwrap()
        .collect();
    assert_eq!(times.len(), 11);
}

#[test]
fn simulate_refuses_bad_settings_and_leaves_nothing() {
    let d = dir("simulate-bad");
    let mesh = d.join("bar.obj");
    std::fs::write(&mesh, OBJ_BAR).unwrap();
    let try_it = |args: &[&str], out: &str, code: i32| -> String {
        let mut c = marrow();
        c.args(["simulate"])
            .arg(&mesh)
            .args(["-r", "8"])
            .args(args)
            .arg("--out")
            .arg(d.join(out));
        let e = stderr_of(&mut c, code);
        assert_eq!(e.trim().lines().count(), 1, "{e}");
        e
    };
    assert!(try_it(&[], "a.npz", 2).contains("--pin"));
    assert!(try_it(&["--pin", "x<0.1"], "a.txt", 2).contains(".pc2"));
    assert!(try_it(&["--pin", "w<0.1"], "a.npz", 2).contains("AXIS<F"));
    assert!(try_it(
        &[
            "--pin",
            "x<0.1",
            "--channel",
            "muscle:%:0:0:1",
            "--youngs",
            "muscle"
        ],
        "a.npz",
        2
    )
    .contains("Pa, kPa, MPa or GPa"));
    // out of range: the parser refuses it (clap's message, its first line naming the flag)
    let e = stderr_of(
        marrow()
            .args(["simulate"])
            .arg(&mesh)
            .args(["--pin", "x<0.1", "--poisson", "0.5", "--out"])
            .arg(d.join("a.npz")),
        2,
    );
    assert!(
        e.lines().next().unwrap().contains("--poisson") && e.contains("0.49"),
        "{e}"
    );
    assert!(try_it(&["--pin", "x<0.1", "--clip", "walk"], "a.npz", 2).contains("no animation"));
    assert!(try_it(&["--pin", "x<0.1", "--gravity", "0,1"], "a.npz", 2).contains("X,Y,Z"));
    assert_no_output(&d, &["bar.obj"]);
}

#[test]
fn no_command_writes_over_its_inputs_and_maps_are_given_once() {
    let d = dir("inputs");
    let map = d.join("m.png");
    write_grey_png(&map);
    let before = std::fs::read(&map).unwrap();
    // render --map m.png --out m.png: refused before any work, the map intact
    let err = stderr_of(
        marrow()
            .args(["render", "-q", "--map"])
            .arg(format!("stiffness={}", map.display()))
            .arg("--out")
            .arg(&map),
        2,
    );
    assert!(err.contains("is an input"), "{err}");
    assert_eq!(std::fs::read(&map).unwrap(), before);
    // the mesh as the output of a bake
    let obj = d.join("t.obj");
    std::fs::write(&obj, OBJ_TETRA).unwrap();
    let json = d.join("t.json");
    std::fs::copy(&obj, &json).unwrap();
    let err = stderr_of(
        marrow()
            .args(["bake", "-q"])
            .arg(&json)
            .arg("--out")
            .arg(&json),
        2,
    );
    assert!(err.contains("is an input"), "{err}");
    assert_eq!(std::fs::read_to_string(&json).unwrap(), OBJ_TETRA);
    // an empty map name and two maps for one channel are usage errors
    let out = d.join("o.json");
    let err = stderr_of(
        marrow()
            .args(["bake", "-q", "--map", "stiffness=", "--out"])
            .arg(&out),
        2,
    );
    assert!(err.contains("name the image after the ="), "{err}");
    let err = stderr_of(
        marrow()
            .args(["bake", "-q", "--map"])
            .arg(format!("stiffness={}", map.display()))
            .arg("--map")
            .arg(format!("stiffness={}", map.display()))
            .arg("--out")
            .arg(&out),
        2,
    );
    assert!(err.contains("given twice"), "{err}");
    assert!(!out.exists());
}

#[test]
fn an_output_name_of_250_characters_is_written() {
    let d = dir("long-name");
    let name = format!("{}.json", "n".repeat(245));
    assert_eq!(name.len(), 250);
    marrow()
        .args(["bake", "-q", "-r", "16", "--out"])
        .arg(d.join(&name))
        .assert()
        .success();
    assert!(read_json(&d.join(&name)).is_ok());
    assert_no_output(&d, &[&name]);
}

#[test]
fn channels_are_validated_where_they_are_made() {
    let d = dir("channel-names");
    let out = d.join("o.vti");
    for (spec, why) in [
        ("wide::0:-1e308:1e308", "wider than a double"),
        ("distance:mm:0:0:1", "built-in field"),
        ("a\u{1}b::0:0:1", "control characters"),
    ] {
        let err = stderr_of(
            marrow()
                .args(["bake", "-q", "-r", "16", "--channel", spec, "--out"])
                .arg(&out),
            2,
        );
        assert!(err.contains(why), "{spec:?}: {err}");
    }
    assert_no_output(&d, &[]);
}

/// Ctrl-C or SIGTERM during a long export leaves no temporary file and an older output as
/// it was (issue 12, class 4).
#[cfg(unix)]
#[test]
fn an_interrupted_export_leaves_nothing_behind() {
    let dir = std::env::temp_dir().join(format!("marrow-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("big.json");
    std::fs::write(&out, b"older output").unwrap();
    let temps = || -> Vec<std::path::PathBuf> {
        std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "tmp"))
            .collect()
    };
    for signal in ["INT", "TERM"] {
        // the signal can come too late, when the export has just finished (the poll below
        // and `kill` take a few milliseconds, longer on a loaded machine): then the attempt
        // proves nothing, and the next one bakes a larger lattice
        let mut interrupted = false;
        for resolution in ["160", "224", "288", "352"] {
            std::fs::write(&out, b"older output").unwrap();
            let bin = assert_cmd::cargo::cargo_bin("marrow");
            let mut child = std::process::Command::new(bin)
                .args(["bake", "-r", resolution, "--quiet", "--out"])
                .arg(&out)
                .spawn()
                .unwrap();
            // wait for the export's temporary file, then interrupt it
            let t = std::time::Instant::now();
            while temps().is_empty() && t.elapsed().as_secs() < 120 {
                if child.try_wait().unwrap().is_some() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            assert!(
                !temps().is_empty(),
                "the export's temporary file never appeared"
            );
            let pid = child.id().to_string();
            assert!(std::process::Command::new("kill")
                .args([&format!("-{signal}"), &pid])
                .status()
                .unwrap()
                .success());
            let status = child.wait().unwrap();
            if status.success() {
                continue;
            }
            assert_eq!(
                temps(),
                Vec::<std::path::PathBuf>::new(),
                "SIG{signal} left a temporary file"
            );
            assert_eq!(std::fs::read(&out).unwrap(), b"older output");
            interrupted = true;
            break;
        }
        assert!(interrupted, "every export finished before SIG{signal} came");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A map wider than the adapter's largest texture (16,384 on lavapipe) rendered: issue 12's
/// class 2, a panic with a backtrace before. It renders, the map drawn at every 2nd texel,
/// and says so in one line.
#[test]
fn render_draws_a_map_wider_than_the_gpu_allows_and_says_so() {
    let d = dir("render-wide");
    let map = d.join("wide.png");
    image::GrayImage::from_pixel(16_385, 2, image::Luma([128]))
        .save(&map)
        .unwrap();
    let out = d.join("r.png");
    let run = marrow()
        .args(["render", "-r", "24", "--size", "64x48", "--map"])
        .arg(format!("stiffness={}", map.display()))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("note: the map is drawn at every 2nd texel"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(image::open(&out).unwrap().to_rgba8().dimensions(), (64, 48));
}

#[test]
fn completions_are_printed_for_each_shell() {
    for (shell, needle) in [
        ("bash", "_marrow()"),
        ("zsh", "#compdef marrow"),
        ("fish", "complete -c marrow"),
    ] {
        let out = marrow().args(["completions", shell]).output().unwrap();
        assert!(out.status.success(), "{shell}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(needle), "{shell}: {needle} missing");
        // the subcommands and a value enum's values are completed
        for word in ["bake", "simulate", "three-quarter"] {
            assert!(text.contains(word), "{shell}: {word} missing");
        }
    }
    let e = stderr_of(marrow().args(["completions", "tcsh"]), 2);
    assert!(e.contains("possible values"), "{e}");
}

#[test]
fn bake_simulate_render_and_info_read_a_project_as_the_app_saved_it() {
    let d = dir("project");
    let project = d.join("character.marrow");
    let mut doc = marrow::document::default_document();
    let saved = marrow_sim::SimSettings {
        resolution: Some(12),
        damping: 0.005,
        ..marrow_sim::SimSettings::default()
    };
    doc.simulation = Some((saved.clone(), Some(0)));
    doc.save_to(&project).unwrap();
    // info: the mesh's facts and what the project holds
    let out = marrow()
        .args(["info", "--json"])
        .arg(&project)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &j["project"];
    assert_eq!(p["resolution"], 80);
    assert_eq!(p["channels"][0]["name"], "stiffness");
    assert_eq!(p["channels"][0]["map"], "512x512");
    assert_eq!(p["skeleton"], true);
    assert_eq!(p["clips"], serde_json::json!(["jog"]));
    assert_eq!(p["simulation_saved"], true);
    assert_eq!(
        j["triangles"],
        doc.lattice.geometry.skin.mesh.triangles.len()
    );
    // bake: the lattice the app had, its paint included
    marrow()
        .args(["bake", "-q"])
        .arg(&project)
        .arg("-o")
        .arg(d.join("p.json"))
        .assert()
        .success();
    let baked = read_json(&d.join("p.json")).unwrap();
    let app = SiteArrays::from_lattice(&doc.lattice, &[]);
    assert_eq!(baked.index, app.index);
    assert_eq!(baked.channels[0].values, app.channels[0].values);
    // --resolution bakes it again finer; channels and maps cannot be given with a project
    marrow()
        .args(["bake", "-q", "-r", "40"])
        .arg(&project)
        .arg("-o")
        .arg(d.join("p40.json"))
        .assert()
        .success();
    assert_eq!(read_json(&d.join("p40.json")).unwrap().resolution, 40);
    let e = stderr_of(
        marrow()
            .arg("bake")
            .arg(&project)
            .args(["--channel", "e:kPa:1:0:2", "-o"])
            .arg(d.join("x.json")),
        2,
    );
    assert!(e.contains("brings its own channels"), "{e}");
    // simulate: the project's settings, except a flag given
    let elements = |res: u32| {
        let s = marrow_sim::SimSettings {
            resolution: Some(res),
            ..saved.clone()
        };
        marrow_sim::Body::build(&doc.lattice, doc.rig.as_ref(), &s)
            .unwrap()
            .element_count()
    };
    // --preview: as the window opens the project, its pinned resolution and its settings
    for (flags, res) in [
        (vec![], 12),
        (vec!["--sim-resolution", "16"], 16),
        (vec!["--preview"], 12),
    ] {
        let out = marrow()
            .arg("simulate")
            .arg(&project)
            .args(["--seconds", "0.05"])
            .args(&flags)
            .arg("-o")
            .arg(d.join("m.npz"))
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{e}");
        assert!(
            e.contains(&format!("of {} elements", elements(res))),
            "{flags:?}: {e}"
        );
        if flags == ["--preview"] {
            assert!(
                e.contains("12 elements along the longest axis (pinned by the project)"),
                "{e}"
            );
            // the project's tolerance (the default 1e-3 here), not the window's of 1e-4
            assert!(e.contains("relative residual 1e-3"), "{e}");
        }
    }
    // render reads it too
    marrow()
        .args(["render", "-q"])
        .arg(&project)
        .args(["--size", "64x48", "-o"])
        .arg(d.join("p.png"))
        .assert()
        .success();
}

#[test]
fn window_sizes_and_resolutions_are_checked_before_a_window_opens() {
    for (args, needle) in [
        (&["--window-size", "1280"][..], "write WIDTHxHEIGHT"),
        (&["--window-size", "1280xabc"][..], "write WIDTHxHEIGHT"),
        (
            &["--window-size", "100x720"][..],
            "a window side of 100 points",
        ),
        (&["--resolution", "1"][..], "2..=4096"),
        (&["-r", "5000"][..], "2..=4096"),
    ] {
        let e = stderr_of(marrow().args(args), 2);
        assert!(e.contains(needle), "{args:?}: {e}");
    }
}

/// A `.vtu` export read by VTK's own reader (`MARROW_PYTHON`: a Python with the `vtk`
/// package; `scripts/test.sh` makes one in `target/pytools`): every occupied site is one
/// linear hexahedron on shared corner points, at the cube SPEC centres it in, and every
/// field equals the JSON export's.
#[test]
fn a_vtu_export_reads_back_in_vtk_as_the_json_export() {
    let Some(python) = std::env::var_os("MARROW_PYTHON") else {
        eprintln!("MARROW_PYTHON is not set: the VTK reader check did not run");
        return;
    };
    let d = dir("vtu");
    for f in ["s.json", "s.vtu"] {
        marrow()
            .args(["bake", "-r", "24", "-q", "--out"])
            .arg(d.join(f))
            .assert()
            .success();
    }
    let j = read_json(&d.join("s.json")).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/read_vtu.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(d.join("s.vtu"))
        .arg("50")
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", Path::new(&python).display()));
    assert!(
        out.status.success(),
        "VTK's reader failed (is the vtk package installed for MARROW_PYTHON?): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = j.count();
    assert_eq!(v["cells"], n);
    assert_eq!(v["types"], serde_json::json!([12]), "linear hexahedra only");
    // shared corners: far fewer points than 8 a cell, at least the cells' own count
    let points = v["points"].as_u64().unwrap() as usize;
    assert!(
        points > n && points < 4 * n,
        "{points} points for {n} cells"
    );
    let g = j.grid;
    let [nx, ny, _] = g.dims;
    for (c, corners) in v["corners"].as_array().unwrap().iter().enumerate() {
        let l = j.index[c] as usize;
        let ijk = [l % nx, (l / nx) % ny, l / (nx * ny)];
        let corners = corners.as_array().unwrap();
        assert_eq!(corners.len(), 8);
        // VTK's hexahedron: the face at k counter-clockwise from (i, j), then k + 1
        let order = [
            [0, 0, 0],
            [1, 0, 0],
            [1, 1, 0],
            [0, 1, 0],
            [0, 0, 1],
            [1, 0, 1],
            [1, 1, 1],
            [0, 1, 1],
        ];
        for (p, o) in corners.iter().zip(order) {
            for a in 0..3 {
                let want = g.origin[a] + g.cell_size * (ijk[a] + o[a]) as f64;
                let got = p[a].as_f64().unwrap();
                assert!(
                    (got - want).abs() <= 1e-9 * g.cell_size,
                    "cell {c}: {got} against {want}"
                );
            }
        }
    }
    let values = |name: &str| -> Vec<Option<f64>> {
        v["arrays"][name]["values"]
            .as_array()
            .unwrap_or_else(|| panic!("no array {name}"))
            .iter()
            .map(|x| x.as_f64())
            .collect()
    };
    let as_f32 = |x: f64| Some(x as f32 as f64);
    let same = |got: Vec<Option<f64>>, want: Vec<Option<f64>>, name: &str| {
        assert_eq!(got.len(), want.len(), "{name}");
        for (k, (a, b)) in got.iter().zip(&want).enumerate() {
            assert_eq!(a, b, "{name}[{k}]");
        }
    };
    same(
        values("site_index"),
        j.index.iter().map(|&x| Some(x as f64)).collect(),
        "site_index",
    );
    same(
        values("distance"),
        j.distance.iter().map(|&x| Some(x as f64)).collect(),
        "distance",
    );
    same(
        values("normal"),
        j.normal.iter().flatten().map(|&x| Some(x as f64)).collect(),
        "normal",
    );
    same(
        values("influence"),
        j.influence.iter().map(|&x| Some(x as f64)).collect(),
        "influence",
    );
    for ch in &j.channels {
        let name = &ch.channel.name;
        same(
            values(name),
            ch.values.iter().map(|&x| as_f32(x)).collect(),
            name,
        );
        same(
            values(&format!("{name}_propagated")),
            ch.propagated
                .iter()
                .map(|&x| if x.is_nan() { None } else { as_f32(x) })
                .collect(),
            name,
        );
    }
}

/// A `.vdb` export read by OpenVDB itself (`MARROW_VDB_PYTHON`: a Python with Debian's
/// `python3-openvdb`; `scripts/test.sh` sets it, and `vdb_print` from `libopenvdb-tools`
/// lists the file): one float grid per channel with its unit, range and scale, `distance`,
/// `influence` and a vec3 `normal` grid, every occupied site active at its (i, j, k) and
/// nothing else, each value the JSON export's, and the transform putting voxel centres on
/// SPEC's site centres.
#[test]
fn a_vdb_export_reads_back_in_openvdb_as_the_json_export() {
    let Some(python) = std::env::var_os("MARROW_VDB_PYTHON") else {
        eprintln!("MARROW_VDB_PYTHON is not set: the OpenVDB reader check did not run");
        return;
    };
    let d = dir("vdb");
    // a map that varies across the skin, so every site's value counts
    let map = d.join("ramp.png");
    image::GrayImage::from_fn(32, 32, |x, y| image::Luma([(x * 8 + y) as u8]))
        .save(&map)
        .unwrap();
    // the default packing (zip) and `--vdb-compression none`
    let packings: [(&str, &[&str]); 3] = [
        ("s.json", &[]),
        ("s.vdb", &[]),
        ("s-none.vdb", &["--vdb-compression", "none"]),
    ];
    for (f, packing) in packings {
        marrow()
            .args(["bake", "-r", "32", "-q", "--channel"])
            .args(["stiffness:kPa:10:1:1000:log", "--channel"])
            .args(["density:kg/m3:1000:900:1100:linear", "--map"])
            .arg(format!("stiffness={}", map.display()))
            .args(packing)
            .arg("--out")
            .arg(d.join(f))
            .assert()
            .success();
    }
    let j = read_json(&d.join("s.json")).unwrap();
    let size = |f: &str| std::fs::metadata(d.join(f)).unwrap().len();
    assert!(
        size("s-none.vdb") > size("s.vdb"),
        "unpacked {} bytes, zipped {}",
        size("s-none.vdb"),
        size("s.vdb")
    );
    for vdb in ["s.vdb", "s-none.vdb"] {
        check_vdb_against_json(&python, &d.join(vdb), &j);
    }
}

/// The checks of [`a_vdb_export_reads_back_in_openvdb_as_the_json_export`] on one `.vdb`.
fn check_vdb_against_json(python: &std::ffi::OsStr, vdb: &Path, j: &SiteArrays) {
    let listing = std::process::Command::new("vdb_print")
        .args(["-l", "-m"])
        .arg(vdb)
        .output()
        .expect("vdb_print (Debian's libopenvdb-tools) runs");
    let listing_text = String::from_utf8_lossy(&listing.stdout).to_string()
        + &String::from_utf8_lossy(&listing.stderr);
    assert!(
        listing.status.success() && !listing_text.contains("WARN"),
        "vdb_print: {listing_text}"
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/read_vdb.py");
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg(vdb)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", Path::new(&python).display()));
    assert!(
        out.status.success(),
        "OpenVDB's reader failed (is python3-openvdb installed for MARROW_VDB_PYTHON?): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let grids = v["grids"].as_object().unwrap();
    let mut names: Vec<&str> = grids.keys().map(|s| s.as_str()).collect();
    names.sort();
    let mut want: Vec<String> = j.channels.iter().map(|c| c.channel.name.clone()).collect();
    want.extend(["distance", "influence", "normal"].map(String::from));
    want.sort();
    assert_eq!(names, want);
    for name in &names {
        assert!(
            listing_text.contains(name),
            "vdb_print lists {name}: {listing_text}"
        );
    }
    assert_eq!(v["metadata"]["resolution"], 32);
    let stiffness = &j.channels[0].values;
    let distinct: std::collections::BTreeSet<u64> = stiffness.iter().map(|x| x.to_bits()).collect();
    assert!(
        distinct.len() > 20,
        "the map paints {} values",
        distinct.len()
    );
    let g = j.grid;
    let [nx, ny, _] = g.dims;
    let n = j.count();
    // site (i, j, k) of the JSON export at rank e
    let ijk = |e: usize| {
        let l = j.index[e] as usize;
        [l % nx, (l / nx) % ny, l / (nx * ny)]
    };
    let by_site = |name: &str| -> std::collections::HashMap<[usize; 3], serde_json::Value> {
        let grid = &grids[name];
        assert_eq!(grid["active"], n, "{name}: active voxels");
        assert_eq!(grid["class"], "unknown");
        // voxel centres on SPEC's site centres
        for (key, at) in [("voxel_000", 0.5), ("voxel_111", 1.5)] {
            for a in 0..3 {
                let got = grid[key][a].as_f64().unwrap();
                let want = g.origin[a] + g.cell_size * at;
                assert!((got - want).abs() <= 1e-9 * g.cell_size, "{name} {key}");
            }
        }
        grid["voxels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| {
                let x = x.as_array().unwrap();
                let p = [0, 1, 2].map(|a| x[a].as_u64().unwrap() as usize);
                (p, x[3].clone())
            })
            .collect()
    };
    let scalar = |name: &str, want: &dyn Fn(usize) -> f32| {
        let got = by_site(name);
        assert_eq!(got.len(), n, "{name}");
        for e in 0..n {
            let x = got[&ijk(e)].as_f64().unwrap();
            assert_eq!(x as f32, want(e), "{name} at {:?}", ijk(e));
        }
    };
    scalar("distance", &|e| j.distance[e] as f32);
    scalar("influence", &|e| j.influence[e]);
    for ch in &j.channels {
        let c = &ch.channel;
        scalar(&c.name, &|e| ch.values[e] as f32);
        let meta = &grids[&c.name]["metadata"];
        assert_eq!(meta["unit"], c.unit.as_str());
        assert_eq!(meta["scale"], c.scale.name());
        assert_eq!(meta["range"], serde_json::json!([c.min, c.max]));
    }
    assert_eq!(grids["normal"]["type"], "vec3s");
    assert_eq!(
        grids["normal"]["metadata"]["vector_type"],
        "covariant_normalize"
    );
    let normals = by_site("normal");
    for e in 0..n {
        let got = normals[&ijk(e)].as_array().unwrap();
        for a in 0..3 {
            assert_eq!(got[a].as_f64().unwrap() as f32, j.normal[e][a], "normal");
        }
    }
}

//! Projects keep the rig and the simulation's settings (version 2), and version 1 files
//! still open.

use glam::{DMat4, DVec3};
use marrow_io::{
    open_project, read_zip, save_project, write_zip, write_zip_with, Packing, Project,
    PROJECT_VERSION_WITHOUT_ATLAS,
};
use marrow_lattice::{shapes::cuboid, Channel, MapSource, Scale, Settings};
use marrow_sim::{
    Clip, Density, Interpolation, Joint, Local, Property, Rig, RigNode, SimSettings, Track,
    VertexSkin,
};

fn rig(nv: usize) -> Rig {
    let node = |name: &str, parent, t: [f64; 3]| RigNode::translated(name, parent, t.into());
    Rig {
        nodes: vec![
            node("root", None, [0.0, 0.0, 0.0]),
            node("tip", Some(0), [0.0, 0.5, 0.0]),
            RigNode {
                name: "fixed".into(),
                parent: None,
                rest: Local::Matrix(DMat4::from_scale(DVec3::splat(2.0))),
            },
        ],
        joints: vec![
            Joint {
                node: 0,
                inverse_bind: DMat4::IDENTITY,
                bone: true,
            },
            Joint {
                node: 1,
                inverse_bind: DMat4::from_translation(DVec3::new(0.0, -0.5, 0.0)),
                bone: true,
            },
        ],
        vertices: (0..nv)
            .map(|i| VertexSkin {
                local: DVec3::new(i as f64 * 0.1, 1.0 / 3.0, 0.0),
                influences: [(0, 0.75), (1, 0.25), (0, 0.0), (0, 0.0)],
            })
            .collect(),
        clips: vec![Clip {
            name: "bend".into(),
            tracks: vec![
                Track {
                    node: 1,
                    property: Property::Rotation,
                    interpolation: Interpolation::Linear,
                    times: vec![0.0, 1.0],
                    values: vec![
                        0.0,
                        0.0,
                        0.0,
                        1.0,
                        0.0,
                        0.0,
                        std::f64::consts::FRAC_1_SQRT_2,
                        std::f64::consts::FRAC_1_SQRT_2,
                    ],
                },
                Track {
                    node: 0,
                    property: Property::Translation,
                    interpolation: Interpolation::CubicSpline,
                    times: vec![0.0, 0.5],
                    values: (0..18).map(|k| k as f64 * 0.1).collect(),
                },
            ],
        }],
    }
}

fn project() -> Project {
    let mesh = cuboid([0.0; 3], [1.0, 2.0, 0.5]);
    let nv = mesh.positions.len();
    Project {
        mesh,
        settings: Settings {
            resolution: 12,
            ..Default::default()
        },
        d_max: None,
        channels: vec![(
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::None,
        )],
        rig: Some(rig(nv)),
        simulation: Some((
            SimSettings {
                density: Density::Value(950.0),
                damping: 0.02,
                resolution: Some(20),
                ..SimSettings::default()
            },
            Some(0),
        )),
    }
}

fn dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("marrow-project-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_rig_and_the_simulation_settings_round_trip_exactly() {
    let d = dir("rt");
    let path = d.join("a.marrow");
    let p = project();
    save_project(&path, &p).unwrap();
    let q = open_project(&path).unwrap();
    assert_eq!(q.simulation, p.simulation);
    let (a, b) = (p.rig.unwrap(), q.rig.unwrap());
    assert_eq!(format!("{:?}", a.nodes), format!("{:?}", b.nodes));
    assert_eq!(format!("{:?}", a.joints), format!("{:?}", b.joints));
    assert_eq!(a.vertices, b.vertices);
    assert_eq!(format!("{:?}", a.clips), format!("{:?}", b.clips));
    let json = read_zip(&path).unwrap();
    let j: serde_json::Value =
        serde_json::from_slice(&json.iter().find(|m| m.0 == "project.json").unwrap().1).unwrap();
    // a mesh without a generated atlas: the version Marrow wrote before atlases
    assert_eq!(j["version"], PROJECT_VERSION_WITHOUT_ATLAS);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_version_1_project_opens_without_rig_or_settings() {
    let d = dir("v1");
    let path = d.join("old.marrow");
    let mut p = project();
    p.rig = None;
    p.simulation = None;
    save_project(&path, &p).unwrap();
    // as version 1 wrote it: no rig or simulation entries
    let mut members = read_zip(&path).unwrap();
    let pj = members.iter_mut().find(|m| m.0 == "project.json").unwrap();
    let mut j: serde_json::Value = serde_json::from_slice(&pj.1).unwrap();
    j["version"] = 1.into();
    j.as_object_mut().unwrap().remove("rig");
    j.as_object_mut().unwrap().remove("simulation");
    pj.1 = serde_json::to_vec(&j).unwrap();
    write_zip(&path, &members, Packing::Deflated).unwrap();
    let q = open_project(&path).unwrap();
    assert!(q.rig.is_none() && q.simulation.is_none());
    assert_eq!(q.mesh.positions, p.mesh.positions);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_damaged_rig_or_a_newer_version_is_refused_by_name() {
    let d = dir("bad");
    let path = d.join("b.marrow");
    save_project(&path, &project()).unwrap();
    let original = read_zip(&path).unwrap();
    type Members = Vec<(String, Vec<u8>)>;
    let with = |f: &dyn Fn(&mut Members)| {
        let mut m = original.clone();
        f(&mut m);
        write_zip(&path, &m, Packing::Deflated).unwrap();
        open_project(&path).expect_err("refused").to_string()
    };
    // a joint naming a node that does not exist
    let e = with(&|m| {
        let r = m.iter_mut().find(|x| x.0 == "rig.json").unwrap();
        let mut j: serde_json::Value = serde_json::from_slice(&r.1).unwrap();
        j["joints"][0]["node"] = 99.into();
        r.1 = serde_json::to_vec(&j).unwrap();
    });
    assert!(e.contains("rig.json") && e.contains("damaged"), "{e}");
    // a rig for another mesh
    let e = with(&|m| {
        let r = m.iter_mut().find(|x| x.0 == "rig.json").unwrap();
        let mut j: serde_json::Value = serde_json::from_slice(&r.1).unwrap();
        let v = j["vertices"].as_array_mut().unwrap();
        v.truncate(v.len() - 11);
        r.1 = serde_json::to_vec(&j).unwrap();
    });
    assert!(e.contains("does not bind the mesh"), "{e}");
    // the rig member missing
    let e = with(&|m| m.retain(|x| x.0 != "rig.json"));
    assert!(e.contains("lacks rig.json"), "{e}");
    // a newer version
    let e = with(&|m| {
        let pj = m.iter_mut().find(|x| x.0 == "project.json").unwrap();
        let mut j: serde_json::Value = serde_json::from_slice(&pj.1).unwrap();
        j["version"] = 99.into();
        pj.1 = serde_json::to_vec(&j).unwrap();
    });
    assert!(
        e.contains("version 99") && e.contains("update Marrow"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A project cut short at any point, or with any byte of any member changed, is refused
/// (never a panic, never a wrong project taken for the saved one).
#[test]
fn truncated_or_corrupted_projects_are_refused() {
    let d = dir("walk");
    let path = d.join("w.marrow");
    let mut p = project();
    // an image map too, so an EXR member is walked as well
    p.channels[0].1 = MapSource::Image(marrow_lattice::MapImage::filled(8, 8, 0.25));
    save_project(&path, &p).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let bad = d.join("bad.marrow");
    let mut accepted = Vec::new();
    for cut in (0..bytes.len()).step_by((bytes.len() / 400).max(1)) {
        std::fs::write(&bad, &bytes[..cut]).unwrap();
        if open_project(&bad).is_ok() {
            accepted.push(cut);
        }
    }
    assert!(
        accepted.is_empty(),
        "truncated at {accepted:?} and accepted"
    );
    // one byte changed anywhere (deflated members: the inflater or the CRC-32 catches it;
    // a changed date or attribute leaves the same project): refused, or the saved project
    let same = |q: &Project| {
        q.mesh.positions == p.mesh.positions
            && q.mesh.triangles == p.mesh.triangles
            && format!("{:?}", q.channels) == format!("{:?}", p.channels)
            && q.simulation == p.simulation
    };
    let mut wrong = Vec::new();
    for at in (0..bytes.len()).step_by((bytes.len() / 600).max(1)) {
        let mut b = bytes.clone();
        b[at] ^= 0x5a;
        std::fs::write(&bad, &b).unwrap();
        if open_project(&bad).is_ok_and(|q| !same(&q)) {
            wrong.push(at);
        }
    }
    assert!(
        wrong.is_empty(),
        "changed at {wrong:?} and taken for another project"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// ZIP64: members written with ZIP64 records (forced here on small members; written for
/// real from 4 GiB) read back whole, stored and deflated.
#[test]
fn zip64_members_read_back() {
    let d = dir("zip64");
    let path = d.join("z.zip");
    let members = vec![
        (
            "a.bin".to_string(),
            (0..70_000u32)
                .flat_map(|i| (i % 251).to_le_bytes())
                .collect(),
        ),
        ("b.json".to_string(), b"{}".to_vec()),
    ];
    for packing in [Packing::Stored, Packing::Deflated] {
        write_zip_with(&path, &members, packing, 0).unwrap();
        let raw = std::fs::read(&path).unwrap();
        // every central directory entry defers its sizes to a ZIP64 extra field
        let central: Vec<_> = (0..raw.len() - 4)
            .filter(|&i| raw[i..i + 4] == [0x50, 0x4b, 0x01, 0x02])
            .collect();
        assert_eq!(central.len(), 2, "{packing:?}");
        for i in central {
            assert_eq!(raw[i + 20..i + 28], [0xff; 8], "{packing:?}");
        }
        assert_eq!(read_zip(&path).unwrap(), members, "{packing:?}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A member over 4 GiB (the size the 32-bit fields cannot hold) round-trips. It writes and
/// reads 4.3 GB, so it is run by hand: `cargo test -p marrow-io --release --test project
/// -- --ignored`.
#[test]
#[ignore = "writes 4.3 GB; run by hand"]
fn a_member_over_4_gib_round_trips() {
    let d = dir("big");
    let path = d.join("big.npz");
    let n = (1usize << 32) + 4096;
    let mut data = vec![0u8; n];
    for (i, b) in data.iter_mut().enumerate().step_by(4093) {
        *b = (i % 255) as u8 + 1;
    }
    let members = vec![
        ("big.npy".to_string(), data),
        ("small".to_string(), vec![7; 10]),
    ];
    write_zip(&path, &members, Packing::Stored).unwrap();
    let back = read_zip(&path).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back[0].1.len(), n);
    assert!(back[0].1 == members[0].1 && back[1] == members[1]);
    std::fs::remove_dir_all(&d).unwrap();
}

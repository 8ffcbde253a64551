//! `marrow simulate` without a mesh (the built-in character, as the window plays it),
//! `--preview` (the window's settings and resolution rule) and `marrow compare` between two
//! runs, end to end.

use std::path::PathBuf;

use assert_cmd::Command;
use marrow_io::read_npz;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("marrow-compare-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str], code: i32) -> (String, String) {
    let out = Command::cargo_bin("marrow")
        .unwrap()
        .args(args)
        .output()
        .unwrap();
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    );
    assert_eq!(out.status.code(), Some(code), "stdout: {o}\nstderr: {e}");
    (o, e)
}

fn number(json: &str, part: &str, key: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v[part][key].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn simulate_without_a_mesh_plays_the_built_in_characters_jog_and_compare_measures_it() {
    let d = dir("character");
    let out = |n: &str| d.join(n).display().to_string();
    // the built-in character at N = 24, a quarter second of its jog, with more options
    let character = |extra: &[&str], file: &str| {
        let path = out(file);
        let args = [
            &["simulate", "-r", "24", "--seconds", "0.25"],
            extra,
            &["-o", &path],
        ]
        .concat();
        run(&args, 0)
    };
    let (_, err) = character(&[], "a.npz");
    assert!(err.contains("simulated 16 frames"), "{err}");
    let a = read_npz(&d.join("a.npz")).unwrap();
    let nv = marrow::character::mesh().positions.len();
    assert_eq!(a["positions"].shape, vec![16, nv, 3]);
    // the skeleton jogs: the skinned pose moves from frame to frame
    let lbs = a["lbs"].f32s();
    let moved = (0..nv * 3).any(|i| (lbs[15 * nv * 3 + i] - lbs[i]).abs() > 1e-3);
    assert!(moved, "the skinned pose does not move: no clip played");

    // a run compared with itself, and with a coarser run of it
    let (o, _) = run(&["compare", &out("a.npz"), &out("a.npz"), "--json"], 0);
    assert_eq!(number(&o, "whole", "amplitude_ratio"), 1.0);
    assert_eq!(number(&o, "whole", "correlation"), 1.0);
    assert_eq!(number(&o, "whole", "trajectory_error"), 0.0);
    assert_eq!(number(&o, "whole", "frames"), 16.0);
    let (_, err) = character(&["--preview"], "p.npz");
    assert!(
        err.contains("preview: ") && err.contains("elements along the longest axis"),
        "{err}"
    );
    assert!(err.contains("relative residual 1e-4"), "{err}");
    assert!(err.contains("ms a frame"), "{err}");
    let (o, _) = run(&["compare", &out("a.npz"), &out("p.npz")], 0);
    assert!(
        o.contains("amplitude ratio") && o.contains("trajectory error"),
        "{o}"
    );
    assert!(o.contains("16 shared frames"), "{o}");

    // runs of two skins, and of other frame times, are refused with the reason
    let bar = d.join("bar.obj");
    std::fs::write(
        &bar,
        "v 0 0 0\nv 0.4 0 0\nv 0.4 0.1 0\nv 0 0.1 0\nv 0 0 0.1\nv 0.4 0 0.1\nv 0.4 0.1 0.1\nv 0 0.1 0.1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n",
    )
    .unwrap();
    let bar = bar.display().to_string();
    run(
        &[
            "simulate",
            &bar,
            "-r",
            "8",
            "--pin",
            "x<0.1",
            "--seconds",
            "0.25",
            "-q",
            "-o",
            &out("bar.npz"),
        ],
        0,
    );
    let (_, err) = run(&["compare", &out("a.npz"), &out("bar.npz")], 1);
    assert!(err.contains("not of the same skin"), "{err}");
    let (_, err) = run(&["compare", &out("a.npz"), &bar], 1);
    assert!(err.contains("bar.obj"), "{err}");
}

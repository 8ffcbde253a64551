//! How far one run of the skin's motion is from another: the measure `marrow compare`
//! prints, and the one the preview's tests hold it to.
//!
//! Over the skin's vertices and the frames both runs hold (matched by time), with the
//! secondary motion of a vertex in a frame `|position - skinned position|`:
//! - **amplitude ratio**: the RMS secondary motion of the run over the reference's;
//! - **correlation**: Pearson's, between each vertex's RMS secondary motion in the two runs
//!   (where the body moves, whatever the amount);
//! - **trajectory error**: the RMS distance between the two runs' skins over the
//!   reference's RMS secondary motion (0: the same motion; about 1.4 for two motions of the
//!   same amplitude that are unrelated).
//!
//! Each over the whole of the shared frames and over the first second of them.

use crate::solver::Recording;

/// Frames match when their times differ by less than this, seconds.
pub const TIME_MATCH: f64 = 1e-6;

/// The three measures over some frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fidelity {
    /// RMS secondary motion of the run over the reference's.
    pub amplitude_ratio: f64,
    /// Pearson correlation of the vertices' RMS secondary motions (NaN where either run's
    /// motion is the same at every vertex).
    pub correlation: f64,
    /// RMS distance between the skins over the reference's RMS secondary motion.
    pub trajectory_error: f64,
    /// Frames measured.
    pub frames: usize,
}

/// The measures over the shared frames and over their first second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Over every shared frame.
    pub whole: Fidelity,
    /// Over the shared frames within one second of the first.
    pub first_second: Fidelity,
    /// Skin vertices.
    pub vertices: usize,
    /// Time of the first and last shared frame, seconds.
    pub span: (f64, f64),
}

/// Compares `run` against `reference` (two recordings of the same skin); why not where the
/// skins or frame times do not match or the reference does not move.
pub fn compare(reference: &Recording, run: &Recording) -> Result<Comparison, String> {
    let nv = reference.positions.first().map_or(0, |p| p.len());
    for (name, r) in [("the reference", reference), ("the run", run)] {
        let frames = r.times.len();
        if r.positions.len() != frames || r.kinematic.len() != frames {
            return Err(format!(
                "{name} holds {frames} frame times but {} frames of positions and {} of skinned positions",
                r.positions.len(),
                r.kinematic.len()
            ));
        }
        if frames == 0 {
            return Err(format!("{name} holds no frames"));
        }
        if let Some(p) = r
            .positions
            .iter()
            .chain(&r.kinematic)
            .find(|p| p.len() != nv)
        {
            return Err(format!(
                "the two runs are not of the same skin: {nv} vertices against {}; compare runs of one mesh",
                p.len()
            ));
        }
    }
    // the frames both hold: a merge of the two (increasing) time lists
    let mut pairs = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < reference.times.len() && j < run.times.len() {
        let (a, b) = (reference.times[i], run.times[j]);
        if (a - b).abs() < TIME_MATCH {
            pairs.push((i, j));
            i += 1;
            j += 1;
        } else if a < b {
            i += 1;
        } else {
            j += 1;
        }
    }
    if pairs.is_empty() {
        return Err(format!(
            "the two runs share no frame time (the reference's frames from {:.4} s to {:.4} s, the run's from {:.4} s to {:.4} s); simulate both at the same --fps",
            reference.times[0],
            reference.times[reference.times.len() - 1],
            run.times[0],
            run.times[run.times.len() - 1]
        ));
    }
    // the skinned poses must agree: the same mesh, rig and clip
    let (i0, j0) = pairs[0];
    let drift = reference.kinematic[i0]
        .iter()
        .zip(&run.kinematic[j0])
        .map(|(a, b)| dist(a, b))
        .fold(0.0, f64::max);
    let size = bounds_diagonal(&reference.kinematic[i0]);
    if drift > 1e-4 * size.max(f64::MIN_POSITIVE) {
        return Err(format!(
            "the two runs are not of the same skin or clip: their skinned poses differ by up to {drift:.3} units at {:.3} s; compare runs of one mesh and one clip",
            reference.times[i0]
        ));
    }
    if rms_motion(reference, &pairs) == 0.0 {
        return Err("the reference does not move (its skin is the skinned pose in every frame); nothing to compare against".into());
    }
    let t0 = reference.times[i0];
    let first: Vec<(usize, usize)> = pairs
        .iter()
        .copied()
        .filter(|&(i, _)| reference.times[i] <= t0 + 1.0 + TIME_MATCH)
        .collect();
    Ok(Comparison {
        whole: measure(reference, run, &pairs),
        first_second: measure(reference, run, &first),
        vertices: nv,
        span: (t0, reference.times[pairs[pairs.len() - 1].0]),
    })
}

fn dist(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    (0..3)
        .map(|k| (a[k] as f64 - b[k] as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn bounds_diagonal(p: &[[f32; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in p {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k] as f64);
            hi[k] = hi[k].max(v[k] as f64);
        }
    }
    (0..3)
        .map(|k| (hi[k] - lo[k]).max(0.0).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// RMS over the vertices and `pairs`' frames of one recording's secondary motion.
fn rms_motion(r: &Recording, pairs: &[(usize, usize)]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for &(f, _) in pairs {
        for (a, b) in r.positions[f].iter().zip(&r.kinematic[f]) {
            sum += dist(a, b).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

fn measure(reference: &Recording, run: &Recording, pairs: &[(usize, usize)]) -> Fidelity {
    let nv = reference.positions[0].len();
    let mut ref_v = vec![0.0; nv];
    let mut run_v = vec![0.0; nv];
    let mut apart = 0.0;
    for &(i, j) in pairs {
        for v in 0..nv {
            ref_v[v] += dist(&reference.positions[i][v], &reference.kinematic[i][v]).powi(2);
            run_v[v] += dist(&run.positions[j][v], &run.kinematic[j][v]).powi(2);
            apart += dist(&reference.positions[i][v], &run.positions[j][v]).powi(2);
        }
    }
    let frames = pairs.len() as f64;
    let count = frames * nv as f64;
    let ref_rms = (ref_v.iter().sum::<f64>() / count).sqrt();
    let run_rms = (run_v.iter().sum::<f64>() / count).sqrt();
    let per_vertex = |s: &mut Vec<f64>| s.iter_mut().for_each(|x| *x = (*x / frames).sqrt());
    per_vertex(&mut ref_v);
    per_vertex(&mut run_v);
    Fidelity {
        amplitude_ratio: run_rms / ref_rms,
        correlation: pearson(&ref_v, &run_v),
        trajectory_error: (apart / count).sqrt() / ref_rms,
        frames: pairs.len(),
    }
}

/// Pearson's correlation of two equally long samples (NaN where either is constant).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa == 0.0 || sbb == 0.0 {
        return f64::NAN;
    }
    sab / (saa * sbb).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three vertices over five frames at 10 fps: each moves about its skinned position by
    /// its own amount along x, `scale` times that.
    fn run(scale: f32, fps: f64, frames: usize) -> Recording {
        let mut r = Recording::default();
        for k in 0..frames {
            let t = k as f64 / fps;
            let kin: Vec<[f32; 3]> = (0..3).map(|v| [v as f32, t as f32, 0.0]).collect();
            let pos = kin
                .iter()
                .enumerate()
                .map(|(v, p)| {
                    let d = scale * (v as f32 + 1.0) * (3.0 * t as f32).sin();
                    [p[0] + d, p[1], p[2]]
                })
                .collect();
            r.times.push(t);
            r.kinematic.push(kin);
            r.positions.push(pos);
        }
        r
    }

    #[test]
    fn identical_runs_agree_and_a_doubled_motion_reads_twice() {
        let a = run(0.1, 10.0, 31);
        let same = compare(&a, &a).unwrap();
        for f in [same.whole, same.first_second] {
            assert!((f.amplitude_ratio - 1.0).abs() < 1e-12);
            assert!((f.correlation - 1.0).abs() < 1e-12);
            assert_eq!(f.trajectory_error, 0.0);
        }
        assert_eq!((same.whole.frames, same.first_second.frames), (31, 11));
        let b = run(0.2, 10.0, 31);
        let c = compare(&a, &b).unwrap();
        assert!((c.whole.amplitude_ratio - 2.0).abs() < 1e-6, "{c:?}");
        assert!((c.whole.correlation - 1.0).abs() < 1e-9);
        // the run is the reference plus the reference's own motion: the error is 1
        assert!((c.whole.trajectory_error - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_shared_frames_are_those_at_equal_times() {
        // 10 fps against 20 fps: the reference's 31 frames all lie among the run's 61
        let c = compare(&run(0.1, 10.0, 31), &run(0.1, 20.0, 61)).unwrap();
        assert_eq!(c.whole.frames, 31);
        assert!(c.whole.trajectory_error < 1e-6);
        assert_eq!(c.span, (0.0, 3.0));
    }

    #[test]
    fn runs_that_do_not_match_are_refused() {
        let a = run(0.1, 10.0, 11);
        let mut other_skin = a.clone();
        other_skin.positions.iter_mut().for_each(|p| {
            p.pop();
        });
        other_skin.kinematic.iter_mut().for_each(|p| {
            p.pop();
        });
        assert!(compare(&a, &other_skin)
            .unwrap_err()
            .contains("not of the same skin"));
        let mut shifted = a.clone();
        shifted.times.iter_mut().for_each(|t| *t += 0.05);
        assert!(compare(&a, &shifted)
            .unwrap_err()
            .contains("share no frame time"));
        let mut moved = a.clone();
        moved.kinematic[0][1][2] += 1.0;
        assert!(compare(&a, &moved).unwrap_err().contains("skinned poses"));
        let still = run(0.0, 10.0, 11);
        assert!(compare(&still, &a).unwrap_err().contains("does not move"));
    }
}

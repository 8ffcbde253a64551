//! What this machine's second core gives, the bake aside: issue 14's "two threads at least
//! 1.8 times faster than one" against the same ratio for work with nothing serial in it.
//! Each kernel runs on a one-thread pool and on an all-thread pool in turn, `ROUNDS` (15)
//! times; printed are the medians and their ratio.
//!
//! - `arithmetic`: a chain of multiply-adds per item, in registers (no memory traffic);
//! - `stream`: one pass reading two arrays of 2.4 M sites and writing a third (the size of
//!   spot_dense's lattice at N = 256: 48 bytes a site), the shape of the bake's per-site
//!   passes;
//! - `fresh`: the same pass into a new array each time (its pages faulted in as it is
//!   written, as the bake's outputs are; the array is freed after the clock stops, since
//!   freeing it is serial);
//! - `gather`: a pass reading one array at random places (as registration and the
//!   exports' reorderings do).
//!
//! `cargo bench -p marrow-lattice --bench ceiling`

use std::hint::black_box;
use std::time::{Duration, Instant};

use rayon::prelude::*;

const SITES: usize = 2_376_755;

fn median(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn arithmetic() {
    let s: f64 = (0..SITES as u64)
        .into_par_iter()
        .map(|i| {
            let mut x = i as f64 * 1e-7;
            for _ in 0..64 {
                x = x.mul_add(0.999_999, 1e-9);
            }
            x
        })
        .sum();
    black_box(s);
}

fn stream(a: &[f64], b: &[[f64; 3]], out: &mut [[f64; 2]]) {
    out.par_iter_mut()
        .zip(a.par_iter().zip(b.par_iter()))
        .for_each(|(o, (x, v))| *o = [x * v[0] + v[1], x * v[2]]);
}

fn fresh(a: &[f64], b: &[[f64; 3]]) -> Vec<[f64; 2]> {
    a.par_iter()
        .zip(b.par_iter())
        .map(|(x, v)| [x * v[0] + v[1], x * v[2]])
        .collect()
}

fn gather(a: &[f64], at: &[u32]) {
    let s: f64 = at.par_iter().map(|&i| a[i as usize]).sum();
    black_box(s);
}

/// One kernel, run on a pool: what it returns is dropped after the clock stops.
type Kernel<'a> = Box<dyn FnMut() -> Vec<[f64; 2]> + Send + 'a>;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let rounds: usize = std::env::var("ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(15);
    let a: Vec<f64> = (0..SITES).map(|i| i as f64).collect();
    let b: Vec<[f64; 3]> = (0..SITES).map(|i| [i as f64, 1.0, 2.0]).collect();
    let mut out = vec![[0.0; 2]; SITES];
    // a fixed random order (splitmix64)
    let at: Vec<u32> = (0..SITES as u64)
        .map(|i| {
            let mut z = i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) % SITES as u64) as u32
        })
        .collect();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    let all = rayon::ThreadPoolBuilder::new().build().expect("a pool");
    println!(
        "kernel        one thread   {} threads   ratio",
        all.current_num_threads()
    );
    let mut kernels: Vec<(&str, Kernel)> = vec![
        (
            "arithmetic",
            Box::new(|| {
                arithmetic();
                Vec::new()
            }),
        ),
        (
            "stream",
            Box::new(|| {
                stream(&a, &b, &mut out);
                Vec::new()
            }),
        ),
        ("fresh", Box::new(|| fresh(&a, &b))),
        (
            "gather",
            Box::new(|| {
                gather(&a, &at);
                Vec::new()
            }),
        ),
    ];
    for (name, k) in kernels.iter_mut() {
        let (mut t1, mut tn) = (Vec::new(), Vec::new());
        for _ in 0..rounds {
            for (pool, times) in [(&one, &mut t1), (&all, &mut tn)] {
                let t = Instant::now();
                let made = pool.install(&mut *k);
                times.push(t.elapsed());
                drop(black_box(made));
            }
        }
        let (m1, mn) = (median(t1), median(tn));
        println!("{name:<12} {m1:>8.1} ms  {mn:>8.1} ms  {:>7.2}", m1 / mn);
    }
}

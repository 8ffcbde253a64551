use glam::{DMat3, DQuat, DVec3, Mat3, Vec3A};
use marrow_lattice::{shapes, Channel, Dirty, Lattice, MapImage, MapSource, Scale, Settings};

use super::*;
use crate::hex::slot;
use crate::settings::{Pin, SimSettings};

/// A 0.4 x 0.1 x 0.1 m box at `n`, stiffness from a map (so a dab can change it).
fn box_lattice(n: u32) -> Lattice {
    let mut lat = Lattice::bake(
        shapes::cuboid([0.0; 3], [0.4, 0.1, 0.1]),
        Settings {
            resolution: n,
            ..Settings::default()
        },
    )
    .unwrap();
    lat.add_channel(
        Channel::new("stiffness", "kPa", 50.0, 1.0, 1000.0, Scale::Log).unwrap(),
        MapSource::Image(MapImage::filled(32, 32, 0.5)),
    )
    .unwrap();
    lat
}

fn settings(resolution: Option<u32>, pinned: bool) -> SimSettings {
    SimSettings {
        pins: if pinned {
            vec![Pin {
                axis: 0,
                below: true,
                fraction: 0.1,
            }]
        } else {
            Vec::new()
        },
        resolution,
        ..SimSettings::default()
    }
}

/// Rotations of every element, varied from element to element.
fn turned(body: &Body) -> Vec<DQuat> {
    (0..body.element_count())
        .map(|e| {
            let a = DVec3::new(1.0, (e % 7) as f64, (e % 3) as f64 - 1.0).normalize();
            DQuat::from_axis_angle(a, 0.05 * (e % 11) as f64)
        })
        .collect()
}

/// `A x` summed element by element from the body's blocks (the assembled method's matrix).
fn reference_product(
    body: &Body,
    rot: &[DQuat],
    (c, ce, s): (f64, f64, f64),
    x: &[DVec3],
) -> Vec<DVec3> {
    let n = body.node_count();
    let mut y: Vec<DVec3> = (0..n)
        .map(|i| (body.mass[i] + s * body.spring[i]) * x[i])
        .collect();
    for e in 0..body.element_count() {
        let r = DMat3::from_quat(rot[e]);
        let nodes = body.element_nodes[e];
        for a in 0..8 {
            for b in 0..8 {
                let k = body.k_block(e, a, b) * c + body.ersatz_block(e, a, b) * ce;
                y[nodes[a] as usize] += r * k * r.transpose() * x[nodes[b] as usize];
            }
        }
    }
    for i in 0..n {
        if body.is_pinned(i) {
            y[i] = DVec3::ZERO;
        }
    }
    y
}

fn wave(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            DVec3::new(
                (i as f64 * 0.37).sin(),
                (i as f64 * 0.11).cos(),
                0.3 - (i % 5) as f64 * 0.1,
            )
        })
        .collect()
}

#[test]
fn the_products_equal_the_assembled_matrix_on_fine_and_coarse_elements() {
    let lat = box_lattice(24);
    // the painted resolution (shared unit matrices) and elements 3 sites wide (stored)
    for resolution in [None, Some(8)] {
        let mut body = Body::build(&lat, None, &settings(resolution, true)).unwrap();
        let rot = turned(&body);
        let coefficients = (2e-4, 3e-5, 1e-4);
        let mut mf = MatrixFree::new(&mut body);
        mf.prepare(&mut body, &rot, coefficients, &[]);
        let x = wave(body.node_count());
        let want = reference_product(&body, &rot, coefficients, &x);
        let scale = want.iter().map(|v| v.length()).fold(0.0, f64::max);
        let mut out = vec![DVec3::ZERO; x.len()];
        let mut step = Step {
            mf: &mut mf,
            body: &body,
        };
        step.apply(&x, &mut out);
        let err = out
            .iter()
            .zip(&want)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max);
        assert!(err <= 1e-12 * scale, "{resolution:?}: {err} of {scale}");
        // the preconditioner's single-precision product
        let x32: Vec<Vec3A> = x.iter().map(|v| v.as_vec3a()).collect();
        mf.product32(&body, &x32);
        let err = (0..x.len())
            .map(|i| (mf.row32(&body, i, x32[i]).as_dvec3() - want[i]).length())
            .fold(0.0, f64::max);
        assert!(
            err <= 1e-5 * scale,
            "{resolution:?} single: {err} of {scale}"
        );
        // the elastic forces at the rest positions displaced by x
        let xs: Vec<DVec3> = body
            .rest
            .iter()
            .zip(&x)
            .map(|(p, d)| *p + 1e-3 * *d)
            .collect();
        let f = mf.forces(&body, &xs);
        for (n, fv) in f.iter().enumerate() {
            let mut want = DVec3::ZERO;
            for &(e, a) in body.incident_of(n) {
                let (e, a) = (e as usize, a as usize);
                let r = DMat3::from_quat(rot[e]);
                let nodes = body.element_nodes[e];
                for b in 0..8 {
                    let (nb, n0) = (nodes[b] as usize, nodes[0] as usize);
                    let u = r.transpose() * (xs[nb] - xs[n0]) - (body.rest[nb] - body.rest[n0]);
                    want -= r * body.k_block(e, a, b) * u;
                }
            }
            assert!(
                (*fv - want).length() <= 1e-9 * (1.0 + want.length()),
                "{n}: {fv} {want}"
            );
        }
    }
}

#[test]
fn unturned_coarse_levels_are_the_galerkin_product_of_the_fine_matrix() {
    let lat = box_lattice(32);
    let mut body = Body::build(&lat, None, &settings(None, true)).unwrap();
    let rot = vec![DQuat::IDENTITY; body.element_count()];
    let (c, ce, s) = (2e-4, 0.0, 1e-4);
    let mut mf = MatrixFree::new(&mut body);
    mf.prepare(&mut body, &rot, (c, ce, s), &[]);
    // the fine matrix assembled as the assembled method does, and mg.rs's Galerkin levels
    let n = body.node_count();
    let mut blocks = vec![Mat3::ZERO; 27 * n];
    for e in 0..body.element_count() {
        let nodes = body.element_nodes[e];
        for a in 0..8 {
            for b in 0..8 {
                let k = body.k_block(e, a, b) * c;
                let d = &mut blocks[27 * nodes[a] as usize + slot(a, b)];
                *d = (d.as_dmat3() + k).as_mat3();
            }
        }
    }
    let pinned: Vec<bool> = (0..n).map(|i| body.is_pinned(i)).collect();
    for i in 0..n {
        let d = &mut blocks[27 * i + crate::hex::SELF_SLOT];
        *d += Mat3::from_diagonal(glam::Vec3::splat(
            (body.mass[i] + s * body.spring[i]) as f32,
        ));
    }
    let galerkin = Multigrid::new(
        body.node_ijk.clone(),
        body.neighbours.clone(),
        blocks,
        &pinned,
    );
    let ours = mf.coarse.as_ref().unwrap();
    assert!(ours.depth() >= 2);
    // node by node (by grid position: the cells' levels also hold corners whose fine
    // nodes are all pinned, which must stay empty)
    for l in 1..galerkin.depth().min(ours.depth() + 1).min(3) {
        let (want, got) = (galerkin.level(l), ours.level(l - 1));
        let at: std::collections::HashMap<[u32; 3], usize> =
            got.ijk.iter().enumerate().map(|(i, p)| (*p, i)).collect();
        let scale = want
            .blocks
            .iter()
            .map(|m| m.abs().to_cols_array().into_iter().fold(0.0, f32::max))
            .fold(0.0, f32::max);
        let mut seen = vec![false; got.len()];
        for (i, p) in want.ijk.iter().enumerate() {
            let j = at[p];
            seen[j] = true;
            for sl in 0..27 {
                let w = if want.nbr[i][sl] == crate::body::NONE {
                    Mat3::ZERO
                } else {
                    want.blocks[27 * i + sl]
                };
                let g = got.blocks[27 * j + sl];
                assert!(
                    (w - g)
                        .abs()
                        .to_cols_array()
                        .into_iter()
                        .fold(0.0, f32::max)
                        <= 1e-5 * scale,
                    "level {l} node {p:?} slot {sl}: {w:?} {g:?}"
                );
            }
        }
        for (j, s) in seen.iter().enumerate() {
            if !s {
                assert!(got.blocks[27 * j..27 * j + 27].iter().all(|m| m
                    .abs()
                    .to_cols_array()
                    .into_iter()
                    .fold(0.0, f32::max)
                    <= 1e-6 * scale));
            }
        }
    }
}

#[test]
fn a_dab_updates_the_kept_levels_as_a_fresh_build_has_them() {
    for resolution in [None, Some(8)] {
        let mut lat = box_lattice(24);
        let s = settings(resolution, true);
        let mut body = Body::build(&lat, None, &s).unwrap();
        let mut mf = MatrixFree::new(&mut body);
        let c = lat.channel_index("stiffness").unwrap();
        let MapSource::Image(img) = lat.source_mut(c).unwrap() else {
            unreachable!()
        };
        for y in 0..16 {
            for x in 0..16 {
                img.texels[(y * 32 + x) as usize] = 1.0;
            }
        }
        let report = lat
            .update(
                c,
                &Dirty::Rect {
                    x0: 0,
                    y0: 0,
                    x1: 8,
                    y1: 8,
                },
            )
            .unwrap();
        body.update_from_ranks(&lat, &report.changed);
        let rot = turned(&body);
        mf.prepare(&mut body, &rot, (2e-4, 1e-5, 1e-4), &[]);
        let mut fresh_body = Body::build(&lat, None, &s).unwrap();
        let mut fresh = MatrixFree::new(&mut fresh_body);
        fresh.prepare(&mut fresh_body, &rot, (2e-4, 1e-5, 1e-4), &[]);
        assert!(!mf.cells.is_empty());
        for (a, b) in mf.cells.iter().zip(&fresh.cells) {
            assert_eq!(a.k, b.k);
            assert_eq!(a.mass, b.mass);
            assert_eq!(a.spring, b.spring);
        }
        let r = wave(body.node_count())
            .iter()
            .map(|v| v.as_vec3a())
            .collect::<Vec<_>>();
        let (mut za, mut zb) = (vec![Vec3A::ZERO; r.len()], vec![Vec3A::ZERO; r.len()]);
        mf.vcycle(&body, &r, &mut za);
        fresh.vcycle(&fresh_body, &r, &mut zb);
        assert_eq!(za, zb);
    }
}

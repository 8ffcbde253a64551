//! What the skeleton holds: each node's skinning weights (from its closest skin point) and
//! how firmly the bones hold it ([`crate::Body`] takes the larger of this and the attach
//! channel).
//!
//! - Within `attach_radius` (a fraction of the bounding box's longest side) of a bone
//!   segment ([`crate::Rig::bone_segments`]: joint to child joint, and a leaf bone's reach
//!   to the end of the skin it drives) lies bone: held.
//! - A leaf bone (a head, a hand, a foot: no child bone that drives skin) holds the whole
//!   part it drives: the nodes whose weights give leaf bones [`LEAF_HOLD`] or more. The
//!   skull, the hand and the foot are bone under a thin skin; a ball round the joint alone
//!   left a head to fall.
//! - On the painted lattice's own resolution (and with [`crate::Coarse::Mean`]) a node is
//!   held or free. An element several sites wide holds its corners by the share of its
//!   sites that lie within the radius, weighted as the sites' mass goes to the corners
//!   ([`crate::coarse`]): 1 where every site around a node is held, a spring in between.
//!   The fine run's held region then shows at the coarse one whatever the element size,
//!   where holding every node within an element's edge of a bone held far more.

use glam::DVec3;
use marrow_lattice::{Bvh, Lattice, Skin};
use rayon::prelude::*;

use crate::body::Body;
use crate::rig::{segment_distance, Rig};
use crate::settings::SimSettings;

/// A node whose skinning weights give leaf bones this much or more follows them.
pub const LEAF_HOLD: f64 = 0.5;

/// The weight `influences` give the joints flagged in `leaf` ([`Rig::leaf_joints`]).
pub(crate) fn leaf_weight(leaf: &[bool], influences: &[(u32, f64); 4]) -> f64 {
    influences
        .iter()
        .filter(|&&(j, _)| leaf.get(j as usize).copied().unwrap_or(false))
        .map(|e| e.1)
        .sum()
}

/// Each node's skinning influences (joint, weight), the four largest of its closest skin
/// point's (the barycentric blend of its triangle's vertices'), renormalized.
pub(crate) fn node_influences(rig: &Rig, skin: &Skin, rest: &[DVec3]) -> Vec<[(u32, f64); 4]> {
    let bvh = Bvh::new(skin);
    let tris = &skin.mesh.triangles;
    rest.par_iter()
        .map(|&p| {
            let hit = bvh.closest(p.to_array(), None);
            let t = tris[hit.triangle as usize];
            let mut acc: Vec<(u32, f64)> = Vec::with_capacity(12);
            for (c, &v) in t.iter().enumerate() {
                let Some(vs) = rig.vertices.get(v as usize) else {
                    continue;
                };
                for &(j, w) in &vs.influences {
                    let w = w * hit.bary[c];
                    if w <= 0.0 {
                        continue;
                    }
                    match acc.iter_mut().find(|e| e.0 == j) {
                        Some(e) => e.1 += w,
                        None => acc.push((j, w)),
                    }
                }
            }
            acc.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            acc.truncate(4);
            let sum: f64 = acc.iter().map(|e| e.1).sum();
            let mut out = [(0u32, 0.0); 4];
            for (o, e) in out.iter_mut().zip(&acc) {
                *o = (e.0, e.1 / sum);
            }
            out
        })
        .collect()
}

/// How firmly the bones hold each node, in [0, 1]; `rest` the nodes' rest positions in
/// mesh units, `size` the skin's longest side.
pub(crate) fn bone_attach(
    body: &Body,
    lattice: &Lattice,
    rig: &Rig,
    s: &SimSettings,
    rest: &[DVec3],
    size: f64,
) -> Vec<f64> {
    let segments = rig.bone_segments();
    let leaf = rig.leaf_joints();
    let leaf_part = |inf: &[(u32, f64); 4]| leaf_weight(&leaf, inf) >= LEAF_HOLD;
    let geo = &lattice.geometry;
    // never closer than a site's edge: on a coarse painted lattice a thin limb's bone may
    // pass no node within the fraction, and the limb would hang free
    let fine_radius = (s.attach_radius * size).max(geo.grid.cell_size);
    let near = |p: DVec3, r: f64| {
        segments
            .iter()
            .any(|&(a, b)| segment_distance(p, a, b) <= r)
    };
    if !body.carries_sites() {
        // a node is held or free; an element of several sites (the mean's rule) holds
        // within its own edge
        let radius = fine_radius.max(body.h / body.meters_per_unit);
        return rest
            .par_iter()
            .zip(&body.node_influences)
            .map(|(&p, inf)| f64::from(u8::from(near(p, radius) || leaf_part(inf))))
            .collect();
    }
    // each element's corners: the weights of its sites within the radius
    let held: Vec<[f64; 8]> = (0..body.element_count())
        .into_par_iter()
        .map(|e| {
            let mut hw = [0.0; 8];
            for &r in body.sites(e) {
                let ijk = geo.grid.ijk(geo.linear(r as usize));
                if near(DVec3::from_array(geo.grid.site_centre(ijk)), fine_radius) {
                    let w = body.coarsening.corner_weights(ijk.map(|v| v % body.factor));
                    for (h, w) in hw.iter_mut().zip(w) {
                        *h += w;
                    }
                }
            }
            hw
        })
        .collect();
    (0..body.node_count())
        .into_par_iter()
        .map(|n| {
            if leaf_part(&body.node_influences[n]) {
                return 1.0;
            }
            let (mut a, mut w) = (0.0, 0.0);
            for &(e, c) in body.incident_of(n) {
                a += held[e as usize][c as usize];
                w += body.corner_weight[e as usize][c as usize];
            }
            let share = if w > 0.0 { a / w } else { 0.0 };
            // a node all of whose sites are held is pinned (no stiff spring)
            if share > 1.0 - 1e-9 {
                1.0
            } else {
                share
            }
        })
        .collect()
}

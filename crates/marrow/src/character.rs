//! The built-in character: a generated body with the volume that jiggles (a belly, a seat,
//! thighs), a skeleton of twelve bones and five ends, a jog clip with bounce in it, and default paint that
//! shows the point in the first minute (a soft belly and seat, firmer limbs).
//!
//! The body is a union of closed ellipsoids, one per part, each bound rigidly to one bone
//! (the lattice fills their union; the simulation's nodes take the influences of their
//! closest skin point). Units are metres, y up, facing +z, as glTF has it.

use std::f64::consts::PI;

use glam::{DMat4, DQuat, DVec3};
use marrow_lattice::{shapes, MapImage, Mesh};
use marrow_sim::{Clip, Interpolation, Joint, Property, Rig, RigNode, Track, VertexSkin};

/// The bones: name, parent, rest translation from the parent. The last five are ends
/// (a hand, a foot, the top of the head) that bind no vertex: they give the leaf bones a
/// length, so the nodes along a shin or a forearm follow it, not only those at its joint.
const BONES: [(&str, Option<usize>, [f64; 3]); 17] = [
    ("hips", None, [0.0, 0.95, 0.0]),
    ("spine", Some(0), [0.0, 0.12, 0.0]),
    ("chest", Some(1), [0.0, 0.20, 0.0]),
    ("head", Some(2), [0.0, 0.22, 0.0]),
    ("upper_arm.L", Some(2), [0.20, 0.10, 0.0]),
    ("forearm.L", Some(4), [0.26, 0.0, 0.0]),
    ("upper_arm.R", Some(2), [-0.20, 0.10, 0.0]),
    ("forearm.R", Some(6), [-0.26, 0.0, 0.0]),
    ("thigh.L", Some(0), [0.13, -0.03, 0.0]),
    ("shin.L", Some(8), [0.0, -0.45, 0.0]),
    ("thigh.R", Some(0), [-0.13, -0.03, 0.0]),
    ("shin.R", Some(10), [0.0, -0.45, 0.0]),
    ("head_end", Some(3), [0.0, 0.30, 0.0]),
    ("hand.L", Some(5), [0.24, 0.0, 0.0]),
    ("hand.R", Some(7), [-0.24, 0.0, 0.0]),
    ("foot.L", Some(9), [0.0, -0.40, 0.05]),
    ("foot.R", Some(11), [0.0, -0.40, 0.05]),
];

/// What a part is painted with by default (the stiffness map's parameter t: 0 soft, 1 stiff).
#[derive(Clone, Copy)]
enum Tissue {
    Soft,
    Medium,
    Firm,
}

impl Tissue {
    fn t(self) -> f32 {
        match self {
            Tissue::Soft => 0.12,
            Tissue::Medium => 0.45,
            Tissue::Firm => 0.8,
        }
    }
}

/// The parts: centre, radii, bone, default paint.
const PARTS: [([f64; 3], [f64; 3], usize, Tissue); 17] = [
    ([0.0, 1.64, 0.0], [0.11, 0.13, 0.12], 3, Tissue::Firm), // head
    ([0.0, 1.50, 0.0], [0.055, 0.08, 0.055], 3, Tissue::Firm), // neck
    ([0.0, 1.32, 0.0], [0.21, 0.19, 0.13], 2, Tissue::Medium), // chest
    ([0.0, 1.08, 0.05], [0.19, 0.17, 0.17], 1, Tissue::Soft), // belly
    ([0.0, 0.95, 0.0], [0.19, 0.13, 0.14], 0, Tissue::Medium), // hips
    ([0.085, 0.90, -0.07], [0.11, 0.12, 0.11], 0, Tissue::Soft), // seat, left
    ([-0.085, 0.90, -0.07], [0.11, 0.12, 0.11], 0, Tissue::Soft), // seat, right
    ([0.33, 1.42, 0.0], [0.15, 0.065, 0.065], 4, Tissue::Firm), // upper arm L
    ([0.59, 1.42, 0.0], [0.14, 0.05, 0.05], 5, Tissue::Firm), // forearm L
    ([-0.33, 1.42, 0.0], [0.15, 0.065, 0.065], 6, Tissue::Firm), // upper arm R
    ([-0.59, 1.42, 0.0], [0.14, 0.05, 0.05], 7, Tissue::Firm), // forearm R
    ([0.13, 0.69, 0.0], [0.105, 0.27, 0.105], 8, Tissue::Medium), // thigh L
    ([0.13, 0.27, 0.0], [0.065, 0.25, 0.07], 9, Tissue::Firm), // shin L
    ([-0.13, 0.69, 0.0], [0.105, 0.27, 0.105], 10, Tissue::Medium), // thigh R
    ([-0.13, 0.27, 0.0], [0.065, 0.25, 0.07], 11, Tissue::Firm), // shin R
    ([0.13, 0.04, 0.04], [0.055, 0.04, 0.11], 9, Tissue::Firm), // foot L
    ([-0.13, 0.04, 0.04], [0.055, 0.04, 0.11], 11, Tissue::Firm), // foot R
];

/// Atlas tiles: 5 x 4 over the map, one a part.
fn tile(i: usize) -> ([f64; 2], f64) {
    (
        [(i % 5) as f64 * 0.2 + 0.01, (i / 5) as f64 * 0.25 + 0.01],
        0.18,
    )
}

fn parts() -> Vec<([f64; 3], [f64; 3], usize, Tissue)> {
    PARTS.to_vec()
}

/// The body's mesh and each vertex's bone.
fn body() -> (Mesh, Vec<usize>) {
    let mut mesh = Mesh::default();
    let mut bone_of = Vec::new();
    for (i, (c, r, bone, _)) in parts().into_iter().enumerate() {
        let mut m = shapes::ellipsoid(c, r, 32, 16);
        let ([u0, v0], w) = tile(i);
        if let Some(tc) = &mut m.texcoords {
            for t in tc.iter_mut() {
                *t = [u0 + w * t[0], v0 + w * t[1]];
            }
        }
        bone_of.extend(std::iter::repeat_n(bone, m.positions.len()));
        shapes::append(&mut mesh, m);
    }
    (mesh, bone_of)
}

/// The character's mesh (what [`rig`] binds and [`default_paint`] paints).
pub fn mesh() -> Mesh {
    body().0
}

/// World rest positions of the bones' joints.
fn rest_world() -> Vec<DVec3> {
    let mut w: Vec<DVec3> = Vec::with_capacity(BONES.len());
    for (_, parent, t) in BONES {
        let t = DVec3::from_array(t);
        w.push(parent.map_or(t, |p| w[p] + t));
    }
    w
}

/// The skeleton, its skin weights and the jog clip.
pub fn rig() -> Rig {
    let (mesh, bone_of) = body();
    let world = rest_world();
    let nodes = BONES
        .iter()
        .map(|&(name, parent, t)| RigNode::translated(name, parent, t.into()))
        .collect();
    let joints = (0..BONES.len())
        .map(|b| Joint {
            node: b,
            inverse_bind: DMat4::from_translation(-world[b]),
            bone: true,
        })
        .collect();
    let vertices = mesh
        .positions
        .iter()
        .zip(&bone_of)
        .map(|(p, &b)| VertexSkin {
            local: DVec3::from_array(*p),
            influences: [(b as u32, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)],
        })
        .collect();
    Rig {
        nodes,
        joints,
        vertices,
        clips: vec![jog()],
    }
}

/// Seconds a stride of the jog takes (two footfalls, so the hips bounce twice).
pub const JOG_PERIOD: f64 = 0.72;

/// The jog: the hips bounce 4 cm twice a stride, the thighs swing 30 degrees, the knees
/// bend, the arms swing against the legs; 30 keys a stride, linear, one stride looping.
fn jog() -> Clip {
    const KEYS: usize = 30;
    let times: Vec<f64> = (0..=KEYS)
        .map(|k| JOG_PERIOD * k as f64 / KEYS as f64)
        .collect();
    let phase = |t: f64| 2.0 * PI * t / JOG_PERIOD;
    let mut tracks = Vec::new();
    let mut rotation = |node: usize, f: &dyn Fn(f64) -> DQuat| {
        tracks.push(Track {
            node,
            property: Property::Rotation,
            interpolation: Interpolation::Linear,
            times: times.clone(),
            values: times.iter().flat_map(|&t| f(phase(t)).to_array()).collect(),
        });
    };
    // thighs: negative about x swings the knee forward
    rotation(8, &|p| DQuat::from_rotation_x(-0.5 * p.sin()));
    rotation(10, &|p| DQuat::from_rotation_x(0.5 * p.sin()));
    // knees bend most as the leg swings through
    rotation(9, &|p| {
        DQuat::from_rotation_x(0.35 + 0.35 * (p - 0.6).cos().max(0.0))
    });
    rotation(11, &|p| {
        DQuat::from_rotation_x(0.35 + 0.35 * (p + PI - 0.6).cos().max(0.0))
    });
    // arms swing forward and back against the legs
    rotation(4, &|p| DQuat::from_rotation_y(0.3 * p.sin()));
    rotation(6, &|p| DQuat::from_rotation_y(0.3 * p.sin()));
    // the chest counter-rotates a little
    rotation(2, &|p| DQuat::from_rotation_y(0.08 * p.sin()));
    let bounce: Vec<f64> = times
        .iter()
        .flat_map(|&t| {
            let p = phase(t);
            // lowest at each footfall, a quick rise: |sin| gives the hard landing
            [0.0, 0.95 + 0.04 * ((p).sin().abs() - 0.64), 0.0]
        })
        .collect();
    tracks.push(Track {
        node: 0,
        property: Property::Translation,
        interpolation: Interpolation::Linear,
        times: times.clone(),
        values: bounce,
    });
    Clip {
        name: "jog".into(),
        tracks,
    }
}

/// The default stiffness paint: every part's tile of a `size` x `size` map filled with its
/// tissue (soft belly and seat, medium chest, hips and thighs, firm head and limbs), the
/// rest of the map at 0.5.
pub fn default_paint(size: u32) -> MapImage {
    let mut map = MapImage::filled(size, size, 0.5);
    for (i, (_, _, _, tissue)) in parts().into_iter().enumerate() {
        let ([u0, v0], w) = tile(i);
        let s = size as f64;
        // the tile with a texel of margin, so the bilinear footprint of every vertex is inside
        let (x0, y0) = (
            ((u0 - 0.005) * s).floor() as u32,
            ((v0 - 0.005) * s).floor() as u32,
        );
        let (x1, y1) = (
            (((u0 + w + 0.005) * s).ceil() as u32).min(size),
            (((v0 + w + 0.005) * s).ceil() as u32).min(size),
        );
        for y in y0..y1 {
            for x in x0..x1 {
                map.texels[(y * size + x) as usize] = tissue.t();
            }
        }
    }
    map
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_is_bound_and_the_rest_pose_is_the_mesh() {
        let rig = rig();
        let mesh = mesh();
        assert_eq!(rig.vertices.len(), mesh.positions.len());
        assert!(rig.has_skeleton());
        let rest = rig.skin(&rig.pose(None, 0.0));
        for (a, b) in rest.iter().zip(&mesh.positions) {
            assert!((*a - DVec3::from_array(*b)).length() < 1e-12);
        }
    }

    #[test]
    fn the_jog_loops_and_bounces() {
        let rig = rig();
        let clip = &rig.clips[0];
        assert!((clip.duration() - JOG_PERIOD).abs() < 1e-12);
        let hips = |t: f64| rig.world_matrices(Some(clip), t)[0].w_axis.y;
        // two bounces a stride: highest at a quarter and three quarters, lowest at footfall
        assert!((hips(0.0) - hips(JOG_PERIOD)).abs() < 1e-9);
        assert!(hips(JOG_PERIOD / 4.0) - hips(0.0) > 0.035);
        assert!(hips(3.0 * JOG_PERIOD / 4.0) - hips(JOG_PERIOD / 2.0) > 0.035);
        // the left knee moves forward (+z) in the first half stride, back in the second
        let knee = |t: f64| rig.world_matrices(Some(clip), t)[9].w_axis.z;
        assert!(knee(JOG_PERIOD / 4.0) > 0.15);
        assert!(knee(3.0 * JOG_PERIOD / 4.0) < -0.15);
    }

    #[test]
    fn the_belly_is_painted_soft_and_the_limbs_firm() {
        let map = default_paint(512);
        let mesh = mesh();
        let tc = mesh.texcoords.as_ref().unwrap();
        let at = |p: [f64; 3]| {
            let v = mesh
                .positions
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    let d = |q: &[f64; 3]| (0..3).map(|k| (q[k] - p[k]).powi(2)).sum::<f64>();
                    d(a.1).total_cmp(&d(b.1))
                })
                .unwrap()
                .0;
            let [u, w] = tc[v];
            map.texels[((w * 512.0) as u32 * 512 + (u * 512.0) as u32) as usize]
        };
        assert_eq!(at([0.0, 1.08, 0.22]), Tissue::Soft.t()); // front of the belly
        assert_eq!(at([0.085, 0.90, -0.18]), Tissue::Soft.t()); // the seat
        assert_eq!(at([0.73, 1.42, 0.0]), Tissue::Firm.t()); // a hand
        assert_eq!(at([0.13, 0.10, 0.07]), Tissue::Firm.t()); // a shin
    }

    #[test]
    fn the_attach_map_from_the_skeleton_holds_the_leaf_parts_and_frees_the_belly() {
        let mesh = mesh();
        let map = marrow_sim::attach_map_from_skeleton(&rig(), &mesh, 512, 512).unwrap();
        let tc = mesh.texcoords.as_ref().unwrap();
        let size = (0..3)
            .map(|k| {
                let (lo, hi) = mesh
                    .positions
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p[k]), h.max(p[k])));
                hi - lo
            })
            .fold(0.0, f64::max);
        assert!((size - 1.77).abs() < 0.03, "the character is {size} tall");
        // the map at the centroid of the triangle whose centroid is nearest p
        let at = |p: [f64; 3]| {
            let mid = |t: &[u32; 3], f: &dyn Fn(usize) -> Vec<f64>| -> Vec<f64> {
                let c = t.map(|v| f(v as usize));
                (0..c[0].len())
                    .map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0)
                    .collect()
            };
            let pos = |v: usize| mesh.positions[v].to_vec();
            let t = mesh
                .triangles
                .iter()
                .min_by(|a, b| {
                    let d = |t: &[u32; 3]| {
                        let c = mid(t, &pos);
                        (0..3).map(|k| (c[k] - p[k]).powi(2)).sum::<f64>()
                    };
                    d(a).total_cmp(&d(b))
                })
                .unwrap();
            let uv = mid(t, &|v| tc[v].to_vec());
            let got = map.sample([uv[0], uv[1]]);
            // what it should be: the value at the centroid's distance from the bones
            let c = DVec3::from_slice(&mid(t, &pos));
            let d = rig()
                .bone_segments()
                .iter()
                .map(|&(a, b)| marrow_sim::rig::segment_distance(c, a, b))
                .fold(f64::INFINITY, f64::min);
            let want = marrow_sim::attach_at(d, size);
            (got, want)
        };
        let by_distance = |p: [f64; 3]| {
            let (got, want) = at(p);
            assert!((got - want).abs() < 0.03, "at {p:?}: {got} against {want}");
            got
        };
        // the thigh's skin is 10 cm from its bone, the character 1.75 m tall (attached from
        // 5.3 cm, free from 10.5 cm); the belly's front and the seat are 0.2 m from the
        // spine: free
        let thigh = by_distance([0.13, 0.69, 0.1]);
        assert!(thigh > 0.0 && thigh < 0.3, "thigh {thigh}");
        assert_eq!(by_distance([0.0, 1.08, 0.22]), 0.0, "front of the belly");
        assert_eq!(by_distance([0.085, 0.90, -0.18]), 0.0, "the seat");
        // the forearm, the shin and the head are leaf bones (their end bones bind no skin):
        // held whole, 5 to 7 cm from the bone as at it
        for p in [[0.59, 1.42, 0.05], [0.13, 0.27, 0.07], [0.0, 1.64, 0.12]] {
            let (got, want) = at(p);
            assert_eq!(got, 1.0, "at {p:?} (by distance {want})");
        }
    }
}

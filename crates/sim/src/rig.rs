//! Skeletons and their clips, independent of any file format: nodes with rest transforms,
//! joints (a node and its inverse bind matrix), per-vertex skin influences and animation
//! clips sampled at any time (glTF 2.0's model: translation, rotation and scale tracks with
//! STEP, LINEAR or CUBICSPLINE interpolation).

use glam::{DMat4, DQuat, DVec3};

/// A node's local transform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Local {
    /// Translation, rotation, scale (animatable).
    Trs {
        /// Translation.
        t: DVec3,
        /// Rotation.
        r: DQuat,
        /// Scale.
        s: DVec3,
    },
    /// A fixed matrix (glTF forbids animating such nodes).
    Matrix(DMat4),
}

impl Local {
    fn matrix(&self) -> DMat4 {
        match *self {
            Local::Trs { t, r, s } => DMat4::from_scale_rotation_translation(s, r, t),
            Local::Matrix(m) => m,
        }
    }
}

/// A node of the scene's hierarchy.
#[derive(Debug, Clone)]
pub struct RigNode {
    /// Its name (may be empty).
    pub name: String,
    /// Its parent.
    pub parent: Option<usize>,
    /// Its rest transform relative to the parent.
    pub rest: Local,
}

impl RigNode {
    /// A node at rest at the translation `t` from its parent, unrotated and unscaled.
    pub fn translated(name: &str, parent: Option<usize>, t: DVec3) -> RigNode {
        RigNode {
            name: name.into(),
            parent,
            rest: Local::Trs {
                t,
                r: DQuat::IDENTITY,
                s: DVec3::ONE,
            },
        }
    }
}

/// What a vertex or lattice node is bound to: a node and the matrix from the mesh's space to
/// the node's (glTF's inverse bind matrix; the identity for an unskinned mesh node, whose
/// vertices follow their node rigidly).
#[derive(Debug, Clone)]
pub struct Joint {
    /// The node.
    pub node: usize,
    /// Inverse bind matrix.
    pub inverse_bind: DMat4,
    /// Whether it is a joint of a glTF skin (a bone), not an unskinned mesh's own node.
    pub bone: bool,
}

/// One vertex: its position in the space its joints bind (before skinning) and up to four
/// joints with weights summing to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexSkin {
    /// Position before skinning.
    pub local: DVec3,
    /// (joint, weight); unused entries have weight 0.
    pub influences: [(u32, f64); 4],
}

/// Which property a track animates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Property {
    /// Translation (3 values a key).
    Translation,
    /// Rotation (quaternion x, y, z, w).
    Rotation,
    /// Scale (3 values a key).
    Scale,
}

/// How a track interpolates between keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Hold the previous key.
    Step,
    /// Linear (spherical for rotations).
    Linear,
    /// Cubic Hermite; each key holds in-tangent, value, out-tangent.
    CubicSpline,
}

/// One animated property of one node.
#[derive(Debug, Clone)]
pub struct Track {
    /// The node.
    pub node: usize,
    /// What it animates.
    pub property: Property,
    /// Interpolation.
    pub interpolation: Interpolation,
    /// Key times in seconds, increasing.
    pub times: Vec<f64>,
    /// Key values, 3 or 4 per key (three times that for cubic splines).
    pub values: Vec<f64>,
}

/// A named animation clip.
#[derive(Debug, Clone)]
pub struct Clip {
    /// Its name (may be empty).
    pub name: String,
    /// Its tracks.
    pub tracks: Vec<Track>,
}

impl Clip {
    /// First and last key time over all tracks.
    pub fn span(&self) -> (f64, f64) {
        let lo = self
            .tracks
            .iter()
            .filter_map(|t| t.times.first().copied())
            .fold(f64::INFINITY, f64::min);
        let hi = self
            .tracks
            .iter()
            .filter_map(|t| t.times.last().copied())
            .fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi.is_finite() {
            (lo.min(hi), hi)
        } else {
            (0.0, 0.0)
        }
    }

    /// The clip's length in seconds.
    pub fn duration(&self) -> f64 {
        let (lo, hi) = self.span();
        hi - lo
    }
}

impl Track {
    fn width(&self) -> usize {
        match self.property {
            Property::Rotation => 4,
            _ => 3,
        }
    }

    /// The value at time `t` (clamped to the first and last keys).
    pub fn sample(&self, t: f64) -> [f64; 4] {
        let w = self.width();
        let n = self.times.len();
        let stride = if self.interpolation == Interpolation::CubicSpline {
            3 * w
        } else {
            w
        };
        let value_at = |k: usize| -> [f64; 4] {
            let off = k * stride
                + if self.interpolation == Interpolation::CubicSpline {
                    w
                } else {
                    0
                };
            let mut v = [0.0; 4];
            v[..w].copy_from_slice(&self.values[off..off + w]);
            v
        };
        if n == 0 || self.values.len() < n * stride {
            return [0.0, 0.0, 0.0, 1.0];
        }
        if t <= self.times[0] || n == 1 {
            return value_at(0);
        }
        if t >= self.times[n - 1] {
            return value_at(n - 1);
        }
        // the key interval holding t
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let u = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
        let out = match self.interpolation {
            Interpolation::Step => value_at(k),
            Interpolation::Linear => {
                let (a, b) = (value_at(k), value_at(k + 1));
                if self.property == Property::Rotation {
                    let qa = DQuat::from_array(a).normalize();
                    let mut qb = DQuat::from_array(b).normalize();
                    if qa.dot(qb) < 0.0 {
                        qb = -qb;
                    }
                    qa.slerp(qb, u).to_array()
                } else {
                    std::array::from_fn(|i| a[i] + u * (b[i] - a[i]))
                }
            }
            Interpolation::CubicSpline => {
                let base0 = k * stride;
                let base1 = (k + 1) * stride;
                let (u2, u3) = (u * u, u * u * u);
                let mut v = [0.0; 4];
                for i in 0..w {
                    let p0 = self.values[base0 + w + i];
                    let m0 = self.values[base0 + 2 * w + i] * dt; // out-tangent of key k
                    let p1 = self.values[base1 + w + i];
                    let m1 = self.values[base1 + i] * dt; // in-tangent of key k + 1
                    v[i] = (2.0 * u3 - 3.0 * u2 + 1.0) * p0
                        + (u3 - 2.0 * u2 + u) * m0
                        + (-2.0 * u3 + 3.0 * u2) * p1
                        + (u3 - u2) * m1;
                }
                v
            }
        };
        if self.property == Property::Rotation {
            DQuat::from_array(out).normalize().to_array()
        } else {
            out
        }
    }
}

/// A skeleton, what the skin's vertices are bound to, and the clips that move it.
#[derive(Debug, Clone, Default)]
pub struct Rig {
    /// Every node of the scene.
    pub nodes: Vec<RigNode>,
    /// Joints of skins, and the nodes of unskinned meshes.
    pub joints: Vec<Joint>,
    /// One entry per mesh vertex, in the imported mesh's vertex order.
    pub vertices: Vec<VertexSkin>,
    /// Animation clips.
    pub clips: Vec<Clip>,
}

/// A pose: every joint's skinning matrix (node world transform times inverse bind).
#[derive(Debug, Clone)]
pub struct Pose {
    /// Per joint.
    pub joints: Vec<DMat4>,
}

impl Rig {
    /// Whether any vertex is bound to a bone of a glTF skin.
    pub fn has_skeleton(&self) -> bool {
        self.joints.iter().any(|j| j.bone)
    }

    /// Whether anything moves: a skeleton, or clips that animate mesh nodes.
    pub fn is_animated(&self) -> bool {
        !self.clips.is_empty()
    }

    /// World matrices of every node, the clip (if any) sampled at `time` seconds of the clip
    /// (looping over its span).
    pub fn world_matrices(&self, clip: Option<&Clip>, time: f64) -> Vec<DMat4> {
        let mut locals: Vec<Local> = self.nodes.iter().map(|n| n.rest).collect();
        if let Some(clip) = clip {
            let (lo, hi) = clip.span();
            let t = if hi > lo {
                lo + (time.max(0.0) % (hi - lo))
            } else {
                lo
            };
            for track in &clip.tracks {
                let Some(Local::Trs { t: tr, r, s }) = locals.get_mut(track.node) else {
                    continue;
                };
                let v = track.sample(t);
                match track.property {
                    Property::Translation => *tr = DVec3::new(v[0], v[1], v[2]),
                    Property::Rotation => *r = DQuat::from_array(v),
                    Property::Scale => *s = DVec3::new(v[0], v[1], v[2]),
                }
            }
        }
        let mut world: Vec<Option<DMat4>> = vec![None; self.nodes.len()];
        fn resolve(
            i: usize,
            nodes: &[RigNode],
            locals: &[Local],
            world: &mut [Option<DMat4>],
            depth: usize,
        ) -> DMat4 {
            if let Some(m) = world[i] {
                return m;
            }
            let l = locals[i].matrix();
            let m = match nodes[i].parent {
                Some(p) if depth < 1000 && p < nodes.len() => {
                    resolve(p, nodes, locals, world, depth + 1) * l
                }
                _ => l,
            };
            world[i] = Some(m);
            m
        }
        (0..self.nodes.len())
            .map(|i| resolve(i, &self.nodes, &locals, &mut world, 0))
            .collect()
    }

    /// The pose at `time` of `clip` (the rest pose without one).
    pub fn pose(&self, clip: Option<&Clip>, time: f64) -> Pose {
        let world = self.world_matrices(clip, time);
        Pose {
            joints: self
                .joints
                .iter()
                .map(|j| world.get(j.node).copied().unwrap_or(DMat4::IDENTITY) * j.inverse_bind)
                .collect(),
        }
    }

    /// The skin's vertices in a pose, by linear-blend skinning.
    pub fn skin(&self, pose: &Pose) -> Vec<DVec3> {
        (0..self.vertices.len())
            .map(|v| self.skin_vertex(pose, v))
            .collect()
    }

    /// Vertex `v` in a pose, by linear-blend skinning.
    pub fn skin_vertex(&self, pose: &Pose, v: usize) -> DVec3 {
        let v = &self.vertices[v];
        let mut p = DVec3::ZERO;
        for &(j, w) in &v.influences {
            if w != 0.0 {
                p += w * pose.joints[j as usize].transform_point3(v.local);
            }
        }
        p
    }

    /// Bone segments in the rest pose, world space: from each bone's joint to each child
    /// bone's joint, and for a leaf bone (a head, a hand, a foot without a child joint) its
    /// reach ([`Rig::leaf_reach`]): what the joint drives is bone as far as its skin goes.
    pub fn bone_segments(&self) -> Vec<(DVec3, DVec3)> {
        let world = self.world_matrices(None, 0.0);
        let mut is_bone = vec![false; self.nodes.len()];
        for j in &self.joints {
            if j.bone && j.node < is_bone.len() {
                is_bone[j.node] = true;
            }
        }
        let at = |i: usize| world[i].transform_point3(DVec3::ZERO);
        // leaf nodes: of a leaf joint (no child bone that drives skin, so also a bone without
        // a child bone at all)
        let mut leaf_node = vec![false; self.nodes.len()];
        for (j, l) in self.leaf_joints().into_iter().enumerate() {
            if l && self.joints[j].node < leaf_node.len() {
                leaf_node[self.joints[j].node] = true;
            }
        }
        let mut out = Vec::new();
        let mut leaves = Vec::new();
        for i in 0..self.nodes.len() {
            if !is_bone[i] {
                continue;
            }
            let children: Vec<usize> = (0..self.nodes.len())
                .filter(|&c| is_bone[c] && self.nodes[c].parent == Some(i))
                .collect();
            if leaf_node[i] {
                leaves.push(i);
            }
            for c in children {
                out.push((at(i), at(c)));
            }
        }
        if !leaves.is_empty() {
            let skin = self.skin(&self.pose(None, 0.0));
            for i in leaves {
                out.push(self.leaf_reach(i, &world, &skin));
            }
        }
        out
    }

    /// Which joints are leaf bones: bones of a glTF skin whose node has no child bone that
    /// drives skin (a head, a hand, a foot at the end of its chain; an end bone that binds
    /// no vertex, as exporters add to give the last bone a length, does not count).
    pub fn leaf_joints(&self) -> Vec<bool> {
        let mut drives = vec![false; self.nodes.len()];
        for v in &self.vertices {
            for &(j, w) in &v.influences {
                if let Some(jt) = self.joints.get(j as usize).filter(|jt| jt.bone && w > 0.0) {
                    if let Some(d) = drives.get_mut(jt.node) {
                        *d = true;
                    }
                }
            }
        }
        let mut has_child = vec![false; self.nodes.len()];
        for (c, n) in self.nodes.iter().enumerate() {
            if let Some(p) = n.parent.filter(|&p| p < has_child.len() && drives[c]) {
                has_child[p] = true;
            }
        }
        self.joints
            .iter()
            .map(|j| j.bone && j.node < has_child.len() && !has_child[j.node])
            .collect()
    }

    /// The segment a leaf bone (node `i`) holds: from its joint towards the mean of the
    /// rest-pose skin vertices it drives most (the vertices whose largest weight is its),
    /// as far as the farthest of them reaches along that direction. A head's runs from the
    /// neck to the crown, a hand's from the wrist to the fingertips, a foot's from the
    /// ankle to the toes, whatever the character's size, units or pose. Where its vertices
    /// lie all around the joint, along the direction from its parent's joint to its own;
    /// its joint alone (a point) where it drives no vertex (an end bone that only gives its
    /// parent a length) or neither direction exists.
    fn leaf_reach(&self, i: usize, world: &[DMat4], skin: &[DVec3]) -> (DVec3, DVec3) {
        let joint = world[i].transform_point3(DVec3::ZERO);
        let driven: Vec<DVec3> = self
            .vertices
            .iter()
            .zip(skin)
            .filter(|(v, _)| {
                let top = v
                    .influences
                    .iter()
                    .filter(|e| e.1 > 0.0)
                    .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
                top.is_some_and(|&(j, _)| {
                    self.joints
                        .get(j as usize)
                        .is_some_and(|jt| jt.bone && jt.node == i)
                })
            })
            .map(|(_, p)| *p)
            .collect();
        if driven.is_empty() {
            return (joint, joint);
        }
        let mean = driven.iter().copied().sum::<DVec3>() / driven.len() as f64;
        let spread = driven
            .iter()
            .map(|p| (*p - joint).length())
            .fold(0.0, f64::max);
        let to_mean = mean - joint;
        // vertices all around the joint (the mean within a tenth of their spread of it)
        // show no direction: the bone runs on along its parent's, if it has one
        let along_parent = self.nodes[i]
            .parent
            .map(|p| joint - world[p].transform_point3(DVec3::ZERO))
            .filter(|d| d.length() > 1e-9 * spread.max(1e-300));
        let dir = if to_mean.length() > 0.1 * spread && to_mean.is_finite() {
            to_mean.normalize()
        } else if let Some(d) = along_parent {
            d.normalize()
        } else {
            return (joint, joint);
        };
        let reach = driven
            .iter()
            .map(|p| (*p - joint).dot(dir))
            .fold(0.0, f64::max);
        (joint, joint + dir * reach)
    }
}

/// Distance from `p` to the segment `a`-`b`.
pub fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + t * ab - p).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(property: Property, interpolation: Interpolation, values: Vec<f64>) -> Track {
        Track {
            node: 0,
            property,
            interpolation,
            times: vec![1.0, 3.0],
            values,
        }
    }

    #[test]
    fn tracks_interpolate_as_gltf_says() {
        let lin = track(
            Property::Translation,
            Interpolation::Linear,
            vec![0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
        );
        assert_eq!(lin.sample(2.0)[..3], [1.0, 2.0, 3.0]);
        assert_eq!(lin.sample(0.0)[..3], [0.0, 0.0, 0.0]);
        assert_eq!(lin.sample(9.0)[..3], [2.0, 4.0, 6.0]);
        let step = track(
            Property::Scale,
            Interpolation::Step,
            vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0],
        );
        assert_eq!(step.sample(2.9)[..3], [1.0; 3]);
        assert_eq!(step.sample(3.0)[..3], [2.0; 3]);
        // a cubic with zero tangents: smoothstep between the values
        let cubic = track(
            Property::Translation,
            Interpolation::CubicSpline,
            vec![0.0; 3]
                .into_iter()
                .chain([0.0, 0.0, 0.0])
                .chain([0.0; 3])
                .chain([0.0; 3])
                .chain([4.0, 0.0, 0.0])
                .chain([0.0; 3])
                .collect(),
        );
        assert!((cubic.sample(1.5)[0] - 4.0 * (3.0 * 0.0625 - 2.0 * 0.015625)).abs() < 1e-12);
        // a cubic with tangents equal to the slope is a straight line
        let line = track(
            Property::Translation,
            Interpolation::CubicSpline,
            vec![
                2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 4.0, 0.0, 0.0, 2.0,
                0.0, 0.0,
            ],
        );
        assert!((line.sample(2.5)[0] - 3.0).abs() < 1e-12);
        let q0 = DQuat::IDENTITY;
        let q1 = DQuat::from_rotation_y(1.0);
        let rot = track(
            Property::Rotation,
            Interpolation::Linear,
            q0.to_array().into_iter().chain(q1.to_array()).collect(),
        );
        let q = DQuat::from_array(rot.sample(2.0));
        assert!(q.dot(DQuat::from_rotation_y(0.5)).abs() > 1.0 - 1e-12);
    }

    #[test]
    fn a_two_bone_rig_skins_and_loops() {
        // root at the origin, child one unit up, rotating about z by a quarter turn in 1 s
        let rig = Rig {
            nodes: vec![
                RigNode::translated("root", None, DVec3::ZERO),
                RigNode::translated("tip", Some(0), DVec3::Y),
            ],
            joints: vec![
                Joint {
                    node: 0,
                    inverse_bind: DMat4::IDENTITY,
                    bone: true,
                },
                Joint {
                    node: 1,
                    inverse_bind: DMat4::from_translation(-DVec3::Y),
                    bone: true,
                },
            ],
            vertices: vec![VertexSkin {
                local: DVec3::new(0.0, 2.0, 0.0),
                influences: [(1, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)],
            }],
            clips: vec![Clip {
                name: "bend".into(),
                tracks: vec![Track {
                    node: 1,
                    property: Property::Rotation,
                    interpolation: Interpolation::Linear,
                    times: vec![0.0, 1.0],
                    values: DQuat::IDENTITY
                        .to_array()
                        .into_iter()
                        .chain(DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2).to_array())
                        .collect(),
                }],
            }],
        };
        assert_eq!(rig.skin(&rig.pose(None, 0.0))[0], DVec3::new(0.0, 2.0, 0.0));
        let p = rig.skin(&rig.pose(Some(&rig.clips[0]), 0.999999999))[0];
        assert!((p - DVec3::new(-1.0, 1.0, 0.0)).length() < 1e-6, "{p}");
        // 1.5 s loops to 0.5 s: an eighth of a turn
        let p = rig.skin(&rig.pose(Some(&rig.clips[0]), 1.5))[0];
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((p - DVec3::new(-s, 1.0 + s, 0.0)).length() < 1e-9, "{p}");
        assert_eq!(rig.bone_segments().len(), 2);
    }

    #[test]
    fn a_leaf_bone_reaches_to_the_end_of_the_skin_it_drives() {
        // root at the origin, neck one unit up (its vertices from 1 to 1.8 above), and an end
        // bone at 1.5 that binds nothing
        let at = |y: f64| VertexSkin {
            local: DVec3::new(0.1, y, 0.0),
            influences: [
                (if y > 1.0 { 1 } else { 0 }, 1.0),
                (0, 0.0),
                (0, 0.0),
                (0, 0.0),
            ],
        };
        let joint = |node: usize, y: f64| Joint {
            node,
            inverse_bind: DMat4::from_translation(DVec3::new(0.0, -y, 0.0)),
            bone: true,
        };
        let mut rig = Rig {
            nodes: vec![
                RigNode::translated("root", None, DVec3::ZERO),
                RigNode::translated("head", Some(0), DVec3::Y),
                RigNode::translated("head_end", Some(1), 0.5 * DVec3::Y),
            ],
            joints: vec![joint(0, 0.0), joint(1, 1.0), joint(2, 1.5)],
            vertices: [0.2, 0.6, 1.2, 1.5, 1.8].map(at).to_vec(),
            clips: Vec::new(),
        };
        // the end bone drives no skin: the head is a leaf (the end too, holding nothing)
        assert_eq!(rig.leaf_joints(), vec![false, true, true]);
        let segs = rig.bone_segments();
        let reach = segs
            .iter()
            .find(|(a, b)| (*a - DVec3::Y).length() < 1e-12 && b.x > 0.0)
            .expect("the head's reach");
        // towards the mean of its vertices (0.1, 1.5), as far as the farthest (1.8) goes
        let dir = DVec3::new(0.1, 0.5, 0.0).normalize();
        let far = DVec3::new(0.1, 0.8, 0.0).dot(dir);
        assert!(
            (reach.1 - (DVec3::Y + dir * far)).length() < 1e-12,
            "{reach:?}"
        );
        // an end bone that binds a vertex is the leaf, and the head is not
        rig.vertices[4].influences[0].0 = 2;
        assert_eq!(rig.leaf_joints(), vec![false, false, true]);
    }
}

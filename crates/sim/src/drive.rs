//! What moves the body: a skeleton's clip (the nodes' kinematic targets skinned with the
//! weights of their closest skin points) or pins with an optional shake.

use glam::{DMat4, DVec3};
use rayon::prelude::*;

use crate::body::Body;
use crate::rig::Rig;
use crate::settings::Shake;

/// The motion the body follows where it is attached.
pub enum Drive {
    /// A rig and one of its clips (None: the rest pose).
    Rig {
        /// The rig.
        rig: Box<Rig>,
        /// Index of the clip played.
        clip: Option<usize>,
        /// Inverses of the joints' rest-pose skinning matrices.
        rest_inverse: Vec<DMat4>,
    },
    /// Held by pins, shaken or still.
    Pins {
        /// The shake.
        shake: Option<Shake>,
        /// The skin at rest, mesh units.
        rest_skin: Vec<DVec3>,
    },
}

impl Drive {
    /// Driven by `clip` of `rig`.
    pub fn rig(rig: Rig, clip: Option<usize>) -> Drive {
        let rest = rig.pose(None, 0.0);
        let rest_inverse = rest
            .joints
            .iter()
            .map(|m| {
                if m.determinant().abs() > 1e-300 {
                    m.inverse()
                } else {
                    DMat4::IDENTITY
                }
            })
            .collect();
        Drive::Rig {
            rig: Box::new(rig),
            clip,
            rest_inverse,
        }
    }

    /// Held by pins; `rest_skin` in mesh units.
    pub fn pins(shake: Option<Shake>, rest_skin: Vec<DVec3>) -> Drive {
        Drive::Pins { shake, rest_skin }
    }

    /// Every node's kinematic target at time `t`, metres.
    pub fn node_targets(&self, body: &Body, t: f64) -> Vec<DVec3> {
        let mpu = body.meters_per_unit;
        match self {
            Drive::Rig {
                rig,
                clip,
                rest_inverse,
            } => {
                let pose = rig.pose(clip.and_then(|c| rig.clips.get(c)), t);
                let relative: Vec<DMat4> = pose
                    .joints
                    .iter()
                    .zip(rest_inverse)
                    .map(|(p, r)| *p * *r)
                    .collect();
                body.rest
                    .par_iter()
                    .zip(body.node_influences.par_iter())
                    .map(|(x, inf)| {
                        let xu = *x / mpu;
                        let mut p = DVec3::ZERO;
                        let mut sum = 0.0;
                        for &(j, w) in inf {
                            if w != 0.0 {
                                p += w * relative[j as usize].transform_point3(xu);
                                sum += w;
                            }
                        }
                        if sum > 0.0 {
                            p * mpu
                        } else {
                            *x
                        }
                    })
                    .collect()
            }
            Drive::Pins { shake, .. } => {
                let d = shake.map_or(DVec3::ZERO, |s| s.offset(t)) * mpu;
                body.rest.iter().map(|x| *x + d).collect()
            }
        }
    }

    /// Skin vertex `v`'s kinematic position at `t`, mesh units (one vertex of
    /// [`Drive::skin_targets`], without skinning the others).
    pub fn skin_target(&self, v: usize, t: f64) -> DVec3 {
        match self {
            Drive::Rig { rig, clip, .. } => {
                let pose = rig.pose(clip.and_then(|c| rig.clips.get(c)), t);
                rig.skin_vertex(&pose, v)
            }
            Drive::Pins {
                shake, rest_skin, ..
            } => rest_skin[v] + shake.map_or(DVec3::ZERO, |s| s.offset(t)),
        }
    }

    /// The skin's kinematic (skinning-only or pinned-only) positions at `t`, mesh units.
    pub fn skin_targets(&self, t: f64) -> Vec<DVec3> {
        match self {
            Drive::Rig { rig, clip, .. } => {
                rig.skin(&rig.pose(clip.and_then(|c| rig.clips.get(c)), t))
            }
            Drive::Pins {
                shake, rest_skin, ..
            } => {
                let d = shake.map_or(DVec3::ZERO, |s| s.offset(t));
                rest_skin.iter().map(|x| *x + d).collect()
            }
        }
    }

    /// What the skin's kinematic pose is made of, for a renderer that skins on the GPU:
    /// each vertex's position before skinning, mesh units, and its (palette entry, weight)
    /// influences into [`Drive::skin_palette`]. With pins, the palette is one translation.
    pub fn skin_influences(&self) -> Vec<(DVec3, [(u32, f64); 4])> {
        match self {
            Drive::Rig { rig, .. } => rig
                .vertices
                .iter()
                .map(|v| (v.local, v.influences))
                .collect(),
            Drive::Pins { rest_skin, .. } => rest_skin
                .iter()
                .map(|p| (*p, [(0, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)]))
                .collect(),
        }
    }

    /// The matrices [`Drive::skin_influences`] blend at `t`: the joints' skinning matrices
    /// (rig), or the shake's translation (pins). Never empty.
    pub fn skin_palette(&self, t: f64) -> Vec<DMat4> {
        match self {
            Drive::Rig { rig, clip, .. } => {
                let joints = rig.pose(clip.and_then(|c| rig.clips.get(c)), t).joints;
                if joints.is_empty() {
                    vec![DMat4::IDENTITY]
                } else {
                    joints
                }
            }
            Drive::Pins { shake, .. } => vec![DMat4::from_translation(
                shake.map_or(DVec3::ZERO, |s| s.offset(t)),
            )],
        }
    }

    /// Length of the clip played, seconds (None without one).
    pub fn clip_duration(&self) -> Option<f64> {
        match self {
            Drive::Rig {
                rig, clip: Some(c), ..
            } => rig.clips.get(*c).map(|c| c.duration()),
            _ => None,
        }
    }
}

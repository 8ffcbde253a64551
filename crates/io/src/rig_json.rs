//! A rig and the simulation's settings as JSON, for projects (`rig.json` and the
//! `simulation` object of `project.json`; docs/project-format.md). Numbers are written as
//! JSON numbers (shortest round-trip form), so a rig reads back bit for bit.

use glam::{DMat4, DQuat, DVec3};
use marrow_sim::rig::{
    Clip, Interpolation, Joint, Local, Property, Rig, RigNode, Track, VertexSkin,
};
use marrow_sim::{Density, Pin, Shake, SimSettings};
use serde_json::{json, Value};

/// The rig as JSON.
pub fn rig_to_json(r: &Rig) -> Value {
    let nodes: Vec<Value> = r
        .nodes
        .iter()
        .map(|n| {
            let rest = match n.rest {
                Local::Trs { t, r, s } => json!({
                    "t": t.to_array(), "r": r.to_array(), "s": s.to_array()
                }),
                Local::Matrix(m) => json!({ "matrix": m.to_cols_array() }),
            };
            json!({ "name": n.name, "parent": n.parent, "rest": rest })
        })
        .collect();
    let joints: Vec<Value> = r
        .joints
        .iter()
        .map(|j| json!({ "node": j.node, "inverse_bind": j.inverse_bind.to_cols_array(), "bone": j.bone }))
        .collect();
    // vertices flat: 3 numbers of position then 4 (joint, weight) pairs each
    let vertices: Vec<f64> = r
        .vertices
        .iter()
        .flat_map(|v| {
            let mut a = v.local.to_array().to_vec();
            for (j, w) in v.influences {
                a.push(j as f64);
                a.push(w);
            }
            a
        })
        .collect();
    let clips: Vec<Value> = r
        .clips
        .iter()
        .map(|c| {
            let tracks: Vec<Value> = c
                .tracks
                .iter()
                .map(|t| {
                    json!({
                        "node": t.node,
                        "property": match t.property {
                            Property::Translation => "translation",
                            Property::Rotation => "rotation",
                            Property::Scale => "scale",
                        },
                        "interpolation": match t.interpolation {
                            Interpolation::Step => "step",
                            Interpolation::Linear => "linear",
                            Interpolation::CubicSpline => "cubicspline",
                        },
                        "times": t.times, "values": t.values,
                    })
                })
                .collect();
            json!({ "name": c.name, "tracks": tracks })
        })
        .collect();
    json!({ "nodes": nodes, "joints": joints, "vertices": vertices, "clips": clips })
}

fn f64s<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array()?;
    if a.len() != N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64()?;
    }
    Some(out)
}

fn list(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(|x| x.as_f64()).collect()
}

/// The rig read back (None where the JSON is not a rig this writer wrote, or names nodes
/// or joints that do not exist).
pub fn rig_from_json(j: &Value) -> Option<Rig> {
    let mut nodes = Vec::new();
    for n in j["nodes"].as_array()? {
        let rest = &n["rest"];
        let rest = if rest.get("matrix").is_some() {
            Local::Matrix(DMat4::from_cols_array(&f64s::<16>(&rest["matrix"])?))
        } else {
            Local::Trs {
                t: DVec3::from_array(f64s::<3>(&rest["t"])?),
                r: DQuat::from_array(f64s::<4>(&rest["r"])?),
                s: DVec3::from_array(f64s::<3>(&rest["s"])?),
            }
        };
        nodes.push(RigNode {
            name: n["name"].as_str().unwrap_or("").into(),
            parent: n["parent"].as_u64().map(|p| p as usize),
            rest,
        });
    }
    let count = nodes.len();
    if nodes.iter().any(|n| n.parent.is_some_and(|p| p >= count)) {
        return None;
    }
    let mut joints = Vec::new();
    for x in j["joints"].as_array()? {
        let node = x["node"].as_u64()? as usize;
        if node >= count {
            return None;
        }
        joints.push(Joint {
            node,
            inverse_bind: DMat4::from_cols_array(&f64s::<16>(&x["inverse_bind"])?),
            bone: x["bone"].as_bool()?,
        });
    }
    let flat = list(&j["vertices"])?;
    if flat.len() % 11 != 0 {
        return None;
    }
    let mut vertices = Vec::with_capacity(flat.len() / 11);
    for c in flat.chunks_exact(11) {
        let mut influences = [(0u32, 0.0); 4];
        for (k, inf) in influences.iter_mut().enumerate() {
            let joint = c[3 + 2 * k];
            if !(joint >= 0.0 && (joint as usize) < joints.len().max(1)) || joint.fract() != 0.0 {
                return None;
            }
            *inf = (joint as u32, c[4 + 2 * k]);
        }
        vertices.push(VertexSkin {
            local: DVec3::new(c[0], c[1], c[2]),
            influences,
        });
    }
    let mut clips = Vec::new();
    for c in j["clips"].as_array()? {
        let mut tracks = Vec::new();
        for t in c["tracks"].as_array()? {
            let node = t["node"].as_u64()? as usize;
            if node >= count {
                return None;
            }
            let property = match t["property"].as_str()? {
                "translation" => Property::Translation,
                "rotation" => Property::Rotation,
                "scale" => Property::Scale,
                _ => return None,
            };
            let interpolation = match t["interpolation"].as_str()? {
                "step" => Interpolation::Step,
                "linear" => Interpolation::Linear,
                "cubicspline" => Interpolation::CubicSpline,
                _ => return None,
            };
            let times = list(&t["times"])?;
            let values = list(&t["values"])?;
            let width = if property == Property::Rotation { 4 } else { 3 }
                * if interpolation == Interpolation::CubicSpline {
                    3
                } else {
                    1
                };
            if values.len() != width * times.len() {
                return None;
            }
            tracks.push(Track {
                node,
                property,
                interpolation,
                times,
                values,
            });
        }
        clips.push(Clip {
            name: c["name"].as_str().unwrap_or("").into(),
            tracks,
        });
    }
    Some(Rig {
        nodes,
        joints,
        vertices,
        clips,
    })
}

/// The simulation's settings and the clip played, as JSON.
pub fn simulation_to_json(s: &SimSettings, clip: Option<usize>) -> Value {
    json!({
        "youngs": s.youngs,
        "density": match &s.density {
            Density::Value(v) => json!(v),
            Density::Channel(c) => json!(c),
        },
        "poisson": s.poisson, "damping": s.damping, "attach": s.attach,
        "attach_radius": s.attach_radius, "gravity": s.gravity,
        "meters_per_unit": s.meters_per_unit, "resolution": s.resolution,
        "pins": s.pins.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        "shake": s.shake.map(|k| format!("{}:{}:{}", ["x", "y", "z"][k.axis], k.amplitude, k.hz)),
        "tolerance": s.tolerance, "max_iterations": s.max_iterations,
        "clip": clip,
    })
}

/// The simulation's settings and clip read back; missing entries take the defaults.
pub fn simulation_from_json(j: &Value) -> (SimSettings, Option<usize>) {
    let d = SimSettings::default();
    let num = |k: &str, default: f64| j[k].as_f64().filter(|v| v.is_finite()).unwrap_or(default);
    let s = SimSettings {
        youngs: j["youngs"].as_str().map_or(d.youngs.clone(), String::from),
        density: match &j["density"] {
            Value::String(c) => Density::Channel(c.clone()),
            v => Density::Value(v.as_f64().unwrap_or(1000.0)),
        },
        poisson: num("poisson", d.poisson).clamp(0.0, 0.49),
        damping: num("damping", d.damping).max(0.0),
        attach: j["attach"].as_str().map(String::from),
        attach_radius: num("attach_radius", d.attach_radius),
        gravity: f64s::<3>(&j["gravity"]).unwrap_or(d.gravity),
        meters_per_unit: num("meters_per_unit", d.meters_per_unit),
        resolution: j["resolution"].as_u64().map(|r| r.clamp(2, 1024) as u32),
        coarse: d.coarse,
        method: d.method,
        pins: j["pins"]
            .as_array()
            .map(|a| a.iter().filter_map(|p| Pin::parse(p.as_str()?)).collect())
            .unwrap_or_default(),
        shake: j["shake"].as_str().and_then(Shake::parse),
        tolerance: num("tolerance", d.tolerance),
        max_iterations: j["max_iterations"]
            .as_u64()
            .map_or(d.max_iterations, |m| m.clamp(1, 100_000) as usize),
    };
    (s, j["clip"].as_u64().map(|c| c as usize))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_round_trip() {
        let s = SimSettings {
            youngs: "E".into(),
            density: Density::Channel("rho".into()),
            poisson: 0.4,
            damping: 0.01,
            attach: Some("attach".into()),
            gravity: [0.0, -3.0, 1.0],
            meters_per_unit: 0.01,
            resolution: Some(20),
            pins: vec![Pin::parse("y<0.05").unwrap()],
            shake: Shake::parse("x:0.05:2"),
            ..SimSettings::default()
        };
        let j: Value = serde_json::from_str(&simulation_to_json(&s, Some(2)).to_string()).unwrap();
        assert_eq!(simulation_from_json(&j), (s, Some(2)));
    }
}

//! The simulation section of the side panel: what the painted channels mean to the solver.

use marrow_sim::{Density, SimSettings};

use super::{Request, Rooms};

/// Lays out the simulation settings; a change asks for a rebuild at the current time.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.heading("Simulation");
    let channels = r.doc.lattice.channels();
    let mut s: SimSettings = r.playback.settings.clone();
    let names: Vec<String> = channels.iter().map(|c| c.channel.name.clone()).collect();
    let choose =
        |ui: &mut egui::Ui, label: &str, value: &mut Option<String>, none: &str, tip: &str| {
            egui::ComboBox::from_label(label)
                .selected_text(value.clone().unwrap_or(none.into()))
                .show_ui(ui, |ui| {
                    ui.selectable_value(value, None, none);
                    for n in &names {
                        ui.selectable_value(value, Some(n.clone()), n);
                    }
                })
                .response
                .on_hover_text(tip);
        };
    let mut youngs = Some(s.youngs.clone());
    choose(
        ui,
        "Young's modulus",
        &mut youngs,
        "(none)",
        "The channel read as Young's modulus (its unit a pressure: Pa, kPa, MPa, GPa)",
    );
    if let Some(y) = youngs {
        s.youngs = y;
    }
    let mut density_channel = match &s.density {
        Density::Channel(c) => Some(c.clone()),
        Density::Value(_) => None,
    };
    choose(
        ui,
        "density",
        &mut density_channel,
        "one value",
        "One density everywhere, or a channel in kg/m3 or g/cm3",
    );
    s.density = match density_channel {
        Some(c) => Density::Channel(c),
        None => {
            let mut v = match s.density {
                Density::Value(v) => v,
                Density::Channel(_) => 1000.0,
            };
            ui.horizontal(|ui| {
                let l = ui.label("kg/m3");
                ui.add(egui::DragValue::new(&mut v).range(1.0..=20000.0))
                    .labelled_by(l.id);
            });
            Density::Value(v)
        }
    };
    ui.add(egui::Slider::new(&mut s.poisson, 0.0..=0.49).text("Poisson's ratio"))
        .on_hover_text("0 to 0.49; flesh is nearly incompressible (0.45)");
    ui.add(egui::Slider::new(&mut s.damping, 0.0..=0.05).text("damping (s)"))
        .on_hover_text(
            "Stiffness-proportional damping, seconds: a mode of f Hz is damped with ratio pi f D",
        );
    let mut attach = s.attach.clone();
    choose(
        ui,
        "attach",
        &mut attach,
        "the bones only",
        "A channel in [0, 1]: 1 follows the skinning exactly, 0 is free flesh. The nodes near \
         the bones follow them in any case; the channel adds to them",
    );
    let skeleton = r.doc.rig.as_ref().is_some_and(|g| g.has_skeleton());
    let uv = r.doc.lattice.geometry.skin.mesh.has_paint_uv();
    if skeleton
        && ui
            .add_enabled(uv, egui::Button::new("Attach from skeleton"))
            .on_hover_text(
                "Adds an attach channel painted from the skeleton: 1 where the skin lies near \
                 a bone (within 3% of the character's size), 0 beyond 6%, and reads it. Paint \
                 on it like any other channel; undo removes it",
            )
            .on_disabled_hover_text("The mesh has no texture coordinates to paint on")
            .clicked()
    {
        r.requests.push(Request::AttachFromSkeleton);
    }
    s.attach = attach;
    ui.horizontal(|ui| {
        let l = ui.label("gravity y (m/s2)");
        ui.add(
            egui::DragValue::new(&mut s.gravity[1])
                .range(-50.0..=50.0)
                .speed(0.1),
        )
        .labelled_by(l.id)
        .on_hover_text("Along y, glTF's up");
    });
    ui.horizontal(|ui| {
        let l = ui.label("metres per unit");
        ui.add(
            egui::DragValue::new(&mut s.meters_per_unit)
                .range(1e-4..=100.0)
                .speed(0.001),
        )
        .labelled_by(l.id)
        .on_hover_text(
            "The mesh's unit in metres: glTF's is 1; a character over 20 units tall is taken to \
             be in centimetres (0.01). Correct it here",
        );
    });
    resolution(ui, r, &mut s);
    if r.doc.rig.is_none() {
        held(ui, &mut s, r.doc.lattice.geometry.skin.diagonal);
    }
    if let Some(st) = r.playback.stats {
        ui.label(format!(
            "{} elements, {} nodes, {} solver iterations a step, playing at {:.0}% of real time",
            st.elements,
            st.nodes,
            st.iterations,
            100.0 * r.playback.rate
        ));
    }
    if ui
        .button("Reset")
        .on_hover_text("Back to the start, the body at rest")
        .clicked()
    {
        r.requests.push(Request::Seek(0.0));
    }
    if s != r.playback.settings {
        r.requests.push(Request::SimSettings(s));
    }
}

/// What holds a mesh without a skeleton: pins (fractions of the bounding box) and a shake.
fn held(ui: &mut egui::Ui, s: &mut SimSettings, diagonal: f64) {
    ui.label("No skeleton: pinned nodes hold the body (default: the lowest 5% along y).");
    let mut text = s
        .pins
        .iter()
        .map(|p| p.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    ui.horizontal(|ui| {
        let l = ui.label("pins");
        let edit = ui
            .add(egui::TextEdit::singleline(&mut text).desired_width(120.0))
            .labelled_by(l.id)
            .on_hover_text("Space-separated, each AXIS<F or AXIS>F: the nodes in that fraction of the bounding box, for example y<0.05");
        if edit.lost_focus() || edit.changed() {
            let pins: Option<Vec<marrow_sim::Pin>> =
                text.split_whitespace().map(marrow_sim::Pin::parse).collect();
            if let Some(p) = pins {
                s.pins = p;
            }
        }
    });
    let mut on = s.shake.is_some();
    ui.checkbox(&mut on, "shake the pins")
        .on_hover_text("A sinusoidal motion of the pinned nodes, to see the body respond");
    if on {
        let mut k = s.shake.unwrap_or(marrow_sim::Shake {
            axis: 0,
            amplitude: 0.02 * diagonal,
            hz: 2.0,
        });
        ui.horizontal(|ui| {
            for (a, n) in ["x", "y", "z"].iter().enumerate() {
                ui.radio_value(&mut k.axis, a, *n);
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("amplitude");
            ui.add(
                egui::DragValue::new(&mut k.amplitude)
                    .range(0.0..=diagonal)
                    .speed(0.001 * diagonal),
            )
            .labelled_by(l.id);
            let l = ui.label("Hz");
            ui.add(
                egui::DragValue::new(&mut k.hz)
                    .range(0.0..=20.0)
                    .speed(0.05),
            )
            .labelled_by(l.id);
        });
        s.shake = Some(k);
    } else {
        s.shake = None;
    }
}

/// The simulation lattice's resolution: chosen for real time (the preview's rule), or
/// pinned by the artist.
fn resolution(ui: &mut egui::Ui, r: &mut Rooms, s: &mut SimSettings) {
    let painted = r.doc.lattice.geometry.settings.resolution;
    let mut auto = r.playback.auto;
    ui.checkbox(&mut auto, "resolution for real time")
        .on_hover_text(
            "Simulates the finest lattice whose step keeps real time on this machine, measured on \
         the body when the simulation is built and again if the machine gets busier or \
         freer. Each element carries the stiffness, mass and attach of the painted sites it \
         covers. Untick to pin a resolution",
        );
    let shown = s.resolution.unwrap_or(painted);
    if auto {
        let chosen = r.playback.chosen.filter(|_| r.playback.is_built());
        ui.label(match chosen {
            Some(m) => format!(
                "{} elements along the longest axis (painted: {painted}); a step {:.1} ms, {:.1}x real time",
                m.resolution,
                m.step * 1e3,
                m.real_time_factor()
            ),
            None => format!(
                "{shown} elements along the longest axis until it plays (painted: {painted})"
            ),
        });
    } else {
        let mut res = shown.min(painted.max(8));
        ui.add(egui::Slider::new(&mut res, 8..=painted.max(8)).text("sim resolution"))
            .on_hover_text(
                "Elements along the longest axis of the simulation lattice: each carries the \
                 painted sites it covers; finer is slower, the painted resolution is the final run",
            );
        s.resolution = Some(res);
    }
    if auto != r.playback.auto {
        r.requests
            .push(Request::PinResolution((!auto).then_some(shown)));
    }
}

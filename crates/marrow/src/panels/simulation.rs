//! The simulation section of the side panel: what the painted channels mean to the solver.

use marrow_sim::{Density, SimSettings};

use super::{Request, Rooms};

/// Lays out the simulation settings; a change asks for a rebuild at the current time.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.heading("Simulation");
    let channels = r.doc.lattice.channels();
    let mut s: SimSettings = r.playback.settings.clone();
    let names: Vec<String> = channels.iter().map(|c| c.channel.name.clone()).collect();
    egui::Grid::new("sim settings")
        .num_columns(2)
        .show(ui, |ui| {
            ui.label("Young's modulus").on_hover_text(
                "The channel read as Young's modulus (its unit a pressure: Pa, kPa, MPa, GPa)",
            );
            egui::ComboBox::from_id_salt("youngs")
                .selected_text(s.youngs.clone())
                .show_ui(ui, |ui| {
                    for n in &names {
                        ui.selectable_value(&mut s.youngs, n.clone(), n);
                    }
                });
            ui.end_row();
            ui.label("density")
                .on_hover_text("kg/m^3 everywhere, or a channel in kg/m3 or g/cm3");
            let mut value = match &s.density {
                Density::Value(v) => *v,
                Density::Channel(_) => 1000.0,
            };
            let mut channel = match &s.density {
                Density::Channel(c) => Some(c.clone()),
                Density::Value(_) => None,
            };
            ui.horizontal(|ui| {
                egui::ComboBox::from_id_salt("density channel")
                    .selected_text(channel.clone().unwrap_or("value".into()))
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut channel, None, "value");
                        for n in &names {
                            ui.selectable_value(&mut channel, Some(n.clone()), n);
                        }
                    });
                if channel.is_none() {
                    ui.add(
                        egui::DragValue::new(&mut value)
                            .range(1.0..=20000.0)
                            .suffix(" kg/m3"),
                    );
                }
            });
            s.density = match channel {
                Some(c) => Density::Channel(c),
                None => Density::Value(value),
            };
            ui.end_row();
            ui.label("Poisson's ratio")
                .on_hover_text("0 to 0.49; flesh is nearly incompressible (0.45)");
            ui.add(egui::Slider::new(&mut s.poisson, 0.0..=0.49));
            ui.end_row();
            ui.label("damping").on_hover_text(
            "Stiffness-proportional damping, seconds: a mode of f Hz is damped with ratio pi f D",
        );
            ui.add(egui::Slider::new(&mut s.damping, 0.0..=0.05).suffix(" s"));
            ui.end_row();
            ui.label("attach").on_hover_text(
            "A channel in [0, 1]: 1 follows the skinning exactly, 0 is free flesh. Without one, \
             the nodes near the bones follow them",
        );
            let mut attach = s.attach.clone();
            egui::ComboBox::from_id_salt("attach")
                .selected_text(attach.clone().unwrap_or("near the bones".into()))
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut attach, None, "near the bones");
                    for n in &names {
                        ui.selectable_value(&mut attach, Some(n.clone()), n);
                    }
                });
            s.attach = attach;
            ui.end_row();
            ui.label("gravity")
                .on_hover_text("m/s^2 along y (glTF's up)");
            ui.add(
                egui::DragValue::new(&mut s.gravity[1])
                    .range(-50.0..=50.0)
                    .speed(0.1)
                    .suffix(" m/s2"),
            );
            ui.end_row();
            ui.label("metres per unit").on_hover_text(
            "The mesh's unit in metres: glTF's is 1; a character over 20 units tall is taken to \
             be in centimetres (0.01). Correct it here",
        );
            ui.add(
                egui::DragValue::new(&mut s.meters_per_unit)
                    .range(1e-4..=100.0)
                    .speed(0.001),
            );
            ui.end_row();
            ui.label("resolution").on_hover_text(
            "Elements along the longest axis of the simulation lattice: each averages the painted \
             sites it covers; finer is slower",
        );
            let mut res = s.resolution.unwrap_or(24);
            ui.add(egui::Slider::new(&mut res, 8..=96));
            s.resolution = Some(res);
            ui.end_row();
        });
    if let Some(sim) = r.playback.current() {
        ui.label(format!(
            "{} elements, {} nodes, {} solver iterations a step, {:.0}% of real time",
            sim.body.element_count(),
            sim.body.node_count(),
            sim.last.iterations,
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

//! The side panel: the brush, the display, the lattice settings and the channels.

use marrow_lattice::{Channel, Lattice, Scale};
use marrow_viewer::Field;

use super::{ChannelEditKind, Request, Rooms};
use crate::brush::{Falloff, Mode};

/// The channel form of the side panel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEdit {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Minimum (map value 0).
    pub min: f64,
    /// Maximum (map value 1).
    pub max: f64,
    /// Default.
    pub default: f64,
    /// Logarithmic scale.
    pub log: bool,
}

impl ChannelEdit {
    /// The form showing `c`.
    pub fn of(c: &Channel) -> ChannelEdit {
        ChannelEdit {
            name: c.name.clone(),
            unit: c.unit.clone(),
            min: c.min,
            max: c.max,
            default: c.default,
            log: c.scale == Scale::Log,
        }
    }
}

const ERROR: egui::Color32 = egui::Color32::from_rgb(230, 110, 90);

/// The name a field has in the display menu.
pub fn field_name(lat: &Lattice, f: Field) -> String {
    let ch = |c: usize| {
        lat.channels()
            .get(c)
            .map_or("?".to_string(), |l| l.channel.name.clone())
    };
    match f {
        Field::Value(c) => format!("{} value", ch(c)),
        Field::Propagated(c) => format!("{} propagated", ch(c)),
        Field::Distance => "surface distance".into(),
        Field::Normal => "normals".into(),
        Field::Influence => "influence".into(),
        Field::Boundary => "boundary / interior".into(),
    }
}

/// Lays out the side panel's sections.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    brush(ui, r);
    ui.separator();
    display(ui, r);
    ui.separator();
    lattice(ui, r);
    ui.separator();
    channels(ui, r);
    ui.separator();
    super::simulation::show(ui, r);
}

fn brush(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.heading("Brush");
    let diag = r.doc.lattice.geometry.skin.diagonal;
    let b = &mut r.tools.brush;
    ui.add(
        egui::Slider::new(&mut b.radius, diag * 0.002..=diag * 0.3)
            .logarithmic(true)
            .text("radius"),
    )
    .on_hover_text("Brush radius in world units ([ and ] change it).");
    ui.add(egui::Slider::new(&mut b.strength, 0.0..=1.0).text("strength"))
        .on_hover_text("How much one dab changes the map.");
    ui.add(egui::Slider::new(&mut b.value, 0.0..=1.0).text("value"))
        .on_hover_text("The map value Set paints (0: channel minimum, 1: maximum).");
    egui::ComboBox::from_label("mode")
        .selected_text(b.mode.name())
        .show_ui(ui, |ui| {
            for m in Mode::ALL {
                ui.selectable_value(&mut b.mode, m, m.name());
            }
        })
        .response
        .on_hover_text("Add, subtract, set, smooth, or erase back to the channel's default.");
    egui::ComboBox::from_label("falloff")
        .selected_text(b.falloff.name())
        .show_ui(ui, |ui| {
            for f in Falloff::ALL {
                ui.selectable_value(&mut b.falloff, f, f.name());
            }
        })
        .response
        .on_hover_text("How the brush weakens towards its rim.");
    let mut mirror = b.mirror.map_or(3, |a| a);
    egui::ComboBox::from_label("mirror")
        .selected_text(["x", "y", "z", "off"][mirror])
        .show_ui(ui, |ui| {
            for (i, n) in ["x", "y", "z", "off"].iter().enumerate() {
                ui.selectable_value(&mut mirror, i, *n);
            }
        })
        .response
        .on_hover_text("Paint mirrored across the skin's middle plane.");
    b.mirror = (mirror < 3).then_some(mirror);
    if ui
        .button("Flood fill")
        .on_hover_text("Set the whole map of this channel to the brush value (undoable).")
        .clicked()
    {
        r.requests.push(Request::FloodFill);
    }
}

fn display(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.heading("Display");
    let lat = &r.doc.lattice;
    let v = &mut *r.view;
    let mut field = v.field;
    egui::ComboBox::from_label("field")
        .selected_text(field_name(lat, field))
        .show_ui(ui, |ui| {
            for f in [
                Field::Value(v.channel),
                Field::Propagated(v.channel),
                Field::Distance,
                Field::Normal,
                Field::Influence,
                Field::Boundary,
            ] {
                ui.selectable_value(&mut field, f, field_name(lat, f));
            }
        })
        .response
        .on_hover_text("What the cut face and the slices show.");
    if field != v.field {
        r.requests.push(Request::SetField(field));
    }
    let mut diverging = v.diverging;
    egui::ComboBox::from_label("colormap")
        .selected_text(if diverging { "cool-warm" } else { "viridis" })
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut diverging, false, "viridis");
            ui.selectable_value(&mut diverging, true, "cool-warm");
        })
        .response
        .on_hover_text(
            "Viridis (perceptually uniform) or a diverging cool-warm map (white in the middle \
             of the range) for the skin, the cut face, the slices and the map view.",
        );
    if diverging != v.diverging {
        r.requests.push(Request::SetDiverging(diverging));
    }
    ui.checkbox(&mut v.wireframe, "wireframe")
        .on_hover_text("The skin's triangle edges over it.");
    ui.checkbox(&mut v.cut_on, "cross-section")
        .on_hover_text("Cut the skin away to show the interior.");
    ui.horizontal(|ui| {
        for (a, n) in ["x", "y", "z"].iter().enumerate() {
            ui.radio_value(&mut v.cut_axis, a, *n)
                .on_hover_text("Axis of the cut plane.");
        }
    });
    ui.add(egui::Slider::new(&mut v.cut_fraction, 0.0..=1.0).text("cut position"))
        .on_hover_text("Where the cut plane lies across the skin.");
    let legend = marrow_viewer::legend(lat, v.field);
    ui.label(format!(
        "{}: {} to {} {}{}",
        legend.label,
        legend.min,
        legend.max,
        legend.unit,
        if legend.log { " (log)" } else { "" }
    ));
}

fn lattice(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.heading("Lattice");
    let lat = &r.doc.lattice;
    let st = &mut *r.state;
    let mut ps = st.pending_settings;
    ui.add(egui::Slider::new(&mut ps.resolution, 16..=256).text("resolution"))
        .on_hover_text("Cells along the longest axis of the skin's bounding box.");
    ui.add(egui::Slider::new(&mut ps.tau, 0.0..=1.0).text("tau"))
        .on_hover_text("Influence threshold: inward neighbours whose carried normal is less aligned than this do not pass paint on.");
    egui::ComboBox::from_label("normals")
        .selected_text(ps.normals.name())
        .show_ui(ui, |ui| {
            ui.selectable_value(
                &mut ps.normals,
                marrow_lattice::NormalMode::Lattice,
                "lattice",
            );
            ui.selectable_value(&mut ps.normals, marrow_lattice::NormalMode::Mesh, "mesh");
        })
        .response
        .on_hover_text("Boundary normals: the lattice rule, or the skin's own normals.");
    st.pending_settings = ps;
    let rebake = r.jobs.rebake.as_ref();
    let document_settings = rebake.map_or(lat.geometry.settings, |b| b.settings);
    let changed = ps != document_settings;
    ui.horizontal(|ui| {
        if ui
            .add_enabled(changed, egui::Button::new("Rebake"))
            .on_hover_text(
                "Build the lattice again with these settings, in the background (undoable).",
            )
            .clicked()
        {
            r.requests.push(Request::Rebake(ps));
        }
        if rebake.is_some()
            && ui
                .button("Cancel")
                .on_hover_text("Stop the rebake and keep the lattice as it is.")
                .clicked()
        {
            r.requests.push(Request::CancelRebake);
        }
    });
    if let Some(b) = rebake {
        ui.add(egui::ProgressBar::new(b.fraction()).text(format!(
            "baking at {}: {} ({:.1} s)",
            b.settings.resolution,
            b.step(),
            b.job.seconds()
        )))
        .on_hover_text("The old lattice stays shown and paintable until the new one is ready.");
    }
    if let Some(e) = &st.rebake_error {
        ui.colored_label(ERROR, e);
    }
    let mut auto = lat.d_max_setting().is_none();
    let mut d_max = lat.d_max();
    let top = lat.geometry.largest_distance().max(2);
    let r1 = ui
        .checkbox(&mut auto, "d_max: the lattice's depth")
        .on_hover_text("How deep paint reaches, in sites.");
    let r2 = ui
        .add_enabled(
            !auto,
            egui::Slider::new(&mut d_max, 2..=top.max(3) * 2).text("d_max"),
        )
        .on_hover_text("Paint fades linearly from the skin to the channel's default at this depth, in sites (applies at once, undoable).");
    if r1.changed() || r2.changed() {
        // one undo step per drag of the slider
        r.requests.push(Request::SetDMax {
            d_max: (!auto).then_some(d_max),
            merge: st.dmax_dragging,
        });
    }
    st.dmax_dragging = r2.dragged();
}

fn channels(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.heading("Channels");
    let lat = &r.doc.lattice;
    for (i, c) in lat.channels().iter().enumerate() {
        let d = &c.channel;
        let label = format!(
            "{} ({} to {} {}, {})",
            d.name,
            d.min,
            d.max,
            d.unit,
            d.scale.name()
        );
        if ui
            .selectable_label(i == r.view.channel, label)
            .on_hover_text("Paint and show this channel.")
            .clicked()
        {
            r.requests.push(Request::SelectChannel(i));
        }
    }
    let e = &mut r.state.channel_edit;
    ui.horizontal(|ui| {
        ui.label("name");
        ui.text_edit_singleline(&mut e.name)
            .on_hover_text("The channel's name in exports.");
    });
    ui.horizontal(|ui| {
        ui.label("unit");
        ui.text_edit_singleline(&mut e.unit)
            .on_hover_text("Free text: kPa, kg/m3, ...");
    });
    ui.horizontal(|ui| {
        ui.add(egui::DragValue::new(&mut e.min).speed(0.1).prefix("min "))
            .on_hover_text("The value where the map is 0.");
        ui.add(egui::DragValue::new(&mut e.max).speed(0.1).prefix("max "))
            .on_hover_text("The value where the map is 1.");
    });
    ui.add(
        egui::DragValue::new(&mut e.default)
            .speed(0.1)
            .prefix("default "),
    )
    .on_hover_text("The value where nothing is painted or the paint does not reach.");
    ui.checkbox(&mut e.log, "logarithmic").on_hover_text(
        "Map and average in ln(value): for quantities spanning decades, like Young's modulus.",
    );
    ui.horizontal(|ui| {
        if ui
            .button("Apply")
            .on_hover_text("Change the selected channel to these settings.")
            .clicked()
        {
            r.requests
                .push(Request::ApplyChannelEdit(ChannelEditKind::Apply));
        }
        if ui
            .button("Add")
            .on_hover_text("Add a new channel with these settings and an unpainted map.")
            .clicked()
        {
            r.requests
                .push(Request::ApplyChannelEdit(ChannelEditKind::Add));
        }
        if ui
            .add_enabled(lat.channels().len() > 1, egui::Button::new("Remove"))
            .on_hover_text("Remove the selected channel.")
            .clicked()
        {
            r.requests.push(Request::RemoveChannel(r.view.channel));
        }
    });
    // only a mesh with vertex colours offers them
    if lat.geometry.skin.mesh.vertex_values.is_some()
        && ui
            .button("Add from COLOR_0")
            .on_hover_text(
                "Add a channel with these settings painted from the mesh's vertex colours \
                 (their first component, 0 to 1, as min to max), as marrow bake --map \
                 NAME=@COLOR_0 does.",
            )
            .clicked()
    {
        r.requests
            .push(Request::ApplyChannelEdit(ChannelEditKind::AddFromColours));
    }
    if let Some(err) = &r.state.channel_error {
        ui.colored_label(ERROR, err);
    }
}

//! The three slice views across x, y and z, with linked crosshairs.

use egui::Sense;

use super::{pixels, Rooms};
use crate::gpu::Draw;
use crate::view::FULL_UV;

/// Lays out the three slices one above the other.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    let lattice = &r.doc.lattice;
    let dims = lattice.geometry.grid.dims;
    let view = &mut *r.view;
    for axis in 0..3 {
        let name = ["x", "y", "z"][axis];
        ui.label(format!("Slice across {name}"));
        ui.add(
            egui::Slider::new(&mut view.slice[axis], 0..=dims[axis] - 1)
                .text(format!("{name} site")),
        )
        .on_hover_text("Position of this slice; clicking in another slice moves it too.");
        let d = [dims[(axis + 1) % 3] as f32, dims[(axis + 2) % 3] as f32];
        let w = ui.available_width();
        let h = (w * d[1] / d[0]).min(220.0);
        let (rect, response) = ui.allocate_exact_size(egui::vec2(w, h), Sense::click_and_drag());
        // the slice's site column and row under a point
        let site_of = |p: egui::Pos2| {
            (
                ((p.x - rect.min.x) / rect.width() * d[0]).clamp(0.0, d[0] - 1.0) as usize,
                ((rect.max.y - p.y) / rect.height() * d[1]).clamp(0.0, d[1] - 1.0) as usize,
            )
        };
        if let Some(p) = response.hover_pos() {
            let (u, v) = site_of(p);
            let mut ijk = [0; 3];
            ijk[axis] = view.slice[axis];
            ijk[(axis + 1) % 3] = u;
            ijk[(axis + 2) % 3] = v;
            view.slice_hover = Some((axis, ijk));
        } else if view.slice_hover.is_some_and(|(a, _)| a == axis) {
            view.slice_hover = None;
        }
        if let Some(p) = response.interact_pointer_pos() {
            if response.clicked() || response.dragged() {
                // a click moves the planes of the other two slices (linked crosshair)
                let (u, v) = site_of(p);
                view.slice[(axis + 1) % 3] = u;
                view.slice[(axis + 2) % 3] = v;
            }
        }
        let px = pixels(ui, rect);
        if let Some(gpu) = r.gpu.as_deref_mut() {
            let v = view.view(lattice, px, r.doc.map(view.channel).is_some(), 0.0);
            let draw = Draw::Slice {
                axis,
                index: view.slice[axis],
                view: v,
            };
            let id = gpu.show(1 + axis, px, draw);
            ui.painter().image(id, rect, FULL_UV, egui::Color32::WHITE);
        }
        // the crosshair: where the other two slices cross this one
        let cu = (view.slice[(axis + 1) % 3] as f32 + 0.5) / d[0];
        let cv = (view.slice[(axis + 2) % 3] as f32 + 0.5) / d[1];
        let stroke = egui::Stroke::new(
            1.0,
            egui::Color32::from_rgba_unmultiplied(255, 220, 80, 160),
        );
        let x = rect.min.x + cu * rect.width();
        let y = rect.max.y - cv * rect.height();
        ui.painter().line_segment(
            [egui::pos2(x, rect.min.y), egui::pos2(x, rect.max.y)],
            stroke,
        );
        ui.painter().line_segment(
            [egui::pos2(rect.min.x, y), egui::pos2(rect.max.x, y)],
            stroke,
        );
        ui.add_space(4.0);
    }
}

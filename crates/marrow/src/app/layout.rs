//! The window's frame: the panels laid out around the 3D view, the dialogs, then the
//! requests they made applied and the offscreen views rendered.

use std::time::Instant;

use super::MarrowApp;
use crate::panels::Rooms;
use crate::view::Layout;

impl MarrowApp {
    /// What lies under the pointer, for the status bar: the channel's value on the skin (3D
    /// view or map view) or at a lattice site (slice views).
    pub fn readout(&self) -> Option<String> {
        let lat = &self.doc.lattice;
        let ch = self.view.channel;
        let c = &lat.channels().get(ch)?.channel;
        let unit = |v: f64| format!("{} {:.4} {}", c.name, v, c.unit);
        if let Some((_, ijk)) = self.view.slice_hover {
            let g = &lat.geometry;
            let Some(r) = g.rank_at(g.grid.linear(ijk)) else {
                return Some(format!("site {ijk:?}: outside the skin"));
            };
            let defined = if lat.propagated(ch, r).is_some() {
                ""
            } else {
                ", paint does not reach it (default)"
            };
            return Some(format!(
                "site {ijk:?}, depth {}: {}{defined}",
                g.distance(r),
                unit(lat.value(ch, r))
            ));
        }
        let t = self.map_value_under_pointer()?;
        Some(format!("skin: {} (map {:.3})", unit(c.t_to_unit(t)), t))
    }

    /// The map value `t` under the pointer: on the skin in the 3D view, or in the map view.
    pub(super) fn map_value_under_pointer(&self) -> Option<f64> {
        let uv = self
            .view
            .hover
            .map(|h| h.uv)
            .filter(|uv| uv[0].is_finite())
            .or(self.view.texture_hover)?;
        Some(self.doc.map(self.view.channel)?.sample(uv))
    }
}

impl eframe::App for MarrowApp {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        // the panels' colour: they are drawn without a fill of their own
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        // the window's size and place eframe keeps itself
        storage.set_string(crate::prefs::KEY, self.preferences());
    }

    fn on_exit(&mut self) {
        // quitting normally: the autosaved copy is not needed for recovery
        self.jobs.autosave.discard();
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let start = Instant::now();
        let ctx = ui.ctx().clone();
        self.logic(&ctx);
        let readout = self.readout();
        let mut requests = Vec::new();
        let mut rooms = Rooms {
            doc: &self.doc,
            history: &self.history,
            jobs: &self.jobs,
            view: &mut self.view,
            tools: &mut self.tools,
            gpu: self.gpu.as_mut(),
            playback: &mut self.playback,
            state: &mut self.panels,
            requests: &mut requests,
        };
        let r = &mut rooms;
        // the panels draw on the clear colour (`clear_color`), not on a fill of their own:
        // a software rasterizer pays for every layer of pixels
        let frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
        if self.paint_background {
            ui.painter()
                .rect_filled(ctx.content_rect(), 0.0, ui.visuals().panel_fill);
        }
        egui::Panel::top("menu")
            .frame(frame)
            .show(ui, |ui| crate::panels::menu::show(ui, r));
        egui::Panel::bottom("status")
            .frame(frame)
            .show(ui, |ui| crate::panels::status::show(ui, r, readout));
        egui::Panel::left("settings")
            .frame(frame)
            .resizable(true)
            .default_size(250.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| crate::panels::side::show(ui, r));
            });
        let layout = r.view.layout;
        egui::Panel::right("slices")
            .frame(frame)
            .resizable(true)
            .default_size(280.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    crate::panels::slices::show(ui, r);
                    if layout == Layout::Model {
                        ui.separator();
                        ui.label("Material map (texture space)");
                        crate::panels::map_view::show(ui, r, 280.0);
                    }
                });
            });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            // the timeline under the 3D view (and the map), as in Blender
            egui::Panel::bottom("timeline")
                .frame(frame)
                .show(ui, |ui| crate::panels::timeline::show(ui, r));
            central(ui, r, layout)
        });
        let can_save = self.doc.project_path.is_some();
        crate::dialogs::show(&ctx, &mut self.dialogs, can_save, &mut requests);
        for req in requests {
            self.apply(req, &ctx);
        }
        self.sync_pose();
        if let Some(g) = &mut self.gpu {
            g.render_frame();
        }
        // the steps this frame asked for run while it is drawn
        self.playback.launch(&self.doc);
        if let Some(p) = &mut self.probe {
            p.updated(start);
        }
    }
}

/// The middle of the window: the 3D view, the map, or both side by side.
fn central(ui: &mut egui::Ui, r: &mut Rooms, layout: Layout) {
    match layout {
        Layout::Model => crate::panels::viewport::show(ui, r),
        Layout::Split | Layout::Map => {
            let full = ui.available_rect_before_wrap();
            let map_rect = if layout == Layout::Split {
                let (left, right) = full.split_left_right_at_fraction(0.5);
                ui.scope_builder(egui::UiBuilder::new().max_rect(left), |ui| {
                    crate::panels::viewport::show(ui, r)
                });
                right
            } else {
                full
            };
            ui.painter()
                .rect_filled(map_rect, 0.0, ui.visuals().panel_fill);
            ui.scope_builder(
                egui::UiBuilder::new().max_rect(map_rect.shrink(8.0)),
                |ui| {
                    let side = ui.available_width().min(ui.available_height() - 32.0);
                    crate::panels::map_view::show(ui, r, side);
                },
            );
        }
    }
}

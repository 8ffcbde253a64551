//! The 3D view: navigation (Blender's and Maya's), the brush cursor, strokes on the skin.

use egui::{PointerButton, Sense};

use super::{pixels, Request, Rooms};
use crate::gpu::Draw;
use crate::tools::{distance, stroke_dabs, Surface, STROKE_SPACING};
use crate::view::FULL_UV;

/// Lays out the 3D view in all of `ui`.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    let size = ui.available_size();
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    if r.gpu.is_none() {
        // the background of the 3D view (a modelling tool's dark grey); the rendered image
        // is opaque and covers it when there is one
        ui.painter()
            .rect_filled(rect, 0.0, egui::Color32::from_rgb(44, 44, 46));
    }
    let ppp = ui.ctx().pixels_per_point();
    let px = pixels(ui, rect);
    let lattice = &r.doc.lattice;
    // navigation: middle drag orbits, shift + middle pans, wheel zooms (Blender); alt +
    // left orbits (Maya)
    let (alt, shift) = ui.input(|i| (i.modifiers.alt, i.modifiers.shift));
    let delta = response.drag_delta();
    let camera = &mut r.view.camera;
    if response.dragged_by(PointerButton::Middle)
        || (alt && response.dragged_by(PointerButton::Primary))
    {
        if shift {
            camera.pan(delta.x, delta.y, rect.height());
        } else {
            camera.orbit(-delta.x * 0.01, delta.y * 0.01);
        }
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            camera.dolly((-scroll * 0.002).exp());
        }
    }
    if response.hovered() || response.dragged() {
        // picking on the moving skin needs its positions on the CPU
        r.view.refresh_moved(r.playback);
    }
    let view = &*r.view;
    let pick = |p: egui::Pos2| {
        view.pick_surface(
            lattice,
            [(p.x - rect.min.x) * ppp, (p.y - rect.min.y) * ppp],
            px,
        )
    };
    let hover = response.hover_pos().and_then(pick);
    let spacing = STROKE_SPACING * r.tools.brush.radius;
    if r.tools.grab {
        grab(r, &response, rect, ppp, px, alt, hover);
        r.view.hover = None;
        show_scene(ui, r, rect, px);
        return;
    }
    if response.dragged_by(PointerButton::Primary) && !alt {
        // a pen's pressure where the device reports one (egui's touch force), else full
        let pressure = ui.input(|i| {
            i.events.iter().rev().find_map(|e| match e {
                egui::Event::Touch { force: Some(f), .. } => Some(*f as f64),
                _ => None,
            })
        });
        let (p, ended) = r.tools.painting(Surface::Skin);
        if let Some(s) = ended {
            r.requests.push(Request::CommitStroke(s));
        }
        if let Some(f) = pressure {
            p.pressure = f.clamp(0.0, 1.0);
        }
        // the stroke starts where the button went down, its dabs spaced on the skin
        let from = p.screen.or_else(|| ui.input(|i| i.pointer.press_origin()));
        if let (Some(p0), Some(p1)) = (from, response.interact_pointer_pos()) {
            let dabs = stroke_dabs(
                p0,
                p1,
                p.screen.is_none(),
                |q| pick(q).map(|h| h.world),
                distance,
                spacing,
                p.last_dab,
            );
            p.last_dab = dabs.last().copied().or(p.last_dab);
            p.screen = Some(p1);
            if !dabs.is_empty() {
                r.requests.push(Request::DabsOnSkin(dabs, p.pressure));
            }
        }
    }
    // a click without a drag paints one dab
    if response.clicked_by(PointerButton::Primary) && !alt {
        if let Some(hit) = hover {
            let (p, ended) = r.tools.painting(Surface::Skin);
            if let Some(s) = ended {
                r.requests.push(Request::CommitStroke(s));
            }
            r.requests
                .push(Request::DabsOnSkin(vec![hit.world], p.pressure));
        }
        r.requests.push(Request::EndStroke);
    }
    if response.drag_stopped() {
        r.requests.push(Request::EndStroke);
    }
    r.view.hover = hover;
    show_scene(ui, r, rect, px);
}

/// The 3D view's image, rendered at the end of the frame.
fn show_scene(ui: &mut egui::Ui, r: &mut Rooms, rect: egui::Rect, px: [u32; 2]) {
    let lattice = &r.doc.lattice;
    if let Some(gpu) = r.gpu.as_deref_mut() {
        let map = r.doc.map(r.view.channel).is_some();
        let v = r.view.view(lattice, px, map, r.tools.brush.radius);
        let id = gpu.show(0, px, Draw::Scene(v));
        ui.painter().image(id, rect, FULL_UV, egui::Color32::WHITE);
    }
}

/// The grab tool: a left drag takes the skin under the pointer and pulls it in the plane
/// facing the camera; letting go lets it wobble back.
fn grab(
    r: &mut Rooms,
    response: &egui::Response,
    rect: egui::Rect,
    ppp: f32,
    px: [u32; 2],
    alt: bool,
    hover: Option<marrow_viewer::Pick>,
) {
    let pixel = |p: egui::Pos2| [(p.x - rect.min.x) * ppp, (p.y - rect.min.y) * ppp];
    if response.drag_started_by(PointerButton::Primary) && !alt {
        let start = response
            .interact_pointer_pos()
            .and_then(|p| r.view.pick_surface(&r.doc.lattice, pixel(p), px))
            .or(hover);
        if let Some(hit) = start {
            let tri = r.doc.lattice.geometry.skin.mesh.triangles[hit.triangle as usize];
            let corner = (0..3)
                .max_by(|&a, &b| hit.bary[a].total_cmp(&hit.bary[b]))
                .unwrap_or(0);
            let forward = -r.view.camera.back().as_dvec3();
            r.requests.push(Request::GrabStart {
                vertex: tri[corner] as usize,
                at: r.view.shown(&r.doc.lattice, &hit),
                normal: forward.to_array(),
            });
        }
    } else if response.dragged_by(PointerButton::Primary) && !alt {
        if let Some(p) = response.interact_pointer_pos() {
            let (o, d) = r.view.camera.ray(pixel(p), px);
            r.requests.push(Request::GrabMove(o, d));
        }
    }
    if response.drag_stopped() {
        r.requests.push(Request::GrabEnd);
    }
}

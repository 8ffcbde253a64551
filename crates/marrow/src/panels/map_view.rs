//! The texture-space view of the map: zoom and pan, the UV layout over it, strokes on it.

use egui::{PointerButton, Sense};
use marrow_lattice::MapImage;

use super::{Request, Rooms};
use crate::tools::{distance, stroke_dabs, Surface, STROKE_SPACING};
use crate::view::{clamp_uv_view, FULL_UV};

/// The texels `rect` of the colormapped image of the map at `step` (its pixel (x, y) is
/// the map's (x step, y step): see `marrow_viewer::map_texels_strided`).
pub fn map_image(map: &MapImage, rect: [u32; 4], diverging: bool, step: u32) -> egui::ColorImage {
    let (w, h) = ((rect[2] - rect[0]) as usize, (rect[3] - rect[1]) as usize);
    let pixels = marrow_viewer::map_texels_strided(map, step, rect)
        .into_iter()
        .map(|t| {
            let c = marrow_viewer::colormap_u8(t, diverging);
            egui::Color32::from_rgb(c[0], c[1], c[2])
        })
        .collect();
    egui::ColorImage::new([w, h], pixels)
}

/// The edges of `skin`'s triangles in texture space, as seen through the window `view` (in
/// texture coordinates) on an image of `size` pixels: faint white lines on transparent.
pub fn uv_layout_image(
    skin: &marrow_lattice::Skin,
    view: egui::Rect,
    size: [usize; 2],
) -> egui::ColorImage {
    let (w, h) = (size[0], size[1]);
    let mut pixels = vec![egui::Color32::TRANSPARENT; w * h];
    if !skin.mesh.has_paint_uv() {
        return egui::ColorImage::new(size, pixels);
    }
    let line = egui::Color32::from_rgba_unmultiplied(255, 255, 255, 70);
    let to_px = |uv: [f64; 2]| {
        [
            (uv[0] as f32 - view.min.x) / view.width() * w as f32,
            (uv[1] as f32 - view.min.y) / view.height() * h as f32,
        ]
    };
    for &t in &skin.kept {
        let Some(uv) = skin.mesh.paint_uv(t as usize) else {
            continue;
        };
        let p = uv.map(to_px);
        if p.iter().any(|q| !q[0].is_finite() || !q[1].is_finite()) {
            continue;
        }
        // triangles wholly to one side of the image are skipped
        let outside =
            |k: usize, lo: f32, hi: f32| p.iter().all(|q| q[k] < lo) || p.iter().all(|q| q[k] > hi);
        if outside(0, 0.0, w as f32) || outside(1, 0.0, h as f32) {
            continue;
        }
        for (a, b) in [(p[0], p[1]), (p[1], p[2]), (p[2], p[0])] {
            let steps = (b[0] - a[0])
                .abs()
                .max((b[1] - a[1]).abs())
                .ceil()
                .clamp(1.0, 65_536.0);
            let n = steps as usize;
            for i in 0..=n {
                let s = i as f32 / steps;
                let x = a[0] + s * (b[0] - a[0]);
                let y = a[1] + s * (b[1] - a[1]);
                if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                    pixels[y as usize * w + x as usize] = line;
                }
            }
        }
    }
    egui::ColorImage::new(size, pixels)
}

/// Lays out the map view, `max_side` points square at most.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms, max_side: f32) {
    let lattice = &r.doc.lattice;
    let Some(map) = r.doc.map(r.view.channel) else {
        ui.label("This channel has no image map.");
        return;
    };
    let view_state = &mut *r.view;
    let (mw, mh) = (map.width as f64, map.height as f64);
    if view_state.map_texture.is_none() {
        // a map wider than the GPU's largest texture is shown at every step-th texel
        let max_side = ui
            .ctx()
            .input(|i| i.max_texture_side)
            .min(u32::MAX as usize);
        let step = marrow_viewer::map_step(map, max_side as u32);
        view_state.map_step = step;
        let [w, h] = marrow_viewer::drawn_size(map, step);
        let img = map_image(map, [0, 0, w, h], view_state.diverging, step);
        view_state.map_texture = Some(ui.ctx().load_texture(
            "material map",
            img,
            egui::TextureOptions::NEAREST,
        ));
    }
    ui.horizontal(|ui| {
        ui.label(format!("zoom {:.0}%", 100.0 / view_state.tex_view.width()));
        if ui
            .add_enabled(view_state.tex_view != FULL_UV, egui::Button::new("Fit"))
            .on_hover_text("Show the whole map again.")
            .clicked()
        {
            view_state.tex_view = FULL_UV;
        }
    });
    let w = ui.available_width().min(max_side).max(32.0);
    let tex = view_state.map_texture.as_ref().expect("created above");
    let response = ui
        .add(
            egui::Image::new((tex.id(), egui::vec2(w, w)))
                .uv(view_state.tex_view)
                .sense(Sense::click_and_drag()),
        )
        .on_hover_text(
            "Paint here in texture space (left drag); the wheel zooms, middle drag pans.",
        );
    // zoom about the pointer with the wheel, pan with the middle button
    let rect = response.rect;
    view_state.tex_rect = Some(rect);
    let uv_of =
        |p: egui::Pos2, view: egui::Rect| view.min + ((p - rect.min) / rect.size()) * view.size();
    if let Some(p) = response.hover_pos() {
        let scroll = ui.input_mut(|i| {
            // the wheel zooms the map: the side panel does not scroll under it
            std::mem::take(&mut i.smooth_scroll_delta).y
        });
        if scroll != 0.0 {
            let v = view_state.tex_view;
            let at = uv_of(p, v);
            let size = (v.width() * (-scroll * 0.004).exp()).clamp(1.0 / 64.0, 1.0);
            let min = at - (p - rect.min) / rect.size() * size;
            view_state.tex_view =
                clamp_uv_view(egui::Rect::from_min_size(min, egui::vec2(size, size)));
        }
    }
    if response.dragged_by(PointerButton::Middle) {
        let d = response.drag_delta() / rect.size() * view_state.tex_view.size();
        view_state.tex_view = clamp_uv_view(view_state.tex_view.translate(-d));
    }
    let view = view_state.tex_view;
    let texel_of = |p: egui::Pos2| {
        let uv = uv_of(p, view);
        [uv.x as f64 * mw, uv.y as f64 * mh]
    };
    // the UV layout over the map: every triangle's edges, drawn into a texture of the view's
    // pixel size whenever the view changes (one textured quad per frame however dense the
    // mesh)
    let ppp = ui.ctx().pixels_per_point();
    let px = [
        (rect.width() * ppp).round().max(1.0) as usize,
        (rect.height() * ppp).round().max(1.0) as usize,
    ];
    let key = (view, px);
    if view_state
        .uv_overlay
        .as_ref()
        .is_none_or(|(k, _)| *k != key)
    {
        let img = uv_layout_image(&lattice.geometry.skin, view, px);
        let tex = ui
            .ctx()
            .load_texture("uv layout", img, egui::TextureOptions::NEAREST);
        view_state.uv_overlay = Some((key, tex));
    }
    if let Some((_, tex)) = &view_state.uv_overlay {
        ui.painter_at(rect)
            .image(tex.id(), rect, FULL_UV, egui::Color32::WHITE);
    }
    // the map under the pointer, for S and the status bar
    view_state.texture_hover = response.hover_pos().map(|p| {
        let uv = uv_of(p, view);
        [uv.x as f64, uv.y as f64]
    });
    let radius = r.tools.texture_radius(lattice, Some(map));
    // the brush's reach on the map around the pointer
    if let Some(p) = response.hover_pos() {
        let shown = radius as f32 / mw as f32 / view.width() * rect.width();
        ui.painter_at(rect).circle_stroke(
            p,
            shown,
            egui::Stroke::new(1.0, egui::Color32::from_rgb(255, 220, 80)),
        );
    }
    let paint_at = response
        .interact_pointer_pos()
        .filter(|_| response.dragged_by(PointerButton::Primary) || response.clicked());
    let stopped = response.drag_stopped() || response.clicked();
    if let Some(p1) = paint_at {
        let (p, ended) = r.tools.painting(Surface::Map);
        if let Some(s) = ended {
            r.requests.push(Request::CommitStroke(s));
        }
        // a stroke starts where the button went down (a click: where it was released)
        let from = p
            .screen
            .or_else(|| ui.input(|i| i.pointer.press_origin()))
            .unwrap_or(p1);
        // dabs spaced along the path, as in the 3D view
        let last = p.last_dab.map(|d| [d[0], d[1]]);
        let dabs = stroke_dabs(
            from,
            p1,
            p.screen.is_none(),
            |q| Some(texel_of(q)),
            distance,
            (STROKE_SPACING * radius).max(0.5),
            last,
        );
        if let Some(d) = dabs.last() {
            p.last_dab = Some([d[0], d[1], 0.0]);
        }
        p.screen = Some(p1);
        if !dabs.is_empty() {
            r.requests.push(Request::DabsOnMap(dabs));
        }
    }
    if stopped {
        r.requests.push(Request::EndStroke);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uv_layout_draws_every_edge_through_the_view_window() {
        // one triangle, its corners at texture coordinates (0, 0), (1, 0) and (0, 1)
        let skin = marrow_lattice::Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
            texcoords: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            normals: None,
            vertex_values: None,
            atlas: None,
        }
        .prepare()
        .unwrap();
        let set = |img: &egui::ColorImage, x: usize, y: usize| img.pixels[y * 20 + x].a() > 0;
        let img = uv_layout_image(&skin, FULL_UV, [20, 20]);
        // the two legs along the top and left edges, and the diagonal between them
        assert!(set(&img, 10, 0) && set(&img, 0, 10) && set(&img, 10, 10));
        // nothing inside the triangle or beyond the diagonal
        assert!(!set(&img, 5, 5) && !set(&img, 15, 15));
        let lit = img.pixels.iter().filter(|p| p.a() > 0).count();
        assert!((55..=65).contains(&lit), "{lit} pixels");
        // zoomed on the top-right quarter: only the top edge and the diagonal's part there
        let quarter = egui::Rect::from_min_max(egui::pos2(0.5, 0.0), egui::pos2(1.0, 0.5));
        let img = uv_layout_image(&skin, quarter, [20, 20]);
        assert!(set(&img, 10, 0) && set(&img, 10, 10));
        assert!(!set(&img, 0, 10) && !set(&img, 19, 19));
    }
}

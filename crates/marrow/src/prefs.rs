//! What the window remembers between runs, beside the window's own size and place (which
//! eframe keeps): the brush (its radius as a fraction of the skin's size, so it suits the
//! next mesh too), the colormap, the layout, the file-dialog choice and the `.vdb` packing.
//! Stored as one JSON string under [`KEY`] in eframe's storage
//! (`~/.local/share/marrow/app.ron` on Linux); anything unreadable in it is ignored, field
//! by field, and the defaults stand.

use serde_json::{json, Value};

use crate::app::MarrowApp;
use crate::brush::{Falloff, Mode};
use crate::view::Layout;

/// The storage key.
pub const KEY: &str = "marrow-preferences";

impl MarrowApp {
    /// The preferences as stored.
    pub fn preferences(&self) -> String {
        let b = &self.tools.brush;
        json!({
            "version": 1,
            "brush": {
                "radius_of_size": b.radius / self.doc.lattice.geometry.skin.diagonal.max(1e-300),
                "strength": b.strength,
                "value": b.value,
                "falloff": b.falloff.name(),
                "mode": b.mode.name(),
                "mirror": b.mirror,
            },
            "diverging": self.view.diverging,
            "layout": match self.view.layout {
                Layout::Model => "model",
                Layout::Split => "split",
                Layout::Map => "map",
            },
            "native_dialogs": self.panels.native_dialogs,
            "vdb_zip": self.panels.vdb_zip,
        })
        .to_string()
    }

    /// Takes the stored preferences: each field that reads as valid, the others left.
    pub fn apply_preferences(&mut self, stored: &str) {
        let Ok(v) = serde_json::from_str::<Value>(stored) else {
            return;
        };
        let b = &v["brush"];
        let unit = |x: &Value| x.as_f64().filter(|x| (0.0..=1.0).contains(x));
        let brush = &mut self.tools.brush;
        if let Some(r) = b["radius_of_size"]
            .as_f64()
            .filter(|r| *r > 0.0 && *r <= 1.0)
        {
            brush.radius = r * self.doc.lattice.geometry.skin.diagonal;
        }
        if let Some(s) = unit(&b["strength"]) {
            brush.strength = s;
        }
        if let Some(s) = unit(&b["value"]) {
            brush.value = s;
        }
        if let Some(f) = Falloff::ALL.into_iter().find(|f| b["falloff"] == f.name()) {
            brush.falloff = f;
        }
        if let Some(m) = Mode::ALL.into_iter().find(|m| b["mode"] == m.name()) {
            brush.mode = m;
        }
        match &b["mirror"] {
            Value::Null => brush.mirror = None,
            m => {
                if let Some(a) = m.as_u64().filter(|a| *a < 3) {
                    brush.mirror = Some(a as usize);
                }
            }
        }
        if let Some(d) = v["diverging"].as_bool() {
            self.view.diverging = d;
        }
        match v["layout"].as_str() {
            Some("model") => self.view.layout = Layout::Model,
            Some("split") => self.view.layout = Layout::Split,
            Some("map") => self.view.layout = Layout::Map,
            _ => {}
        }
        // the system's dialogs only where they can open
        if let Some(n) = v["native_dialogs"].as_bool() {
            self.panels.native_dialogs = n && crate::files::native_available();
        }
        if let Some(z) = v["vdb_zip"].as_bool() {
            self.panels.vdb_zip = z;
        }
    }
}

//! The window's side of the paint's texture space: painting a mesh whose own texture
//! coordinates overlap in a generated atlas instead (one undo step).

use super::MarrowApp;
use crate::document::Effect;

impl MarrowApp {
    /// Paints in a texture atlas generated for the skin, every map carried into it
    /// ([`crate::document::Document::paint_in_atlas`]); one undo takes it back.
    pub fn paint_in_atlas(&mut self) {
        self.end_stroke();
        if self.doc.lattice.geometry.skin.mesh.atlas.is_some() {
            return;
        }
        match self.doc.paint_in_atlas() {
            Ok(inverse) => {
                self.history.push(inverse);
                self.refresh(Effect::Scene);
            }
            Err(e) => self.dialogs.error = Some(e.to_string()),
        }
    }
}

//! Where the paint lives on the skin, beyond a mesh's own texture coordinates: a generated
//! atlas in place of coordinates that overlap (mirrored or stacked islands), and a channel
//! started from the mesh's vertex colours.

use marrow_lattice::{Atlas, Channel, MapSource};

use crate::document::{Document, DocumentError};
use crate::history::Action;

impl Document {
    /// Paints in a texture atlas generated for the skin (at the lattice's resolution)
    /// rather than in its own texture coordinates: every image map is carried into the
    /// atlas ([`marrow_lattice::atlas::resample`]), so what is painted stays where it is on
    /// the skin. The mesh keeps its own coordinates for its textures. Returns the change
    /// that takes it back (one undo step).
    pub fn paint_in_atlas(&mut self) -> Result<Action, DocumentError> {
        let g = &self.lattice.geometry;
        let atlas = marrow_lattice::atlas::for_painting(&g.skin, g.settings.resolution);
        let sources = self
            .lattice
            .channels()
            .iter()
            .map(|l| match l.source() {
                MapSource::Image(m) => {
                    let mut new = marrow_lattice::atlas::resample(&g.skin, m, &atlas);
                    new.wrap = m.wrap;
                    MapSource::Image(new)
                }
                other => other.clone(),
            })
            .collect();
        self.set_paint_space(Some(atlas), sources)
    }

    /// Lays the maps out in `atlas` (None: the mesh's own texture coordinates), the
    /// channels painted from `sources` (one a channel). Returns the change that takes it
    /// back.
    pub fn set_paint_space(
        &mut self,
        atlas: Option<Atlas>,
        sources: Vec<MapSource>,
    ) -> Result<Action, DocumentError> {
        let (atlas, sources) = self.lattice_mut().set_paint_space(atlas, sources)?;
        Ok(Action::PaintSpace { atlas, sources })
    }

    /// Adds `channel` painted from the mesh's vertex colours (COLOR_0's first component,
    /// as `marrow bake --map NAME=@COLOR_0` reads them). Returns the change that takes it
    /// back and the channel to show.
    pub fn add_colour_channel(
        &mut self,
        channel: Channel,
    ) -> Result<(Action, usize), DocumentError> {
        let values = self
            .lattice
            .geometry
            .skin
            .mesh
            .vertex_values
            .clone()
            .ok_or(DocumentError::NoVertexColours)?;
        let added = self
            .lattice_mut()
            .add_channel(channel, MapSource::Vertex(values))?;
        Ok((Action::Remove { index: added }, added))
    }
}

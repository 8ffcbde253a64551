//! The document: the lattice with its channels and maps, its name and the file it belongs
//! to; opening, saving and the exports. Nothing here knows about the window.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use marrow_lattice::{Channel, Geometry, Lattice, MapImage, MapSource, Scale, Settings};

use crate::history::Action;

/// Why a document operation failed; each message names the problem and, where there is one,
/// the fix.
#[derive(Debug, thiserror::Error)]
pub enum DocumentError {
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] marrow_io::IoError),
    /// Building the lattice.
    #[error(transparent)]
    Lattice(#[from] marrow_lattice::LatticeError),
    /// A project without channels.
    #[error("{0}: the project has no channel")]
    NoChannel(PathBuf),
    /// An image map on a mesh without texture coordinates.
    #[error("the mesh has no texture coordinates, so an image map cannot be laid on it")]
    NoTexcoords,
    /// A vertex-colour channel on a mesh without COLOR_0.
    #[error("the mesh has no COLOR_0 vertex colours to start a channel from; paint an image map instead")]
    NoVertexColours,
    /// A map operation on a channel without an image map.
    #[error("this channel has no image map")]
    NoImageMap,
    /// Encoding an image.
    #[error("the image could not be encoded: {0}")]
    Image(#[from] image::ImageError),
    /// A background job's thread died.
    #[error("{0} stopped unexpectedly; the document is unchanged")]
    Lost(&'static str),
}

/// The unpainted stiffness channel a mesh opens with.
pub fn default_channel() -> Channel {
    Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).expect("valid channel")
}

/// Whether `path` names a project file.
pub fn is_project_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("marrow"))
}

/// Reads a project (.marrow) or a mesh and bakes its lattice (a mesh with an unpainted
/// stiffness channel: a 1024 x 1024 map on its own texture coordinates, or a map on a
/// texture atlas generated for it where it has none).
pub fn load(path: &Path) -> Result<Loaded, DocumentError> {
    load_at(path, None)
}

/// [`load`], a mesh baked at `resolution` sites along its longest axis where given (a
/// project keeps its own).
pub fn load_at(path: &Path, resolution: Option<u32>) -> Result<Loaded, DocumentError> {
    if is_project_path(path) {
        let p = marrow_io::open_project(path)?;
        if p.channels.is_empty() {
            return Err(DocumentError::NoChannel(path.to_owned()));
        }
        Ok(Loaded {
            lattice: Lattice::assemble(
                for_painting(Geometry::build(p.mesh, p.settings)?),
                p.d_max,
                p.channels,
            )?,
            rig: p.rig,
            simulation: p.simulation,
        })
    } else {
        let (mesh, _, rig) = marrow_io::load_mesh_rig(path)?;
        from_mesh(mesh, rig, resolution)
    }
}

/// A mesh as opening it gives it: baked at `resolution` (or the one `marrow info`
/// suggests), with an unpainted stiffness channel on its own texture coordinates, or on a
/// texture atlas generated for painting where they do not lay out every triangle.
pub fn from_mesh(
    mesh: marrow_lattice::Mesh,
    rig: Option<marrow_sim::Rig>,
    resolution: Option<u32>,
) -> Result<Loaded, DocumentError> {
    // the resolution `marrow info` suggests: limbs a few sites deep
    let (lo, hi) = mesh.positions.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                [0, 1, 2].map(|k| lo[k].min(p[k])),
                [0, 1, 2].map(|k| hi[k].max(p[k])),
            )
        },
    );
    let resolution = resolution.unwrap_or_else(|| marrow_lattice::suggested_resolution(lo, hi));
    let settings = Settings {
        resolution,
        ..Default::default()
    };
    let mut geometry = Geometry::build(mesh, settings)?;
    if needs_atlas(&geometry.skin) {
        let atlas = marrow_lattice::atlas::for_painting(&geometry.skin, resolution);
        geometry.set_atlas(Some(atlas))?;
    }
    let source = match paint_map_size(&geometry.skin.mesh) {
        Some([w, h]) => MapSource::Image(MapImage::filled(w, h, 0.5)),
        None => MapSource::None,
    };
    Ok(Loaded {
        lattice: Lattice::assemble(for_painting(geometry), None, [(default_channel(), source)])?,
        rig: rig.filter(|r| r.has_skeleton() || r.is_animated()),
        simulation: None,
    })
}

/// Whether a skin is painted in a generated atlas: it has no texture coordinates, or some
/// of its triangles lack them (a part without TEXCOORD_0).
pub fn needs_atlas(skin: &marrow_lattice::Skin) -> bool {
    skin.mesh.atlas.is_none()
        && skin.kept.iter().any(|&t| {
            skin.mesh
                .paint_uv(t as usize)
                .is_none_or(|q| q.iter().flatten().any(|x| !x.is_finite()))
        })
}

/// The size of a new image map on `mesh`: its generated atlas's, 1024 x 1024 on its own
/// texture coordinates, None where it has neither.
pub fn paint_map_size(mesh: &marrow_lattice::Mesh) -> Option<[u32; 2]> {
    match (&mesh.atlas, &mesh.texcoords) {
        (Some(a), _) => Some(a.size),
        (None, Some(_)) => Some([1024, 1024]),
        (None, None) => None,
    }
}

/// A baked geometry with the index its brush strokes' updates walk made now, on the
/// loading thread, so that the first stroke does not wait for it.
pub fn for_painting(geometry: Geometry) -> Geometry {
    geometry.prepare_updates();
    geometry
}

/// What opening a file gives: the lattice, the rig of a mesh with a skeleton or clips, and
/// a project's simulation settings.
pub struct Loaded {
    /// The lattice.
    pub lattice: Lattice,
    /// The rig the simulation plays.
    pub rig: Option<marrow_sim::Rig>,
    /// The simulation's settings and clip, from a project.
    pub simulation: Option<(marrow_sim::SimSettings, Option<usize>)>,
}

/// Sites along the built-in character's longest axis: its belly is 15 sites deep front to
/// back, its thighs 9 across.
pub const DEFAULT_RESOLUTION: u32 = 80;

/// The built-in default character ([`crate::character`]) at N = 80 with its default
/// stiffness paint (map 512 x 512: a soft belly and seat, firmer limbs).
pub fn default_lattice() -> Lattice {
    let settings = Settings {
        resolution: DEFAULT_RESOLUTION,
        ..Default::default()
    };
    Lattice::assemble(
        for_painting(
            Geometry::build(crate::character::mesh(), settings)
                .expect("the default character bakes"),
        ),
        None,
        [(
            default_channel(),
            MapSource::Image(crate::character::default_paint(512)),
        )],
    )
    .expect("the default channel")
}

/// The built-in character as a document: [`default_lattice`] and its rig.
pub fn default_document() -> Document {
    let mut d = Document::new(default_lattice(), "default character".into());
    d.rig = Some(crate::character::rig());
    d
}

/// What the GPU must upload after a change of the lattice: a rectangle of the channel's
/// map, and the box of sites whose values changed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Upload {
    /// The channel whose map changed.
    pub channel: usize,
    /// Texel rectangle `[x0, y0, x1, y1)` of that map.
    pub rect: Option<[u32; 4]>,
    /// Box of lattice sites whose values changed.
    pub field_box: Option<([usize; 3], [usize; 3])>,
    /// Ranks of the sites whose values changed (the simulation takes them).
    pub changed: Vec<u32>,
}

/// What the window must refresh after a change of the document.
#[derive(Debug, PartialEq)]
pub enum Effect {
    /// Texels of a channel's map changed: they go through the incremental update.
    Texels {
        /// The channel.
        channel: usize,
        /// The texels.
        texels: Vec<u32>,
    },
    /// Every value may have changed (d_max): the field is shown again.
    Field,
    /// Show this channel: its definition, map or place changed.
    Channel(usize),
    /// The geometry is to be rebaked with these settings.
    Rebake(Settings),
    /// The skin's texture space changed (a generated atlas laid on or taken off): the
    /// scene is drawn again and the simulation rebuilt.
    Scene,
}

/// The open document.
pub struct Document {
    /// The lattice and its channels, shared with a lattice export that reads it on a thread
    /// while it runs (the window's edits wait for it: [`Document::lattice_mut`]).
    pub lattice: Arc<Lattice>,
    /// The name shown in the title bar.
    pub name: String,
    /// Where it was last saved or opened as a project.
    pub project_path: Option<PathBuf>,
    /// The skeleton and clips the simulation plays (None: pins and a shake).
    pub rig: Option<marrow_sim::Rig>,
    /// The simulation's settings and clip as last saved or opened (the timeline keeps the
    /// live ones and hands them over before a save).
    pub simulation: Option<(marrow_sim::SimSettings, Option<usize>)>,
    /// The share of the painted texels another part of the skin paints too, through the
    /// mesh's own texture coordinates (mirrored or stacked islands), where it is at least
    /// [`marrow_lattice::atlas::OVERLAP_REPORTED`]: the status line says so.
    pub uv_overlap: Option<f64>,
}

/// [`marrow_lattice::atlas::uv_overlap`] of a lattice's mesh's own texture coordinates,
/// where it is worth reporting.
fn reported_overlap(lattice: &Lattice) -> Option<f64> {
    marrow_lattice::atlas::uv_overlap(&lattice.geometry.skin)
        .filter(|&o| o >= marrow_lattice::atlas::OVERLAP_REPORTED)
}

impl Document {
    /// A document of `lattice` with no file yet.
    pub fn new(lattice: Lattice, name: String) -> Document {
        Document {
            uv_overlap: reported_overlap(&lattice),
            lattice: Arc::new(lattice),
            name,
            project_path: None,
            rig: None,
            simulation: None,
        }
    }

    /// The document read from `path`: its name the file's, its project path set when it is
    /// a project.
    pub fn opened(path: &Path, loaded: Loaded) -> Document {
        Document {
            uv_overlap: reported_overlap(&loaded.lattice),
            lattice: Arc::new(loaded.lattice),
            name: file_name(path, "document"),
            project_path: is_project_path(path).then(|| path.to_owned()),
            rig: loaded.rig,
            simulation: loaded.simulation,
        }
    }

    /// The lattice, to change. A lattice export reading it on a thread holds it while it
    /// runs: the window holds its edits back until the export ends, and a change that
    /// comes meanwhile all the same waits here for the export to let go of it (the
    /// lattice is never copied for an export).
    pub fn lattice_mut(&mut self) -> &mut Lattice {
        // only the window's thread makes the exports' handles, so none appears once they
        // are all gone
        while Arc::strong_count(&self.lattice) > 1 {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        Arc::get_mut(&mut self.lattice).expect("no export holds the lattice")
    }

    /// Replaces the lattice (a rebake's result); an export reading the old one goes on
    /// with it.
    pub fn set_lattice(&mut self, lattice: Lattice) {
        self.lattice = Arc::new(lattice);
    }

    /// The document as a project.
    pub fn project(&self) -> marrow_io::Project {
        marrow_io::Project {
            mesh: self.lattice.geometry.skin.mesh.clone(),
            settings: self.lattice.geometry.settings,
            d_max: self.lattice.d_max_setting(),
            channels: self.channels(),
            rig: self.rig.clone(),
            simulation: self.simulation.clone(),
        }
    }

    /// The channels with their sources, in order.
    pub fn channels(&self) -> Vec<(Channel, MapSource)> {
        self.lattice
            .channels()
            .iter()
            .map(|c| (c.channel.clone(), c.source().clone()))
            .collect()
    }

    /// Saves the document as a project (atomically) and makes `path` its file.
    pub fn save_to(&mut self, path: &Path) -> Result<(), DocumentError> {
        marrow_io::save_project(path, &self.project())?;
        self.project_path = Some(path.to_owned());
        self.name = file_name(path, "project");
        Ok(())
    }

    /// Channel `channel`'s image map, if it has one.
    pub fn map(&self, channel: usize) -> Option<&MapImage> {
        match self.lattice.source(channel) {
            Ok(MapSource::Image(img)) => Some(img),
            _ => None,
        }
    }

    /// Carries the changed texels of channel `channel`'s map (inside `rect`, computed when
    /// not given) into the lattice (the incremental update); returns what the GPU must
    /// upload.
    pub fn paint(
        &mut self,
        channel: usize,
        texels: Vec<u32>,
        rect: Option<[u32; 4]>,
    ) -> Result<Upload, DocumentError> {
        let rect = rect.or_else(|| {
            self.map(channel)
                .and_then(|map| crate::brush::bounds(map, texels.iter().copied()))
        });
        let report = self
            .lattice_mut()
            .update(channel, &marrow_lattice::Dirty::Texels(texels))?;
        Ok(Upload {
            channel,
            rect,
            field_box: report.bounds(&self.lattice.geometry),
            changed: report.changed,
        })
    }

    /// Applies a change taken from the history (an undo or a redo); `settings` are the
    /// lattice settings the document has now (a rebake's under way). Returns the change that
    /// takes it back and what the window must refresh; None where it no longer applies.
    pub fn apply(&mut self, a: Action, settings: Settings) -> Option<(Action, Effect)> {
        let lat = self.lattice_mut();
        Some(match a {
            Action::Paint(mut s) => {
                let Ok(MapSource::Image(map)) = lat.source_mut(s.channel) else {
                    return None;
                };
                let texels = s.swap(map);
                let channel = s.channel;
                (Action::Paint(s), Effect::Texels { channel, texels })
            }
            Action::Settings(target) => (Action::Settings(settings), Effect::Rebake(target)),
            Action::DMax(d) => {
                let current = lat.d_max_setting();
                lat.set_d_max(d).ok()?;
                (Action::DMax(current), Effect::Field)
            }
            Action::Channel { index, channel } => {
                let current = lat.channels().get(index)?.channel.clone();
                lat.set_channel(index, channel).ok()?;
                let inverse = Action::Channel {
                    index,
                    channel: current,
                };
                (inverse, Effect::Channel(index))
            }
            Action::Insert {
                index,
                channel,
                source,
            } => {
                lat.insert_channel(index, channel, source).ok()?;
                (Action::Remove { index }, Effect::Channel(index))
            }
            Action::Remove { index } => {
                if lat.channels().len() < 2 {
                    return None;
                }
                let layer = lat.remove_channel(index).ok()?;
                let n = lat.channels().len();
                let inverse = Action::Insert {
                    index,
                    channel: layer.channel.clone(),
                    source: layer.source().clone(),
                };
                (inverse, Effect::Channel(index.saturating_sub(1).min(n - 1)))
            }
            Action::PaintSpace { atlas, sources } => {
                let (atlas, sources) = lat.set_paint_space(atlas, sources).ok()?;
                (Action::PaintSpace { atlas, sources }, Effect::Scene)
            }
            Action::Source { index, source } => {
                let current = lat.source(index).ok()?.clone();
                lat.set_source(index, source).ok()?;
                let inverse = Action::Source {
                    index,
                    source: current,
                };
                (inverse, Effect::Channel(index))
            }
        })
    }

    /// Changes channel `index` to `channel` or, with `add`, adds `channel` with an unpainted
    /// map the size of channel `index`'s. Returns the change that takes it back and the
    /// channel to show.
    pub fn edit_channel(
        &mut self,
        index: usize,
        channel: Channel,
        add: bool,
    ) -> Result<(Action, usize), DocumentError> {
        if add {
            let size = match self.map(index) {
                Some(m) => Some([m.width, m.height]),
                None => paint_map_size(&self.lattice.geometry.skin.mesh),
            };
            let source = match size {
                Some([w, h]) => MapSource::Image(MapImage::filled(w, h, 0.0)),
                None => MapSource::None,
            };
            let added = self.lattice_mut().add_channel(channel, source)?;
            Ok((Action::Remove { index: added }, added))
        } else {
            let old = self.lattice.channels()[index].channel.clone();
            self.lattice_mut().set_channel(index, channel)?;
            Ok((
                Action::Channel {
                    index,
                    channel: old,
                },
                index,
            ))
        }
    }

    /// Makes `img` channel `channel`'s map in place of one of another size (or none): its
    /// wrap mode kept. Returns the change that takes it back.
    pub fn replace_map(
        &mut self,
        channel: usize,
        mut img: MapImage,
    ) -> Result<Action, DocumentError> {
        if !self.lattice.geometry.skin.mesh.has_paint_uv() {
            return Err(DocumentError::NoTexcoords);
        }
        if let Some(m) = self.map(channel) {
            img.wrap = m.wrap;
        }
        let old = self.lattice.source(channel)?.clone();
        self.lattice_mut()
            .set_source(channel, MapSource::Image(img))?;
        Ok(Action::Source {
            index: channel,
            source: old,
        })
    }

    /// The same channels laid on a new geometry (a rebake's result).
    pub fn relaid(&self, geometry: Geometry) -> Result<Lattice, DocumentError> {
        Ok(Lattice::assemble(
            geometry,
            self.lattice.d_max_setting(),
            self.channels(),
        )?)
    }

    /// Writes channel `channel`'s map as a 16-bit grey PNG (atomically).
    pub fn export_map(&self, channel: usize, path: &Path) -> Result<(), DocumentError> {
        let map = self.map(channel).ok_or(DocumentError::NoImageMap)?;
        let img =
            image::ImageBuffer::<image::Luma<u16>, _>::from_fn(map.width, map.height, |x, y| {
                image::Luma([
                    (map.texels[(x + map.width * y) as usize].clamp(0.0, 1.0) * 65535.0).round()
                        as u16,
                ])
            });
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, image::ImageFormat::Png)?;
        Ok(marrow_io::write_atomic(path, |w| {
            w.write_all(bytes.get_ref())
        })?)
    }
}

/// Writes the export of `lattice` the file name's extension names (the writers of `marrow
/// bake`), a `.vdb`'s leaves packed as `vdb` says.
pub fn export_lattice(
    lattice: &Lattice,
    path: &Path,
    vdb: marrow_io::VdbCompression,
) -> Result<(), DocumentError> {
    let sites = marrow_io::LatticeSites::new(lattice, &[]);
    Ok(marrow_io::export_with(path, &sites, vdb)?)
}

/// The file name of `path` for display (`fallback` when it has none).
pub fn file_name(path: &Path, fallback: &str) -> String {
    path.file_name()
        .map_or(fallback.into(), |n| n.to_string_lossy().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A change of the lattice waits for an export that reads it to let go of it: the
    /// export's thread marks that it is done before it drops its handle, and the change
    /// finds the mark.
    #[test]
    fn a_change_waits_for_the_export_reading_the_lattice() {
        use std::sync::atomic::{AtomicBool, Ordering};
        let mut doc = Document::new(
            Lattice::assemble(
                Geometry::build(
                    marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 16, 8),
                    Settings {
                        resolution: 12,
                        ..Default::default()
                    },
                )
                .unwrap(),
                None,
                [(default_channel(), MapSource::None)],
            )
            .unwrap(),
            "sphere".into(),
        );
        let held = Arc::clone(&doc.lattice);
        let done = Arc::new(AtomicBool::new(false));
        let mark = Arc::clone(&done);
        let reader = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(30));
            mark.store(true, Ordering::SeqCst);
            drop(held);
        });
        doc.lattice_mut().set_d_max(Some(2)).unwrap();
        assert!(
            done.load(Ordering::SeqCst),
            "the change came before the export ended"
        );
        reader.join().unwrap();
        assert_eq!(doc.lattice.d_max_setting(), Some(2));
    }

    /// A mesh opens at the suggested resolution (`marrow info`'s), or at the one asked for
    /// (`marrow MESH --resolution N`); a project keeps its own.
    #[test]
    fn a_mesh_opens_at_the_suggested_resolution_or_the_one_asked_for() {
        let dir = std::env::temp_dir().join(format!("marrow-doc-res-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let obj = dir.join("tetra.obj");
        std::fs::write(
            &obj,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        )
        .unwrap();
        let res = |l: &Loaded| l.lattice.geometry.settings.resolution;
        assert_eq!(
            res(&load(&obj).unwrap()),
            48,
            "the unit tetrahedron's suggestion"
        );
        assert_eq!(res(&load_at(&obj, Some(20)).unwrap()), 20);
        let project = dir.join("tetra.marrow");
        let mut doc = Document::new(load_at(&obj, Some(20)).unwrap().lattice, "tetra".into());
        doc.save_to(&project).unwrap();
        assert_eq!(
            res(&load_at(&project, Some(30)).unwrap()),
            20,
            "the project's own"
        );
    }

    #[test]
    fn a_failed_project_load_names_the_file_and_a_mesh_opens_with_the_default_channel() {
        let dir = std::env::temp_dir().join(format!("marrow-doc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("broken.marrow");
        std::fs::write(&bad, b"not a project").unwrap();
        let e = load(&bad).err().expect("refused").to_string();
        assert!(e.contains("broken.marrow"), "{e}");
        let lat = default_lattice();
        assert_eq!(lat.channels().len(), 1);
        assert_eq!(lat.channels()[0].channel, default_channel());
        let doc = Document::opened(
            &dir.join("x.marrow"),
            Loaded {
                lattice: lat,
                rig: None,
                simulation: None,
            },
        );
        assert_eq!(doc.name, "x.marrow");
        assert!(doc.project_path.is_some());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_change_applied_gives_back_its_inverse_and_what_to_refresh() {
        let mut doc = Document::new(default_lattice(), "d".into());
        let settings = doc.lattice.geometry.settings;
        let density =
            Channel::new("density", "kg/m3", 1000.0, 900.0, 1100.0, Scale::Linear).unwrap();
        let (undo, shown) = doc.edit_channel(0, density, true).unwrap();
        assert_eq!(shown, 1);
        assert_eq!(doc.lattice.channels().len(), 2);
        // undoing the addition removes it and shows the channel before it
        let (redo, effect) = doc.apply(undo, settings).unwrap();
        assert_eq!(effect, Effect::Channel(0));
        assert_eq!(doc.lattice.channels().len(), 1);
        // redoing puts it back, map and all
        let (_, effect) = doc.apply(redo, settings).unwrap();
        assert_eq!(effect, Effect::Channel(1));
        assert_eq!(doc.lattice.channels()[1].channel.name, "density");
        assert!(doc.map(1).is_some());
        // the last channel cannot be removed
        doc.apply(Action::Remove { index: 1 }, settings).unwrap();
        assert!(doc.apply(Action::Remove { index: 0 }, settings).is_none());
        // a settings change asks for a rebake and gives back the settings it replaces
        let mut other = settings;
        other.resolution = 32;
        let (back, effect) = doc.apply(Action::Settings(other), settings).unwrap();
        assert_eq!(effect, Effect::Rebake(other));
        assert!(matches!(back, Action::Settings(s) if s == settings));
    }
}

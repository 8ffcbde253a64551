//! The brush tool: its settings, its state (ready, or painting a stroke with everything the
//! stroke needs), and the dab path, which goes one way: the pointer's positions become dabs
//! (`stroke_dabs`), a dab writes the map and says what it changed (`Dab`), the document
//! carries that into the lattice and says what the GPU must upload (`Document::paint`).

use marrow_lattice::{Lattice, MapImage, MapSource};
use marrow_viewer::Picker;

use crate::brush::{self, Brush, Mode};
use crate::history::Stroke;

/// Distance between the dabs of a stroke, as a share of the brush radius.
pub const STROKE_SPACING: f64 = 0.25;

/// The screen step, in points, at which a stroke's path is followed.
const STROKE_STEP_PX: f32 = 1.5;

/// At most this many screen steps are followed in one frame.
const MAX_STROKE_STEPS: usize = 2048;

/// The dabs of a stroke between two pointer positions (screen points): the path from `p0` to
/// `p1` is followed in steps of [`STROKE_STEP_PX`] (its start too when the stroke begins
/// there), and a dab goes at each point `at` finds on the canvas that lies `spacing` or more
/// from the last dab (Blender's "space" stroke): fast strokes leave no gaps, a resting pointer
/// adds nothing, and a path leaving the canvas paints up to its edge.
pub fn stroke_dabs<P: Copy>(
    p0: egui::Pos2,
    p1: egui::Pos2,
    first: bool,
    mut at: impl FnMut(egui::Pos2) -> Option<P>,
    dist: impl Fn(P, P) -> f64,
    spacing: f64,
    mut last: Option<P>,
) -> Vec<P> {
    let n = (((p1 - p0).length() / STROKE_STEP_PX).ceil() as usize).min(MAX_STROKE_STEPS);
    let mut dabs = Vec::new();
    for i in (if first { 0 } else { 1 })..=n {
        let t = if n == 0 { 1.0 } else { i as f32 / n as f32 };
        let Some(q) = at(p0 + (p1 - p0) * t) else {
            continue;
        };
        if last.is_none_or(|l| dist(l, q) >= spacing) {
            dabs.push(q);
            last = Some(q);
        }
    }
    dabs
}

/// Euclidean distance.
pub fn distance<const N: usize>(a: [f64; N], b: [f64; N]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Where a stroke is painted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// On the skin in the 3D view.
    Skin,
    /// On the map in the texture view.
    Map,
}

/// A stroke under way.
#[derive(Debug)]
pub struct Painting {
    /// Where it is painted.
    pub surface: Surface,
    /// The last dab: a world point on the skin, or texel coordinates (and 0) on the map.
    pub last_dab: Option<[f64; 3]>,
    /// Where the pointer's path was last followed to (screen).
    pub screen: Option<egui::Pos2>,
    /// The pen's last pressure (1 without a pen).
    pub pressure: f64,
    /// The undo record of what it changed so far.
    pub record: Option<Stroke>,
}

/// The brush tool's state.
#[derive(Debug, Default)]
pub enum ToolState {
    /// No stroke under way.
    #[default]
    Ready,
    /// A stroke under way.
    Painting(Painting),
}

/// The brush and its state.
#[derive(Debug, Default)]
pub struct Tools {
    /// Brush settings.
    pub brush: Brush,
    /// Ready or painting.
    pub state: ToolState,
    /// The modifier keys held this frame.
    pub modifiers: egui::Modifiers,
    /// The grab tool instead of the brush: left drag pulls the skin (the simulation follows).
    pub grab: bool,
}

impl Tools {
    /// The stroke under way on `surface`, begun if there is none (a stroke on the other
    /// surface is ended first: its record is returned).
    pub fn painting(&mut self, surface: Surface) -> (&mut Painting, Option<Stroke>) {
        let mut ended = None;
        if !matches!(&self.state, ToolState::Painting(p) if p.surface == surface) {
            ended = self.end_stroke();
            self.state = ToolState::Painting(Painting {
                surface,
                last_dab: None,
                screen: None,
                pressure: 1.0,
                record: None,
            });
        }
        let ToolState::Painting(p) = &mut self.state else {
            unreachable!("set above")
        };
        (p, ended)
    }

    /// Ends the stroke under way; returns its undo record if it changed anything.
    pub fn end_stroke(&mut self) -> Option<Stroke> {
        match std::mem::take(&mut self.state) {
            ToolState::Painting(p) => p.record.filter(|s| !s.is_empty()),
            ToolState::Ready => None,
        }
    }

    /// Whether a stroke under way has changed something (the document is modified).
    pub fn has_unsaved_stroke(&self) -> bool {
        matches!(&self.state, ToolState::Painting(p) if p.record.as_ref().is_some_and(|s| !s.is_empty()))
    }

    /// The brush with the held modifier keys applied (as in Blender): Shift smooths, Ctrl
    /// inverts (add and subtract swap, set and erase-to-default swap).
    pub fn effective_brush(&self) -> Brush {
        let mut b = self.brush;
        if self.modifiers.shift {
            b.mode = Mode::Smooth;
        } else if self.modifiers.command {
            b.mode = match b.mode {
                Mode::Add => Mode::Subtract,
                Mode::Subtract => Mode::Add,
                Mode::Set => Mode::Erase,
                Mode::Erase => Mode::Set,
                Mode::Smooth => Mode::Smooth,
            };
        }
        b
    }

    /// The texture-space brush radius in texels of `map`: the 3D brush's share of the skin's
    /// diagonal, as a share of the map's width, doubled.
    pub fn texture_radius(&self, lattice: &Lattice, map: Option<&MapImage>) -> f64 {
        let diag = lattice.geometry.skin.diagonal;
        map.map_or(0.0, |m| 2.0 * self.brush.radius / diag * m.width as f64)
    }
}

/// What a dab (or a fill, an import, an undo) changed in a channel's map.
#[derive(Debug, Clone, Default)]
pub struct Dab {
    /// The channel.
    pub channel: usize,
    /// The changed texels with their values before.
    pub before: crate::brush::Before,
    /// Their bounding rectangle `[x0, y0, x1, y1)` on the map (None: nothing changed).
    pub rect: Option<[u32; 4]>,
}

impl Dab {
    fn new(lattice: &Lattice, channel: usize, before: crate::brush::Before) -> Dab {
        let rect = match lattice.source(channel) {
            Ok(MapSource::Image(map)) => brush::bounds(map, before.keys().copied()),
            _ => None,
        };
        Dab {
            channel,
            before,
            rect,
        }
    }

    /// Whether it changed nothing.
    pub fn is_empty(&self) -> bool {
        self.before.is_empty()
    }
}

/// The map value `t` of channel `c`'s default.
fn default_t(lattice: &Lattice, channel: usize) -> f64 {
    let d = &lattice.channels()[channel].channel;
    ((d.to_work(d.default) - d.to_work(d.min)) / d.work_range()).clamp(0.0, 1.0)
}

/// One dab of `brush` at a point on the skin, on channel `channel`'s map.
pub fn dab_skin(
    lattice: &mut Lattice,
    picker: &Picker,
    channel: usize,
    brush: &Brush,
    centre: [f64; 3],
    pressure: f64,
) -> Dab {
    let default_t = default_t(lattice, channel);
    // the map is taken out for the dab, so the skin can be read while it is written
    let Ok(MapSource::Image(slot)) = lattice.source_mut(channel) else {
        return Dab::default();
    };
    let mut map = std::mem::replace(slot, MapImage::filled(1, 1, 0.0));
    let before = brush::dab(
        &lattice.geometry.skin,
        picker.bvh(),
        &mut map,
        brush,
        centre,
        pressure,
        default_t,
    );
    if let Ok(MapSource::Image(slot)) = lattice.source_mut(channel) {
        *slot = map;
    }
    Dab::new(lattice, channel, before)
}

/// One texture-space dab at texel coordinates `c` with a radius of `radius` texels.
pub fn dab_map(
    lattice: &mut Lattice,
    channel: usize,
    brush: &Brush,
    c: [f64; 2],
    radius: f64,
) -> Dab {
    let default_t = default_t(lattice, channel);
    let Ok(MapSource::Image(map)) = lattice.source_mut(channel) else {
        return Dab::default();
    };
    let before = brush::dab_texture(map, brush, c, radius, 1.0, default_t);
    Dab::new(lattice, channel, before)
}

/// Sets every texel of channel `channel`'s map to `values(i)` (a fill, an import of the same
/// size); returns what changed.
pub fn fill(lattice: &mut Lattice, channel: usize, values: impl Fn(usize) -> f32) -> Dab {
    let Ok(MapSource::Image(map)) = lattice.source_mut(channel) else {
        return Dab::default();
    };
    let mut before = crate::brush::Before::default();
    for (i, t) in map.texels.iter_mut().enumerate() {
        let v = values(i);
        if t.to_bits() != v.to_bits() {
            before.insert(i as u32, *t);
            *t = v;
        }
    }
    Dab::new(lattice, channel, before)
}

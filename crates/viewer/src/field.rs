//! What the interior views show: a lattice field as texels of the 3D field texture.

use marrow_lattice::Lattice;

/// A lattice field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// A channel's final value.
    Value(usize),
    /// A channel's propagated value (grey where undefined).
    Propagated(usize),
    /// Surface distance.
    Distance,
    /// Normals as colour (x, y, z to r, g, b).
    Normal,
    /// dot(m, n).
    Influence,
    /// Boundary sites and interior sites.
    Boundary,
}

impl Field {
    /// From the command line's names: distance, normal, influence, boundary, value[:CHANNEL],
    /// propagated[:CHANNEL] (channel by name; the first without one).
    pub fn parse(s: &str, lattice: &Lattice) -> Option<Field> {
        let (kind, ch) = s.split_once(':').map_or((s, None), |(a, b)| (a, Some(b)));
        let channel = || match ch {
            Some(name) => lattice.channel_index(name),
            None => (!lattice.channels().is_empty()).then_some(0),
        };
        Some(match kind {
            "distance" => Field::Distance,
            "normal" => Field::Normal,
            "influence" => Field::Influence,
            "boundary" => Field::Boundary,
            "value" => Field::Value(channel()?),
            "propagated" => Field::Propagated(channel()?),
            _ => return None,
        })
    }

    /// Whether the field is shown as colour directly (normals, boundary) or through a colormap.
    pub fn is_rgb(self) -> bool {
        matches!(self, Field::Normal | Field::Boundary)
    }
}

/// What a legend shows for a field: the colormap spans `min..max` (in ln where `log`).
#[derive(Debug, Clone, PartialEq)]
pub struct Legend {
    /// Name of the field.
    pub label: String,
    /// Value at the colormap's start.
    pub min: f64,
    /// Value at its end.
    pub max: f64,
    /// Unit.
    pub unit: String,
    /// Logarithmic scale.
    pub log: bool,
}

/// The legend of a field.
pub fn legend(lat: &Lattice, field: Field) -> Legend {
    let ch = |c: usize, what: &str| {
        let d = &lat.channels()[c].channel;
        Legend {
            label: format!("{} ({what})", d.name),
            min: d.min,
            max: d.max,
            unit: d.unit.clone(),
            log: d.scale == marrow_lattice::Scale::Log,
        }
    };
    let plain = |label: &str, min: f64, max: f64| Legend {
        label: label.into(),
        min,
        max,
        unit: String::new(),
        log: false,
    };
    match field {
        Field::Value(c) => ch(c, "value"),
        Field::Propagated(c) => ch(c, "propagated"),
        Field::Distance => plain(
            "surface distance",
            1.0,
            lat.geometry.largest_distance().max(2) as f64,
        ),
        Field::Influence => plain("influence", 0.0, 1.0),
        Field::Normal => plain("normal", -1.0, 1.0),
        Field::Boundary => plain("boundary", 0.0, 1.0),
    }
}

/// The texel of an occupied rank: rgb (or r through the colormap, in [0, 1]) and a = 1, or
/// a = 0.5 where the field is undefined.
pub fn texel(lat: &Lattice, field: Field, rank: usize) -> [f32; 4] {
    Texels::new(lat, field).at(rank)
}

/// [`texel`] for many ranks of one field, with what is the same for every rank worked out
/// once: a log channel's range and default were four logarithms a texel (the dab bench's
/// upload went from 0.49-0.60 to 0.32-0.40 ms without them).
struct Texels<'a> {
    lat: &'a Lattice,
    field: Field,
    /// The channel's min and the width of its range in the working space, and its default.
    min: f64,
    range: f64,
    default: f64,
    /// The largest distance the colormap spans.
    top: f32,
}

impl<'a> Texels<'a> {
    fn new(lat: &'a Lattice, field: Field) -> Texels<'a> {
        let (min, range, default) = match field {
            Field::Value(c) | Field::Propagated(c) => {
                let d = &lat.channels()[c].channel;
                (d.to_work(d.min), d.work_range(), d.default_work())
            }
            _ => (0.0, 1.0, 0.0),
        };
        Texels {
            lat,
            field,
            min,
            range,
            default,
            top: lat.geometry.largest_distance().max(2) as f32,
        }
    }

    #[inline]
    fn at(&self, rank: usize) -> [f32; 4] {
        let (lat, g) = (self.lat, &self.lat.geometry);
        let t_of = |work: f64| ((work - self.min) / self.range) as f32;
        match self.field {
            Field::Value(c) => [
                t_of(lat.value_work_given(c, rank, self.default)),
                0.0,
                0.0,
                1.0,
            ],
            Field::Propagated(c) => {
                let p = lat.propagated_work(c, rank);
                if p.is_nan() {
                    [0.0, 0.0, 0.0, 0.5]
                } else {
                    [t_of(p), 0.0, 0.0, 1.0]
                }
            }
            Field::Distance => [
                (g.distance(rank) as f32 - 1.0) / (self.top - 1.0),
                0.0,
                0.0,
                1.0,
            ],
            Field::Influence => [g.influence(rank), 0.0, 0.0, 1.0],
            Field::Normal => {
                let n = g.normal(rank);
                [n[0] * 0.5 + 0.5, n[1] * 0.5 + 0.5, n[2] * 0.5 + 0.5, 1.0]
            }
            Field::Boundary => {
                if g.distance(rank) == 1 {
                    [0.93, 0.42, 0.25, 1.0]
                } else {
                    [0.75, 0.75, 0.72, 1.0]
                }
            }
        }
    }
}

/// Texels of the box `lo..=hi` (site coordinates), x fastest; zero outside the skin.
pub fn texels_in_box(lat: &Lattice, field: Field, lo: [usize; 3], hi: [usize; 3]) -> Vec<[f32; 4]> {
    texels_strided(lat, field, lo, hi, 1)
}

/// The texels `lo..=hi` of a texture that holds every `step`-th site: texel (i, j, k) is
/// site (i step, j step, k step).
pub fn texels_strided(
    lat: &Lattice,
    field: Field,
    lo: [usize; 3],
    hi: [usize; 3],
    step: usize,
) -> Vec<[f32; 4]> {
    let g = &lat.geometry;
    let texels = Texels::new(lat, field);
    let mut out =
        Vec::with_capacity((hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1));
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            let row = g.grid.linear([0, j * step, k * step]);
            for i in lo[0]..=hi[0] {
                out.push(match g.rank_at(row + i * step) {
                    Some(r) => texels.at(r),
                    None => [0.0; 4],
                });
            }
        }
    }
    out
}

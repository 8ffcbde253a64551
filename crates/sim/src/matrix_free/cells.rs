//! The coarse levels of the matrix-free multigrid, kept across steps (Georgii and
//! Westermann 2008): every coarse level is a grid of cells twice as wide as the level
//! below's, and each cell stores, in the rest frame, the Galerkin product `P^T K P` of its
//! children's stiffness (and of their mass and attach springs, which rotations leave
//! alone). A step rotates each cell's stiffness by its children's mean rotation and
//! assembles the level's 27-block rows from its cells, an eighth of the work of the level
//! below, instead of forming `P^T A P` again (which cost as much as two solver iterations).
//! `P` is trilinear interpolation from a cell's corners, which within a cell is the
//! interpolation the whole grid uses, so the sum over cells is the exact Galerkin operator
//! wherever the children turn alike. A brush dab recomputes only the cells above the
//! elements it changed.

use glam::{DQuat, Mat3, Mat3A, Vec3A};
use rayon::prelude::*;

use crate::body::{Body, NONE};
use crate::hex::{slot, CORNERS};
use crate::mg::Level;

/// Weight of corner `a` of a cell at child `q`'s corner `b`: trilinear, `w[q][b][a]`.
fn child_weights() -> [[[f64; 8]; 8]; 8] {
    std::array::from_fn(|q| {
        std::array::from_fn(|b| {
            std::array::from_fn(|a| {
                (0..3)
                    .map(|k| {
                        let t = (CORNERS[q][k] + CORNERS[b][k]) as f64 / 2.0;
                        if CORNERS[a][k] == 1 {
                            t
                        } else {
                            1.0 - t
                        }
                    })
                    .product()
            })
        })
    })
}

/// A 24 x 24 matrix, column-major, and an 8 x 8 scalar one, row-major.
pub(crate) type K24 = Vec<f32>;

/// A cell's recomputed matrices: (cell, stiffness, ersatz, mass, springs).
type Rebuilt = (u32, K24, K24, Vec<f32>, Vec<f32>);

/// One coarse level.
pub(crate) struct CellLevel {
    /// Each cell's eight nodes on this level.
    pub cell_nodes: Vec<[u32; 8]>,
    /// Each cell's children on the level below (elements for the first): `(child, q)`.
    children_start: Vec<u32>,
    children: Vec<(u32, u8)>,
    /// The cell of each child.
    pub parent_of_child: Vec<u32>,
    /// Incident (cell, corner) of each node.
    incident_start: Vec<u32>,
    incident: Vec<(u32, u8)>,
    /// Rest-frame stiffness (576 per cell), its damped ersatz part (empty where none),
    /// mass and springs (64 per cell).
    pub(crate) k: K24,
    kers: K24,
    pub(crate) mass: Vec<f32>,
    pub(crate) spring: Vec<f32>,
    /// Each cell's rotation this step.
    pub rot: Vec<DQuat>,
}

/// What the level below gives a level's cells: per child its stiffness (24 x 24, rest
/// frame), ersatz, mass and spring (8 x 8), and which of its corners take part.
pub(crate) trait Children: Sync {
    fn stiffness(&self, c: usize, ersatz: bool, out: &mut [f64; 576]);
    fn scalars(&self, c: usize, spring: bool, out: &mut [f64; 64]);
    fn corner_active(&self, c: usize, b: usize) -> bool;
}

/// The body's elements as the first level's children.
pub(crate) struct Elements<'a> {
    pub body: &'a Body,
    pub active: &'a [bool],
    /// Each node's spring shared out among its elements.
    pub spring_share: &'a [f64],
}

impl Children for Elements<'_> {
    fn stiffness(&self, e: usize, ersatz: bool, out: &mut [f64; 576]) {
        for a in 0..8 {
            for b in 0..8 {
                let m = if ersatz {
                    self.body.ersatz_block(e, a, b)
                } else {
                    self.body.k_block(e, a, b)
                };
                for j in 0..3 {
                    for i in 0..3 {
                        out[24 * (3 * b + j) + 3 * a + i] = m.col(j)[i];
                    }
                }
            }
        }
    }
    fn scalars(&self, e: usize, spring: bool, out: &mut [f64; 64]) {
        out.fill(0.0);
        for a in 0..8 {
            out[9 * a] = if spring {
                self.spring_share[self.body.element_nodes[e][a] as usize]
            } else {
                self.body.corner_mass[e][a]
            };
        }
    }
    fn corner_active(&self, e: usize, b: usize) -> bool {
        self.active[self.body.element_nodes[e][b] as usize]
    }
}

impl Children for CellLevel {
    fn stiffness(&self, c: usize, ersatz: bool, out: &mut [f64; 576]) {
        let src = if ersatz { &self.kers } else { &self.k };
        for (o, v) in out.iter_mut().zip(&src[576 * c..576 * c + 576]) {
            *o = *v as f64;
        }
    }
    fn scalars(&self, c: usize, spring: bool, out: &mut [f64; 64]) {
        let src = if spring { &self.spring } else { &self.mass };
        for (o, v) in out.iter_mut().zip(&src[64 * c..64 * c + 64]) {
            *o = *v as f64;
        }
    }
    fn corner_active(&self, _: usize, _: usize) -> bool {
        true
    }
}

/// A coarse level's cells, its solver level (blocks to fill) and the parents of the level
/// below's nodes on it.
pub(crate) type Coarsened = (CellLevel, Level, Vec<[(u32, f64); 8]>);

/// Builds the topology of the level above `below_min` (each child's lowest corner in the
/// grid of the level below): cells, nodes, neighbours, and the below level's nodes'
/// parents. `below_ijk` are the below level's node coordinates.
pub(crate) fn coarsen(below_min: &[[u32; 3]], below_ijk: &[[u32; 3]]) -> Coarsened {
    let hi = below_ijk.iter().fold([0u32; 3], |m, p| {
        [m[0].max(p[0]), m[1].max(p[1]), m[2].max(p[2])]
    });
    // cells and nodes of this level on a dense grid (node coordinates up to hi / 2 + 1)
    let nd = hi.map(|h| (h / 2 + 2) as usize);
    let lin = |c: [u32; 3]| c[0] as usize + nd[0] * (c[1] as usize + nd[1] * c[2] as usize);
    let mut cell_of = vec![NONE; nd[0] * nd[1] * nd[2]];
    for p in below_min {
        cell_of[lin(p.map(|v| v / 2))] = 0;
    }
    let cell_min = crate::mg::number_marked(&mut cell_of, nd);
    let mut node_of = vec![NONE; nd[0] * nd[1] * nd[2]];
    for c in &cell_min {
        for o in CORNERS {
            node_of[lin([c[0] + o[0] as u32, c[1] + o[1] as u32, c[2] + o[2] as u32])] = 0;
        }
    }
    let ijk = crate::mg::number_marked(&mut node_of, nd);
    let cell_nodes: Vec<[u32; 8]> = cell_min
        .iter()
        .map(|c| {
            CORNERS
                .map(|o| node_of[lin([c[0] + o[0] as u32, c[1] + o[1] as u32, c[2] + o[2] as u32])])
        })
        .collect();
    let nbr = crate::mg::stencil_neighbours(&ijk, nd, &node_of);
    let parent_of_child: Vec<u32> = below_min
        .iter()
        .map(|p| cell_of[lin(p.map(|v| v / 2))])
        .collect();
    let (children_start, children) = invert(
        cell_min.len(),
        below_min
            .iter()
            .enumerate()
            .map(|(i, p)| (parent_of_child[i], (i as u32, q_of(*p)))),
    );
    let (incident_start, incident) = invert(
        ijk.len(),
        cell_nodes.iter().enumerate().flat_map(|(c, ns)| {
            ns.iter()
                .enumerate()
                .map(move |(a, &n)| (n, (c as u32, a as u8)))
        }),
    );
    // parents of the level below's nodes: trilinear, even coordinates on a node
    let parents: Vec<[(u32, f64); 8]> = below_ijk
        .par_iter()
        .map(|p| {
            let opts = p.map(|v| {
                if v % 2 == 0 {
                    [(v / 2, 1.0), (NONE, 0.0)]
                } else {
                    [(v / 2, 0.5), (v / 2 + 1, 0.5)]
                }
            });
            let mut out = [(NONE, 0.0); 8];
            let mut k = 0;
            for a in opts[0] {
                for b in opts[1] {
                    for c in opts[2] {
                        if a.0 != NONE && b.0 != NONE && c.0 != NONE {
                            let n = node_of[lin([a.0, b.0, c.0])];
                            out[k] = (n, a.1 * b.1 * c.1);
                            k += 1;
                        }
                    }
                }
            }
            out
        })
        .collect();
    let cells = cell_min.len();
    let level = CellLevel {
        cell_nodes,
        children_start,
        children,
        parent_of_child,
        incident_start,
        incident,
        k: vec![0.0; 576 * cells],
        kers: Vec::new(),
        mass: vec![0.0; 64 * cells],
        spring: vec![0.0; 64 * cells],
        rot: vec![DQuat::IDENTITY; cells],
    };
    (level, Level::with_parents(ijk, nbr, Vec::new()), parents)
}

fn q_of(p: [u32; 3]) -> u8 {
    ((p[0] & 1) + 2 * (p[1] & 1) + 4 * (p[2] & 1)) as u8
}

/// A list of (key, value) as per-key ranges, in key order then input order.
fn invert<T: Copy>(keys: usize, pairs: impl Iterator<Item = (u32, T)>) -> (Vec<u32>, Vec<T>) {
    let pairs: Vec<(u32, T)> = pairs.collect();
    let mut start = vec![0u32; keys + 1];
    for &(k, _) in &pairs {
        start[k as usize + 1] += 1;
    }
    for k in 0..keys {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut list: Vec<Option<T>> = vec![None; pairs.len()];
    for (k, v) in pairs {
        list[fill[k as usize] as usize] = Some(v);
        fill[k as usize] += 1;
    }
    (start, list.into_iter().map(|v| v.unwrap()).collect())
}

impl CellLevel {
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cell_nodes.len()
    }

    /// Each cell's lowest corner (its node 0's coordinates) on this level's grid.
    pub fn cell_min(&self, ijk: &[[u32; 3]]) -> Vec<[u32; 3]> {
        self.cell_nodes.iter().map(|n| ijk[n[0] as usize]).collect()
    }

    /// Recomputes the rest-frame matrices of `cells` (all where None) from `below`.
    pub fn rebuild(&mut self, below: &dyn Children, ersatz: bool, cells: Option<&[u32]>) {
        let w = child_weights();
        if ersatz && self.kers.is_empty() {
            self.kers = vec![0.0; self.k.len()];
        }
        let all: Vec<u32>;
        let cells = match cells {
            Some(c) => c,
            None => {
                all = (0..self.len() as u32).collect();
                &all
            }
        };
        let this = &*self;
        let done: Vec<Rebuilt> = cells
            .par_iter()
            .map(|&c| {
                let kids = &this.children[this.children_start[c as usize] as usize
                    ..this.children_start[c as usize + 1] as usize];
                let k = galerkin24(below, kids, &w, false);
                let ke = if ersatz {
                    galerkin24(below, kids, &w, true)
                } else {
                    Vec::new()
                };
                let m = galerkin8(below, kids, &w, false);
                let s = galerkin8(below, kids, &w, true);
                (c, k, ke, m, s)
            })
            .collect();
        for (c, k, ke, m, s) in done {
            let c = c as usize;
            self.k[576 * c..576 * c + 576].copy_from_slice(&k);
            if ersatz {
                self.kers[576 * c..576 * c + 576].copy_from_slice(&ke);
            }
            self.mass[64 * c..64 * c + 64].copy_from_slice(&m);
            self.spring[64 * c..64 * c + 64].copy_from_slice(&s);
        }
    }

    /// The cells above `children` of the level below, sorted.
    pub fn parents_of(&self, children: &[u32]) -> Vec<u32> {
        let mut p: Vec<u32> = children
            .iter()
            .map(|&c| self.parent_of_child[c as usize])
            .collect();
        p.sort_unstable();
        p.dedup();
        p
    }

    /// Each cell's rotation: the normalised mean of its children's (`below`).
    pub fn rotate(&mut self, below: &[DQuat]) {
        let (start, kids) = (&self.children_start, &self.children);
        self.rot.par_iter_mut().enumerate().for_each(|(c, q)| {
            let ks = &kids[start[c] as usize..start[c + 1] as usize];
            let first = below[ks[0].0 as usize];
            let mut s = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
            for &(k, _) in ks {
                let v = below[k as usize];
                s += if v.dot(first) < 0.0 { -v } else { v };
            }
            *q = s.normalize();
        });
    }

    /// Fills `level`'s blocks: `sum over cells of R (c K + ce K_ersatz) R^T + (M + s S) I`.
    pub fn assemble(&self, level: &mut Level, c: f64, ce: f64, s: f64) {
        let rot: Vec<Mat3A> = self
            .rot
            .iter()
            .map(|q| Mat3A::from_quat(q.as_quat()))
            .collect();
        let (c, ce, s) = (c as f32, ce as f32, s as f32);
        let ersatz = !self.kers.is_empty() && ce != 0.0;
        level.blocks.resize(27 * level.ijk.len(), Mat3::ZERO);
        level
            .blocks
            .par_chunks_mut(27)
            .enumerate()
            .for_each(|(n, dst)| {
                let mut out = [Mat3A::ZERO; 27];
                for &(cell, a) in &self.incident
                    [self.incident_start[n] as usize..self.incident_start[n + 1] as usize]
                {
                    let (cell, a) = (cell as usize, a as usize);
                    let r = rot[cell];
                    let rt = r.transpose();
                    let k = &self.k[576 * cell..576 * cell + 576];
                    let m = &self.mass[64 * cell..64 * cell + 64];
                    let sp = &self.spring[64 * cell..64 * cell + 64];
                    for b in 0..8 {
                        let blk = |src: &[f32]| {
                            let col = |j: usize| {
                                let o = 24 * (3 * b + j) + 3 * a;
                                Vec3A::new(src[o], src[o + 1], src[o + 2])
                            };
                            Mat3A::from_cols(col(0), col(1), col(2))
                        };
                        let mut kab = blk(k) * c;
                        if ersatz {
                            kab += blk(&self.kers[576 * cell..576 * cell + 576]) * ce;
                        }
                        let d = m[8 * a + b] + s * sp[8 * a + b];
                        out[slot(a, b)] +=
                            r * kab * rt + Mat3A::from_diagonal(glam::Vec3::splat(d));
                    }
                }
                for (d, o) in dst.iter_mut().zip(&out) {
                    *d = Mat3::from(*o);
                }
            });
    }
}

/// `sum over children of W^T K W` (24 x 24), W the trilinear weights with the rows of
/// corners not taking part left out.
fn galerkin24(
    below: &dyn Children,
    kids: &[(u32, u8)],
    w: &[[[f64; 8]; 8]; 8],
    ersatz: bool,
) -> K24 {
    let mut out = [0.0f64; 576];
    let mut k = [0.0f64; 576];
    let mut t = [0.0f64; 576];
    for &(child, q) in kids {
        let (child, q) = (child as usize, q as usize);
        below.stiffness(child, ersatz, &mut k);
        let wq: [[f64; 8]; 8] = std::array::from_fn(|b| {
            if below.corner_active(child, b) {
                w[q][b]
            } else {
                [0.0; 8]
            }
        });
        // t = K (W x I3): column 3B + j of t = sum_b W[b][B] column 3b + j of K
        t.fill(0.0);
        for bb in 0..8 {
            for (b, wb) in wq.iter().enumerate() {
                let wbb = wb[bb];
                if wbb == 0.0 {
                    continue;
                }
                for j in 0..3 {
                    let src = 24 * (3 * b + j);
                    let dst = 24 * (3 * bb + j);
                    for i in 0..24 {
                        t[dst + i] += wbb * k[src + i];
                    }
                }
            }
        }
        // out += (W x I3)^T t: row 3A + i of out = sum_a W[a][A] row 3a + i of t
        for col in 0..24 {
            for (a, wa) in wq.iter().enumerate() {
                for aa in 0..8 {
                    let waa = wa[aa];
                    if waa == 0.0 {
                        continue;
                    }
                    for i in 0..3 {
                        out[24 * col + 3 * aa + i] += waa * t[24 * col + 3 * a + i];
                    }
                }
            }
        }
    }
    out.iter().map(|v| *v as f32).collect()
}

/// `sum over children of W^T M W` (8 x 8) of their mass or springs.
fn galerkin8(
    below: &dyn Children,
    kids: &[(u32, u8)],
    w: &[[[f64; 8]; 8]; 8],
    spring: bool,
) -> Vec<f32> {
    let mut out = [0.0f64; 64];
    let mut m = [0.0f64; 64];
    for &(child, q) in kids {
        let (child, q) = (child as usize, q as usize);
        below.scalars(child, spring, &mut m);
        for a in 0..8 {
            if !below.corner_active(child, a) {
                continue;
            }
            for b in 0..8 {
                if !below.corner_active(child, b) {
                    continue;
                }
                let mab = m[8 * a + b];
                if mab == 0.0 {
                    continue;
                }
                for aa in 0..8 {
                    let wa = w[q][a][aa] * mab;
                    if wa == 0.0 {
                        continue;
                    }
                    for bb in 0..8 {
                        out[8 * aa + bb] += wa * w[q][b][bb];
                    }
                }
            }
        }
    }
    out.iter().map(|v| *v as f32).collect()
}

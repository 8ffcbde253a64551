//! The simulated body: one hexahedral element per occupied site of the (possibly coarser)
//! simulation lattice, nodes at the voxel corners shared between neighbours, the material of
//! every element read from the lattice's channels, and the skin embedded in the elements.

use glam::{DMat3, DVec3};
use marrow_lattice::Lattice;
use rayon::prelude::*;

use crate::coarse::{Coarsening, ElementMatrix};
use crate::error::{Result, SimError};
use crate::hex::{lame, UnitMatrices, CORNERS, SELF_SLOT};
use crate::rig::Rig;
use crate::settings::{density_factor, pressure_factor, Coarse, Density, SimSettings};

/// No node or element here.
pub const NONE: u32 = u32::MAX;

/// Per-element material, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus, Pa.
    pub youngs: f64,
    /// Density, kg/m^3.
    pub density: f64,
    /// Attach in [0, 1] (from the attach channel; 0 without one).
    pub attach: f64,
}

/// The simulated body at rest.
pub struct Body {
    /// Fine sites per element edge.
    pub factor: usize,
    /// Element edge, metres.
    pub h: f64,
    /// Element dims of the simulation grid.
    pub dims: [usize; 3],
    /// Corner of element (0, 0, 0), mesh units.
    pub origin: [f64; 3],
    /// Metres per mesh unit.
    pub meters_per_unit: f64,
    /// Linear cell index of each element (increasing).
    pub element_cell: Vec<u32>,
    /// The eight nodes of each element (corner order of [`CORNERS`]).
    pub element_nodes: Vec<[u32; 8]>,
    /// The fine lattice ranks inside each element: `fine[fine_start[e]..fine_start[e + 1]]`.
    pub fine_start: Vec<u32>,
    /// See `fine_start`.
    pub fine: Vec<u32>,
    /// Element of each fine rank.
    pub element_of_rank: Vec<u32>,
    /// Material of each element: the mean of its sites' (in each channel's working space).
    pub materials: Vec<Material>,
    /// Lamé parameters (mu, lambda) of each element's mean material, Pa.
    pub lame: Vec<(f64, f64)>,
    /// Each element's stiffness from the sites it covers ([`crate::coarse`]) where an
    /// element is several sites wide; None on the painted lattice's own resolution, where
    /// an element is its site and [`Body::lame`] gives it.
    pub stiffness: Option<Vec<ElementMatrix>>,
    /// Where an element covers several sites: the shape functions' gradients its rotation
    /// is taken from, averaged over its occupied sites ([`Coarsening::mean_gradients`]);
    /// None where every element's are the unit cube's at its centre.
    pub rotation_gradients: Option<Vec<[DVec3; 8]>>,
    /// Each coarse element's ersatz material (mu, lambda; Pa), the part of its stiffness in
    /// its empty part ([`crate::coarse::ERSATZ`]), which the step damps.
    pub ersatz: Vec<(f64, f64)>,
    /// Each element's mass at its corners, kg: every site's at the trilinear weights of
    /// its centre (an eighth each on the painted resolution).
    pub corner_mass: Vec<[f64; 8]>,
    /// Each element's attach at its corners, weighted as the mass, and the weights' sums.
    corner_attach: Vec<[f64; 8]>,
    pub(crate) corner_weight: Vec<[f64; 8]>,
    pub(crate) coarsening: Coarsening,
    /// Rest position of each node, metres.
    pub rest: Vec<DVec3>,
    /// Incident (element, corner) of each node: `incident[incident_start[n]..]`.
    pub incident_start: Vec<u32>,
    /// See `incident_start`.
    pub incident: Vec<(u32, u8)>,
    /// Grid coordinates of each node (its corner of the simulation grid).
    pub node_ijk: Vec<[u32; 3]>,
    /// Neighbouring nodes in the 3 x 3 x 3 stencil (slot 13 is the node itself).
    pub neighbours: Vec<[u32; 27]>,
    /// Lumped mass of each node, kg.
    pub mass: Vec<f64>,
    /// Attach of each node in [0, 1]: 1 follows its kinematic target exactly.
    pub attach: Vec<f64>,
    /// Stiffness of the spring drawing each partly attached node to its target (N/m):
    /// `a / (1 - a)` times the node's diagonal stiffness; 0 for free and pinned nodes.
    pub spring: Vec<f64>,
    /// Skinning influences of each node (joint, weight), from its closest skin point.
    pub node_influences: Vec<[(u32, f64); 4]>,
    /// Each skin vertex's element corners and trilinear weights.
    pub embedding: Vec<([u32; 8], [f64; 8])>,
    /// The unit-cube element matrices.
    pub unit: UnitMatrices,
    /// Poisson's ratio.
    pub poisson: f64,
    /// Channel indices read: Young's modulus, density, attach.
    channels: (usize, Option<usize>, Option<usize>),
    constant_density: f64,
    youngs_factor: f64,
    density_factor: f64,
    /// Attach from the skeleton (`hold.rs`), per node.
    bone_attach: Vec<f64>,
    /// Nodes held by a pin.
    held: Vec<bool>,
    /// Elements and nodes refreshed since the solver last looked ([`Body::take_changes`]).
    changed: (Vec<u32>, Vec<u32>),
}

fn channel_index(lattice: &Lattice, name: &str, role: &'static str) -> Result<usize> {
    lattice
        .channel_index(name)
        .ok_or_else(|| SimError::NoChannel {
            name: name.into(),
            role,
            available: lattice
                .channels()
                .iter()
                .map(|c| c.channel.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The mean of a channel over some ranks, averaged in its working space (ln for logarithmic
/// channels, so a coarse element of soft and stiff sites takes their geometric mean).
fn channel_mean(lattice: &Lattice, channel: usize, ranks: &[u32]) -> f64 {
    let layer = &lattice.channels()[channel];
    let sum: f64 = ranks
        .iter()
        .map(|&r| lattice.value_work(channel, r as usize))
        .sum();
    layer.channel.from_work(sum / ranks.len() as f64)
}

impl Body {
    /// Builds the body of `lattice`; `rig` gives the skin's joints (None: a mesh without
    /// one, held by the pins).
    pub fn build(lattice: &Lattice, rig: Option<&Rig>, s: &SimSettings) -> Result<Body> {
        if !(0.0..=0.49).contains(&s.poisson) {
            return Err(SimError::Setting(format!(
                "Poisson's ratio {} is out of range; use 0 to 0.49",
                s.poisson
            )));
        }
        if !(s.meters_per_unit > 0.0 && s.meters_per_unit.is_finite()) {
            return Err(SimError::Setting(format!(
                "meters per unit {} must be a positive number",
                s.meters_per_unit
            )));
        }
        if !(s.damping >= 0.0 && s.damping.is_finite()) {
            return Err(SimError::Setting(format!(
                "damping {} must be 0 or more",
                s.damping
            )));
        }
        let geo = &lattice.geometry;
        let nsites = geo.site_count();
        if nsites == 0 {
            return Err(SimError::Empty);
        }
        let youngs = channel_index(lattice, &s.youngs, "Young's modulus")?;
        let yc = &lattice.channels()[youngs].channel;
        let youngs_factor = pressure_factor(&yc.unit).ok_or_else(|| SimError::NotAPressure {
            channel: yc.name.clone(),
            unit: yc.unit.clone(),
        })?;
        let (density, constant_density, density_factor) = match &s.density {
            Density::Value(v) => {
                if !(*v > 0.0 && v.is_finite()) {
                    return Err(SimError::Setting(format!(
                        "density {v} must be a positive number of kg/m3"
                    )));
                }
                (None, *v, 1.0)
            }
            Density::Channel(name) => {
                let c = channel_index(lattice, name, "density")?;
                let ch = &lattice.channels()[c].channel;
                let f = density_factor(&ch.unit).ok_or_else(|| SimError::NotADensity {
                    channel: ch.name.clone(),
                    unit: ch.unit.clone(),
                })?;
                (Some(c), 0.0, f)
            }
        };
        let attach = match &s.attach {
            Some(name) => Some(channel_index(lattice, name, "attach")?),
            None => None,
        };
        let grid = geo.grid;
        let fine_n = geo.settings.resolution as usize;
        let factor = match s.resolution {
            Some(m) if m >= 1 => fine_n.div_ceil(m as usize).max(1),
            Some(_) => {
                return Err(SimError::Setting(
                    "the simulation resolution must be at least 1".into(),
                ))
            }
            None => 1,
        };
        let dims = grid.dims.map(|d| d.div_ceil(factor));
        let ncell = dims[0] * dims[1] * dims[2];
        let cell_of = |ijk: [usize; 3]| {
            ijk[0] / factor + dims[0] * (ijk[1] / factor + dims[1] * (ijk[2] / factor))
        };
        // elements: occupied coarse cells in increasing linear order
        let mut cell_elem = vec![NONE; ncell];
        let mut count = vec![0u32; ncell];
        let rank_cell: Vec<u32> = (0..nsites)
            .map(|r| cell_of(grid.ijk(geo.linear(r))) as u32)
            .collect();
        for &c in &rank_cell {
            count[c as usize] += 1;
        }
        let mut element_cell = Vec::new();
        for (c, &n) in count.iter().enumerate() {
            if n > 0 {
                cell_elem[c] = element_cell.len() as u32;
                element_cell.push(c as u32);
            }
        }
        let ne = element_cell.len();
        let element_of_rank: Vec<u32> = rank_cell.iter().map(|&c| cell_elem[c as usize]).collect();
        let (fine_start, fine) = group(
            ne,
            element_of_rank
                .iter()
                .enumerate()
                .map(|(r, &e)| (e as usize, r as u32)),
        );
        // nodes: corners of elements, numbered in increasing corner order
        let nd = [dims[0] + 1, dims[1] + 1, dims[2] + 1];
        let corner_lin = |ijk: [usize; 3]| ijk[0] + nd[0] * (ijk[1] + nd[1] * ijk[2]);
        let cell_ijk = |c: usize| {
            [
                c % dims[0],
                (c / dims[0]) % dims[1],
                c / (dims[0] * dims[1]),
            ]
        };
        let mut corner_node = vec![NONE; nd[0] * nd[1] * nd[2]];
        for &c in &element_cell {
            let ijk = cell_ijk(c as usize);
            for off in CORNERS {
                corner_node[corner_lin([ijk[0] + off[0], ijk[1] + off[1], ijk[2] + off[2]])] = 0;
            }
        }
        let mut node_corner = Vec::new();
        for (k, v) in corner_node.iter_mut().enumerate() {
            if *v == 0 {
                *v = node_corner.len() as u32;
                node_corner.push(k);
            }
        }
        let nn = node_corner.len();
        let element_nodes: Vec<[u32; 8]> = element_cell
            .iter()
            .map(|&c| {
                let ijk = cell_ijk(c as usize);
                CORNERS.map(|off| {
                    corner_node[corner_lin([ijk[0] + off[0], ijk[1] + off[1], ijk[2] + off[2]])]
                })
            })
            .collect();
        let mpu = s.meters_per_unit;
        let hu = grid.cell_size * factor as f64; // mesh units
        let h = hu * mpu;
        let origin = grid.origin;
        let node_ijk = |k: usize| [k % nd[0], (k / nd[0]) % nd[1], k / (nd[0] * nd[1])];
        let rest_units: Vec<DVec3> = node_corner
            .iter()
            .map(|&k| {
                let ijk = node_ijk(k);
                DVec3::new(
                    origin[0] + hu * ijk[0] as f64,
                    origin[1] + hu * ijk[1] as f64,
                    origin[2] + hu * ijk[2] as f64,
                )
            })
            .collect();
        let rest: Vec<DVec3> = rest_units.iter().map(|p| *p * mpu).collect();
        // incident elements of each node, in element order
        let (incident_start, incident) = group(
            nn,
            element_nodes.iter().enumerate().flat_map(|(e, en)| {
                en.iter()
                    .enumerate()
                    .map(move |(a, &n)| (n as usize, (e as u32, a as u8)))
            }),
        );
        let neighbours: Vec<[u32; 27]> = node_corner
            .par_iter()
            .map(|&k| {
                let ijk = node_ijk(k);
                std::array::from_fn(|sl| {
                    let d = [sl % 3, (sl / 3) % 3, sl / 9];
                    let q = [0, 1, 2].map(|a| (ijk[a] + d[a]) as isize - 1);
                    if (0..3).all(|a| q[a] >= 0 && (q[a] as usize) < nd[a]) {
                        corner_node[corner_lin(q.map(|x| x as usize))]
                    } else {
                        NONE
                    }
                })
            })
            .collect();
        debug_assert!(neighbours
            .iter()
            .enumerate()
            .all(|(i, n)| n[SELF_SLOT] == i as u32));

        let mut body = Body {
            factor,
            h,
            dims,
            origin,
            meters_per_unit: mpu,
            element_cell,
            element_nodes,
            fine_start,
            fine,
            element_of_rank,
            materials: vec![
                Material {
                    youngs: 0.0,
                    density: 0.0,
                    attach: 0.0
                };
                ne
            ],
            lame: vec![(0.0, 0.0); ne],
            stiffness: (factor > 1 && s.coarse == Coarse::Sites)
                .then(|| vec![[[DMat3::ZERO; 8]; 8]; ne]),
            rotation_gradients: None,
            ersatz: vec![(0.0, 0.0); ne],
            corner_mass: vec![[0.0; 8]; ne],
            corner_attach: vec![[0.0; 8]; ne],
            corner_weight: vec![[0.0; 8]; ne],
            coarsening: Coarsening::new(factor),
            rest,
            incident_start,
            incident,
            node_ijk: node_corner
                .iter()
                .map(|&k| node_ijk(k).map(|v| v as u32))
                .collect(),
            neighbours,
            mass: vec![0.0; nn],
            attach: vec![0.0; nn],
            spring: vec![0.0; nn],
            node_influences: vec![[(0, 0.0); 4]; nn],
            embedding: Vec::new(),
            unit: UnitMatrices::new(),
            poisson: s.poisson,
            channels: (youngs, density, attach),
            constant_density,
            youngs_factor,
            density_factor,
            bone_attach: Vec::new(),
            held: Vec::new(),
            changed: Default::default(),
        };
        let all: Vec<u32> = (0..ne as u32).collect();
        body.refresh_elements(lattice, &all);
        body.rotation_gradients = body.mean_gradients(lattice);

        // what holds the body
        let skin = &geo.skin;
        let (lo, hi) = (DVec3::from_array(skin.lo), DVec3::from_array(skin.hi));
        let skinned = rig.is_some_and(|r| r.has_skeleton());
        let mut held = vec![false; nn];
        for pin in &s.pins {
            let mut any = false;
            for (i, p) in rest_units.iter().enumerate() {
                if pin.holds(*p, lo, hi) {
                    held[i] = true;
                    any = true;
                }
            }
            if !any {
                return Err(SimError::EmptyPin(pin.to_string()));
            }
        }
        if !skinned && s.pins.is_empty() && attach.is_none() && s.gravity != [0.0; 3] {
            return Err(SimError::Unheld);
        }
        // skinning weights of the nodes, and what the bones hold (`hold.rs`)
        if let Some(rig) = rig {
            body.node_influences = crate::hold::node_influences(rig, skin, &rest_units);
        }
        if let Some(rig) = rig.filter(|r| r.has_skeleton()) {
            body.bone_attach = crate::hold::bone_attach(
                &body,
                lattice,
                rig,
                s,
                &rest_units,
                (hi - lo).max_element(),
            );
        }
        body.held = held;
        body.refresh_nodes(&(0..nn as u32).collect::<Vec<_>>());

        body.embedding = crate::embed::embed(&body, &skin.mesh.positions, &cell_elem);
        Ok(body)
    }

    /// Number of elements.
    pub fn element_count(&self) -> usize {
        self.element_cell.len()
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.rest.len()
    }

    /// The elements and nodes whose material, mass or springs changed since the last call
    /// (the solver's kept hierarchy follows them).
    pub(crate) fn take_changes(&mut self) -> (Vec<u32>, Vec<u32>) {
        std::mem::take(&mut self.changed)
    }

    /// Whether node `i` follows its target exactly.
    pub fn is_pinned(&self, i: usize) -> bool {
        self.attach[i] >= 1.0 - 1e-9
    }

    /// Reads the material of `elements` from the lattice again (after a channel changed):
    /// their mean material, and where an element covers several sites its stiffness, mass
    /// and attach from each of them ([`crate::coarse`]).
    pub fn refresh_elements(&mut self, lattice: &Lattice, elements: &[u32]) {
        self.changed.0.extend_from_slice(elements);
        let (youngs, density, attach) = self.channels;
        let vol = self.h.powi(3);
        let k3 = (self.factor * self.factor * self.factor) as f64;
        let site_volume = vol / k3;
        let value = |c: usize, r: u32| {
            let ch = &lattice.channels()[c].channel;
            ch.from_work(lattice.value_work(c, r as usize))
        };
        // the sites' own material, or (Coarse::Mean) the mean over the whole cube
        let sites_rule = self.carries_sites();
        let this = &*self;
        let done: Vec<_> = elements
            .par_iter()
            .map(|&e| {
                let e = e as usize;
                let ranks = this.sites(e);
                let m = Material {
                    youngs: channel_mean(lattice, youngs, ranks) * this.youngs_factor,
                    density: match density {
                        Some(c) => channel_mean(lattice, c, ranks) * this.density_factor,
                        None => this.constant_density,
                    },
                    attach: match attach {
                        Some(c) => channel_mean(lattice, c, ranks).clamp(0.0, 1.0),
                        None => 0.0,
                    },
                };
                let (mut cm, mut ca, mut cw) = ([0.0; 8], [0.0; 8], [0.0; 8]);
                let mut sites = Vec::with_capacity(if sites_rule { ranks.len() } else { 0 });
                for &r in ranks {
                    let off = this.offset(lattice, r);
                    let w = if sites_rule {
                        this.coarsening.corner_weights(off)
                    } else {
                        [0.125; 8]
                    };
                    let rho = match density {
                        Some(c) => value(c, r) * this.density_factor,
                        None => this.constant_density,
                    };
                    let a = match attach {
                        Some(c) => value(c, r).clamp(0.0, 1.0),
                        None => 0.0,
                    };
                    for k in 0..8 {
                        cm[k] += rho.max(0.0) * site_volume * w[k];
                        ca[k] += a * w[k];
                        cw[k] += w[k];
                    }
                    if sites_rule {
                        let (mu, la) = lame(
                            (value(youngs, r) * this.youngs_factor).max(0.0),
                            this.poisson,
                        );
                        sites.push((off, mu, la));
                    }
                }
                // boxed: an element matrix is 4.6 KB, and an unboxed Option of one holds
                // that much for every element at the painted resolution too (160 MB of
                // CesiumMan at N = 128, the run's peak)
                let k = sites_rule.then(|| {
                    Box::new(
                        this.coarsening
                            .stiffness(&this.unit, this.h, sites.into_iter()),
                    )
                });
                (m, cm, ca, cw, k)
            })
            .collect();
        for (&e, (m, cm, ca, cw, k)) in elements.iter().zip(done) {
            let e = e as usize;
            self.materials[e] = m;
            self.lame[e] = lame(m.youngs.max(0.0), self.poisson);
            self.corner_mass[e] = cm;
            self.corner_attach[e] = ca;
            self.corner_weight[e] = cw;
            if let (Some(all), Some(k)) = (&mut self.stiffness, k) {
                let (k, ersatz) = *k;
                all[e] = k;
                self.ersatz[e] = ersatz;
            }
        }
    }

    /// Where elements cover several sites and take their material: each one's shape
    /// function gradients averaged over its occupied sites.
    fn mean_gradients(&self, lattice: &Lattice) -> Option<Vec<[DVec3; 8]>> {
        self.carries_sites().then(|| {
            (0..self.element_count())
                .into_par_iter()
                .map(|e| {
                    self.coarsening
                        .mean_gradients(self.sites(e).iter().map(|&r| self.offset(lattice, r)))
                })
                .collect()
        })
    }

    /// Whether elements are several sites wide and carry their sites' own stiffness, mass
    /// and attach ([`crate::coarse`]; not at the painted resolution, nor with
    /// [`crate::Coarse::Mean`]).
    pub fn carries_sites(&self) -> bool {
        self.stiffness.is_some()
    }

    /// The (element, corner) pairs of node `n`.
    pub fn incident_of(&self, n: usize) -> &[(u32, u8)] {
        &self.incident[self.incident_start[n] as usize..self.incident_start[n + 1] as usize]
    }

    /// The fine lattice ranks inside element `e`.
    pub fn sites(&self, e: usize) -> &[u32] {
        &self.fine[self.fine_start[e] as usize..self.fine_start[e + 1] as usize]
    }

    /// The position of fine rank `r` in its element, in sites.
    pub(crate) fn offset(&self, lattice: &Lattice, r: u32) -> [usize; 3] {
        let geo = &lattice.geometry;
        geo.grid
            .ijk(geo.linear(r as usize))
            .map(|v| v % self.factor)
    }

    /// Element e's ersatz stiffness block (a, b), N/m, unrotated (part of
    /// [`Body::k_block`]).
    #[inline]
    pub fn ersatz_block(&self, e: usize, a: usize, b: usize) -> DMat3 {
        let (mu, la) = self.ersatz[e];
        (self.unit.k_mu[a][b] * mu + self.unit.k_lambda[a][b] * la) * self.h
    }

    /// Element e's stiffness block (a, b), N/m, unrotated.
    #[inline]
    pub fn k_block(&self, e: usize, a: usize, b: usize) -> DMat3 {
        match &self.stiffness {
            Some(k) => k[e][a][b],
            None => {
                let (mu, la) = self.lame[e];
                (self.unit.k_mu[a][b] * mu + self.unit.k_lambda[a][b] * la) * self.h
            }
        }
    }

    /// Recomputes mass, attach and spring of `nodes` from their elements.
    pub fn refresh_nodes(&mut self, nodes: &[u32]) {
        self.changed.1.extend_from_slice(nodes);
        for &n in nodes {
            let n = n as usize;
            let inc = self.incident_of(n);
            let (mut m, mut a, mut w) = (0.0, 0.0, 0.0);
            for &(e, c) in inc {
                let (e, c) = (e as usize, c as usize);
                m += self.corner_mass[e][c];
                a += self.corner_attach[e][c];
                w += self.corner_weight[e][c];
            }
            self.mass[n] = m;
            let mut att = if w > 0.0 { a / w } else { 0.0 };
            if let Some(&b) = self.bone_attach.get(n) {
                att = att.max(b);
            }
            if self.held.get(n).copied().unwrap_or(false) {
                att = 1.0;
            }
            self.attach[n] = att;
            self.spring[n] = if self.is_pinned(n) || att <= 1e-9 {
                0.0
            } else {
                att / (1.0 - att) * self.node_stiffness(n)
            };
        }
    }

    /// Takes the channels' new values at the changed fine ranks (the lattice's
    /// [`marrow_lattice::UpdateReport::changed`]): their elements' materials and their
    /// nodes' masses and attach, in time proportional to what changed.
    pub fn update_from_ranks(&mut self, lattice: &Lattice, changed: &[u32]) -> Vec<u32> {
        let mut elements: Vec<u32> = changed
            .iter()
            .filter_map(|&r| self.element_of_rank.get(r as usize).copied())
            .collect();
        elements.sort_unstable();
        elements.dedup();
        self.refresh_elements(lattice, &elements);
        let mut nodes: Vec<u32> = elements
            .iter()
            .flat_map(|&e| self.element_nodes[e as usize])
            .collect();
        nodes.sort_unstable();
        nodes.dedup();
        self.refresh_nodes(&nodes);
        elements
    }

    /// The diagonal stiffness scale of a node (N/m): the mean diagonal entry of its block of
    /// the rest stiffness matrix.
    pub fn node_stiffness(&self, n: usize) -> f64 {
        let inc = self.incident_of(n);
        let mut k = DMat3::ZERO;
        for &(e, a) in inc {
            k += self.k_block(e as usize, a as usize, a as usize);
        }
        (k.x_axis.x + k.y_axis.y + k.z_axis.z) / 3.0
    }

    /// Nodes with a nonzero mass count; total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }
}

/// Groups `(key, value)` pairs by key, keeping their order within a key: the values of key
/// k are `values[start[k]..start[k + 1]]`.
fn group<T: Copy + Default>(
    keys: usize,
    items: impl Iterator<Item = (usize, T)> + Clone,
) -> (Vec<u32>, Vec<T>) {
    let mut start = vec![0u32; keys + 1];
    for (k, _) in items.clone() {
        start[k + 1] += 1;
    }
    for k in 0..keys {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut values = vec![T::default(); start[keys] as usize];
    for (k, v) in items {
        values[fill[k] as usize] = v;
        fill[k] += 1;
    }
    (start, values)
}

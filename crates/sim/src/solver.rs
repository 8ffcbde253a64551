//! Time integration of the body: corotated linear elasticity on the voxel elements, BDF2
//! (second-order backward differences) with one linearisation a step, the linear system
//! solved by conjugate gradients preconditioned with a multigrid V-cycle: matrix-free on
//! the fine level with coarse levels kept across steps (`matrix_free`, the default), or on
//! the assembled matrix with a hierarchy formed every step (`mg.rs`, [`Method::Assembled`]).
//!
//! Why this integrator: BDF2 is implicit and L-stable, so a stiffness ratio of 1:100,000 in
//! one body at 60 steps a second stays bounded (the stiff part's high frequencies are damped
//! away instead of blowing up), while its numerical damping of the slow modes the artist
//! watches is fourth order in `omega dt` (a 5 Hz bending mode at 240 steps a second loses
//! under 1% of its amplitude a second), unlike backward Euler, which visibly damps jiggle.
//! Each step linearises the corotated forces about the step's start (rotations fixed, the
//! stiffness matrix `R K R^T` of each element), and the linear solve runs to a
//! relative residual (`tolerance`, 1e-3 by default, chosen by the motion: within 0.003
//! of a converged solve's on the cantilever and the walks), so the motion shows the painted
//! stiffness rather than the softness of an unconverged iteration. All sums run in a fixed
//! order (fixed chunks, per-node gathers), so a run is bit-for-bit repeatable.

use glam::{DMat3, DQuat, DVec3, Mat3};
use rayon::prelude::*;

use crate::body::Body;
use crate::drive::Drive;
use crate::hex::{extract_rotation, slot, SELF_SLOT};
use crate::matrix_free::{self, MatrixFree};
use crate::mg::Multigrid;
use crate::settings::{Method, SimSettings};

/// What one step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// Final relative residual.
    pub residual: f64,
}

/// Where the steps' time went (wall clock), summed since the simulation was made.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Phases {
    /// Steps taken.
    pub steps: usize,
    /// The drive's targets and the step's predictions.
    pub targets: std::time::Duration,
    /// The elements' rotations.
    pub rotations: std::time::Duration,
    /// The step's matrix: assembled, or the matrix-free operator and coarse levels set up.
    pub setup: std::time::Duration,
    /// The elastic forces.
    pub forces: std::time::Duration,
    /// The linear solve (the assembled method's hierarchy included).
    pub solve: std::time::Duration,
}

/// A running simulation.
pub struct Simulation {
    /// The body.
    pub body: Body,
    /// What moves it.
    pub drive: Drive,
    gravity: DVec3,
    damping: f64,
    tolerance: f64,
    max_iterations: usize,
    time: f64,
    x: Vec<DVec3>,
    v: Vec<DVec3>,
    /// Previous step's positions and velocities and its step size (BDF2).
    prev: Option<(Vec<DVec3>, Vec<DVec3>, f64)>,
    rot: Vec<DQuat>,
    target: Vec<DVec3>,
    external: Vec<DVec3>,
    /// Springs (node, stiffness N/m, anchor in metres) implicit in the step: a grab.
    pulls: Vec<(u32, f64, DVec3)>,
    /// The step's matrix, 27 blocks a node, stored in single precision (products sum in
    /// double): half the bytes a solver iteration streams, at a relative perturbation of the
    /// matrix of 6e-8.
    blocks: Vec<Mat3>,
    /// The matrix-free solver's hierarchy (None: [`Method::Assembled`]).
    matrix_free: Option<MatrixFree>,
    /// Statistics of the last step.
    pub last: StepStats,
    /// Where the steps' time went.
    pub phases: Phases,
    /// Levels of the last step's multigrid hierarchy.
    pub levels: usize,
}

/// The skin through [`Simulation::record`]: per frame its time, the simulated positions and
/// the skinning-only ones (mesh order, f32 as the motion writers take them).
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Seconds.
    pub times: Vec<f64>,
    /// The simulated skin.
    pub positions: Vec<Vec<[f32; 3]>>,
    /// The skin as the skeleton alone carries it.
    pub kinematic: Vec<Vec<[f32; 3]>>,
    /// Solver iterations over every step.
    pub iterations: usize,
}

impl Simulation {
    /// A simulation of `body` at rest, at time 0, driven by `drive`.
    pub fn new(mut body: Body, drive: Drive, s: &SimSettings) -> Simulation {
        let n = body.node_count();
        let matrix_free = (s.method == Method::MatrixFree).then(|| MatrixFree::new(&mut body));
        let mut sim = Simulation {
            x: body.rest.clone(),
            v: vec![DVec3::ZERO; n],
            prev: None,
            rot: vec![DQuat::IDENTITY; body.element_count()],
            target: body.rest.clone(),
            external: vec![DVec3::ZERO; n],
            pulls: Vec::new(),
            blocks: Vec::new(),
            matrix_free,
            gravity: DVec3::from_array(s.gravity),
            damping: s.damping,
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            time: 0.0,
            body,
            drive,
            last: StepStats::default(),
            phases: Phases::default(),
            levels: 0,
        };
        sim.reset();
        sim
    }

    /// Back to time 0: every node at its kinematic target, at rest.
    pub fn reset(&mut self) {
        self.reset_at(0.0);
    }

    /// Restarts at time `t` (seconds, of the clip where one plays): every node at its
    /// kinematic target then, at rest (a scrubbed timeline starts the motion there).
    pub fn reset_at(&mut self, t: f64) {
        self.time = if t.is_finite() { t.max(0.0) } else { 0.0 };
        self.target = self.drive.node_targets(&self.body, self.time);
        self.x = self.target.clone();
        self.v.iter_mut().for_each(|v| *v = DVec3::ZERO);
        self.prev = None;
        self.rot.iter_mut().for_each(|q| *q = DQuat::IDENTITY);
        let x = std::mem::take(&mut self.x);
        self.rotations_at(&x);
        self.x = x;
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Node positions, metres.
    pub fn positions(&self) -> &[DVec3] {
        &self.x
    }

    /// Node velocities, m/s.
    pub fn velocities(&self) -> &[DVec3] {
        &self.v
    }

    /// Kinematic targets of the nodes at the current time, metres.
    pub fn targets(&self) -> &[DVec3] {
        &self.target
    }

    /// External forces on the nodes (newtons), held until changed.
    pub fn set_external_forces(&mut self, f: Vec<DVec3>) {
        assert_eq!(f.len(), self.body.node_count());
        self.external = f;
    }

    /// Springs drawing nodes to anchors, held until changed: (node, stiffness in N/m,
    /// anchor in metres). They are implicit in the step (on the matrix's diagonal), so a
    /// stiff pull on light nodes stays stable; pinned nodes ignore them.
    pub fn set_pulls(&mut self, pulls: Vec<(u32, f64, DVec3)>) {
        self.pulls = pulls
            .into_iter()
            .filter(|&(n, k, p)| (n as usize) < self.body.node_count() && k > 0.0 && p.is_finite())
            .collect();
    }

    /// Advances by `frame` seconds in `substeps` equal steps.
    pub fn advance(&mut self, frame: f64, substeps: usize) -> StepStats {
        let n = substeps.max(1);
        let mut total = StepStats::default();
        for _ in 0..n {
            let s = self.step(frame / n as f64);
            total.iterations += s.iterations;
            total.residual = total.residual.max(s.residual);
        }
        total
    }

    /// Records `frames` frames `frame` seconds apart, the first at the current state, each
    /// next one advanced in `substeps` steps; `each(k)` runs before frame k is taken (for
    /// progress), and returning false stops the recording there (the frames before k are
    /// kept: a cancelled export). `Err(time)` where the skin stopped being finite: the simulation became
    /// unstable at that time.
    pub fn record(
        &mut self,
        frames: usize,
        frame: f64,
        substeps: usize,
        mut each: impl FnMut(usize) -> bool,
    ) -> std::result::Result<Recording, f64> {
        let f32s = |v: Vec<DVec3>| -> Vec<[f32; 3]> {
            v.into_iter().map(|p| p.as_vec3().to_array()).collect()
        };
        let mut r = Recording {
            times: Vec::with_capacity(frames),
            positions: Vec::with_capacity(frames),
            kinematic: Vec::with_capacity(frames),
            iterations: 0,
        };
        for k in 0..frames {
            if k > 0 {
                r.iterations += self.advance(frame, substeps).iterations;
            }
            if !each(k) {
                break;
            }
            let kin = self.skin_kinematic();
            let p = self.skin_positions_from(&kin);
            if p.iter().any(|v| !v.is_finite()) {
                return Err(self.time());
            }
            r.times.push(self.time());
            r.positions.push(f32s(p));
            r.kinematic.push(f32s(kin));
        }
        Ok(r)
    }

    /// Each element's rotation at positions `x`, refined from the last ones.
    fn rotations_at(&mut self, x: &[DVec3]) {
        let centre = self.body.unit.centre_gradients;
        let coarse = self.body.rotation_gradients.as_deref();
        let en = &self.body.element_nodes;
        self.rot.par_iter_mut().enumerate().for_each(|(e, q)| {
            let g = coarse.map_or(&centre, |c| &c[e]);
            let nodes = en[e];
            let x0 = x[nodes[0] as usize];
            let mut f = DMat3::ZERO;
            for b in 1..8 {
                let d = x[nodes[b] as usize] - x0;
                f += DMat3::from_cols(d * g[b].x, d * g[b].y, d * g[b].z);
            }
            // F = sum x_b grad N_b / h; the rotation ignores the positive scale 1/h
            *q = extract_rotation(&f, *q, 12);
        });
    }

    /// Element stiffness block (a, b) of element e, unrotated.
    #[inline]
    fn k_block(&self, e: usize, a: usize, b: usize) -> DMat3 {
        self.body.k_block(e, a, b)
    }

    /// Element e's corner displacements from rest in its own rotated frame,
    /// `R^T (x_b - x_0) - (X_b - X_0)`.
    #[inline]
    fn local_displacements(&self, e: usize, r: &DMat3, x: &[DVec3]) -> [DVec3; 8] {
        let nodes = self.body.element_nodes[e];
        let rest = &self.body.rest;
        let rt = r.transpose();
        let (x0, r0) = (x[nodes[0] as usize], rest[nodes[0] as usize]);
        std::array::from_fn(|b| {
            let n = nodes[b] as usize;
            rt * (x[n] - x0) - (rest[n] - r0)
        })
    }

    /// Elastic forces at positions `x` with the rotations `rot`, per node.
    fn elastic_forces(&self, x: &[DVec3], rot: &[DMat3]) -> Vec<DVec3> {
        let body = &self.body;
        let per_element: Vec<[DVec3; 8]> = (0..body.element_count())
            .into_par_iter()
            .map(|e| {
                let u = self.local_displacements(e, &rot[e], x);
                std::array::from_fn(|a| {
                    let mut f = DVec3::ZERO;
                    for (b, ub) in u.iter().enumerate() {
                        f -= self.k_block(e, a, b) * *ub;
                    }
                    rot[e] * f
                })
            })
            .collect();
        (0..body.node_count())
            .into_par_iter()
            .map(|n| {
                let inc = &body.incident
                    [body.incident_start[n] as usize..body.incident_start[n + 1] as usize];
                inc.iter()
                    .map(|&(e, a)| per_element[e as usize][a as usize])
                    .fold(DVec3::ZERO, |s, f| s + f)
            })
            .collect()
    }

    /// Assembles `M + c R K R^T + ce R K_ersatz R^T + s diag(spring)` into the 27-slot
    /// blocks (`K_ersatz`: coarse elements' ersatz material, damped alone).
    fn assemble(&mut self, c: f64, s: f64, ce: f64, rot: &[DMat3]) {
        let mut blocks = std::mem::take(&mut self.blocks);
        blocks.resize(27 * self.body.node_count(), Mat3::ZERO);
        let this = &*self;
        let body = &self.body;
        blocks.par_chunks_mut(27).enumerate().for_each(|(n, dst)| {
            let mut out = [DMat3::ZERO; 27];
            let inc = &body.incident
                [body.incident_start[n] as usize..body.incident_start[n + 1] as usize];
            for &(e, a) in inc {
                let (e, a) = (e as usize, a as usize);
                let r = rot[e];
                let rt = r.transpose();
                if ce > 0.0 && body.ersatz[e] != (0.0, 0.0) {
                    for b in 0..8 {
                        let k = this.k_block(e, a, b) * c + body.ersatz_block(e, a, b) * ce;
                        out[slot(a, b)] += r * k * rt;
                    }
                } else {
                    for b in 0..8 {
                        out[slot(a, b)] += r * this.k_block(e, a, b) * rt * c;
                    }
                }
            }
            out[SELF_SLOT] += DMat3::from_diagonal(DVec3::splat(body.mass[n] + s * body.spring[n]));
            for (d, o) in dst.iter_mut().zip(&out) {
                *d = o.as_mat3();
            }
        });
        self.blocks = blocks;
    }

    /// One step of `dt` seconds.
    pub fn step(&mut self, dt: f64) -> StepStats {
        self.step_with(dt, false)
    }

    /// One step of `dt` seconds with the drive held where it is (its time does not advance):
    /// the body moves on under its forces while the clip stands still (a grab while paused).
    pub fn step_held(&mut self, dt: f64) -> StepStats {
        self.step_with(dt, true)
    }

    fn step_with(&mut self, dt: f64, hold: bool) -> StepStats {
        // a step makes a hundred parallel calls or more; from outside the thread pool each
        // one wakes a worker and puts the caller to sleep (about 20 us on Linux, the whole
        // step of a small body several times over), so the step runs on a worker of the
        // pool, where they cost next to nothing (the same work in the same chunks: the
        // result is the same bit for bit)
        if rayon::current_thread_index().is_none() {
            return rayon::scope(|_| self.step_in_pool(dt, hold));
        }
        self.step_in_pool(dt, hold)
    }

    fn step_in_pool(&mut self, dt: f64, hold: bool) -> StepStats {
        let mut clock = std::time::Instant::now();
        let mut lap = |d: &mut std::time::Duration| {
            let now = std::time::Instant::now();
            *d += now - clock;
            clock = now;
        };
        let mut ph = self.phases;
        let n = self.body.node_count();
        let t1 = if hold { self.time } else { self.time + dt };
        let target1 = self.drive.node_targets(&self.body, t1);
        // BDF2 needs the previous step, of the same size; the first step is backward Euler
        let prev = self
            .prev
            .as_ref()
            .filter(|(_, _, dtp)| (dtp - dt).abs() <= 1e-12 * dt);
        let (beta, xh, vh): (f64, Vec<DVec3>, Vec<DVec3>) = match prev {
            Some((xp, vp, _)) => (
                2.0 * dt / 3.0,
                (0..n).map(|i| (4.0 * self.x[i] - xp[i]) / 3.0).collect(),
                (0..n).map(|i| (4.0 * self.v[i] - vp[i]) / 3.0).collect(),
            ),
            None => (dt, self.x.clone(), self.v.clone()),
        };
        // rotations where the step will end, predicted from the last two steps (the lag of
        // rotations taken at the start feeds energy into large, fast rotations); the free
        // velocities start from the last two extrapolated, the pinned ones are prescribed
        let (predicted, guess): (Vec<DVec3>, Vec<DVec3>) = match prev {
            Some((xp, vp, _)) => (0..n)
                .map(|i| (2.0 * self.x[i] - xp[i], 2.0 * self.v[i] - vp[i]))
                .unzip(),
            None => (0..n)
                .map(|i| (self.x[i] + dt * self.v[i], self.v[i]))
                .unzip(),
        };
        let pinned: Vec<bool> = (0..n).map(|i| self.body.is_pinned(i)).collect();
        lap(&mut ph.targets);
        self.rotations_at(&predicted);
        lap(&mut ph.rotations);
        let coefficients = (
            beta * (beta + self.damping),
            beta * crate::coarse::ERSATZ_DAMPING,
            beta * beta,
        );
        let mut mf = self.matrix_free.take();
        let f = match &mut mf {
            Some(mf) => {
                mf.prepare(&mut self.body, &self.rot, coefficients, &self.pulls);
                lap(&mut ph.setup);
                let f = mf.forces(&self.body, &xh);
                lap(&mut ph.forces);
                f
            }
            None => {
                let _ = self.body.take_changes();
                let rot: Vec<DMat3> = self.rot.par_iter().map(|q| DMat3::from_quat(*q)).collect();
                let f = self.elastic_forces(&xh, &rot);
                lap(&mut ph.forces);
                let (c, ce, s) = coefficients;
                self.assemble(c, s, ce, &rot);
                for &(node, k, _) in &self.pulls {
                    let d = &mut self.blocks[27 * node as usize + SELF_SLOT];
                    *d += glam::Mat3::from_diagonal(glam::Vec3::splat((s * k) as f32));
                }
                lap(&mut ph.setup);
                f
            }
        };
        let g = self.gravity;
        let body = &self.body;
        let mut b: Vec<DVec3> = (0..n)
            .map(|i| {
                let m = body.mass[i];
                m * vh[i]
                    + beta
                        * (f[i] + m * g + self.external[i] + body.spring[i] * (target1[i] - xh[i]))
            })
            .collect();
        for &(node, k, anchor) in &self.pulls {
            let i = node as usize;
            b[i] += beta * k * (anchor - xh[i]);
        }
        let mut v: Vec<DVec3> = (0..n)
            .map(|i| {
                if pinned[i] {
                    (target1[i] - xh[i]) / beta
                } else {
                    guess[i]
                }
            })
            .collect();
        let stats = match &mut mf {
            Some(m) => {
                self.levels = m.depth();
                let mut sys = matrix_free::Step {
                    mf: m,
                    body: &self.body,
                };
                crate::cg::solve(
                    &mut sys,
                    &b,
                    &mut v,
                    &pinned,
                    self.tolerance,
                    self.max_iterations,
                )
            }
            None => self.solve(&b, &mut v, &pinned),
        };
        self.matrix_free = mf;
        lap(&mut ph.solve);
        ph.steps += 1;
        self.phases = ph;
        let xn: Vec<DVec3> = (0..n)
            .map(|i| {
                if pinned[i] {
                    target1[i]
                } else {
                    xh[i] + beta * v[i]
                }
            })
            .collect();
        let xo = std::mem::replace(&mut self.x, xn);
        let vo = std::mem::replace(&mut self.v, v);
        self.prev = Some((xo, vo, dt));
        self.target = target1;
        self.time = t1;
        self.last = stats;
        stats
    }

    /// Solves `A v = b` for the free nodes, the pinned entries of `v` prescribed, by
    /// conjugate gradients preconditioned with a multigrid V-cycle on the assembled matrix
    /// (the method before `matrix_free`, kept to measure against).
    fn solve(&mut self, b: &[DVec3], v: &mut [DVec3], pinned: &[bool]) -> StepStats {
        // the hierarchy is rebuilt every step: its Galerkin products cost about two solver
        // iterations, and coarse levels kept from earlier steps (rotated elements since)
        // more than double the iterations within four steps of a walk
        let blocks = std::mem::take(&mut self.blocks);
        let mut mg = Multigrid::new(
            self.body.node_ijk.clone(),
            self.body.neighbours.clone(),
            blocks,
            pinned,
        );
        let stats = crate::cg::solve(&mut mg, b, v, pinned, self.tolerance, self.max_iterations);
        self.levels = mg.depth();
        self.blocks = mg.into_blocks();
        stats
    }

    /// Kinetic, elastic (corotated, at the current rotations) and gravitational energy, J.
    pub fn energy(&self) -> (f64, f64, f64) {
        let body = &self.body;
        let kinetic: f64 = (0..body.node_count())
            .map(|i| 0.5 * body.mass[i] * self.v[i].length_squared())
            .sum();
        let elastic: f64 = (0..body.element_count())
            .map(|e| {
                let u = self.local_displacements(e, &DMat3::from_quat(self.rot[e]), &self.x);
                let mut s = 0.0;
                for a in 0..8 {
                    for b in 0..8 {
                        s += u[a].dot(self.k_block(e, a, b) * u[b]);
                    }
                }
                0.5 * s
            })
            .sum();
        let potential: f64 = (0..body.node_count())
            .map(|i| -body.mass[i] * self.gravity.dot(self.x[i]))
            .sum();
        (kinetic, elastic, potential)
    }

    /// The skin's vertices now, mesh units: the skinning-only (or pinned-only) position plus
    /// the interpolated deviation of its element's nodes from their targets.
    pub fn skin_positions(&self) -> Vec<DVec3> {
        self.skin_positions_from(&self.skin_kinematic())
    }

    /// [`Simulation::skin_positions`] from the kinematic positions already computed (the
    /// result of [`Simulation::skin_kinematic`]), so a frame that needs both skins once.
    pub fn skin_positions_from(&self, lbs: &[DVec3]) -> Vec<DVec3> {
        let mpu = self.body.meters_per_unit;
        lbs.par_iter()
            .zip(self.body.embedding.par_iter())
            .map(|(p, (nodes, w))| {
                let mut d = DVec3::ZERO;
                for (n, w) in nodes.iter().zip(w) {
                    let n = *n as usize;
                    d += *w * (self.x[n] - self.target[n]);
                }
                *p + d / mpu
            })
            .collect()
    }

    /// Every node's deviation from its kinematic target now, mesh units: what the skin's
    /// embedding interpolates onto the skinning-only pose ([`Simulation::skin_positions`]
    /// is that sum on the CPU; a renderer does it on the GPU from this, the palette and
    /// the influences of [`Drive::skin_influences`]).
    pub fn node_deviations(&self) -> Vec<DVec3> {
        let to_units = 1.0 / self.body.meters_per_unit;
        self.x
            .iter()
            .zip(&self.target)
            .map(|(x, t)| (*x - *t) * to_units)
            .collect()
    }

    /// The skinning matrices now ([`Drive::skin_palette`]).
    pub fn skin_palette(&self) -> Vec<glam::DMat4> {
        self.drive.skin_palette(self.time)
    }

    /// Skin vertex `v`'s skinning-only (or pinned-only) position now, mesh units.
    pub fn skin_kinematic_vertex(&self, v: usize) -> DVec3 {
        self.drive.skin_target(v, self.time)
    }

    /// The skinning-only (or pinned-only) positions of the skin now, mesh units.
    pub fn skin_kinematic(&self) -> Vec<DVec3> {
        self.drive.skin_targets(self.time)
    }
}

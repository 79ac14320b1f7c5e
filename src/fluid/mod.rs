//! Cundall's pore-network flow, fully coupled to the particles (SPEC section 2).
//!
//! The stage is plugged in by the scene, not by the engine: before each mechanical cycle the
//! scene calls [`Fluid::step`], which (1) rebuilds the network when the set of bounding
//! contacts changed, moving fluid contents from the old domains to the new ones without loss,
//! (2) recomputes the domain volumes at the current positions, (3) advances the pressures over
//! the mechanical step with the chosen method, and (4) writes the pressure forces into the
//! particles' external forces and the walls' external loads, and the fluid's stiffness into
//! the engine's time-step estimate.

pub mod network;
pub mod permeability;
pub mod solver;

use crate::engine::team::{for_ranges, SharedSlice};
use crate::engine::World;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::params::{FarBoundary, FluidMethod, FluidParams};
use network::{EdgeSet, Geometry, Topology, Vert};
use serde::{Deserialize, Serialize};
use solver::{Domains, Pipe, Workspace};

/// Largest number of conjugate-gradient iterations of one implicit solve.
pub const MAX_CG_ITERATIONS: u32 = 20_000;
/// The largest relative fluid volume balance error a healthy run can have (it closes to about
/// 1e-13: SPEC section 2); more is reported as an instability.
pub const MAX_BALANCE_ERROR: f64 = 1e-6;
/// The held fluid spring's step, k*dt, at most this times sqrt(m/k_fluid) (a zero-order
/// hold of a spring goes unstable near 2).
pub const HOLD_SAFETY: f64 = 1.0;

/// Counters of the fluid stage (for summaries and the performance doc).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FluidStats {
    pub network_rebuilds: u64,
    pub solves: u64,
    /// Total CG iterations (implicit) or sub-steps (explicit).
    pub iterations: u64,
    pub max_iterations: u32,
    /// Smallest explicit stability limit seen (s).
    pub min_explicit_limit_s: f64,
    /// Domains whose volume was raised to the floor at the last step.
    pub floored_domains: usize,
    /// Cluster loops that no domain encloses (dropped from the network), at the last rebuild.
    pub orphan_loops: u32,
    /// With `solve_interval` > 1: the fewest cycles the fluid stiffness allowed the pressures
    /// to be held for (the interval actually used is the smaller of the two); 0 when the
    /// fluid is solved every cycle.
    pub fewest_hold_cycles: u32,
}

/// The cycles, time and injected volume since the last fluid step (with
/// `solve_interval` > 1), and the most cycles the pressures may be held
/// ([`Fluid::hold_limit`]; 0 before the first step, which the first cycle then takes).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
struct Pending {
    cycles: u32,
    time: f64,
    volume: f64,
    cap: u32,
}

/// The fluid stage.
#[derive(Clone, Serialize, Deserialize)]
pub struct Fluid {
    pub params: FluidParams,
    /// Initial hydraulic aperture a0 (m) and the aperture-halving normal force F0 (N/m).
    pub a0: f64,
    /// a0 from the permeability formula taken literally (all apertures equal to a0), for
    /// reference; `a0` is the aperture at which the consolidated network, narrowed by
    /// compression, conducts as the formula's network does (effective medium), times
    /// `aperture_factor`.
    pub formula_a0: f64,
    pub f0: f64,
    pub hole_centre: Option<Vec2>,
    /// Injection rate into the hole domain (m^3/s per metre).
    pub rate: f64,
    /// Cumulative injected and drained volumes (m^3 per metre).
    pub injected: f64,
    pub drained: f64,
    /// Sum over non-drained domains of the reference contents created minus removed since the
    /// start: stored = sum(excess) + r_delta.
    r_delta: f64,
    /// The network's contacts (planar), and the candidates they were made from.
    pub edges: EdgeSet,
    candidates: EdgeSet,
    pub stats: FluidStats,
    pub topo: Topology,
    pub geom: Geometry,
    /// Contents (reference, excess) and the per-step volumes and pressures. Everything,
    /// the solver's workspace and warm start included, is serialised, so a restored stage
    /// continues bit for bit.
    pub dom: Domains,
    ws: Workspace,
    pipes: Vec<Pipe>,
    contact_idx: Vec<u32>,
    contact_epoch: u64,
    entry_domain: Vec<u32>,
    /// With `solve_interval` > 1: what has passed since the last fluid step.
    pending: Pending,
    /// One past the largest domain in `entry_domain`, for the unchecked reads of the
    /// particles' pressure forces (set with it, and again after a deserialisation).
    #[serde(skip)]
    entry_domain_bound: Option<u32>,
}

/// Aperture of a contact: compressed `a0*F0/(Fn + F0)`, open (non-negative surface gap g)
/// `a0 + g`. The law follows the contact's geometry, not its bond.
#[inline]
pub fn aperture(a0: f64, f0: f64, gap: f64, fn_compressive: f64) -> f64 {
    if gap >= 0.0 {
        a0 + gap
    } else {
        a0 * f0 / (fn_compressive.max(0.0) + f0)
    }
}

/// Pipe length Lp = 4*r1*r2/(r1 + r2); a wall contact is the limit r2 -> infinity, 4*r1.
#[inline]
pub fn pipe_length(r1: f64, r2: Option<f64>) -> f64 {
    match r2 {
        Some(r2) => 4.0 * r1 * r2 / (r1 + r2),
        None => 4.0 * r1,
    }
}

/// Poiseuille conductance of a pipe: q = C*(pA - pB) with C = a^3/(12*mu*Lp).
#[inline]
pub fn conductance(a: f64, mu: f64, lp: f64) -> f64 {
    a * a * a / (12.0 * mu * lp)
}

/// The initial aperture from the Tokyo-model permeability (SPEC section 2):
/// `a0 = [12*pi*k0*(1 - Sh)^N * sum r^2 / sum Lp]^(1/3)`.
pub fn initial_aperture(k0: f64, sh: f64, n: f64, sum_r2: f64, sum_lp: f64) -> f64 {
    libm::cbrt(12.0 * std::f64::consts::PI * k0 * libm::pow(1.0 - sh, n) * sum_r2 / sum_lp)
}

impl Fluid {
    /// Build the network on the current state of `w` (all domains at p0) with the hole
    /// (if any) fed at `rate`. `sh` is the sample's hydrate saturation (for a0).
    pub fn new(
        w: &World,
        params: &FluidParams,
        sh: f64,
        hole_centre: Option<Vec2>,
        rate: f64,
    ) -> Result<Self> {
        let candidates = network::select_edges(w, &EdgeSet::default(), 0.0);
        let edges = network::planarize(w, &candidates);
        let topo = network::trace(w, &edges, hole_centre);
        if topo.domains() == 0 {
            return Err(Error::NotConverged {
                stage: "pore network".into(),
                what: "the contact graph encloses no domain".into(),
            });
        }
        if hole_centre.is_some() && topo.hole.is_none() {
            return Err(Error::NotConverged {
                stage: "pore network".into(),
                what: "no domain encloses the injection hole (is the hole ring closed?)".into(),
            });
        }
        let f0 = if params.f0 > 0.0 {
            params.f0
        } else {
            mean_normal_force(w)
        };
        // the pair pipes of the initial network: (Lp, surface gap, compressive normal force)
        let mut pp_pipes: Vec<(f64, f64, f64)> = Vec::new();
        for p in topo.pipes.iter().filter(|p| p.j != u32::MAX) {
            let (i, j) = (p.i as usize, p.j as usize);
            let (ri, rj) = (w.p.radius[i], w.p.radius[j]);
            let gap = (w.p.pos[j] - w.p.pos[i]).norm() - ri - rj;
            let fnc = w
                .contacts
                .binary_search_by(|c| (c.i, c.j).cmp(&(p.i, p.j)))
                .map(|k| w.contacts[k].fn_ - w.contacts[k].fbn)
                .unwrap_or(0.0);
            pp_pipes.push((pipe_length(ri, Some(rj)), gap, fnc));
        }
        let sum_r2: f64 = w.p.radius.iter().map(|r| r * r).sum();
        let sum_lp: f64 = pp_pipes.iter().map(|p| p.0).sum();
        let formula_a0 = initial_aperture(params.k0, sh, params.tokyo_exponent, sum_r2, sum_lp);
        if !(formula_a0.is_finite() && formula_a0 > 0.0 && f0.is_finite() && f0 > 0.0) {
            return Err(Error::NotConverged {
                stage: "pore network".into(),
                what: format!(
                    "initial aperture a0 = {formula_a0:e} or F0 = {f0:e} is not positive"
                ),
            });
        }
        // a0 such that the consolidated network, its apertures narrowed by compression,
        // conducts as the network of the formula does (every aperture a0_formula), both taken
        // as random networks in Kirkpatrick's effective medium (docs/fluid.md). The surface
        // gaps of pairs bonded apart are left out: they add to a0, not scale it.
        let z = 2.0 * pp_pipes.len() as f64 / topo.domains() as f64;
        let Some(gain) = compression_aperture_gain(&pp_pipes, f0, z) else {
            return Err(Error::NotConverged {
                stage: "pore network".into(),
                what: format!(
                    "no effective-medium conductance for the initial aperture ({} pair pipes, \
                     {} domains, mean coordination {z:.3}: a connected network needs more than 2)",
                    pp_pipes.len(),
                    topo.domains()
                ),
            });
        };
        let a0 = params.aperture_factor * formula_a0 * gain;
        let mut f = Fluid {
            params: params.clone(),
            a0,
            formula_a0,
            f0,
            hole_centre,
            rate,
            injected: 0.0,
            drained: 0.0,
            r_delta: 0.0,
            edges,
            candidates,
            stats: FluidStats {
                min_explicit_limit_s: f64::INFINITY,
                ..Default::default()
            },
            topo,
            geom: Geometry::default(),
            dom: Domains::default(),
            ws: Workspace::default(),
            pipes: Vec::new(),
            contact_idx: Vec::new(),
            contact_epoch: u64::MAX,
            entry_domain: Vec::new(),
            pending: Pending::default(),
            entry_domain_bound: None,
        };
        f.after_trace(w);
        let nd = f.topo.domains();
        f.dom.reference = f.dom.volume.clone();
        f.dom.excess = vec![0.0; nd];
        f.dom.update_pressures(f.params.p0, f.kf());
        Ok(f)
    }

    /// Change the injection rate into the hole (m^3/s per metre) from the next step on.
    pub fn set_rate(&mut self, q: f64) {
        self.rate = q;
    }

    /// The bulk modulus the network uses: Kf * kf_scale.
    pub fn kf(&self) -> f64 {
        self.params.bulk_modulus * self.params.kf_scale
    }

    fn floor(&self) -> f64 {
        self.params.volume_floor
    }

    /// Geometry, flags and per-entry tables of a freshly traced topology.
    fn after_trace(&mut self, w: &World) {
        let nd = self.topo.domains();
        network::geometry(
            w,
            &self.topo,
            self.floor(),
            &mut self.geom,
            &mut self.dom.volume,
        );
        self.dom.drained = self
            .topo
            .at_wall
            .iter()
            .map(|&a| a && self.params.boundary == FarBoundary::Drained)
            .collect();
        // the hole's entry is set by each fluid step
        self.dom.source = vec![0.0; nd];
        self.dom.pressure.resize(nd, self.params.p0);
        self.entry_domain.clear();
        for d in 0..nd {
            let n = self.topo.start[d + 1] - self.topo.start[d];
            self.entry_domain
                .extend(std::iter::repeat_n(d as u32, n as usize));
        }
        self.entry_domain_bound = Some(nd as u32);
        self.contact_epoch = u64::MAX;
        self.stats.orphan_loops = self.topo.orphan_loops;
    }

    /// Fluid stored in the non-drained domains since the start (m^3 per metre).
    pub fn stored(&self) -> f64 {
        let mut s = 0.0;
        for d in 0..self.dom.len() {
            if !self.dom.drained[d] {
                s += self.dom.excess[d];
            }
        }
        s + self.r_delta
    }

    /// |injected - stored - drained| relative to the largest of the three (absolute while
    /// all are below 1e-12 m^3 per metre: nothing has moved yet).
    pub fn balance_error(&self) -> f64 {
        let (i, s, d) = (self.injected, self.stored(), self.drained);
        let e = (i - s - d).abs();
        let scale = i.abs().max(s.abs()).max(d.abs());
        if scale > 1e-12 {
            e / scale
        } else {
            e
        }
    }

    /// The volume balance must close to round-off (the contents are conserved by
    /// construction); a larger error means a broken state, reported as an instability.
    pub fn check_balance(&self) -> std::result::Result<(), String> {
        let e = self.balance_error();
        if e.is_finite() && e <= MAX_BALANCE_ERROR {
            return Ok(());
        }
        Err(format!(
            "the fluid volume balance is broken: injected {:.6e}, stored {:.6e}, drained {:.6e} m^3 per metre (relative error {e:.2e}, at most {MAX_BALANCE_ERROR:e})",
            self.injected,
            self.stored(),
            self.drained
        ))
    }

    /// Pressure of the hole domain (the injection pressure), or p0 without a hole.
    pub fn hole_pressure(&self) -> f64 {
        match self.topo.hole {
            Some(h) => self.dom.pressure[h as usize],
            None => self.params.p0,
        }
    }

    /// Volume of the hole domain (m^3 per metre).
    pub fn hole_volume(&self) -> f64 {
        match self.topo.hole {
            Some(h) => self.dom.volume[h as usize],
            None => 0.0,
        }
    }

    /// Rebuild the network on a given edge set and move the contents across: contents of
    /// merged domains add up, a split domain's content is shared by volume, so fluid is
    /// conserved (what crosses to or from the drained boundary is booked as drained).
    pub fn rebuild_with(&mut self, w: &World, edges: EdgeSet) {
        let old_topo = std::mem::take(&mut self.topo);
        let old = std::mem::take(&mut self.dom);
        self.topo = network::trace(w, &edges, self.hole_centre);
        self.edges = edges;
        self.after_trace(w);
        self.stats.network_rebuilds += 1;
        let (no, nn) = (old.len(), self.topo.domains());
        // union-find over old domains [0, no) and new domains [no, no + nn)
        let mut parent: Vec<u32> = (0..(no + nn) as u32).collect();
        fn root(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        fn unite(p: &mut [u32], a: u32, b: u32) {
            let (ra, rb) = (root(p, a), root(p, b));
            if ra != rb {
                let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                p[hi as usize] = lo;
            }
        }
        let mut has_old = vec![false; nn];
        for &(u, v, dn) in &self.topo.half_edges {
            if let Ok(k) = old_topo
                .half_edges
                .binary_search_by(|e| (e.0, e.1).cmp(&(u, v)))
            {
                let dold = old_topo.half_edges[k].2;
                unite(&mut parent, dold, no as u32 + dn);
                has_old[dn as usize] = true;
            }
        }
        // new domains made only of new edges join a neighbour across a pipe
        for _ in 0..4 {
            let mut changed = false;
            for p in &self.topo.pipes {
                let (a, b) = (p.a as usize, p.b as usize);
                if has_old[a] != has_old[b] {
                    unite(&mut parent, no as u32 + p.a, no as u32 + p.b);
                    has_old[a] = true;
                    has_old[b] = true;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        // clusters, in order of their smallest member
        let mut members: Vec<(u32, u32)> = (0..(no + nn) as u32)
            .map(|x| (root(&mut parent, x), x))
            .collect();
        members.sort_unstable();
        let mut reference = vec![0.0; nn];
        let mut excess = vec![0.0; nn];
        let mut k = 0;
        while k < members.len() {
            let r = members[k].0;
            let mut e = k;
            while e < members.len() && members[e].0 == r {
                e += 1;
            }
            let olds: Vec<usize> = members[k..e]
                .iter()
                .filter(|m| (m.1 as usize) < no)
                .map(|m| m.1 as usize)
                .collect();
            let news: Vec<usize> = members[k..e]
                .iter()
                .filter(|m| (m.1 as usize) >= no)
                .map(|m| m.1 as usize - no)
                .collect();
            k = e;
            if news.is_empty() {
                // old domains that vanished entirely (cluster loops dropped): their fluid
                // leaves the network; count it as drained so the balance still closes
                for &o in &olds {
                    if !old.drained[o] {
                        self.drained += old.excess[o] + old.reference[o];
                        self.r_delta -= old.reference[o];
                    }
                }
                continue;
            }
            let drained_any =
                olds.iter().any(|&o| old.drained[o]) || news.iter().any(|&n| self.dom.drained[n]);
            if olds.len() == 1
                && news.len() == 1
                && old.drained[olds[0]] == self.dom.drained[news[0]]
            {
                // unchanged domain: keep its content as it is
                reference[news[0]] = old.reference[olds[0]];
                excess[news[0]] = old.excess[olds[0]];
                continue;
            }
            let (mut r_old, mut e_old, mut v_old) = (0.0, 0.0, 0.0);
            for &o in olds.iter().filter(|&&o| !old.drained[o]) {
                r_old += old.reference[o];
                e_old += old.excess[o];
                v_old += old.volume[o];
            }
            let nd_news: Vec<usize> = news
                .iter()
                .copied()
                .filter(|&n| !self.dom.drained[n])
                .collect();
            let v_new: f64 = nd_news.iter().map(|&n| self.dom.volume[n]).sum();
            // content ratio minus one: (M/V - 1)
            let ratio_m1 = if drained_any || olds.is_empty() {
                if v_old > 0.0 {
                    (e_old + (r_old - v_old)) / v_old
                } else {
                    0.0
                }
            } else if v_new > 0.0 {
                (e_old + (r_old - v_new)) / v_new
            } else {
                0.0
            };
            let (mut r_new, mut e_new) = (0.0, 0.0);
            for &n in &nd_news {
                let v = self.dom.volume[n];
                reference[n] = v;
                excess[n] = v * ratio_m1;
                r_new += v;
                e_new += excess[n];
            }
            self.r_delta += r_new - r_old;
            // what the non-drained domains lost (or gained) went to (or came from) the drain;
            // without a drained member this is round-off only, and is booked the same way
            self.drained += (e_old - e_new) + (r_old - r_new);
        }
        self.dom.reference = reference;
        self.dom.excess = excess;
        self.dom.update_pressures(self.params.p0, self.kf());
    }

    fn refresh_contact_index(&mut self, w: &World) {
        if self.contact_epoch == w.rebuilds && self.contact_idx.len() == self.topo.pipes.len() {
            return;
        }
        self.contact_idx = self
            .topo
            .pipes
            .iter()
            .map(|p| {
                if p.j == u32::MAX {
                    u32::MAX
                } else {
                    w.contacts
                        .binary_search_by(|c| (c.i, c.j).cmp(&(p.i, p.j)))
                        .map(|k| k as u32)
                        .unwrap_or(u32::MAX)
                }
            })
            .collect();
        self.contact_epoch = w.rebuilds;
    }

    /// Conductances of the pipes at the current state.
    fn conductances(&mut self, w: &World) {
        let mu = self.params.viscosity;
        let kw = 2.0 * w.laws.wall_ec;
        let (a0, f0) = (self.a0, self.f0);
        let idx = &self.contact_idx;
        let np = self.topo.pipes.len();
        self.pipes.resize(np, Pipe { a: 0, b: 0, c: 0.0 });
        let out = SharedSlice::new(&mut self.pipes);
        let pipes = &self.topo.pipes;
        assert!(idx.len() >= np);
        // the two particle arrays cut to one length, so that one check covers an index in both
        let m = w.p.pos.len().min(w.p.radius.len());
        let (pos, rad) = (&w.p.pos[..m], &w.p.radius[..m]);
        let one = |ci: u32, p: &network::NetPipe| {
            let i = p.i as usize;
            let (pi, ri) = (pos[i], rad[i]);
            let (gap, fnc, lp) = if p.j == u32::MAX {
                let ov = w.walls[p.wall as usize].overlap_at(pi, ri);
                (-ov, kw * ov.max(0.0), pipe_length(ri, None))
            } else {
                let j = p.j as usize;
                let (pj, rj) = (pos[j], rad[j]);
                let gap = (pj - pi).norm() - ri - rj;
                let fnc = if ci == u32::MAX {
                    0.0
                } else {
                    let c = &w.contacts[ci as usize];
                    c.fn_ - c.fbn
                };
                (gap, fnc, pipe_length(ri, Some(rj)))
            };
            Pipe {
                a: p.a,
                b: p.b,
                c: conductance(aperture(a0, f0, gap, fnc), mu, lp),
            }
        };
        for_ranges(w.team(), np, 8, 1024, |r| {
            // SAFETY: the ranges are disjoint, one a thread
            let o = unsafe { out.range(r.clone()) };
            for ((slot, p), &ci) in o.iter_mut().zip(&pipes[r.clone()]).zip(&idx[r]) {
                *slot = one(ci, p);
            }
        });
    }

    /// Advance the fluid over the coming mechanical step `dt` and load the particles.
    pub fn step(&mut self, w: &mut World, dt: f64) -> Result<()> {
        self.step_with(w, dt, None::<fn(&mut World, bool)>)
    }

    /// One cycle on several threads: as [`Self::step`] followed by `contacts` (the world's
    /// contact pass of the cycle, [`World::contact_phase`]), with the contact pass run beside
    /// the pressure solve. Neither reads what the other writes: the solve works on the
    /// network's own state, the contact pass on the particles' positions and the contacts
    /// (the conductances have read the contacts' forces before it), and the pressures reach
    /// the particles' external forces only after both, before the caller gathers the
    /// forces. So the numbers are those of [`Self::step`] then the cycle. A cycle whose
    /// network was rebuilt changes the time step after the solve, which the contact pass
    /// must use: that cycle runs the two in turn.
    pub fn step_beside(
        &mut self,
        w: &mut World,
        dt: f64,
        contacts: impl FnOnce(&mut World, bool) + Send,
    ) -> Result<()> {
        self.step_with(w, dt, Some(contacts))
    }

    /// [`Self::step`], with `contacts` (if any) run in the cycle as [`Self::step_beside`]
    /// says. With `solve_interval` > 1 the pressures (and their forces in the world) are held
    /// until that many cycles have passed; then one fluid step over their summed time, at
    /// the mean rate they injected.
    fn step_with<F: FnOnce(&mut World, bool) + Send>(
        &mut self,
        w: &mut World,
        dt: f64,
        contacts: Option<F>,
    ) -> Result<()> {
        let every = self.params.solve_interval.max(1);
        if every == 1 {
            return self.solve(w, dt, self.rate, contacts);
        }
        let p = &mut self.pending;
        p.cycles += 1;
        p.time += dt;
        p.volume += self.rate * dt;
        if p.cycles < every.min(p.cap) {
            if let Some(c) = contacts {
                c(w, false);
            }
            return Ok(());
        }
        let (t, v) = (p.time, p.volume);
        let r = self.solve(w, t, v / t, contacts);
        let cap = self.hold_limit(w, dt);
        let fewest = &mut self.stats.fewest_hold_cycles;
        if *fewest == 0 || cap < *fewest {
            *fewest = cap;
        }
        self.pending = Pending {
            cap,
            ..Pending::default()
        };
        r
    }

    /// How many cycles the pressures may be held: the fluid acts on the particles as a
    /// spring (`extra_stiffness`, Kf*chord^2/V), and held over k cycles it is integrated with a
    /// step of k*dt, so k*dt stays under [`HOLD_SAFETY`] of the fastest fluid-spring period
    /// scale `sqrt(m/k_f)`. (Holding it longer blew the 4 mm sample apart within 100 cycles
    /// at k = 10.)
    fn hold_limit(&self, w: &World, dt: f64) -> u32 {
        let mut tmin = f64::INFINITY;
        for (i, &k) in w.extra_stiffness.iter().enumerate() {
            if k > 0.0 {
                tmin = tmin.min((w.p.imass[i] / k).sqrt());
            }
        }
        if !tmin.is_finite() {
            return crate::params::MAX_SOLVE_INTERVAL;
        }
        ((HOLD_SAFETY * tmin / dt).floor() as u32).clamp(1, crate::params::MAX_SOLVE_INTERVAL)
    }

    /// One fluid step over `dt` with `rate` into the hole: the network (rebuilt if the contact
    /// set changed), the geometry, the conductances, the pressure solve, the forces on the
    /// particles. `contacts` (if any) runs beside the pressure solve, or after the step when
    /// the network was rebuilt (see [`Self::step_beside`]).
    fn solve<F: FnOnce(&mut World, bool) + Send>(
        &mut self,
        w: &mut World,
        dt: f64,
        rate: f64,
        contacts: Option<F>,
    ) -> Result<()> {
        let rebuilt = self.network_stage(w);
        let (solved, secs, contacts) = match contacts {
            Some(c) if !rebuilt => {
                let ((r, secs), ()) = match w.take_team() {
                    // the two parts on the world's team, each on whichever of its threads
                    // takes it (neither uses rayon)
                    Some(team) => {
                        let solve = std::sync::Mutex::new(Some((&mut *self, dt, rate)));
                        let pass = std::sync::Mutex::new(Some((c, &mut *w)));
                        let out = std::sync::Mutex::new(None);
                        team.run(2, |k| {
                            if k == 0 {
                                let taken = solve.lock().unwrap_or_else(|e| e.into_inner()).take();
                                if let Some((f, dt, rate)) = taken {
                                    let r = f.pressure_stage(dt, rate);
                                    *out.lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                                }
                            } else {
                                let taken = pass.lock().unwrap_or_else(|e| e.into_inner()).take();
                                if let Some((c, w)) = taken {
                                    c(w, true);
                                }
                            }
                        });
                        let r = out
                            .into_inner()
                            .unwrap_or_else(|e| e.into_inner())
                            .expect("the solve ran");
                        w.put_team(Some(team));
                        (r, ())
                    }
                    None => rayon::join(|| self.pressure_stage(dt, rate), || c(w, true)),
                };
                (r, secs, None)
            }
            other => {
                let (r, secs) = self.pressure_stage(dt, rate);
                (r, secs, other)
            }
        };
        w.times.pressure_solve += secs;
        let r = self.finish_stage(w, solved, rebuilt);
        if let Some(c) = contacts {
            c(w, false);
        }
        r
    }

    /// The network (rebuilt if the contact set changed), the geometry and the conductances.
    /// Returns whether the network was rebuilt.
    fn network_stage(&mut self, w: &mut World) -> bool {
        let clock = std::time::Instant::now();
        let gap_off = self.params.separation_gap * self.a0;
        let mut rebuilt = false;
        if network::edges_changed(w, &self.candidates, gap_off) {
            let cand = network::select_edges(w, &self.candidates, gap_off);
            let edges = network::planarize(w, &cand);
            self.candidates = cand;
            if edges != self.edges {
                self.rebuild_with(w, edges);
                rebuilt = true;
            }
        }
        if !rebuilt {
            self.set_bounds();
            network::geometry(
                w,
                &self.topo,
                self.floor(),
                &mut self.geom,
                &mut self.dom.volume,
            );
        }
        self.refresh_contact_index(w);
        self.conductances(w);
        w.times.fluid_network += clock.elapsed().as_secs_f64();
        rebuilt
    }

    /// The pressure solve over `dt` with `rate` into the hole, on the network's own state
    /// (the world is not touched). Returns its outcome and its wall time.
    fn pressure_stage(&mut self, dt: f64, rate: f64) -> (Result<()>, f64) {
        let clock = std::time::Instant::now();
        let (p0, kf) = (self.params.p0, self.kf());
        if let Some(h) = self.topo.hole {
            self.dom.source[h as usize] = rate;
        }
        let solved = match self.params.method {
            FluidMethod::Implicit => solver::step_implicit(
                &mut self.dom,
                &self.pipes,
                dt,
                p0,
                kf,
                self.params.solver_tolerance,
                MAX_CG_ITERATIONS,
                self.stats.network_rebuilds,
                &mut self.ws,
            ),
            FluidMethod::Explicit => Ok(solver::step_explicit(
                &mut self.dom,
                &self.pipes,
                dt,
                p0,
                kf,
                self.params.explicit_safety,
                &mut self.ws,
            )),
        };
        let r = solved.map(|(dr, st)| {
            self.drained += dr;
            if self.topo.hole.is_some() {
                self.injected += rate * dt;
            }
            self.stats.solves += 1;
            self.stats.iterations += st.iterations as u64;
            self.stats.max_iterations = self.stats.max_iterations.max(st.iterations);
            self.stats.min_explicit_limit_s = self.stats.min_explicit_limit_s.min(st.dt_stable);
            self.stats.floored_domains = self
                .geom
                .raw_volume
                .iter()
                .zip(&self.dom.volume)
                .filter(|(r, v)| r < v)
                .count();
        });
        (r, clock.elapsed().as_secs_f64())
    }

    /// After the pressure solve: its outcome checked, the forces on the particles, and the
    /// time step when the network was rebuilt.
    fn finish_stage(&mut self, w: &mut World, solved: Result<()>, rebuilt: bool) -> Result<()> {
        solved?;
        let clock = std::time::Instant::now();
        if self.dom.pressure.iter().any(|p| !p.is_finite()) {
            return Err(Error::Unstable {
                time: w.time,
                step: w.steps,
                what: "a pore pressure is not finite".into(),
            });
        }
        self.load(w);
        if rebuilt {
            w.update_time_step();
        }
        w.times.fluid_forces += clock.elapsed().as_secs_f64();
        Ok(())
    }

    /// One past the largest domain in `entry_domain`.
    fn compute_entry_domain_bound(&self) -> u32 {
        self.entry_domain.iter().map(|&d| d + 1).max().unwrap_or(0)
    }

    /// The bounds of the geometry's and the load's unchecked reads, where a deserialisation
    /// (which skips them) left them unset.
    fn set_bounds(&mut self) {
        self.topo.set_bounds();
        if self.entry_domain_bound.is_none() {
            self.entry_domain_bound = Some(self.compute_entry_domain_bound());
        }
    }

    /// Write the pressure forces and the fluid stiffness into the world.
    #[allow(clippy::needless_range_loop)]
    pub fn load(&self, w: &mut World) {
        let n = w.p.len();
        let kf = self.kf();
        let t = &self.topo;
        let g = &self.geom;
        // the entries' reads below are unchecked: every entry a particle lists, and every
        // domain an entry names, checked here once against the arrays they index
        let pb = t.part_bound.unwrap_or_else(|| t.compute_part_bound()) as usize;
        let db = self
            .entry_domain_bound
            .unwrap_or_else(|| self.compute_entry_domain_bound()) as usize;
        let (ed, chord) = (&self.entry_domain[..], &g.chord[..]);
        let (pres, drained, vol) = (
            &self.dom.pressure[..],
            &self.dom.drained[..],
            &self.dom.volume[..],
        );
        assert!(
            pb <= ed.len().min(chord.len()) && db <= pres.len().min(drained.len()).min(vol.len()),
            "the network's entries do not match its domains"
        );
        let mut stiff = std::mem::take(&mut w.extra_stiffness);
        stiff.resize(n, 0.0);
        let (forces, stiffs) = (
            SharedSlice::new(&mut w.p.ext_force[..]),
            SharedSlice::new(&mut stiff[..]),
        );
        for_ranges(w.team(), n, 8, 512, |r| {
            // SAFETY: the ranges are disjoint, one a thread
            let (fs, ks) = unsafe { (forces.range(r.clone()), stiffs.range(r.clone())) };
            for ((i, fo), ko) in r.zip(fs).zip(ks) {
                let mut f = Vec2::ZERO;
                let mut k = 0.0;
                if i + 1 < t.part_start.len() {
                    let es =
                        &t.part_entries[t.part_start[i] as usize..t.part_start[i + 1] as usize];
                    for &e in es {
                        let e = e as usize;
                        // SAFETY: e < pb and d < db, both checked against the arrays above
                        let (c, p, drained, v) = unsafe {
                            let d = *ed.get_unchecked(e) as usize;
                            (
                                *chord.get_unchecked(e),
                                *pres.get_unchecked(d),
                                *drained.get_unchecked(d),
                                *vol.get_unchecked(d),
                            )
                        };
                        f += Vec2::new(c.y, -c.x) * p;
                        if !drained {
                            k += kf * c.norm2() / v;
                        }
                    }
                }
                *fo = f;
                *ko = k;
            }
        });
        w.extra_stiffness = stiff;
        // the walls' forces: the pressure on each domain's wall pieces, summed in domain
        // order (a domain without wall pieces, most of them, would add p*0 = +-0 to each
        // sum, which leaves it as it is for a finite p: skipping it gives the same bits;
        // the pressures are checked finite after each solve, before they are loaded)
        let mut sums = [0.0f64; 4];
        if w.walls.len() == 4 {
            for (&p, wl) in self.dom.pressure.iter().zip(&g.wall_len) {
                if *wl != [0.0; 4] {
                    for k in 0..4 {
                        sums[k] += p * wl[k];
                    }
                }
            }
        }
        for (k, wall) in w.walls.iter_mut().enumerate() {
            wall.ext_force = sums.get(k).copied().unwrap_or(0.0);
        }
    }

    /// Steady-state permeability along `axis` (0: x, 1: y; m^2): the domains at the wall
    /// where the axis starts held at `dp`, those at the opposite wall at 0, the two other
    /// walls impermeable. Darcy in 2D with unit thickness: q = (k/mu) * dp/L * H.
    pub fn permeability(&mut self, w: &World, dp: f64, axis: usize) -> Result<f64> {
        if axis > 1 {
            return Err(Error::param("axis", axis, "0 (x) or 1 (y)"));
        }
        self.refresh_contact_index(w);
        self.conductances(w);
        let nd = self.dom.len();
        let (lo_wall, hi_wall) = (2 * axis as u8, 2 * axis as u8 + 1);
        let mut inlet = vec![false; nd];
        let mut outlet = vec![false; nd];
        for d in 0..nd {
            for e in self.topo.entries_of(d) {
                let k = match e.v {
                    Vert::Wall(k, _) => k,
                    Vert::Corner(a, b) => [a, b][axis],
                    _ => continue,
                };
                if k == lo_wall {
                    inlet[d] = true;
                } else if k == hi_wall {
                    outlet[d] = true;
                }
            }
        }
        let fixed: Vec<Option<f64>> = (0..nd)
            .map(|d| {
                if inlet[d] {
                    Some(dp)
                } else if outlet[d] {
                    Some(0.0)
                } else {
                    None
                }
            })
            .collect();
        let p = solver::steady_state(nd, &self.pipes, &fixed, 1e-12, 200_000)?;
        let mut q = 0.0;
        for pp in &self.pipes {
            let (a, b) = (pp.a as usize, pp.b as usize);
            if inlet[a] && !inlet[b] {
                q += pp.c * (p[a] - p[b]);
            } else if inlet[b] && !inlet[a] {
                q += pp.c * (p[b] - p[a]);
            }
        }
        let across = 2 * (1 - axis);
        let len = w.walls[hi_wall as usize].pos - w.walls[lo_wall as usize].pos;
        let h = w.walls[across + 1].pos - w.walls[across].pos;
        Ok(self.params.viscosity * q * len / (h * dp))
    }

    /// Set every non-drained domain to pressure `p` (content from the current volume).
    pub fn set_uniform_pressure(&mut self, p: f64) {
        let kf = self.kf();
        for d in 0..self.dom.len() {
            if !self.dom.drained[d] {
                let target = self.dom.volume[d] * (p - self.params.p0) / kf
                    + (self.dom.volume[d] - self.dom.reference[d]);
                self.injected += target - self.dom.excess[d];
                self.dom.excess[d] = target;
            }
        }
        self.dom.update_pressures(self.params.p0, kf);
    }
}

/// Kirkpatrick's effective-medium conductance of a random network of conductances `g` whose
/// nodes have mean coordination `z`: the g_m with `sum_i (g_i - g_m)/(g_i + (z/2 - 1)*g_m) = 0`
/// (S. Kirkpatrick, Rev. Mod. Phys. 45, 574, 1973). Each term falls as g_m rises, so the root
/// is bracketed by the smallest and largest g_i and found by bisection (in log g_m). `None`
/// for an empty set, a non-positive or non-finite conductance, or z <= 2 (no connected
/// network in the effective medium).
pub fn effective_medium_conductance(g: &[f64], z: f64) -> Option<f64> {
    let c = z / 2.0 - 1.0;
    if g.is_empty() || !(c > 0.0 && c.is_finite()) {
        return None;
    }
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &gi in g {
        if !(gi > 0.0 && gi.is_finite()) {
            return None;
        }
        lo = lo.min(gi);
        hi = hi.max(gi);
    }
    let residual = |gm: f64| g.iter().map(|&gi| (gi - gm) / (gi + c * gm)).sum::<f64>();
    // (lo*hi stays far from overflow: pipe conductances are of order a^3/Lp ~ 1e-11)
    while hi > lo * (1.0 + 1e-14) {
        let mid = libm::sqrt(lo * hi);
        if !(mid > lo && mid < hi) {
            break;
        }
        if residual(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(libm::sqrt(lo * hi))
}

/// The factor by which a0 must exceed the formula's aperture so that the compressed network
/// conducts as the uncompressed one: with pair pipes `(Lp, gap, Fn)`, each compressed
/// aperture `a0*s_i`, `s_i = F0/(max(Fn_i, 0) + F0)`, and the conductance `a^3/(12*mu*Lp)`,
/// the effective-medium conductance scales as a0^3, so the factor is
/// `[G_em(1/Lp) / G_em(s^3/Lp)]^(1/3)` at the network's coordination `z` (1 when nothing
/// is compressed).
pub fn compression_aperture_gain(pipes: &[(f64, f64, f64)], f0: f64, z: f64) -> Option<f64> {
    if !(f0 > 0.0 && f0.is_finite()) {
        return None;
    }
    let open: Vec<f64> = pipes.iter().map(|&(lp, _, _)| 1.0 / lp).collect();
    let compressed: Vec<f64> = pipes
        .iter()
        .map(|&(lp, _, fnc)| {
            let s = f0 / (fnc.max(0.0) + f0);
            s * s * s / lp
        })
        .collect();
    let ratio =
        effective_medium_conductance(&open, z)? / effective_medium_conductance(&compressed, z)?;
    Some(libm::cbrt(ratio))
}

/// Mean compressive normal force over the touching contacts (N per metre).
pub fn mean_normal_force(w: &World) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for c in &w.contacts {
        let f = c.fn_ - c.fbn;
        if f > 0.0 {
            s += f;
            n += 1;
        }
    }
    if n > 0 {
        s / n as f64
    } else {
        0.0
    }
}

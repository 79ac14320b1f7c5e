//! The explicit DEM cycle: neighbour list, contact pass, force gather, walls, integration.
//!
//! Every parallel pass writes only to its own element and every reduction is either exact
//! (min, max) or done in a fixed order, so a run gives the same bits at any thread count.

use super::grid::neighbour_pairs;
use super::team::{for_ranges, map_parts, ranges, SharedSlice, Team, TeamSlot};
use crate::math::{StateHasher, Vec2};
use crate::model::block::{evaluate_block, hooke_stretch, prefetch, Kinematics, CONTACT_BLOCK};
use crate::model::walls::servo_velocity;
use crate::model::{Axis, Contact, ContactType, CrackMode, Laws, Model, Particles, Wall};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How many contacts ahead of the block being evaluated the contact pass prefetches.
const PREFETCH_AHEAD: usize = 4 * CONTACT_BLOCK;

/// Contacts per task of the gathered contact pass (a multiple of [`CONTACT_BLOCK`]).
const PASS_CHUNK: usize = 64 * CONTACT_BLOCK;

/// Whether the contact passes prefetch the records ahead, chosen by measuring both in the
/// run itself. Prefetching changes no value, only the time: measured on three machines of
/// this kind it made the peer benchmark's N20000 contact pass 20 % faster (Intel Ice Lake),
/// about as fast (a third machine) and 6-10 % slower (Intel Sapphire Rapids, where the
/// `hf` contact pass was 12 % slower with it too). So after [`PrefetchTuner::RUN`] passes
/// to warm the caches, [`PrefetchTuner::TRIAL`] passes alternate between the two in runs of
/// `RUN`, and the rest use the one whose runs took less time, compared by their medians (a
/// run that the system interrupted does not decide it). Not serialised: a restored world
/// measures again.
#[derive(Clone, Debug, Default)]
struct PrefetchTuner {
    passes: u32,
    /// Seconds of the current run of passes.
    run: f64,
    /// Seconds of each finished trial run, without and with the prefetch.
    runs: [Vec<f64>; 2],
    choice: Option<bool>,
}

impl PrefetchTuner {
    const TRIAL: u32 = 512;
    const RUN: u32 = 16;

    /// Whether the next pass prefetches.
    fn ahead(&self) -> bool {
        self.choice.unwrap_or((self.passes / Self::RUN) % 2 == 1)
    }

    /// A pass made with `ahead` (as [`Self::ahead`] said) took `secs`.
    fn record(&mut self, ahead: bool, secs: f64) {
        if self.choice.is_some() {
            return;
        }
        self.passes += 1;
        if self.passes <= Self::RUN {
            return;
        }
        self.run += secs;
        if self.passes.is_multiple_of(Self::RUN) {
            self.runs[ahead as usize].push(std::mem::take(&mut self.run));
        }
        if self.passes == Self::RUN + Self::TRIAL {
            let median = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let [without, with] = &mut self.runs;
            self.choice = Some(median(with) < median(without));
            self.runs = Default::default();
        }
    }
}

/// Where the two-thread (and more) contact pass cuts the contacts into its stretches, one a
/// thread: moved after every pass towards stretches that take the same time. Their cost per
/// contact differs (in the peer benchmark the later half of the contacts needs the Coulomb
/// cap about twice as often, and a core may be slower or shared), and a pass lasts as long
/// as its slowest stretch. Where the cuts lie changes no value (each particle's force is
/// still its contacts' in contact order, see [`World::contact_pass_summed`]), so they may
/// follow the clock. Not serialised.
#[derive(Clone, Debug, Default)]
struct StretchBalance {
    /// The cuts (contact indices, multiples of [`CONTACT_BLOCK`] but the last, which is the
    /// contact count): stretch s is `cuts[s]..cuts[s + 1]`.
    cuts: Vec<usize>,
}

impl StretchBalance {
    /// How far each pass moves a cut towards balance (a fraction of the way).
    const GAIN: f64 = 0.25;

    /// The cuts of `n` contacts into `parts` stretches: the last ones, or equal stretches if
    /// the count or the number of stretches changed.
    fn cuts(&mut self, n: usize, parts: usize) -> &[usize] {
        if self.cuts.len() != parts + 1 || self.cuts.last() != Some(&n) {
            let per = n
                .div_ceil(parts)
                .next_multiple_of(CONTACT_BLOCK)
                .max(CONTACT_BLOCK);
            self.cuts = (0..=parts).map(|s| (s * per).min(n)).collect();
        }
        &self.cuts
    }

    /// The stretches of the last [`Self::cuts`] took `secs`: move the cuts so that each
    /// stretch's share of the contacts follows its speed.
    fn update(&mut self, secs: &[f64]) {
        let parts = self.cuts.len().saturating_sub(1);
        // (a time that is not positive, or NaN, says nothing)
        let timed = |t: &f64| t.is_finite() && *t > 0.0;
        if parts < 2 || secs.len() != parts || !secs.iter().all(timed) {
            return;
        }
        let n = self.cuts[parts];
        if n < parts * CONTACT_BLOCK {
            return;
        }
        // each stretch's speed (contacts a second), from its length and its time
        let speed = |len: usize, t: f64| len as f64 / t;
        let total: f64 = self
            .cuts
            .windows(2)
            .zip(secs)
            .map(|(w, &t)| speed(w[1] - w[0], t))
            .sum();
        if !timed(&total) {
            return;
        }
        // the cuts move in place, so the start of the stretch before is kept as it was
        let (mut at, mut old_lo) = (0.0, self.cuts[0]);
        for s in 1..parts {
            let old_hi = self.cuts[s];
            let l = old_hi - old_lo;
            at += l as f64 + Self::GAIN * (n as f64 * speed(l, secs[s - 1]) / total - l as f64);
            // every stretch keeps at least one block
            let cut = ((at / CONTACT_BLOCK as f64).round() as usize * CONTACT_BLOCK).clamp(
                self.cuts[s - 1] + CONTACT_BLOCK,
                n - (parts - s) * CONTACT_BLOCK,
            );
            self.cuts[s] = cut;
            at = cut as f64;
            old_lo = old_hi;
        }
    }
}

/// Evaluate the contacts `cs` block by block in order ([`evaluate_block`]), with `ahead`
/// the records [`PREFETCH_AHEAD`] contacts ahead prefetched, and hand each evaluated block
/// to `each` with its offset in `cs`. Returns whether a bond failed.
fn evaluate_stretch(
    cs: &mut [Contact],
    k: Kinematics,
    dt: f64,
    laws: &Laws,
    ahead: bool,
    mut each: impl FnMut(usize, &[Contact]),
) -> bool {
    let n = cs.len();
    let before = |lo: usize, cs: &[Contact]| {
        if ahead {
            let a = (lo + PREFETCH_AHEAD).min(n);
            prefetch(&cs[a..(a + CONTACT_BLOCK).min(n)], laws.hooke.is_some());
        }
    };
    if let Some(law) = &laws.hooke {
        return hooke_stretch(cs, k, dt, laws, law, before, each);
    }
    let mut any = false;
    for lo in (0..n).step_by(CONTACT_BLOCK) {
        before(lo, cs);
        let hi = (lo + CONTACT_BLOCK).min(n);
        any |= evaluate_block(&mut cs[lo..hi], k, dt, laws);
        each(lo, &cs[lo..hi]);
    }
    any
}

/// [`evaluate_stretch`], each contact's force on j and moments written to `outs` (the
/// contact pass whose forces a gather collects).
fn evaluate_into(
    cs: &mut [Contact],
    outs: &mut [PairOut],
    k: Kinematics,
    dt: f64,
    laws: &Laws,
    ahead: bool,
) -> bool {
    evaluate_stretch(cs, k, dt, laws, ahead, |lo, b| {
        for (c, out) in b.iter().zip(&mut outs[lo..]) {
            *out = PairOut {
                force_j: c.force_j,
                mom_i: c.mom_i,
                mom_j: c.mom_j,
            };
        }
    })
}

/// The most of its radius a particle may move in one step before the health check calls the
/// run unstable. A stable quasi-static run moves particles by far less (the time step resolves
/// every contact's oscillation), and the contact detection assumes small steps.
pub const MAX_STEP_TRAVEL: f64 = 0.5;

/// The model's stress validity limit: the mean overlap of the contacts in compression, as a
/// fraction of the smaller radius of each, at most this after consolidation. Linear contacts
/// between rigid disks stop describing the grains well long before overlaps of this size, and
/// the pore domains between them shrink to their floor (SPEC section 2); measured on the 4 mm
/// hydrate-free sample: 0.055 at 1 MPa, 0.12 at 2.5, 0.21 at 5, 0.35 at 10 MPa (isotropic), so
/// the limit sits near 6 MPa and admits the paper's in-situ stress study (up to 5 MPa).
pub const MAX_MEAN_OVERLAP: f64 = 0.25;

/// Wall-clock seconds spent in each stage of the cycle: a performance counter (not part of the
/// state: it is not serialised, hashed or restored).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Neighbour-list rebuilds (broad phase, contact list merge, adjacency, time step).
    pub neighbour_search: f64,
    /// The contact pass: contact laws, bond checks.
    pub contact_forces: f64,
    /// Summing contact forces and moments per particle.
    pub force_gather: f64,
    /// Wall contacts and servo control.
    pub walls: f64,
    /// Damping and the velocity and position update.
    pub integration: f64,
    /// The pore network: rebuilds after contact changes, domain geometry, pipe conductances.
    pub fluid_network: f64,
    /// The pressure update (implicit solve or explicit sub-steps).
    pub pressure_solve: f64,
    /// Fluid-pressure forces on the particles and walls, and the fluid stiffness.
    pub fluid_forces: f64,
    /// Crack monitor, AE and breakdown bookkeeping, time series.
    pub monitors: f64,
}

impl StageTimes {
    pub fn total(&self) -> f64 {
        self.neighbour_search
            + self.contact_forces
            + self.force_gather
            + self.walls
            + self.integration
            + self.fluid_network
            + self.pressure_solve
            + self.fluid_forces
            + self.monitors
    }
}

/// Seconds since `t`, and reset `t` to now.
#[inline]
pub fn lap(t: &mut std::time::Instant) -> f64 {
    let now = std::time::Instant::now();
    let d = now.duration_since(*t).as_secs_f64();
    *t = now;
    d
}

/// A bond failure reported by the contact pass.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BondFailure {
    pub i: u32,
    pub j: u32,
    pub mode: CrackMode,
    pub ctype: ContactType,
    pub point: Vec2,
    /// Unit vector along the line of centres.
    pub normal: Vec2,
    pub ri: f64,
    pub rj: f64,
    pub energy: f64,
}

#[inline]
fn sign0(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The mechanical state of a DEM assembly and the settings of its cycle.
#[derive(Clone, Serialize, Deserialize)]
pub struct World {
    pub p: Particles,
    /// Neighbour pairs and bonded pairs, sorted by (i, j).
    pub contacts: Vec<Contact>,
    pub walls: Vec<Wall>,
    #[serde(skip, default = "default_laws")]
    pub laws: Laws,
    pub dt: f64,
    pub time: f64,
    pub steps: u64,
    pub damping: f64,
    pub dt_safety: f64,
    pub density_scaling: bool,
    /// Under density scaling, the quantile of the sediment grains' own critical steps that
    /// the step is raised to (0.5: their median).
    pub ds_quantile: f64,
    /// Under density scaling, the longest critical step the inertias are raised to (the
    /// `hf` scene holds the one of the injection's start, so that a loose grain after
    /// breakdown cannot lengthen the step and add inertia to every grain).
    #[serde(default)]
    pub ds_step_cap: Option<f64>,
    /// Under density scaling: the step as a multiple of the quantile's (1 by default; the
    /// `hf` scene's `numerics.density_scaling_step_factor`; samples stored before it have 1).
    #[serde(default = "one")]
    pub ds_step_factor: f64,
    /// Verlet skin (m).
    pub skin: f64,
    /// Servo gain and the largest wall displacement per step as a fraction of the skin.
    pub servo_alpha: f64,
    pub wall_step_fraction: f64,
    /// Failures of the last step.
    pub failures: Vec<BondFailure>,
    ref_pos: Vec<Vec2>,
    ref_walls: Vec<f64>,
    adj_start: Vec<u32>,
    adj: Vec<u32>,
    /// Each particle's first contact in contact order, the head of its adjacency list
    /// (`u32::MAX` for none): built with the adjacency, and again after a restore (see
    /// [`Self::first_contacts`]). The two-thread contact pass reads it for every contact.
    #[serde(skip)]
    first_contact: Vec<u32>,
    wall_near: Vec<Vec<u32>>,
    /// Under the Hooke walls: per axis, the particles near either wall of it, each once, in
    /// order (from the last rebuild).
    #[serde(skip)]
    wall_axis_near: [Vec<u32>; 2],
    needs_rebuild: bool,
    /// Kinetic energy at the full step (set when `track_energy`).
    pub track_energy: bool,
    pub kinetic_full: f64,
    /// Number of neighbour-list rebuilds (a performance counter).
    pub rebuilds: u64,
    /// Extra translational stiffness per particle from stages outside the engine (the fluid:
    /// a pressurised domain acts as a spring on the particles bounding it). Used by the time
    /// step when its length matches the particle count.
    pub extra_stiffness: Vec<f64>,
    /// Viscous damping of the translational velocities, `F -= viscous*v` (LAMMPS's `fix
    /// viscous`; kg/s per metre of thickness). 0 in the model's own scenes.
    #[serde(default)]
    pub viscous: f64,
    /// A fixed time step instead of the critical-step estimate (the peer benchmark).
    #[serde(default)]
    pub fixed_dt: Option<f64>,
    /// The next cycle's velocity update is a half step: velocity Verlet started from rest at
    /// the forces of the start state (this leapfrog's velocities are then the half-step ones
    /// of velocity Verlet, which its velocity-dependent forces see too).
    #[serde(default)]
    pub half_kick: bool,
    /// Shear displacement history of each particle's contact with the nearer wall of each
    /// axis, when the walls follow LAMMPS's Hooke law (`laws.hooke`).
    #[serde(default)]
    pub wall_shear: Vec<[Vec2; 2]>,
    /// Where the time went (performance counter).
    #[serde(skip)]
    pub times: StageTimes,
    /// Each contact's force on j and moments on i and j from the last parallel contact pass,
    /// packed (32 bytes a contact) for the gather, which would otherwise read them out of the
    /// contact records (about 200 bytes each).
    #[serde(skip)]
    pair_out: Vec<PairOut>,
    /// The contact vector of the rebuild before last, emptied, kept for its memory: the
    /// rebuild merges into it and keeps the one it replaced, so that a rebuild neither
    /// allocates nor faults in fresh pages for the records (10 MB for 50,000 pairs).
    #[serde(skip)]
    spare: Vec<Contact>,
    /// The threads of the dry cycle's passes on several threads (`super::team`).
    #[serde(skip)]
    team: TeamSlot,
    /// Whether the contact passes prefetch their records (measured in the run).
    #[serde(skip)]
    prefetch: PrefetchTuner,
    /// The cuts of the contacts into the stretches of the pass on several threads.
    #[serde(skip)]
    balance: StretchBalance,
}

/// The constants of one integration step.
#[derive(Clone, Copy)]
struct KickConsts {
    alpha: f64,
    visc: f64,
    dtv: f64,
    dt: f64,
}

/// One stretch of particles for [`integrate_chunk`].
struct KickArgs<'a> {
    x: &'a mut [Vec2],
    v: &'a mut [Vec2],
    w: &'a mut [f64],
    th: &'a mut [f64],
    f: &'a [Vec2],
    m: &'a [f64],
    im: &'a [f64],
    ii: &'a [f64],
    x0: &'a [Vec2],
    c: KickConsts,
}

/// The leapfrog update of `World::integrate` (no energy tracking) over a stretch of
/// particles, in blocks of 8 on lanes with no branch (AVX2 where the processor has it); the
/// same operations as the scalar update, so the same bits. Returns the largest squared
/// displacement from the reference positions.
fn integrate_chunk(a: KickArgs) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            return unsafe { integrate_chunk_avx2(a) };
        }
    }
    integrate_chunk_lanes(a)
}

/// One particle's update (`World::integrate`'s, operation for operation); returns its
/// squared displacement from `x0`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn kick(
    c: &KickConsts,
    f: Vec2,
    m: f64,
    im: f64,
    ii: f64,
    x0: Vec2,
    x: &mut Vec2,
    v: &mut Vec2,
    w: &mut f64,
    th: &mut f64,
) -> f64 {
    let mut fdx = f.x - c.alpha * f.x.abs() * sign0(v.x);
    let mut fdy = f.y - c.alpha * f.y.abs() * sign0(v.y);
    if c.visc != 0.0 {
        fdx -= v.x * c.visc;
        fdy -= v.y * c.visc;
    }
    let md = m - c.alpha * m.abs() * sign0(*w);
    let km = c.dtv / im;
    let vx = v.x + fdx * km;
    let vy = v.y + fdy * km;
    let wk = *w + md * (c.dtv / ii);
    *v = Vec2::new(vx, vy);
    *w = wk;
    let xx = x.x + vx * c.dt;
    let xy = x.y + vy * c.dt;
    *x = Vec2::new(xx, xy);
    *th += wk * c.dt;
    let (dx, dy) = (xx - x0.x, xy - x0.y);
    dx * dx + dy * dy
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn integrate_chunk_avx2(a: KickArgs) -> f64 {
    integrate_chunk_lanes(a)
}

#[inline(always)]
fn integrate_chunk_lanes(a: KickArgs) -> f64 {
    let KickArgs {
        x,
        v,
        w,
        th,
        f,
        m,
        im,
        ii,
        x0,
        c,
    } = a;
    const L: usize = 8;
    let n = x.len();
    let mut mx = [0.0f64; L];
    let full = n / L * L;
    for b in (0..full).step_by(L) {
        let r = b..b + L;
        let (xs, vs, ws, ts) = (
            &mut x[r.clone()],
            &mut v[r.clone()],
            &mut w[r.clone()],
            &mut th[r.clone()],
        );
        let (fs, ms, ims, iis, x0s) = (
            &f[r.clone()],
            &m[r.clone()],
            &im[r.clone()],
            &ii[r.clone()],
            &x0[r],
        );
        for l in 0..L {
            let d2 = kick(
                &c, fs[l], ms[l], ims[l], iis[l], x0s[l], &mut xs[l], &mut vs[l], &mut ws[l],
                &mut ts[l],
            );
            mx[l] = mx[l].max(d2);
        }
    }
    for k in full..n {
        let d2 = kick(
            &c, f[k], m[k], im[k], ii[k], x0[k], &mut x[k], &mut v[k], &mut w[k], &mut th[k],
        );
        mx[0] = mx[0].max(d2);
    }
    mx.iter().fold(0.0, |a, &b| a.max(b))
}

/// What the gather takes from one contact.
#[derive(Clone, Copy, Default)]
struct PairOut {
    force_j: Vec2,
    mom_i: f64,
    mom_j: f64,
}

fn one() -> f64 {
    1.0
}

fn default_laws() -> Laws {
    Laws::new(&crate::params::Material::default())
}

impl World {
    pub fn new(p: Particles, laws: Laws, dt_safety: f64, damping: f64, skin: f64) -> Self {
        let mut w = World {
            p,
            contacts: Vec::new(),
            walls: Vec::new(),
            laws,
            dt: 0.0,
            time: 0.0,
            steps: 0,
            damping,
            dt_safety,
            density_scaling: false,
            ds_quantile: 0.5,
            ds_step_cap: None,
            ds_step_factor: 1.0,
            skin,
            servo_alpha: 0.5,
            wall_step_fraction: 0.01,
            failures: Vec::new(),
            ref_pos: Vec::new(),
            ref_walls: Vec::new(),
            adj_start: Vec::new(),
            adj: Vec::new(),
            first_contact: Vec::new(),
            wall_near: Vec::new(),
            wall_axis_near: Default::default(),
            pair_out: Vec::new(),
            spare: Vec::new(),
            team: TeamSlot::default(),
            prefetch: PrefetchTuner::default(),
            balance: StretchBalance::default(),
            needs_rebuild: true,
            track_energy: false,
            kinetic_full: 0.0,
            rebuilds: 0,
            extra_stiffness: Vec::new(),
            viscous: 0.0,
            fixed_dt: None,
            half_kick: false,
            wall_shear: Vec::new(),
            times: StageTimes::default(),
        };
        w.p.ensure_buffers();
        w.rebuild();
        w
    }

    /// Restore what serialisation skips (laws come from the parameters).
    pub fn restore(&mut self, laws: Laws) {
        self.laws = laws;
        self.p.ensure_buffers();
        self.needs_rebuild = true;
        self.rebuild();
    }

    /// Ask for a neighbour-list rebuild before the next step (after particles were added or
    /// removed, radii changed, or walls moved by hand).
    pub fn invalidate(&mut self) {
        self.needs_rebuild = true;
    }

    /// Remove particles (and their contacts).
    pub fn remove_particles(&mut self, keep: &[bool]) {
        let map = self.p.retain(keep);
        self.extra_stiffness.clear();
        if !self.wall_shear.is_empty() {
            let mut k = 0;
            self.wall_shear.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        self.contacts
            .retain(|c| keep[c.i as usize] && keep[c.j as usize]);
        for c in &mut self.contacts {
            c.i = map[c.i as usize];
            c.j = map[c.j as usize];
        }
        self.needs_rebuild = true;
        self.rebuild();
    }

    /// Rebuild the neighbour list, keeping the state of persisting and bonded contacts, the
    /// per-particle adjacency, the wall lists and the time step.
    pub fn rebuild(&mut self) {
        let t0 = std::time::Instant::now();
        self.rebuild_inner();
        self.times.neighbour_search += t0.elapsed().as_secs_f64();
    }

    fn rebuild_inner(&mut self) {
        self.rebuilds += 1;
        let pairs = neighbour_pairs(&self.p.pos, &self.p.radius, self.skin);
        let mut old = std::mem::take(&mut self.contacts);
        let mut merged = std::mem::take(&mut self.spare);
        merged.clear();
        merged.reserve(pairs.len() + 16);
        let mut oi = old.drain(..).peekable();
        for (i, j) in pairs {
            while let Some(c) = oi.peek() {
                if (c.i, c.j) < (i, j) {
                    let c = oi.next().unwrap();
                    if c.is_bonded() {
                        merged.push(c);
                    }
                } else {
                    break;
                }
            }
            match oi.peek() {
                Some(c) if (c.i, c.j) == (i, j) => merged.push(oi.next().unwrap()),
                _ => {
                    let (iu, ju) = (i as usize, j as usize);
                    let mut c = Contact::new(
                        i,
                        j,
                        ContactType::of(self.p.kind[iu], self.p.kind[ju]),
                        self.p.radius[iu],
                        self.p.radius[ju],
                        &self.laws,
                    );
                    if let Some(law) = &self.laws.hooke {
                        c.set_hooke(law, self.p.mass[iu], self.p.mass[ju]);
                    }
                    merged.push(c);
                }
            }
        }
        for c in oi {
            if c.is_bonded() {
                merged.push(c);
            }
        }
        self.contacts = merged;
        self.spare = old;
        // adjacency (CSR): entry = contact index * 2 + side (1 = particle j)
        let n = self.p.len();
        let mut start = vec![0u32; n + 1];
        for c in &self.contacts {
            start[c.i as usize + 1] += 1;
            start[c.j as usize + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut adj = vec![0u32; start[n] as usize];
        for (k, c) in self.contacts.iter().enumerate() {
            adj[fill[c.i as usize] as usize] = (k as u32) << 1;
            fill[c.i as usize] += 1;
            adj[fill[c.j as usize] as usize] = ((k as u32) << 1) | 1;
            fill[c.j as usize] += 1;
        }
        self.adj_start = start;
        self.adj = adj;
        self.first_contact = self.first_contacts();
        self.wall_near = self
            .walls
            .iter()
            .map(|w| {
                (0..n as u32)
                    .filter(|&i| {
                        w.overlap_at(self.p.pos[i as usize], self.p.radius[i as usize]) > -self.skin
                    })
                    .collect()
            })
            .collect();
        if self.laws.hooke.is_some() {
            for (ax, axis) in [Axis::X, Axis::Y].into_iter().enumerate() {
                let mut cand: Vec<u32> = self
                    .walls
                    .iter()
                    .zip(&self.wall_near)
                    .filter(|(w, _)| w.axis == axis)
                    .flat_map(|(_, near)| near.iter().copied())
                    .collect();
                cand.sort_unstable();
                cand.dedup();
                self.wall_axis_near[ax] = cand;
            }
        }
        self.ref_pos = self.p.pos.clone();
        self.ref_walls = self.walls.iter().map(|w| w.pos).collect();
        self.update_time_step();
        self.needs_rebuild = false;
    }

    /// Per-particle (translational, rotational) stiffness from its neighbour pairs and walls.
    fn particle_stiffness(&self) -> Vec<(f64, f64)> {
        let kw = 2.0 * self.laws.wall_ec;
        let mut wall_k = vec![0.0; self.p.len()];
        for near in &self.wall_near {
            for &i in near {
                wall_k[i as usize] += kw;
            }
        }
        if self.extra_stiffness.len() == wall_k.len() {
            for (k, e) in wall_k.iter_mut().zip(&self.extra_stiffness) {
                *k += e;
            }
        }
        (0..self.p.len())
            .into_par_iter()
            .with_min_len(512)
            .map(|i| {
                let r = self.p.radius[i];
                let (mut kt, mut kr) = (wall_k[i], 0.0);
                for &e in &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize] {
                    let (a, b) = self.contacts[(e >> 1) as usize].stiffness_for(r);
                    kt += a;
                    kr += b;
                }
                (kt, kr)
            })
            .collect()
    }

    /// dt = safety * min_i min(sqrt(m_i/k_i), sqrt(I_i/k_rot_i)). Under density scaling the
    /// inertial masses of the particles whose own critical step is below the `ds_quantile`
    /// quantile of the sediment grains' critical steps (default their median), times
    /// `ds_step_factor` and at most `ds_step_cap`, are raised to it first. Returns that
    /// critical step under density scaling.
    pub fn update_time_step(&mut self) -> Option<f64> {
        if let Some(dt) = self.fixed_dt {
            self.p.imass.clone_from(&self.p.mass);
            self.p.iinertia.clone_from(&self.p.inertia);
            self.dt = dt;
            return None;
        }
        let k = self.particle_stiffness();
        let crit = |m: f64, i: f64, (kt, kr): (f64, f64)| -> f64 {
            let a = if kt > 0.0 {
                (m / kt).sqrt()
            } else {
                f64::INFINITY
            };
            let b = if kr > 0.0 {
                (i / kr).sqrt()
            } else {
                f64::INFINITY
            };
            a.min(b)
        };
        let n = self.p.len();
        let mut raised_to = None;
        if self.density_scaling {
            let mut own: Vec<f64> = (0..n)
                .filter(|&i| self.p.kind[i] == crate::model::Kind::Sediment)
                .map(|i| crit(self.p.mass[i], self.p.inertia[i], k[i]))
                .filter(|v| v.is_finite())
                .collect();
            if own.is_empty() {
                own = (0..n)
                    .map(|i| crit(self.p.mass[i], self.p.inertia[i], k[i]))
                    .filter(|v| v.is_finite())
                    .collect();
            }
            // the quantile's order statistic (a selection, not a full sort: this runs at
            // every neighbour rebuild)
            let q = self.ds_quantile.clamp(0.0, 1.0);
            let at = ((own.len() as f64 * q).floor() as usize).min(own.len().saturating_sub(1));
            let mut tau = if own.is_empty() {
                0.0
            } else {
                *own.select_nth_unstable_by(at, f64::total_cmp).1
            } * self.ds_step_factor;
            if let Some(cap) = self.ds_step_cap {
                tau = tau.min(cap);
            }
            raised_to = Some(tau);
            for (i, &(kt, kr)) in k.iter().enumerate() {
                self.p.imass[i] = self.p.mass[i].max(kt * tau * tau);
                self.p.iinertia[i] = self.p.inertia[i].max(kr * tau * tau);
            }
        } else {
            self.p.imass.clone_from(&self.p.mass);
            self.p.iinertia.clone_from(&self.p.inertia);
        }
        let dt = (0..n)
            .map(|i| crit(self.p.imass[i], self.p.iinertia[i], k[i]))
            .fold(f64::INFINITY, f64::min);
        self.dt = if dt.is_finite() {
            self.dt_safety * dt
        } else {
            // free particles only: any step resolves them; keep the previous or a tiny one
            if self.dt > 0.0 {
                self.dt
            } else {
                1e-9
            }
        };
        raised_to
    }

    /// Stop every particle and wall (velocities and spins zeroed; positions and contact
    /// state untouched).
    pub fn bring_to_rest(&mut self) {
        self.p.vel.fill(Vec2::ZERO);
        self.p.omega.fill(0.0);
        for wall in self.walls.iter_mut() {
            wall.vel = 0.0;
        }
    }

    /// Turn density scaling on or off (takes effect now).
    pub fn set_density_scaling(&mut self, on: bool) {
        self.density_scaling = on;
        self.update_time_step();
    }

    /// Do a pending neighbour rebuild now (so that `dt` is the one the next cycle uses; a
    /// stage that runs before the cycle, such as the fluid, calls this first).
    pub fn prepare(&mut self) {
        if self.needs_rebuild {
            self.rebuild();
        }
    }

    /// Make the world's team for the current thread count (rayon's, inside the simulation's
    /// pool) if it has none: the cycle's parallel passes then run on it (`super::team`).
    /// Nothing for one thread.
    pub fn ensure_team(&mut self) {
        self.team.get(rayon::current_num_threads());
    }

    /// The world's team, if it has one.
    pub fn team(&self) -> Option<&Team> {
        self.team.current()
    }

    /// Take the team out of the world (to run parts that need the world mutably); put it
    /// back with [`Self::put_team`].
    pub fn take_team(&mut self) -> Option<Team> {
        self.team.take()
    }
    pub fn put_team(&mut self, t: Option<Team>) {
        self.team.put(t);
    }

    /// Recompute the contact outputs (forces) at the current positions without advancing the
    /// state: a contact pass with a zero increment. The bonds' normal forces are of total
    /// form, so a bond at its strength at these positions fails here: its failure stays in
    /// `failures` for the caller to record (`CrackMonitor::take_failures`; the `hf` scene
    /// counts it as preparation damage).
    pub fn refresh_contact_forces(&mut self) {
        self.prepare();
        self.contact_pass(0.0);
        self.gather();
        self.wall_pass();
    }

    /// One cycle of length `self.dt`.
    pub fn step(&mut self) {
        if self.needs_rebuild {
            self.rebuild();
        }
        // each contact's force is added to its particles in the pass that makes it (the same
        // sums in the same order as the gather's, so the same numbers): in one loop on one
        // thread (measured 5-8 % faster there than the stretches' pass with one stretch), by
        // stretches of contacts on several
        let mut t = std::time::Instant::now();
        let ahead = self.prefetch.ahead();
        if rayon::current_num_threads() == 1 {
            self.contact_pass_fused(self.dt);
        } else {
            self.contact_pass_summed(self.dt);
        }
        self.timed_contact_pass(ahead, lap(&mut t));
        self.finish_cycle(false);
    }

    /// The first part of a cycle on several threads: the contact pass at the current
    /// positions, its forces kept per contact (no particle's force is touched, and the
    /// external forces are not read). [`Self::finish_cycle`] with `gather` completes the
    /// cycle; in between, the external forces may be set (the fluid's pressure solve runs
    /// beside this pass, see `Fluid::step_beside`). The same numbers as [`Self::step`].
    /// `parallel`: over the world's team (or rayon); otherwise as one loop on this thread.
    pub fn contact_phase(&mut self, parallel: bool) {
        if self.needs_rebuild {
            self.rebuild();
        }
        let mut t = std::time::Instant::now();
        let ahead = self.prefetch.ahead();
        if parallel {
            self.contact_pass(self.dt);
        } else {
            self.contact_pass_serial(self.dt);
        }
        self.timed_contact_pass(ahead, lap(&mut t));
    }

    /// A cycle's contact pass, made with the prefetch `ahead` or not, took `secs`.
    fn timed_contact_pass(&mut self, ahead: bool, secs: f64) {
        self.times.contact_forces += secs;
        self.prefetch.record(ahead, secs);
    }

    /// The rest of a cycle after the contact pass: the particles' forces gathered from the
    /// contacts' (when `gather`; `Self::step`'s pass has summed them already), the
    /// walls, the servo, the integration and the rebuild criterion.
    pub fn finish_cycle(&mut self, gather: bool) {
        let dt = self.dt;
        let mut t = std::time::Instant::now();
        if gather {
            self.gather();
            self.times.force_gather += lap(&mut t);
        }
        self.wall_pass();
        self.servo(dt);
        self.times.walls += lap(&mut t);
        let maxd = self.integrate(dt);
        self.times.integration += lap(&mut t);
        for w in &mut self.walls {
            w.pos += w.vel * dt;
        }
        self.time += dt;
        self.steps += 1;
        // rebuild criterion: no pair can have closed by more than the skin (radii change only
        // through callers that `invalidate()`, which rebuilds before the next cycle)
        let maxw = self
            .walls
            .iter()
            .zip(&self.ref_walls)
            .fold(0.0f64, |m, (w, r)| m.max((w.pos - r).abs()));
        if 2.0 * maxd > self.skin || maxd + maxw > self.skin {
            self.needs_rebuild = true;
        }
    }

    /// Whether the contact passes prefetch their records ahead: `None` while the run is
    /// still measuring both ([`PrefetchTuner`]). Changes no value, only the time.
    pub fn prefetch_choice(&self) -> Option<bool> {
        self.prefetch.choice
    }

    /// Each particle's first contact, the head of its adjacency list (`u32::MAX` for none).
    fn first_contacts(&self) -> Vec<u32> {
        let (adj, start) = (&self.adj, &self.adj_start);
        (0..start.len().saturating_sub(1))
            .map(|p| {
                if start[p] == start[p + 1] {
                    u32::MAX
                } else {
                    adj[start[p] as usize] >> 1
                }
            })
            .collect()
    }

    /// [`Self::contact_pass_summed`] on one thread, as one serial loop.
    fn contact_pass_fused(&mut self, dt: f64) {
        let ahead = self.prefetch.ahead();
        let (k, force, moment) = self.p.contact_pass_arrays();
        let any_failed = evaluate_stretch(&mut self.contacts, k, dt, &self.laws, ahead, |_, b| {
            for c in b {
                let (i, j) = (c.i as usize, c.j as usize);
                force[i] -= c.force_j;
                moment[i] += c.mom_i;
                force[j] += c.force_j;
                moment[j] += c.mom_j;
            }
        });
        self.record_failures(any_failed);
    }

    fn contact_pass(&mut self, dt: f64) {
        let ahead = self.prefetch.ahead();
        let laws = &self.laws;
        let k = Kinematics::of(&self.p);
        let any_failed = std::sync::atomic::AtomicBool::new(false);
        let n = self.contacts.len();
        self.pair_out.resize(n, PairOut::default());
        let (cs, outs) = (
            SharedSlice::new(&mut self.contacts),
            SharedSlice::new(&mut self.pair_out),
        );
        for_ranges(self.team.current(), n, CONTACT_BLOCK, PASS_CHUNK, |r| {
            // SAFETY: the ranges are disjoint, one a thread
            let (cs, outs) = unsafe { (cs.range(r.clone()), outs.range(r)) };
            if evaluate_into(cs, outs, k, dt, laws, ahead) {
                any_failed.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        });
        self.record_failures(any_failed.into_inner());
    }

    /// [`Self::contact_pass`] as one loop on the calling thread (the pass that runs beside
    /// the pressure solve, on whichever thread of the team takes it).
    fn contact_pass_serial(&mut self, dt: f64) {
        let ahead = self.prefetch.ahead();
        let k = Kinematics::of(&self.p);
        self.pair_out
            .resize(self.contacts.len(), PairOut::default());
        let any = evaluate_into(
            &mut self.contacts,
            &mut self.pair_out,
            k,
            dt,
            &self.laws,
            ahead,
        );
        self.record_failures(any);
    }

    /// The contact pass with the particles' forces summed in it, so that no gather pass
    /// follows. The contacts are cut into one stretch a thread. A
    /// contact's force goes straight to a particle whose first contact (the head of its
    /// adjacency list) lies in the contact's own stretch: that stretch then holds the
    /// particle's first contributions, and only that thread writes it. The others are kept in
    /// a list, and the lists are applied after the pass in stretch order. Every particle's
    /// force is then its external force plus its contacts' in contact order, as
    /// [`Self::gather`] sums them: the same bits at any thread count.
    fn contact_pass_summed(&mut self, dt: f64) {
        let ahead = self.prefetch.ahead();
        if self.first_contact.len() + 1 != self.adj_start.len() {
            // not serialised: rebuilt after a restore
            self.first_contact = self.first_contacts();
        }
        let laws = &self.laws;
        let firsts = &self.first_contact;
        let first = |p: usize| firsts[p] as usize;
        let (k, force, moment) = self.p.contact_pass_arrays();
        let (force, moment) = (SharedSlice::new(force), SharedSlice::new(moment));
        let n = self.contacts.len();
        let threads = rayon::current_num_threads().max(1);
        let cuts = self.balance.cuts(n, threads);
        let contacts = SharedSlice::new(&mut self.contacts);
        let eval = |s: usize| -> (bool, Vec<u32>, f64) {
            let started = std::time::Instant::now();
            let (lo, hi) = (cuts[s], cuts[s + 1]);
            // SAFETY: stretch s is evaluated by one thread only (the cuts do not decrease)
            let stretch = unsafe { contacts.range(lo..hi) };
            let mut later = Vec::new();
            let any = evaluate_stretch(stretch, k, dt, laws, ahead, |b, block| {
                for (o, c) in block.iter().enumerate() {
                    let kc = lo + b + o;
                    let e = (kc as u32) << 1;
                    let (i, j) = (c.i as usize, c.j as usize);
                    let (fi, fj) = (first(i), first(j));
                    // a particle's first contact comes no later than any of its contacts;
                    // checked, so that the writes below stay race-free even if the
                    // adjacency were wrong (first(i) lies in exactly one stretch)
                    assert!(fi <= kc && fj <= kc);
                    // SAFETY: particle i's first contact lies in this stretch, so no
                    // other thread writes it during the pass (see above)
                    if fi >= lo {
                        unsafe {
                            *force.at(i) -= c.force_j;
                            *moment.at(i) += c.mom_i;
                        }
                    } else {
                        later.push(e);
                    }
                    if fj >= lo {
                        // SAFETY: as for i
                        unsafe {
                            *force.at(j) += c.force_j;
                            *moment.at(j) += c.mom_j;
                        }
                    } else {
                        later.push(e | 1);
                    }
                }
            });
            (any, later, started.elapsed().as_secs_f64())
        };
        // the same stretches, on the world's team (whose helpers wait spinning between
        // passes) or, if it cannot be made, through rayon
        let team = self.team.get(threads);
        let stretches = map_parts(team, threads, eval);
        let mut any_failed = false;
        let secs: Vec<f64> = stretches.iter().map(|r| r.2).collect();
        self.balance.update(&secs);
        for (any, later, _) in &stretches {
            any_failed |= any;
            for &e in later {
                let c = &self.contacts[(e >> 1) as usize];
                if e & 1 == 1 {
                    self.p.force[c.j as usize] += c.force_j;
                    self.p.moment[c.j as usize] += c.mom_j;
                } else {
                    self.p.force[c.i as usize] -= c.force_j;
                    self.p.moment[c.i as usize] += c.mom_i;
                }
            }
        }
        self.record_failures(any_failed);
    }

    /// The failures of the last contact pass, in contact order.
    fn record_failures(&mut self, any_failed: bool) {
        self.failures.clear();
        // failures are rare: scan for them only in a cycle that had one
        if !any_failed {
            return;
        }
        let failed: Vec<usize> = self
            .contacts
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .filter(|(_, c)| c.failed.is_some())
            .map(|(k, _)| k)
            .collect();
        for k in failed {
            let c = &self.contacts[k];
            let (i, j) = (c.i as usize, c.j as usize);
            let d = self.p.pos[j] - self.p.pos[i];
            let dist = d.norm();
            let n = d * (1.0 / dist);
            let (ri, rj) = (self.p.radius[i], self.p.radius[j]);
            let overlap = ri + rj - dist;
            self.failures.push(BondFailure {
                i: c.i,
                j: c.j,
                mode: c.failed.unwrap(),
                ctype: c.ctype,
                point: self.p.pos[i] + n * (ri - 0.5 * overlap),
                normal: n,
                ri,
                rj,
                energy: c.released,
            });
        }
    }

    fn gather(&mut self) {
        let outs = &self.pair_out;
        let adj = &self.adj;
        let start = &self.adj_start;
        let ext = &self.p.ext_force;
        let n = self.p.force.len();
        let (force, moment) = (
            SharedSlice::new(&mut self.p.force),
            SharedSlice::new(&mut self.p.moment),
        );
        for_ranges(self.team.current(), n, 8, 512, |r| {
            // SAFETY: the ranges are disjoint, one a thread
            let (fo, mo) = unsafe { (force.range(r.clone()), moment.range(r.clone())) };
            for ((i, f), m) in r.zip(fo).zip(mo) {
                let mut fs = ext[i];
                let mut ms = 0.0;
                for &e in &adj[start[i] as usize..start[i + 1] as usize] {
                    let c = &outs[(e >> 1) as usize];
                    if e & 1 == 1 {
                        fs += c.force_j;
                        ms += c.mom_j;
                    } else {
                        fs -= c.force_j;
                        ms += c.mom_i;
                    }
                }
                *f = fs;
                *m = ms;
            }
        });
    }

    fn wall_pass(&mut self) {
        if let Some(law) = self.laws.hooke {
            self.wall_pass_hooke(&law);
            return;
        }
        let kw = 2.0 * self.laws.wall_ec;
        for (w, near) in self.walls.iter_mut().zip(&self.wall_near) {
            w.force = w.ext_force;
            w.stiffness = 0.0;
            w.contacts = 0;
            for &i in near {
                let i = i as usize;
                let ov = w.overlap_at(self.p.pos[i], self.p.radius[i]);
                if ov > 0.0 {
                    let f = kw * ov;
                    match w.axis {
                        Axis::X => self.p.force[i].x += w.normal * f,
                        Axis::Y => self.p.force[i].y += w.normal * f,
                    }
                    w.force += f;
                    w.stiffness += kw;
                    w.contacts += 1;
                }
            }
        }
    }

    /// Walls under LAMMPS's `fix wall/gran hooke/history` (one fix per axis, a plane pair each):
    /// each particle meets only the nearer wall of each axis, as a disk of radius 0 and
    /// infinite mass, with the pair law and a shear history per particle and axis.
    fn wall_pass_hooke(&mut self, law: &crate::model::hooke::HookeLaw) {
        let n = self.p.len();
        if self.wall_shear.len() != n {
            self.wall_shear = vec![[Vec2::ZERO; 2]; n];
        }
        for w in self.walls.iter_mut() {
            w.force = w.ext_force;
            w.stiffness = 0.0;
            w.contacts = 0;
        }
        let dt = self.dt;
        for (ax, axis) in [Axis::X, Axis::Y].into_iter().enumerate() {
            let lo = self
                .walls
                .iter()
                .position(|w| w.axis == axis && w.normal > 0.0);
            let hi = self
                .walls
                .iter()
                .position(|w| w.axis == axis && w.normal < 0.0);
            let (wlo, whi) = (
                lo.map_or(f64::NEG_INFINITY, |k| self.walls[k].pos),
                hi.map_or(f64::INFINITY, |k| self.walls[k].pos),
            );
            // candidates: the particles near either wall of the axis, each once, in order
            for &i in &self.wall_axis_near[ax] {
                let i = i as usize;
                let x = self.p.pos[i];
                let c = if axis == Axis::X { x.x } else { x.y };
                let (del1, del2) = (c - wlo, whi - c);
                let (dd, k) = if del1 < del2 { (del1, lo) } else { (-del2, hi) };
                let d = if axis == Axis::X {
                    Vec2::new(dd, 0.0)
                } else {
                    Vec2::new(0.0, dd)
                };
                let rsq = d.x * d.x + d.y * d.y;
                let radius = self.p.radius[i];
                if rsq > radius * radius {
                    self.wall_shear[i][ax] = Vec2::ZERO;
                    continue;
                }
                let Some(k) = k else { continue };
                let wv = self.walls[k].vel;
                let vwall = if axis == Axis::X {
                    Vec2::new(wv, 0.0)
                } else {
                    Vec2::new(0.0, wv)
                };
                let rinv = 1.0 / rsq.sqrt();
                let wr3 = radius * self.p.omega[i] * rinv;
                let o = crate::model::hooke::evaluate(
                    law,
                    d,
                    rsq,
                    radius,
                    self.p.vel[i] - vwall,
                    wr3,
                    self.p.mass[i],
                    &mut self.wall_shear[i][ax],
                    dt,
                );
                self.p.force[i] += o.force_i;
                self.p.moment[i] -= radius * o.tor3;
                let w = &mut self.walls[k];
                w.force += o.fn_;
                w.stiffness += law.kn;
                w.contacts += 1;
            }
        }
    }

    /// Particles within the skin of wall `k` (the candidates for wall contact), as of the last
    /// neighbour rebuild.
    pub fn wall_candidates(&self, k: usize) -> &[u32] {
        &self.wall_near[k]
    }

    /// The length over which a wall's force is spread: the distance between the two walls of
    /// the other axis when there are two, otherwise the particles' extent.
    pub fn wall_length(&self, k: usize) -> f64 {
        let axis = self.walls[k].axis;
        let (mut n, mut lo, mut hi) = (0, f64::MAX, f64::MIN);
        for w in self.walls.iter().filter(|w| w.axis != axis) {
            n += 1;
            lo = lo.min(w.pos);
            hi = hi.max(w.pos);
        }
        if n >= 2 {
            hi - lo
        } else {
            let (lo, hi) = self.extent(axis == Axis::X);
            hi - lo
        }
    }

    /// Extent of the particles along y (`along_y`) or x.
    pub fn extent(&self, along_y: bool) -> (f64, f64) {
        let mut lo = f64::MAX;
        let mut hi = f64::MIN;
        for (p, r) in self.p.pos.iter().zip(&self.p.radius) {
            let c = if along_y { p.y } else { p.x };
            lo = lo.min(c - r);
            hi = hi.max(c + r);
        }
        (lo, hi)
    }

    /// Stress on wall k (force over its length).
    pub fn wall_stress(&self, k: usize) -> f64 {
        self.walls[k].force / self.wall_length(k)
    }

    fn servo(&mut self, dt: f64) {
        let vmax = self.wall_step_fraction * self.skin / dt;
        for k in 0..self.walls.len() {
            if let Some(target) = self.walls[k].servo {
                let len = self.wall_length(k);
                let v = servo_velocity(&self.walls[k], target, len, dt, self.servo_alpha, vmax);
                self.walls[k].vel = v;
            }
        }
    }

    /// Central-difference update with local non-viscous damping. Returns the largest
    /// displacement since the last rebuild.
    /// On the world's team if it has one, otherwise through rayon.
    fn integrate(&mut self, dt: f64) -> f64 {
        let alpha = self.damping;
        let visc = self.viscous;
        // the velocity step (a half one to start velocity Verlet from rest)
        let dtv = if std::mem::take(&mut self.half_kick) {
            0.5 * dt
        } else {
            dt
        };
        let p = &mut self.p;
        let ref_pos = &self.ref_pos;
        let c = KickConsts {
            alpha,
            visc,
            dtv,
            dt,
        };
        if self.track_energy {
            // particle by particle, the energy summed in particle order (so it does not
            // depend on the threads); max is exact in any order
            let (mut maxd2, mut ke) = (0.0f64, 0.0);
            for (i, &x0) in ref_pos.iter().enumerate().take(p.len()) {
                let (v_old, w_old) = (p.vel[i], p.omega[i]);
                let d2 = kick(
                    &c,
                    p.force[i],
                    p.moment[i],
                    p.imass[i],
                    p.iinertia[i],
                    x0,
                    &mut p.pos[i],
                    &mut p.vel[i],
                    &mut p.omega[i],
                    &mut p.theta[i],
                );
                maxd2 = maxd2.max(d2);
                let vm = (v_old + p.vel[i]) * 0.5;
                let wm = 0.5 * (w_old + p.omega[i]);
                ke += 0.5 * p.imass[i] * vm.norm2() + 0.5 * p.iinertia[i] * wm * wm;
            }
            self.kinetic_full = ke;
            return maxd2.sqrt();
        }
        let (force, moment, imass, iinertia) = (&p.force, &p.moment, &p.imass, &p.iinertia);
        // one contiguous part a thread of the team, or chunks for rayon: each particle's
        // update is the same operations whatever the part, and max is exact
        let team = self.team.current();
        let parts = ranges(team, p.pos.len(), 8, 512);
        let (x, v) = (SharedSlice::new(&mut p.pos), SharedSlice::new(&mut p.vel));
        let (w, th) = (
            SharedSlice::new(&mut p.omega),
            SharedSlice::new(&mut p.theta),
        );
        map_parts(team, parts.len(), |t| {
            let r = parts[t].clone();
            // SAFETY: the parts are disjoint, one a thread
            integrate_chunk(KickArgs {
                x: unsafe { x.range(r.clone()) },
                v: unsafe { v.range(r.clone()) },
                w: unsafe { w.range(r.clone()) },
                th: unsafe { th.range(r.clone()) },
                f: &force[r.clone()],
                m: &moment[r.clone()],
                im: &imass[r.clone()],
                ii: &iinertia[r.clone()],
                x0: &ref_pos[r],
                c,
            })
        })
        .into_iter()
        .fold(0.0, f64::max)
        .sqrt()
    }

    /// Strain energy in all contacts and walls at the last evaluation.
    pub fn strain_energy(&self) -> f64 {
        let mut e: f64 = self.contacts.iter().map(|c| c.strain_energy()).sum();
        let kw = 2.0 * self.laws.wall_ec;
        for (w, near) in self.walls.iter().zip(&self.wall_near) {
            for &i in near {
                let i = i as usize;
                let ov = w.overlap_at(self.p.pos[i], self.p.radius[i]);
                if ov > 0.0 {
                    e += 0.5 * kw * ov * ov;
                }
            }
        }
        e
    }

    /// Mean unbalanced force over mean contact force (0 when there are no contact forces).
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let n = self.p.len().max(1) as f64;
        let fu: f64 = self.p.force.iter().map(|f| f.norm()).sum::<f64>() / n;
        let mut fc = 0.0;
        let mut nc = 0usize;
        for c in &self.contacts {
            let f = c.force_j.norm();
            if f > 0.0 {
                fc += f;
                nc += 1;
            }
        }
        if nc == 0 {
            return if fu > 0.0 { f64::INFINITY } else { 0.0 };
        }
        fu / (fc / nc as f64)
    }

    /// Contacts that touch or are bonded.
    pub fn active_contacts(&self) -> usize {
        self.contacts
            .iter()
            .filter(|c| c.is_bonded() || c.force_j != Vec2::ZERO)
            .count()
    }

    pub fn bond_counts(&self) -> (usize, usize) {
        let fj = self
            .contacts
            .iter()
            .filter(|c| c.model == Model::FlatJoint)
            .count();
        let pb = self
            .contacts
            .iter()
            .filter(|c| c.model == Model::ParallelBond)
            .count();
        (fj, pb)
    }

    /// Hash of the whole mechanical state (positions, velocities, rotations, contact state,
    /// walls, time): two runs agree bit for bit iff their hashes agree (up to collisions).
    pub fn state_hash(&self) -> u64 {
        let mut h = StateHasher::default();
        for i in 0..self.p.len() {
            h.f64(self.p.pos[i].x);
            h.f64(self.p.pos[i].y);
            h.f64(self.p.vel[i].x);
            h.f64(self.p.vel[i].y);
            h.f64(self.p.omega[i]);
            h.f64(self.p.theta[i]);
        }
        for c in &self.contacts {
            h.u64(((c.i as u64) << 32) | c.j as u64);
            h.u64(c.model as u64);
            h.f64(c.fs);
            h.f64(c.mr);
            h.f64(c.fbs);
            h.f64(c.mb);
        }
        for w in &self.walls {
            h.f64(w.pos);
            h.f64(w.vel);
        }
        h.f64(self.time);
        h.finish()
    }

    /// The mean overlap of the contacts in compression as a fraction of each one's smaller
    /// radius (0 with none), and how many there are.
    pub fn mean_overlap(&self) -> (f64, usize) {
        let (mut sum, mut n) = (0.0, 0usize);
        for c in &self.contacts {
            let (i, j) = (c.i as usize, c.j as usize);
            let ov = self.p.radius[i] + self.p.radius[j] - (self.p.pos[i] - self.p.pos[j]).norm();
            if ov > 0.0 {
                sum += ov / self.p.radius[i].min(self.p.radius[j]);
                n += 1;
            }
        }
        (if n > 0 { sum / n as f64 } else { 0.0 }, n)
    }

    /// Detect a broken state: non-finite positions or velocities, a particle that moves more
    /// than [`MAX_STEP_TRAVEL`] of its radius in one step (the explicit integration has lost
    /// stability: the kinetic energy grows without bound), or particles in contact far outside
    /// the region `[lo, hi]` (escape). Free debris far outside is removed (`remove_debris`);
    /// the count is returned.
    pub fn check_health(&mut self, lo: Vec2, hi: Vec2) -> Result<usize, String> {
        for i in 0..self.p.len() {
            let x = self.p.pos[i];
            let v = self.p.vel[i];
            if !(x.x.is_finite() && x.y.is_finite() && v.x.is_finite() && v.y.is_finite()) {
                return Err(format!(
                    "particle {i} has a non-finite position or velocity"
                ));
            }
            let travel = v.norm() * self.dt / self.p.radius[i];
            if travel > MAX_STEP_TRAVEL {
                return Err(format!(
                    "particle {i} moves {travel:.2} of its radius per step (at most {MAX_STEP_TRAVEL} in a stable run): the integration is unstable, the kinetic energy growing without bound (time step {:.3e} s)",
                    self.dt
                ));
            }
        }
        self.remove_debris(lo, hi)
    }

    /// Remove debris: particles outside `[lo, hi]` grown by its diagonal that touch nothing and
    /// are bonded to nothing (fragments thrown off a failing specimen). A particle that is
    /// outside but still in contact is not debris and is reported as an error (escape).
    /// Returns the number removed.
    pub fn remove_debris(&mut self, lo: Vec2, hi: Vec2) -> Result<usize, String> {
        let span = (hi - lo).norm();
        let out: Vec<bool> = self
            .p
            .pos
            .iter()
            .map(|x| {
                x.x < lo.x - span || x.x > hi.x + span || x.y < lo.y - span || x.y > hi.y + span
            })
            .collect();
        if !out.iter().any(|o| *o) {
            return Ok(0);
        }
        for c in &self.contacts {
            if (out[c.i as usize] || out[c.j as usize])
                && (c.is_bonded() || c.force_j != Vec2::ZERO)
            {
                let k = if out[c.i as usize] { c.i } else { c.j };
                return Err(format!(
                    "particle {k} left the sample region while still in contact (at {:.3e}, {:.3e})",
                    self.p.pos[k as usize].x, self.p.pos[k as usize].y
                ));
            }
        }
        let keep: Vec<bool> = out.iter().map(|o| !o).collect();
        let n = out.iter().filter(|o| **o).count();
        self.remove_particles(&keep);
        Ok(n)
    }

    /// Install bonds on every pair whose surface gap is below `gap` (flat joints on s_s,
    /// parallel bonds on s_h and h_h). Returns the number installed.
    pub fn install_bonds(&mut self, gap: f64) -> usize {
        if gap > self.skin {
            // the neighbour list must reach the installation gap
            self.skin = gap * 1.0001;
        }
        self.rebuild();
        let mut n = 0;
        for c in &mut self.contacts {
            if c.is_bonded() {
                continue;
            }
            let (i, j) = (c.i as usize, c.j as usize);
            let d = (self.p.pos[j] - self.p.pos[i]).norm();
            let g = d - self.p.radius[i] - self.p.radius[j];
            if g < gap {
                c.install_bond(d, self.p.radius[i], self.p.radius[j], &self.laws);
                n += 1;
            }
        }
        self.rebuild();
        n
    }
}

#[cfg(test)]
mod tests {
    use super::{PrefetchTuner, StretchBalance, CONTACT_BLOCK};

    /// The cuts move until the stretches take the same time, stay block-aligned and keep at
    /// least a block each, and start again from equal stretches when the count changes.
    #[test]
    fn stretch_cuts_follow_the_stretches_speed() {
        let mut b = StretchBalance::default();
        let n = 10_000;
        assert_eq!(b.cuts(n, 2), &[0, 5000, n]);
        // the second stretch's contacts cost twice as much: it should get a third of them
        for _ in 0..100 {
            let c = b.cuts(n, 2).to_vec();
            let secs = [(c[1] - c[0]) as f64, 2.0 * (c[2] - c[1]) as f64];
            b.update(&secs);
        }
        let c = b.cuts(n, 2).to_vec();
        assert!(c[1] % CONTACT_BLOCK == 0, "{c:?}");
        // (within the steps the damped, block-rounded update still takes)
        let step = CONTACT_BLOCK as f64 / (2.0 * StretchBalance::GAIN);
        assert!((c[1] as f64 - 2.0 * n as f64 / 3.0).abs() <= step, "{c:?}");
        // a stretch that never finishes is left one block, not none
        for _ in 0..100 {
            b.update(&[1.0, 1e9]);
        }
        let c = b.cuts(n, 2)[1];
        assert!(
            c <= n - CONTACT_BLOCK && c as f64 >= n as f64 - 2.0 * step,
            "{c}"
        );
        // three stretches, a new count, a count too small to cut, a zero time
        assert_eq!(b.cuts(n + 1, 3).len(), 4);
        b.update(&[1.0, 2.0, 3.0]);
        let c = b.cuts(n + 1, 3).to_vec();
        assert!(c.windows(2).all(|w| w[1] >= w[0] + CONTACT_BLOCK), "{c:?}");
        assert_eq!(b.cuts(5, 2), &[0, 5, 5]);
        b.update(&[1.0, 0.0]);
        assert_eq!(b.cuts(5, 2), &[0, 5, 5]);
    }

    /// The tuner warms up, alternates the two settings in runs, and keeps the faster by the
    /// median run, whatever a few interrupted passes took.
    #[test]
    fn prefetch_tuner_keeps_the_faster_setting() {
        for (with, without, expect) in [(1.0, 2.0, true), (2.0, 1.0, false)] {
            let mut t = PrefetchTuner::default();
            let mut seen = [0u32; 2];
            let mut k = 0;
            while t.choice.is_none() {
                let ahead = t.ahead();
                if t.passes >= PrefetchTuner::RUN {
                    seen[ahead as usize] += 1;
                }
                // the faster setting's passes now and then interrupted for long
                let faster = ahead == expect;
                k += 1;
                let stall = if faster && k % 50 == 0 { 1e3 } else { 0.0 };
                t.record(ahead, stall + if ahead { with } else { without });
            }
            assert_eq!(t.choice, Some(expect));
            assert_eq!(seen, [PrefetchTuner::TRIAL / 2; 2]);
            // the choice holds from then on
            for _ in 0..100 {
                assert_eq!(t.ahead(), expect);
                t.record(!expect, 0.0);
            }
            assert_eq!(t.choice, Some(expect));
        }
    }
}

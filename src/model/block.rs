//! The contact pass in blocks: contacts are evaluated [`CONTACT_BLOCK`] at a time, in contact
//! order. Two kinds of block are gathered into lanes and computed with no branch (AVX2 where
//! the processor has it, chosen at run time):
//! - a block whose contacts all follow LAMMPS's Hooke law (`model::hooke`, the peer
//!   benchmark's law);
//! - a block of the model's own laws that holds a parallel bond (rolling-resistance linear,
//!   parallel bond and flat joint side by side, each lane's result selected by its model).
//!
//! Every other block goes contact by contact through [`Contact::evaluate`]: measured on the
//! Brazilian test (2026-12-16), blocks of flat joints and rolling contacts alone were about
//! 6 % slower on lanes than scalar (their branches are predictable, and the lanes gather
//! about 25 numbers a contact), while blocks with parallel bonds, where the models mix, were
//! about 16 % faster. The lanes do the same IEEE operations in the same order as the scalar
//! laws, with selects where they branch and no FMA, so both give the same bits (tests
//! `hooke_blocks_give_the_bits_of_the_scalar_law`, `bonded_blocks_give_the_bits_of_the_scalar_laws`).

use super::contact::{Contact, Laws, Model, PairState};
use super::hooke::HookeLaw;
use super::particles::Particles;
use crate::math::Vec2;

/// Contacts per block.
pub const CONTACT_BLOCK: usize = 8;

/// The particle arrays a contact's evaluation reads.
#[derive(Clone, Copy)]
pub struct Kinematics<'a> {
    pub pos: &'a [Vec2],
    pub vel: &'a [Vec2],
    pub omega: &'a [f64],
    pub radius: &'a [f64],
}

impl<'a> Kinematics<'a> {
    /// The particles' arrays.
    pub fn of(p: &'a Particles) -> Self {
        Kinematics {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            radius: &p.radius,
        }
    }

    /// The same arrays cut to the length of `pos`, so that one bounds check on an index
    /// covers it in all four (the gathers index each array with the same i and j).
    #[inline(always)]
    pub fn cut(self) -> Self {
        let n = self.pos.len();
        Kinematics {
            pos: self.pos,
            vel: &self.vel[..n],
            omega: &self.omega[..n],
            radius: &self.radius[..n],
        }
    }

    /// The kinematics of particles i and j.
    #[inline(always)]
    pub fn pair(&self, i: usize, j: usize) -> PairState {
        PairState {
            xi: self.pos[i],
            xj: self.pos[j],
            vi: self.vel[i],
            vj: self.vel[j],
            wi: self.omega[i],
            wj: self.omega[j],
            ri: self.radius[i],
            rj: self.radius[j],
        }
    }
}

/// Ask the processor to bring the records of `cs` into the cache (no effect on any value):
/// the contact pass streams its records in order, and calling this a few blocks ahead hides
/// the wait for them. `hooke`: only the two cache lines of each record that LAMMPS's law
/// reads and writes (the layout of [`Contact`]).
#[inline(always)]
pub fn prefetch(cs: &[Contact], hooke: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        if hooke {
            for c in cs {
                let p = c as *const Contact as *const i8;
                // SAFETY: a prefetch never faults, and both addresses lie within the record
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(p);
                    _mm_prefetch::<_MM_HINT_T0>(p.add(64));
                }
            }
            return;
        }
        let start = cs.as_ptr() as *const i8;
        let bytes = std::mem::size_of_val(cs);
        let mut off = 0;
        while off < bytes {
            // SAFETY: a prefetch never faults and the address lies within `cs`
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.add(off)) };
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (cs, hooke);
}

/// Evaluate up to [`CONTACT_BLOCK`] contacts for one step of length `dt`, as
/// [`Contact::evaluate`] does each of them. Returns whether a bond failed.
pub fn evaluate_block(cs: &mut [Contact], k: Kinematics, dt: f64, laws: &Laws) -> bool {
    debug_assert!(cs.len() <= CONTACT_BLOCK);
    if let Some(law) = &laws.hooke {
        if all_hooke(cs) {
            hooke_apply(cs, &gather_hooke(cs, k), dt, law);
            return false;
        }
    }
    if laws.hooke.is_none() && cs.iter().any(|c| c.model == Model::ParallelBond) {
        // the model's own laws, mixed (see the module's note)
        return bonded_block(cs, k, dt, laws);
    }
    let mut any = false;
    for c in cs.iter_mut() {
        let s = k.pair(c.i as usize, c.j as usize);
        c.evaluate(&s, dt, laws);
        any |= c.failed.is_some();
    }
    any
}

fn bonded_block(cs: &mut [Contact], k: Kinematics, dt: f64, laws: &Laws) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            return unsafe { bonded_block_avx2(cs, k, dt, laws) };
        }
    }
    bonded_block_lanes(cs, k, dt, laws)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn bonded_block_avx2(cs: &mut [Contact], k: Kinematics, dt: f64, laws: &Laws) -> bool {
    bonded_block_lanes(cs, k, dt, laws)
}

/// The model's own laws on lanes (`Contact::evaluate` for the rolling-resistance linear
/// model, the parallel bond and the flat joint, operation for operation, each model's result
/// selected by the lane's model). A lane whose bond fails, whose pair has no direction, or
/// that follows another law is left to [`Contact::evaluate`] after the block: the lanes write
/// nothing back for it, so it starts from its state before the cycle.
#[inline(always)]
fn bonded_block_lanes(cs: &mut [Contact], k: Kinematics, dt: f64, laws: &Laws) -> bool {
    const B: usize = CONTACT_BLOCK;
    let m = cs.len().min(B);
    // the unused lanes hold a harmless pair: 1 apart, radii 0, rolling (not touching)
    let mut xj = [1.0f64; B];
    let (mut xi, mut yi, mut yj) = ([0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut vxi, mut vyi, mut vxj, mut vyj) = ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut wi, mut wj, mut ri, mut rj) = ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    // 0 rolling, 1 parallel bond, 2 flat joint, 3 another law (left to the scalar path)
    let mut kind = [0u8; B];
    let (mut kn, mut ks, mut kroll, mut rbar) =
        ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut area, mut rb, mut inertia) = ([1.0f64; B], [0.0f64; B], [1.0f64; B]);
    let (mut kbn, mut kbs, mut kbm, mut d0) = ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut fs, mut mr, mut fbs, mut mb) = ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let Kinematics {
        pos,
        vel,
        omega,
        radius,
    } = k.cut();
    for (l, c) in cs[..m].iter().enumerate() {
        let (i, j) = (c.i as usize, c.j as usize);
        let (a, b) = (pos[i], pos[j]);
        (xi[l], yi[l], xj[l], yj[l]) = (a.x, a.y, b.x, b.y);
        let (va, vb) = (vel[i], vel[j]);
        (vxi[l], vyi[l], vxj[l], vyj[l]) = (va.x, va.y, vb.x, vb.y);
        (wi[l], wj[l], ri[l], rj[l]) = (omega[i], omega[j], radius[i], radius[j]);
        kind[l] = match c.model {
            Model::Rolling => 0,
            Model::ParallelBond => 1,
            Model::FlatJoint => 2,
            Model::Hooke | Model::HookeBond => 3,
        };
        (kn[l], ks[l], kroll[l], rbar[l]) = (c.kn, c.ks, c.kroll, c.rbar);
        (area[l], rb[l], inertia[l]) = (c.sec.area, c.sec.rb, c.sec.inertia);
        (kbn[l], kbs[l], kbm[l], d0[l]) = (c.kbn, c.kbs, c.kbm, c.d0);
        (fs[l], mr[l], fbs[l], mb[l]) = (c.fs, c.mr, c.fbs, c.mb);
    }
    let mu_r = laws.rr.mu * laws.friction_scale;
    let mur_r = laws.rr.mu_r * laws.friction_scale;
    let mu_p = laws.pb.mu;
    let (sp, sf) = (&laws.pb.strength, &laws.fj.strength);
    // per lane: fs, mr, fbs, mb, fn_, fbn, force_j (x, y), mom_i, mom_j
    let mut out = [[0.0f64; 10]; B];
    let mut scalar = [false; B];
    for l in 0..B {
        let (roll, pb, fj) = (kind[l] == 0, kind[l] == 1, kind[l] == 2);
        let dvx = xj[l] - xi[l];
        let dvy = yj[l] - yi[l];
        let dist = (dvx * dvx + dvy * dvy).sqrt();
        let undirected = dist.is_nan() | (dist <= 0.0);
        let inv = 1.0 / dist;
        let (nx, ny) = (dvx * inv, dvy * inv);
        let (tx, ty) = (-ny, nx);
        let overlap = ri[l] + rj[l] - dist;
        let apart = roll & (overlap <= 0.0);
        // contact point: the middle of the overlap (or of the gap of a bonded pair)
        let h = ri[l] - 0.5 * overlap;
        let xcx = xi[l] + nx * h;
        let xcy = yi[l] + ny * h;
        let (cix, ciy) = (xcx - xi[l], xcy - yi[l]);
        let (cjx, cjy) = (xcx - xj[l], xcy - yj[l]);
        let vcix = vxi[l] + (-ciy) * wi[l];
        let vciy = vyi[l] + cix * wi[l];
        let vcjx = vxj[l] + (-cjy) * wj[l];
        let vcjy = vyj[l] + cjx * wj[l];
        let (vrx, vry) = (vcjx - vcix, vcjy - vciy);
        let dus = (vrx * tx + vry * ty) * dt;
        let dtheta = (wj[l] - wi[l]) * dt;
        // the linear part (rolling, parallel bond): no tension, Coulomb slip
        let fnl = if overlap > 0.0 { kn[l] * overlap } else { 0.0 };
        let trial = fs[l] - ks[l] * dus;
        let mu = if roll { mu_r } else { mu_p };
        let cap = mu * fnl.max(0.0);
        let fs_lin = if trial.abs() > cap {
            cap * trial.signum()
        } else {
            trial
        };
        // rolling moment
        let mtrial = mr[l] - kroll[l] * dtheta;
        let mcap = mur_r * rbar[l] * fnl.max(0.0);
        let mr_roll = if mtrial.abs() > mcap {
            mcap * mtrial.signum()
        } else {
            mtrial
        };
        // parallel bond
        let fbn = kbn[l] * (dist - d0[l]);
        let fbs_p = fbs[l] - kbs[l] * dus;
        let mb_p = mb[l] - kbm[l] * dtheta;
        let avg = fbn / area[l];
        let sig_p = avg + mb_p.abs() * rb[l] / inertia[l];
        let tau_p = fbs_p.abs() / area[l];
        let fail_p = (sig_p > sp.sigma_c) | (tau_p > (sp.cohesion - avg * sp.tan_phi).max(0.0));
        // flat joint
        let fnj = kn[l] * (d0[l] - dist);
        let fs_j = trial;
        let sig_j = -fnj / area[l];
        let fail_j = (sig_j.max(0.0) > sf.sigma_c)
            | (fs_j.abs() / area[l] > (sf.cohesion - sig_j * sf.tan_phi).max(0.0));
        scalar[l] = (kind[l] == 3) | undirected | (pb & fail_p) | (fj & fail_j);
        // the lane's model
        let fs_new = if fj { fs_j } else { fs_lin };
        let mr_new = if roll { mr_roll } else { mr[l] };
        let fbs_new = if pb { fbs_p } else { fbs[l] };
        let mb_new = if pb { mb_p } else { mb[l] };
        let fn_new = if fj { fnj } else { fnl };
        let fbn_new = if pb { fbn } else { 0.0 };
        let fnt = if pb { fnl - fbn } else { fn_new };
        let fst = if pb { fs_lin + fbs_p } else { fs_new };
        let mj = if pb {
            mb_p
        } else if roll {
            mr_roll
        } else {
            0.0
        };
        let fx = nx * fnt + tx * fst;
        let fy = ny * fnt + ty * fst;
        let mom_j = (cjx * fy - cjy * fx) + mj;
        let mom_i = (cix * (-fy) - ciy * (-fx)) - mj;
        out[l] = if apart {
            // not touching: no force, no memory
            [0.0, 0.0, fbs_new, mb_new, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        } else {
            [
                fs_new, mr_new, fbs_new, mb_new, fn_new, fbn_new, fx, fy, mom_i, mom_j,
            ]
        };
    }
    let mut any = false;
    for (l, c) in cs[..m].iter_mut().enumerate() {
        if scalar[l] {
            let s = k.pair(c.i as usize, c.j as usize);
            c.evaluate(&s, dt, laws);
            any |= c.failed.is_some();
            continue;
        }
        let o = &out[l];
        c.failed = None;
        (c.fs, c.mr, c.fbs, c.mb) = (o[0], o[1], o[2], o[3]);
        (c.fn_, c.fbn) = (o[4], o[5]);
        c.force_j = Vec2::new(o[6], o[7]);
        (c.mom_i, c.mom_j) = (o[8], o[9]);
    }
    any
}

/// A block's inputs to LAMMPS's pair force, gathered into lanes.
struct HookeLanes {
    dx: [f64; CONTACT_BLOCK],
    dy: [f64; CONTACT_BLOCK],
    vrx: [f64; CONTACT_BLOCK],
    vry: [f64; CONTACT_BLOCK],
    ri: [f64; CONTACT_BLOCK],
    rj: [f64; CONTACT_BLOCK],
    wi: [f64; CONTACT_BLOCK],
    wj: [f64; CONTACT_BLOCK],
    meff: [f64; CONTACT_BLOCK],
    sx: [f64; CONTACT_BLOCK],
    sy: [f64; CONTACT_BLOCK],
    d0: [f64; CONTACT_BLOCK],
    kbn: [f64; CONTACT_BLOCK],
    bond: [bool; CONTACT_BLOCK],
}

/// Below this, and above its inverse, the shortcut of [`hooke_lanes`] does not trust `fnm^2`
/// (it may underflow or overflow) and leaves the lane to the full law.
const SLIP_TEST_RANGE: f64 = 1e-150;

/// `fs > fnm` (with `fs = sqrt(s)` correctly rounded) can only hold where `s > fnm^2 *
/// (1 - 4 eps)`; this factor leaves a wide margin below that bound.
const SLIP_TEST_MARGIN: f64 = 1.0 - 1e-12;

/// LAMMPS's pair force on lanes: `Contact::evaluate_hooke` and `hooke::evaluate`, operation
/// for operation, both branches computed and the taken one selected.
///
/// The law's divisions and square roots set its pace (the processor's divider is shared by
/// the lanes), so the block is first evaluated without the Coulomb cap (`CAP` false): no
/// square root of the shear history or of the shear force, no division by it. A lane that
/// touches and might slip (`sqrt(s) > fnm` is not ruled out by `s <= fnm^2 * (1 - 1e-12)`, or
/// fnm is outside the range where its square is trusted) makes that pass give up, and the
/// block is evaluated again with the cap. Without a slipping lane the cap selects the
/// uncapped values in every lane, so both give the same bits. `BOND` false leaves out the
/// central spring of the bonded variant, which a lane without a bond does not add.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn hooke_lanes<const BOND: bool, const CAP: bool>(
    a: &HookeLanes,
    dt: f64,
    law: &HookeLaw,
    out: &mut [[f64; 8]; CONTACT_BLOCK],
) -> bool {
    let mut may_slip = false;
    for l in 0..CONTACT_BLOCK {
        let (dx, dy) = (a.dx[l], a.dy[l]);
        let rsq = dx * dx + dy * dy;
        let radsum = a.ri[l] + a.rj[l];
        let touch = rsq < radsum * radsum;
        // hooke::evaluate
        let r = rsq.sqrt();
        let rinv = 1.0 / r;
        let rsqinv = 1.0 / rsq;
        let wr3 = (a.ri[l] * a.wi[l] + a.rj[l] * a.wj[l]) * rinv;
        let vnnr = a.vrx[l] * dx + a.vry[l] * dy;
        let vn1 = dx * vnnr * rsqinv;
        let vn2 = dy * vnnr * rsqinv;
        let vt1 = a.vrx[l] - vn1;
        let vt2 = a.vry[l] - vn2;
        let damp = a.meff[l] * law.gamma_n * vnnr * rsqinv;
        let ccel = law.kn * (radsum - r) * rinv - damp;
        let vtr1 = vt1 + dy * wr3;
        let vtr2 = vt2 - dx * wr3;
        let mut shx = a.sx[l] + vtr1 * dt;
        let mut shy = a.sy[l] + vtr2 * dt;
        // |shear| != 0 (LAMMPS's shrmag != 0): sqrt(x) is 0 exactly where x is
        let moving = (shx * shx + shy * shy) != 0.0;
        let rsht = (shx * dx + shy * dy) * rsqinv;
        shx -= rsht * dx;
        shy -= rsht * dy;
        let mut fs1 = -(law.kt * shx);
        let mut fs2 = -(law.kt * shy);
        let fsq = fs1 * fs1 + fs2 * fs2;
        let fnm = law.mu * (ccel * r).abs();
        if CAP {
            // the Coulomb limit
            let fs = fsq.sqrt();
            let q = fnm / fs;
            let slip = fs > fnm;
            shx = if slip && moving { shx * q } else { shx };
            shy = if slip && moving { shy * q } else { shy };
            fs1 = if slip {
                if moving {
                    fs1 * q
                } else {
                    0.0
                }
            } else {
                fs1
            };
            fs2 = if slip {
                if moving {
                    fs2 * q
                } else {
                    0.0
                }
            } else {
                fs2
            };
        } else {
            let trusted = fnm > SLIP_TEST_RANGE && fnm < 1.0 / SLIP_TEST_RANGE;
            may_slip |= touch & (!trusted | (fsq > fnm * fnm * SLIP_TEST_MARGIN));
        }
        let fx = dx * ccel + fs1;
        let fy = dy * ccel + fs2;
        let tor3 = rinv * (dx * fs2 - dy * fs1);
        let fnc = ccel * r;
        // a pair that does not touch carries nothing and forgets its history
        let (shx, shy) = if touch { (shx, shy) } else { (0.0, 0.0) };
        let (fx, fy) = if touch { (fx, fy) } else { (0.0, 0.0) };
        let (tor3, fnc) = if touch { (tor3, fnc) } else { (0.0, 0.0) };
        // the central spring of the bonded variant
        let (fx, fy, fbn) = if BOND {
            let dr = r - a.d0[l];
            let rk = a.kbn[l] * dr;
            let fbond = if r > 0.0 { -2.0 * rk / r } else { 0.0 };
            let (fx, fy) = if a.bond[l] {
                (fx + dx * fbond, fy + dy * fbond)
            } else {
                (fx, fy)
            };
            (fx, fy, if a.bond[l] { 2.0 * rk } else { 0.0 })
        } else {
            (fx, fy, 0.0)
        };
        out[l] = [shx, shy, fnc, fbn, fx, fy, -a.ri[l] * tor3, -a.rj[l] * tor3];
    }
    CAP || !may_slip
}

/// [`hooke_lanes`] with the cap only if a lane may slip, with the spring only if a lane has
/// a bond.
#[inline(always)]
fn hooke_law<const BOND: bool>(
    a: &HookeLanes,
    dt: f64,
    law: &HookeLaw,
    out: &mut [[f64; 8]; CONTACT_BLOCK],
) {
    if !hooke_lanes::<BOND, false>(a, dt, law, out) {
        hooke_lanes::<BOND, true>(a, dt, law, out);
    }
}

/// The inputs of up to [`CONTACT_BLOCK`] contacts to LAMMPS's pair force, in lanes.
#[inline(always)]
fn gather_hooke(cs: &[Contact], k: Kinematics) -> HookeLanes {
    let mut a = HookeLanes::padding();
    gather_hooke_into(cs, k, &mut a);
    a
}

/// Whether every contact of the block follows LAMMPS's law (its blocks go on lanes).
#[inline(always)]
pub fn all_hooke(cs: &[Contact]) -> bool {
    cs.iter().all(is_hooke)
}

/// Whether the contact follows LAMMPS's law.
#[inline(always)]
fn is_hooke(c: &Contact) -> bool {
    matches!(c.model, Model::Hooke | Model::HookeBond)
}

/// LAMMPS's pair force over a stretch of contacts, block by block in order, as
/// [`evaluate_block`] does each block, with each block's inputs gathered one block ahead:
/// the lanes of block b are written while the law runs on block b - 1, so that the law's
/// vector loads do not wait for the gather's scalar stores to reach the cache. (Nothing the
/// law writes is gathered: the contact pass reads the particles' kinematics and writes only
/// the contacts' own records, and the forces `each` sums.) `before` runs before each
/// block is evaluated (the caller's prefetch), `each` after it, with its offset. Returns
/// whether a bond failed (in a block that is not all Hooke, which goes through
/// [`evaluate_block`]).
pub fn hooke_stretch(
    cs: &mut [Contact],
    k: Kinematics,
    dt: f64,
    laws: &Laws,
    law: &HookeLaw,
    mut before: impl FnMut(usize, &[Contact]),
    mut each: impl FnMut(usize, &[Contact]),
) -> bool {
    const B: usize = CONTACT_BLOCK;
    let n = cs.len();
    let mut lanes = [HookeLanes::padding(), HookeLanes::padding()];
    let mut ready = [false; 2];
    if n > 0 {
        ready[0] = gather_hooke_into(&cs[..B.min(n)], k, &mut lanes[0]);
    }
    let mut any = false;
    for (b, lo) in (0..n).step_by(B).enumerate() {
        let hi = (lo + B).min(n);
        before(lo, cs);
        let (cur, nxt) = (b % 2, (b + 1) % 2);
        ready[nxt] = hi < n && gather_hooke_into(&cs[hi..(hi + B).min(n)], k, &mut lanes[nxt]);
        if ready[cur] {
            hooke_apply(&mut cs[lo..hi], &lanes[cur], dt, law);
        } else {
            any |= evaluate_block(&mut cs[lo..hi], k, dt, laws);
        }
        each(lo, &cs[lo..hi]);
    }
    any
}

impl HookeLanes {
    /// Every lane a harmless pair: 1 apart, radii 0 (not touching).
    fn padding() -> Self {
        const B: usize = CONTACT_BLOCK;
        HookeLanes {
            dx: [1.0; B],
            dy: [0.0; B],
            vrx: [0.0; B],
            vry: [0.0; B],
            ri: [0.0; B],
            rj: [0.0; B],
            wi: [0.0; B],
            wj: [0.0; B],
            meff: [0.0; B],
            sx: [0.0; B],
            sy: [0.0; B],
            d0: [0.0; B],
            kbn: [0.0; B],
            bond: [false; B],
        }
    }
}

/// [`gather_hooke`] into `a` (the lanes past `cs` set to the padding pair). Returns whether
/// every contact of `cs` follows LAMMPS's law ([`all_hooke`]); where one does not, `a` is
/// not to be used.
#[inline(always)]
fn gather_hooke_into(cs: &[Contact], k: Kinematics, a: &mut HookeLanes) -> bool {
    let m = cs.len().min(CONTACT_BLOCK);
    if m < CONTACT_BLOCK {
        // the last, short block of a stretch
        *a = HookeLanes::padding();
    }
    let Kinematics {
        pos,
        vel,
        omega,
        radius,
    } = k.cut();
    let mut all = true;
    for (l, c) in cs[..m].iter().enumerate() {
        all &= is_hooke(c);
        let (i, j) = (c.i as usize, c.j as usize);
        let d = pos[i] - pos[j];
        let vr = vel[i] - vel[j];
        (a.dx[l], a.dy[l], a.vrx[l], a.vry[l]) = (d.x, d.y, vr.x, vr.y);
        (a.ri[l], a.rj[l], a.wi[l], a.wj[l]) = (radius[i], radius[j], omega[i], omega[j]);
        (a.meff[l], a.sx[l], a.sy[l]) = (c.rbar, c.fs, c.fbs);
        (a.d0[l], a.kbn[l], a.bond[l]) = (c.d0, c.kbn, c.model == Model::HookeBond);
    }
    all
}

/// LAMMPS's law on gathered lanes, written back to the block's contacts `cs`.
fn hooke_apply(cs: &mut [Contact], a: &HookeLanes, dt: f64, law: &HookeLaw) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            unsafe { hooke_apply_avx2(cs, a, dt, law) };
            return;
        }
    }
    hooke_apply_lanes(cs, a, dt, law);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn hooke_apply_avx2(cs: &mut [Contact], a: &HookeLanes, dt: f64, law: &HookeLaw) {
    hooke_apply_lanes(cs, a, dt, law);
}

/// [`hooke_lanes`] on gathered lanes, written back to the block's contacts.
#[inline(always)]
fn hooke_apply_lanes(cs: &mut [Contact], a: &HookeLanes, dt: f64, law: &HookeLaw) {
    const B: usize = CONTACT_BLOCK;
    let m = cs.len().min(B);
    let mut out = [[0.0f64; 8]; B];
    if a.bond.iter().any(|&b| b) {
        hooke_law::<true>(a, dt, law, &mut out);
    } else {
        hooke_law::<false>(a, dt, law, &mut out);
    }
    for (c, o) in cs[..m].iter_mut().zip(&out) {
        c.failed = None;
        c.fs = o[0];
        c.fbs = o[1];
        c.fn_ = o[2];
        c.fbn = o[3];
        c.force_j = Vec2::new(-o[4], -o[5]);
        c.mom_i = o[6];
        c.mom_j = o[7];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;
    use crate::model::contact::ContactType;
    use crate::params::Material;

    /// A contact's state and results, as bits.
    fn state_bits(c: &Contact) -> [u64; 15] {
        [
            c.fs,
            c.mr,
            c.fbs,
            c.mb,
            c.fn_,
            c.fbn,
            c.force_j.x,
            c.force_j.y,
            c.mom_i,
            c.mom_j,
            c.kn,
            c.ks,
            c.kroll,
            c.kbn,
            c.released,
        ]
        .map(f64::to_bits)
    }

    /// The contacts evaluated one at a time by [`Contact::evaluate`].
    fn evaluated_one_by_one(cs: &[Contact], k: Kinematics, dt: f64, laws: &Laws) -> Vec<Contact> {
        let mut out = cs.to_vec();
        for c in &mut out {
            let s = k.pair(c.i as usize, c.j as usize);
            c.evaluate(&s, dt, laws);
        }
        out
    }

    /// Disks for the tests.
    struct Disks {
        pos: Vec<Vec2>,
        vel: Vec<Vec2>,
        omega: Vec<f64>,
        radius: Vec<f64>,
    }

    impl Disks {
        fn kinematics(&self) -> Kinematics<'_> {
            Kinematics {
                pos: &self.pos,
                vel: &self.vel,
                omega: &self.omega,
                radius: &self.radius,
            }
        }
    }

    /// `n` disks of radius 0.1-0.2 mm at random in a square of side `side`, with random
    /// velocities (up to 0.5 m/s) and spins (up to 500 1/s).
    fn random_disks(rng: &mut Rng, n: usize, side: f64) -> Disks {
        let (mut pos, mut vel, mut omega, mut radius) = (vec![], vec![], vec![], vec![]);
        for _ in 0..n {
            pos.push(Vec2::new(rng.uniform() * side, rng.uniform() * side));
            vel.push(Vec2::new(rng.uniform() - 0.5, rng.uniform() - 0.5));
            omega.push(1e3 * (rng.uniform() - 0.5));
            radius.push(1e-4 + 1e-4 * rng.uniform());
        }
        Disks {
            pos,
            vel,
            omega,
            radius,
        }
    }

    /// Random pairs, touching or not, sliding or sticking, bonded or not: the blocks (on
    /// lanes and, where the processor has it, AVX2) give the bits of the scalar law.
    #[test]
    fn hooke_blocks_give_the_bits_of_the_scalar_law() {
        let law = HookeLaw {
            kn: 1e8,
            kt: 5e7,
            gamma_n: 4e5,
            mu: 0.25,
            bond_k: 1e8,
        };
        let mut laws = Laws::new(&Material::default());
        laws.hooke = Some(law);
        let mut rng = Rng::new(7);
        let n = 64;
        let disks = random_disks(&mut rng, n, 1e-3);
        let k = disks.kinematics();
        let (pos, radius) = (&disks.pos, &disks.radius);
        let mut cs = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let d = (pos[i] - pos[j]).norm();
                if d > 1.2 * (radius[i] + radius[j]) {
                    continue;
                }
                let mut c = Contact::new(i as u32, j as u32, ContactType::SS, 1e-4, 1e-4, &laws);
                c.model = Model::Hooke;
                c.rbar = 1e-4 * (1.0 + rng.uniform());
                // a shear history on most pairs, on some large enough to slip (the
                // Coulomb cap); none on some
                if rng.uniform() < 0.8 {
                    let scale = if rng.uniform() < 0.1 { 1e-4 } else { 1e-6 };
                    c.fs = scale * (rng.uniform() - 0.5);
                    c.fbs = scale * (rng.uniform() - 0.5);
                }
                if rng.uniform() < 0.5 {
                    c.model = Model::HookeBond;
                    c.kbn = 0.5 * law.bond_k;
                    c.d0 = d * (1.0 + 0.01 * (rng.uniform() - 0.5));
                }
                cs.push(c);
            }
        }
        assert!(cs.len() > 3 * CONTACT_BLOCK, "{}", cs.len());
        let dt = 1e-7;
        // as built (about half bonded), and with no bonds (the law without the spring)
        let mut unbonded = cs.clone();
        for c in &mut unbonded {
            c.model = Model::Hooke;
        }
        // the pass without the Coulomb cap must give up on some blocks and not on others
        let (mut fast, mut capped) = (0, 0);
        for cs in [cs, unbonded] {
            let scalar = evaluated_one_by_one(&cs, k, dt, &laws);
            let touching = scalar.iter().filter(|c| c.fn_ != 0.0).count();
            assert!(touching > 0 && touching < scalar.len(), "{touching}");
            let mut dispatched = cs.clone();
            for b in dispatched.chunks_mut(CONTACT_BLOCK) {
                evaluate_block(b, k, dt, &laws);
            }
            let mut lanes = cs.clone();
            for b in lanes.chunks_mut(CONTACT_BLOCK) {
                let a = gather_hooke(b, k);
                let mut out = [[0.0f64; 8]; CONTACT_BLOCK];
                if hooke_lanes::<true, false>(&a, dt, &law, &mut out) {
                    fast += 1;
                } else {
                    capped += 1;
                }
                hooke_apply_lanes(b, &a, dt, &law);
            }
            for ((a, b), c) in scalar.iter().zip(&dispatched).zip(&lanes) {
                assert_eq!(state_bits(a), state_bits(b), "pair ({}, {})", a.i, a.j);
                assert_eq!(state_bits(a), state_bits(c), "pair ({}, {})", a.i, a.j);
            }
        }
        assert!(fast > 0 && capped > 0, "{fast} {capped}");
    }

    /// Random pairs under the model's own laws (rolling, parallel bonds, flat joints; touching
    /// or apart, sticking or slipping, some bonds failing): the blocks give the bits of
    /// [`Contact::evaluate`], failures and the switch to the rolling model included.
    #[test]
    fn bonded_blocks_give_the_bits_of_the_scalar_laws() {
        let laws = Laws::new(&Material::default());
        let mut rng = Rng::new(11);
        let n = 80;
        let disks = random_disks(&mut rng, n, 1.2e-3);
        let k = disks.kinematics();
        let (pos, radius) = (&disks.pos, &disks.radius);
        let kinds = [ContactType::SS, ContactType::SH, ContactType::HH];
        let mut cs = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let d = (pos[i] - pos[j]).norm();
                let (ri, rj) = (radius[i], radius[j]);
                if d > 1.1 * (ri + rj) {
                    continue;
                }
                let ct = kinds[rng.below(3)];
                let mut c = Contact::new(i as u32, j as u32, ct, ri, rj, &laws);
                if rng.uniform() < 0.6 {
                    // installed a little apart from here, so that some bonds are loaded
                    // past their strength
                    c.install_bond(d * (1.0 + 0.08 * (rng.uniform() - 0.5)), ri, rj, &laws);
                }
                let scale = if c.model == Model::Rolling {
                    1.0
                } else {
                    500.0
                };
                c.fs = scale * (rng.uniform() - 0.5);
                c.mr = 1e-5 * (rng.uniform() - 0.5);
                if c.model == Model::ParallelBond {
                    c.fbs = 5000.0 * (rng.uniform() - 0.5);
                    c.mb = 0.2 * (rng.uniform() - 0.5);
                }
                cs.push(c);
            }
        }
        assert!(cs.len() > 4 * CONTACT_BLOCK, "{}", cs.len());
        let dt = 1e-7;
        let scalar = evaluated_one_by_one(&cs, k, dt, &laws);
        let count = |f: &dyn Fn(&Contact) -> bool| scalar.iter().filter(|c| f(c)).count();
        let failed = count(&|c| c.failed.is_some());
        let apart = count(&|c| c.model == Model::Rolling && c.fn_ == 0.0);
        let fj = count(&|c| c.model == Model::FlatJoint);
        let pb = count(&|c| c.model == Model::ParallelBond);
        let roll = scalar.len() - fj - pb;
        assert!(
            failed > 0 && failed < (fj + pb) / 2 && apart > 0 && fj > 0 && pb > 0 && roll > apart,
            "{failed} {apart} {fj} {pb} {roll}"
        );
        let mut dispatched = cs.clone();
        let mut any = false;
        for b in dispatched.chunks_mut(CONTACT_BLOCK) {
            any |= evaluate_block(b, k, dt, &laws);
        }
        assert!(any);
        let mut lanes = cs.clone();
        for b in lanes.chunks_mut(CONTACT_BLOCK) {
            bonded_block_lanes(b, k, dt, &laws);
        }
        for ((a, b), c) in scalar.iter().zip(&dispatched).zip(&lanes) {
            for x in [b, c] {
                assert_eq!(state_bits(a), state_bits(x), "pair ({}, {})", a.i, a.j);
                assert_eq!((a.model, a.failed), (x.model, x.failed));
            }
        }
    }
}

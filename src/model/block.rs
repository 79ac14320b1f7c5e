//! The contact pass in blocks: contacts are evaluated [`CONTACT_BLOCK`] at a time, in contact
//! order. A block whose contacts all follow LAMMPS's Hooke law (`model::hooke`) is gathered
//! into lanes and computed with no branch (AVX2 where the processor has it, chosen at run
//! time); every other block goes contact by contact through [`Contact::evaluate`]. The lanes
//! do the same IEEE operations in the same order as the scalar law, with selects where it
//! branches and no FMA, so both give the same bits (test
//! `hooke_blocks_give_the_bits_of_the_scalar_law`).

use super::contact::{Contact, Laws, Model, PairState};
use super::hooke::HookeLaw;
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

impl Kinematics<'_> {
    /// The kinematics of particles i and j.
    #[inline]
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

/// Evaluate up to [`CONTACT_BLOCK`] contacts for one step of length `dt`, as
/// [`Contact::evaluate`] does each of them. Returns whether a bond failed.
pub fn evaluate_block(cs: &mut [Contact], k: Kinematics, dt: f64, laws: &Laws) -> bool {
    debug_assert!(cs.len() <= CONTACT_BLOCK);
    if let Some(law) = &laws.hooke {
        if cs
            .iter()
            .all(|c| matches!(c.model, Model::Hooke | Model::HookeBond))
        {
            hooke_block(cs, k, dt, law);
            return false;
        }
    }
    let mut any = false;
    for c in cs.iter_mut() {
        let s = k.pair(c.i as usize, c.j as usize);
        c.evaluate(&s, dt, laws);
        any |= c.failed.is_some();
    }
    any
}

fn hooke_block(cs: &mut [Contact], k: Kinematics, dt: f64, law: &HookeLaw) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            unsafe { hooke_block_avx2(cs, k, dt, law) };
            return;
        }
    }
    hooke_block_lanes(cs, k, dt, law);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn hooke_block_avx2(cs: &mut [Contact], k: Kinematics, dt: f64, law: &HookeLaw) {
    hooke_block_lanes(cs, k, dt, law);
}

/// LAMMPS's pair force on lanes: `Contact::evaluate_hooke` and `hooke::evaluate`, operation
/// for operation, both branches computed and the taken one selected.
#[inline(always)]
fn hooke_block_lanes(cs: &mut [Contact], k: Kinematics, dt: f64, law: &HookeLaw) {
    const B: usize = CONTACT_BLOCK;
    let m = cs.len().min(B);
    // the unused lanes hold a harmless pair: 1 apart, radii 0 (not touching)
    let mut dx = [1.0f64; B];
    let (mut dy, mut vrx, mut vry) = ([0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut ri, mut rj, mut wi, mut wj) = ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut meff, mut sx, mut sy) = ([0.0f64; B], [0.0f64; B], [0.0f64; B]);
    let (mut d0, mut kbn, mut bond) = ([0.0f64; B], [0.0f64; B], [false; B]);
    for (l, c) in cs[..m].iter().enumerate() {
        let (i, j) = (c.i as usize, c.j as usize);
        let d = k.pos[i] - k.pos[j];
        let vr = k.vel[i] - k.vel[j];
        (dx[l], dy[l], vrx[l], vry[l]) = (d.x, d.y, vr.x, vr.y);
        (ri[l], rj[l], wi[l], wj[l]) = (k.radius[i], k.radius[j], k.omega[i], k.omega[j]);
        (meff[l], sx[l], sy[l]) = (c.rbar, c.fs, c.fbs);
        (d0[l], kbn[l], bond[l]) = (c.d0, c.kbn, c.model == Model::HookeBond);
    }
    let mut out = [[0.0f64; 8]; B];
    for l in 0..B {
        let (dx, dy) = (dx[l], dy[l]);
        let rsq = dx * dx + dy * dy;
        let radsum = ri[l] + rj[l];
        let touch = rsq < radsum * radsum;
        // hooke::evaluate
        let r = rsq.sqrt();
        let rinv = 1.0 / r;
        let rsqinv = 1.0 / rsq;
        let wr3 = (ri[l] * wi[l] + rj[l] * wj[l]) * rinv;
        let vnnr = vrx[l] * dx + vry[l] * dy;
        let vn1 = dx * vnnr * rsqinv;
        let vn2 = dy * vnnr * rsqinv;
        let vt1 = vrx[l] - vn1;
        let vt2 = vry[l] - vn2;
        let damp = meff[l] * law.gamma_n * vnnr * rsqinv;
        let ccel = law.kn * (radsum - r) * rinv - damp;
        let vtr1 = vt1 + dy * wr3;
        let vtr2 = vt2 - dx * wr3;
        let mut shx = sx[l] + vtr1 * dt;
        let mut shy = sy[l] + vtr2 * dt;
        let shrmag = (shx * shx + shy * shy).sqrt();
        let rsht = (shx * dx + shy * dy) * rsqinv;
        shx -= rsht * dx;
        shy -= rsht * dy;
        let mut fs1 = -(law.kt * shx);
        let mut fs2 = -(law.kt * shy);
        let fs = (fs1 * fs1 + fs2 * fs2).sqrt();
        let fnm = law.mu * (ccel * r).abs();
        // the Coulomb limit
        let q = fnm / fs;
        let slip = fs > fnm;
        let moving = shrmag != 0.0;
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
        let fx = dx * ccel + fs1;
        let fy = dy * ccel + fs2;
        let tor3 = rinv * (dx * fs2 - dy * fs1);
        let fnc = ccel * r;
        // a pair that does not touch carries nothing and forgets its history
        let (shx, shy) = if touch { (shx, shy) } else { (0.0, 0.0) };
        let (fx, fy) = if touch { (fx, fy) } else { (0.0, 0.0) };
        let (tor3, fnc) = if touch { (tor3, fnc) } else { (0.0, 0.0) };
        // the central spring of the bonded variant
        let dr = r - d0[l];
        let rk = kbn[l] * dr;
        let fbond = if r > 0.0 { -2.0 * rk / r } else { 0.0 };
        let (fx, fy) = if bond[l] {
            (fx + dx * fbond, fy + dy * fbond)
        } else {
            (fx, fy)
        };
        let fbn = if bond[l] { 2.0 * rk } else { 0.0 };
        out[l] = [shx, shy, fnc, fbn, fx, fy, -ri[l] * tor3, -rj[l] * tor3];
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
        let mut pos = Vec::new();
        let mut vel = Vec::new();
        let mut omega = Vec::new();
        let mut radius = Vec::new();
        for _ in 0..n {
            pos.push(Vec2::new(rng.uniform() * 1e-3, rng.uniform() * 1e-3));
            vel.push(Vec2::new(rng.uniform() - 0.5, rng.uniform() - 0.5));
            omega.push(1e3 * (rng.uniform() - 0.5));
            radius.push(1e-4 + 1e-4 * rng.uniform());
        }
        let k = Kinematics {
            pos: &pos,
            vel: &vel,
            omega: &omega,
            radius: &radius,
        };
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
                // a shear history, large enough to slip on some pairs; none on some
                if rng.uniform() < 0.8 {
                    c.fs = 1e-6 * (rng.uniform() - 0.5);
                    c.fbs = 1e-6 * (rng.uniform() - 0.5);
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
        let mut scalar = cs.clone();
        for c in &mut scalar {
            let s = k.pair(c.i as usize, c.j as usize);
            c.evaluate(&s, dt, &laws);
        }
        let touching = scalar.iter().filter(|c| c.fn_ != 0.0).count();
        assert!(touching > 0 && touching < scalar.len(), "{touching}");
        let bits = |c: &Contact| {
            [
                c.fs,
                c.fbs,
                c.fn_,
                c.fbn,
                c.force_j.x,
                c.force_j.y,
                c.mom_i,
                c.mom_j,
            ]
            .map(f64::to_bits)
        };
        let mut dispatched = cs.clone();
        for b in dispatched.chunks_mut(CONTACT_BLOCK) {
            evaluate_block(b, k, dt, &laws);
        }
        let mut lanes = cs.clone();
        for b in lanes.chunks_mut(CONTACT_BLOCK) {
            hooke_block_lanes(b, k, dt, &law);
        }
        for ((a, b), c) in scalar.iter().zip(&dispatched).zip(&lanes) {
            assert_eq!(bits(a), bits(b), "pair ({}, {})", a.i, a.j);
            assert_eq!(bits(a), bits(c), "pair ({}, {})", a.i, a.j);
        }
    }
}

//! A particle-particle contact: which law it follows, its state, and its evaluation.
//!
//! Sign conventions: the contact normal `n` points from particle i to particle j, the shear
//! direction is `t = n.perp()`, normal forces are compression positive, and the shear force
//! `fs` is the force on j along t (the force on i is opposite). Moments act on j with the
//! stored sign and on i with the opposite sign.

use super::bond::{CrackMode, Section, Strength};
use super::hooke::{self, HookeLaw};
use super::particles::Kind;
use super::{flat_joint, linear, parallel_bond, rolling};
use crate::math::Vec2;
use crate::params::Material;
use serde::{Deserialize, Serialize};

/// Contact type by the kinds of the two particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Hash)]
pub enum ContactType {
    #[serde(rename = "s_s")]
    SS,
    #[serde(rename = "s_h")]
    SH,
    #[serde(rename = "h_h")]
    HH,
}

impl ContactType {
    pub fn of(a: Kind, b: Kind) -> Self {
        match (a, b) {
            (Kind::Sediment, Kind::Sediment) => ContactType::SS,
            (Kind::Hydrate, Kind::Hydrate) => ContactType::HH,
            _ => ContactType::SH,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            ContactType::SS => "s_s",
            ContactType::SH => "s_h",
            ContactType::HH => "h_h",
        }
    }
}

/// The law a contact follows now.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Model {
    /// Bonded s_s contact.
    FlatJoint,
    /// Bonded s_h or h_h contact (linear + parallel bond).
    ParallelBond,
    /// Unbonded, or bond broken: rolling-resistance linear.
    Rolling,
    /// LAMMPS's granular Hooke law with shear history (the peer benchmark, `model::hooke`).
    /// `rbar` holds the pair's effective mass, (`fs`, `fbs`) its shear displacement vector.
    Hooke,
    /// `Hooke` with a central spring in parallel that never breaks (`kbn` half its
    /// stiffness, LAMMPS's harmonic K; `d0` its rest length).
    HookeBond,
}

/// The material resolved into what the contact pass needs.
#[derive(Clone, Debug)]
pub struct Laws {
    pub fj: FjLaw,
    pub pb: PbLaw,
    pub rr: RrLaw,
    pub wall_ec: f64,
    /// Friction used by rolling-resistance contacts; zero during frictionless packing.
    pub friction_scale: f64,
    /// When set, every contact (and wall) follows LAMMPS's granular Hooke law instead.
    pub hooke: Option<HookeLaw>,
}

#[derive(Clone, Debug)]
pub struct FjLaw {
    pub ec: f64,
    pub kr: f64,
    pub lambda: f64,
    pub strength: Strength,
}
#[derive(Clone, Debug)]
pub struct PbLaw {
    pub ec: f64,
    pub kr: f64,
    pub mu: f64,
    pub ecb: f64,
    pub krb: f64,
    pub lambda: f64,
    pub strength: Strength,
}
#[derive(Clone, Debug)]
pub struct RrLaw {
    pub ec: f64,
    pub kr: f64,
    pub mu: f64,
    pub mu_r: f64,
}

impl Laws {
    pub fn new(m: &Material) -> Self {
        let f = &m.flat_joint;
        let p = &m.parallel_bond;
        let r = &m.rolling;
        Laws {
            fj: FjLaw {
                ec: f.ec,
                kr: f.kr,
                lambda: f.radius_multiplier,
                strength: Strength::new(f.tensile_strength, f.cohesion, f.friction_angle_deg),
            },
            pb: PbLaw {
                ec: p.ec,
                kr: p.kr,
                mu: p.mu,
                ecb: p.ecb,
                krb: p.krb,
                lambda: p.radius_multiplier,
                strength: Strength::new(p.tensile_strength, p.cohesion, p.friction_angle_deg),
            },
            rr: RrLaw {
                ec: r.ec,
                kr: r.kr,
                mu: r.mu,
                mu_r: r.mu_r,
            },
            wall_ec: m.wall_ec,
            friction_scale: 1.0,
            hooke: None,
        }
    }
}

/// One particle pair in the neighbour list. Pairs that do not touch and are not bonded carry
/// zero force.
///
/// The layout is fixed (`repr(C)`, one record on three whole cache lines) so that what every
/// step reads and writes for LAMMPS's law lies in the first two lines: the pair, the law, the
/// shear history and the results in the first, the effective mass, the normal forces and the
/// central spring in the second. The contact pass of the peer benchmark then streams two thirds
/// of each record. The model's own laws read all three lines.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[repr(C, align(64))]
pub struct Contact {
    // line 0
    pub i: u32,
    pub j: u32,
    pub model: Model,
    /// Set by the evaluation in the step the bond failed.
    pub failed: Option<CrackMode>,
    pub ctype: ContactType,
    /// Results of the last evaluation: force on j, moments on i and j.
    pub force_j: Vec2,
    pub mom_i: f64,
    pub mom_j: f64,
    /// State: shear force of the linear part / interface, bond shear force.
    pub fs: f64,
    pub fbs: f64,
    // line 1
    /// Effective radius (rolling model).
    pub rbar: f64,
    /// Results of the last evaluation: normal force of the linear part or interface
    /// (compression +), bond normal force (tension +).
    pub fn_: f64,
    pub fbn: f64,
    /// Centre distance at bond installation (normal reference of the bond).
    pub d0: f64,
    /// Parallel-bond normal stiffness.
    pub kbn: f64,
    /// Normal and shear stiffness of the linear part (flat joint: of the interface).
    pub kn: f64,
    pub ks: f64,
    /// State: rolling moment.
    pub mr: f64,
    // line 2
    /// Rolling stiffness (rolling model).
    pub kroll: f64,
    /// Bond section (flat joint and parallel bond).
    pub sec: Section,
    /// Parallel-bond shear and bending stiffnesses.
    pub kbs: f64,
    pub kbm: f64,
    /// State: bond moment.
    pub mb: f64,
    /// Strain energy released when the bond failed (J per metre of thickness).
    pub released: f64,
}

// The layout the comment on [`Contact`] describes.
const _: () = {
    assert!(std::mem::size_of::<Contact>() == 3 * 64);
    assert!(std::mem::offset_of!(Contact, fbs) + 8 == 64);
    assert!(std::mem::offset_of!(Contact, rbar) == 64);
    assert!(std::mem::offset_of!(Contact, kroll) == 128);
};

/// The kinematics of one particle pair at one step.
pub struct PairState {
    pub xi: Vec2,
    pub xj: Vec2,
    pub vi: Vec2,
    pub vj: Vec2,
    pub wi: f64,
    pub wj: f64,
    pub ri: f64,
    pub rj: f64,
}

impl Contact {
    /// A new unbonded (rolling-resistance) contact.
    pub fn new(i: u32, j: u32, ctype: ContactType, ri: f64, rj: f64, laws: &Laws) -> Self {
        let mut c = Contact {
            i,
            j,
            ctype,
            model: Model::Rolling,
            kn: 0.0,
            ks: 0.0,
            kroll: 0.0,
            rbar: rolling::effective_radius(ri, rj),
            sec: Section::new(1.0, ri, rj),
            kbn: 0.0,
            kbs: 0.0,
            kbm: 0.0,
            d0: 0.0,
            fs: 0.0,
            mr: 0.0,
            fbs: 0.0,
            mb: 0.0,
            fn_: 0.0,
            fbn: 0.0,
            force_j: Vec2::ZERO,
            mom_i: 0.0,
            mom_j: 0.0,
            failed: None,
            released: 0.0,
        };
        c.set_rolling(ri, rj, laws);
        c
    }

    fn set_rolling(&mut self, ri: f64, rj: f64, laws: &Laws) {
        self.model = Model::Rolling;
        self.kn = linear::normal_stiffness(laws.rr.ec, ri, rj);
        self.ks = self.kn / laws.rr.kr;
        self.kroll = rolling::rolling_stiffness(self.ks, self.rbar);
        self.kbn = 0.0;
        self.kbs = 0.0;
        self.kbm = 0.0;
        self.fbs = 0.0;
        self.mb = 0.0;
        self.fbn = 0.0;
        self.mr = 0.0;
    }

    /// Install a bond at centre distance `d`: a flat joint on s_s pairs, a linear parallel
    /// bond otherwise. Bond forces start at zero; a flat joint on a compressed contact keeps
    /// the contact's compressive force (its reference is max(d, ri + rj): touching for an
    /// overlapping pair, the current distance across a gap), so installation neither unloads
    /// the sample nor pre-stresses a joint in tension.
    pub fn install_bond(&mut self, d: f64, ri: f64, rj: f64, laws: &Laws) {
        self.mr = 0.0;
        match self.ctype {
            ContactType::SS => {
                self.model = Model::FlatJoint;
                self.sec = Section::new(laws.fj.lambda, ri, rj);
                let (kn, ks) = flat_joint::stiffness(laws.fj.ec, laws.fj.kr, ri, rj, &self.sec);
                self.kn = kn;
                self.ks = ks;
                self.kroll = 0.0;
                self.d0 = d.max(ri + rj);
                self.kbn = 0.0;
                self.kbs = 0.0;
                self.kbm = 0.0;
            }
            _ => {
                self.model = Model::ParallelBond;
                self.sec = Section::new(laws.pb.lambda, ri, rj);
                self.kn = linear::normal_stiffness(laws.pb.ec, ri, rj);
                self.ks = self.kn / laws.pb.kr;
                self.kroll = 0.0;
                let k = parallel_bond::stiffness(laws.pb.ecb, laws.pb.krb, ri, rj, &self.sec);
                self.kbn = k.kn;
                self.kbs = k.ks;
                self.kbm = k.km;
                self.d0 = d;
                self.fbs = 0.0;
                self.mb = 0.0;
            }
        }
    }

    /// Switch to LAMMPS's granular Hooke law (`Model::Hooke`), with the pair's masses.
    pub fn set_hooke(&mut self, law: &HookeLaw, mi: f64, mj: f64) {
        self.model = Model::Hooke;
        self.kn = law.kn;
        self.ks = law.kt;
        self.kroll = 0.0;
        self.kbn = 0.0;
        self.kbs = 0.0;
        self.kbm = 0.0;
        self.rbar = mi * mj / (mi + mj);
        self.fs = 0.0;
        self.fbs = 0.0;
    }

    /// Add the never-breaking central spring of rest length `r0` (`Model::HookeBond`).
    pub fn install_spring(&mut self, law: &HookeLaw, r0: f64) {
        self.model = Model::HookeBond;
        self.kbn = 0.5 * law.bond_k;
        self.d0 = r0;
    }

    pub fn is_bonded(&self) -> bool {
        matches!(
            self.model,
            Model::FlatJoint | Model::ParallelBond | Model::HookeBond
        )
    }

    /// LAMMPS's pair force (`Model::Hooke`, `Model::HookeBond`).
    fn evaluate_hooke(&mut self, s: &PairState, dt: f64, law: &HookeLaw) {
        let d = s.xi - s.xj;
        let rsq = d.x * d.x + d.y * d.y;
        let radsum = s.ri + s.rj;
        let mut f = Vec2::ZERO;
        let mut tor3 = 0.0;
        self.fn_ = 0.0;
        if rsq < radsum * radsum {
            let rinv = 1.0 / rsq.sqrt();
            let wr3 = (s.ri * s.wi + s.rj * s.wj) * rinv;
            let mut shear = Vec2::new(self.fs, self.fbs);
            let o = hooke::evaluate(
                law,
                d,
                rsq,
                radsum,
                s.vi - s.vj,
                wr3,
                self.rbar,
                &mut shear,
                dt,
            );
            self.fs = shear.x;
            self.fbs = shear.y;
            f = o.force_i;
            tor3 = o.tor3;
            self.fn_ = o.fn_;
        } else {
            self.fs = 0.0;
            self.fbs = 0.0;
        }
        self.fbn = 0.0;
        if self.model == Model::HookeBond {
            // LAMMPS bond_style harmonic: E = K*(r - r0)^2, F = -2K(r - r0) d/r
            let r = rsq.sqrt();
            let dr = r - self.d0;
            let rk = self.kbn * dr;
            let fbond = if r > 0.0 { -2.0 * rk / r } else { 0.0 };
            f += d * fbond;
            self.fbn = 2.0 * rk;
        }
        self.force_j = -f;
        self.mom_i = -s.ri * tor3;
        self.mom_j = -s.rj * tor3;
    }

    /// Translational and rotational stiffness this contact adds to particle `r`'s time-step
    /// estimate.
    pub fn stiffness_for(&self, r: f64) -> (f64, f64) {
        let kt = (self.kn + self.kbn).max(self.ks + self.kbs);
        let kr = (self.ks + self.kbs) * r * r + self.kbm + self.kroll;
        (kt, kr)
    }

    /// Strain energy stored in the contact at the last evaluation.
    pub fn strain_energy(&self) -> f64 {
        if matches!(self.model, Model::Hooke | Model::HookeBond) {
            // spring energies (the dashpot stores none): normal, shear, bond K*(r - r0)^2
            let fs2 = self.fs * self.fs + self.fbs * self.fbs;
            let mut e = 0.5 * self.ks * fs2;
            if self.kn > 0.0 && self.fn_ > 0.0 {
                e += 0.5 * self.fn_ * self.fn_ / self.kn;
            }
            if self.kbn > 0.0 {
                e += 0.25 * self.fbn * self.fbn / self.kbn;
            }
            return e;
        }
        let mut e = 0.0;
        if self.kn > 0.0 {
            e += 0.5 * self.fn_ * self.fn_ / self.kn;
        }
        if self.ks > 0.0 {
            e += 0.5 * self.fs * self.fs / self.ks;
        }
        if self.kroll > 0.0 {
            e += 0.5 * self.mr * self.mr / self.kroll;
        }
        if self.kbn > 0.0 {
            e += 0.5 * self.fbn * self.fbn / self.kbn
                + 0.5 * self.fbs * self.fbs / self.kbs
                + 0.5 * self.mb * self.mb / self.kbm;
        }
        e
    }

    /// Evaluate the contact for one step of length `dt`: update its state from the relative
    /// motion, check the bond, switch a broken bond to the rolling model, and store the forces.
    pub fn evaluate(&mut self, s: &PairState, dt: f64, laws: &Laws) {
        self.failed = None;
        if let (Model::Hooke | Model::HookeBond, Some(law)) = (self.model, &laws.hooke) {
            self.evaluate_hooke(s, dt, law);
            return;
        }
        let dvec = s.xj - s.xi;
        let dist = dvec.norm();
        if dist.is_nan() || dist <= 0.0 {
            self.clear_output();
            return;
        }
        let n = dvec * (1.0 / dist);
        let t = n.perp();
        let overlap = s.ri + s.rj - dist;
        if self.model == Model::Rolling && overlap <= 0.0 {
            // not touching: no force, no memory
            self.fs = 0.0;
            self.mr = 0.0;
            self.clear_output();
            return;
        }
        // contact point: the middle of the overlap (or of the gap of a bonded pair)
        let xc = s.xi + n * (s.ri - 0.5 * overlap);
        let ci = xc - s.xi;
        let cj = xc - s.xj;
        let vci = s.vi + ci.perp() * s.wi;
        let vcj = s.vj + cj.perp() * s.wj;
        let vrel = vcj - vci;
        let dus = vrel.dot(t) * dt;
        let dtheta = (s.wj - s.wi) * dt;

        let (fn_total, fs_total, m_j) = match self.model {
            Model::Rolling => {
                let mu = laws.rr.mu * laws.friction_scale;
                let fnl = linear::normal_force(self.kn, overlap);
                self.fs = linear::shear_update(self.fs, self.ks, dus, mu, fnl).0;
                self.mr = rolling::moment_update(
                    self.mr,
                    self.kroll,
                    dtheta,
                    laws.rr.mu_r * laws.friction_scale,
                    self.rbar,
                    fnl,
                );
                self.fn_ = fnl;
                self.fbn = 0.0;
                (fnl, self.fs, self.mr)
            }
            Model::ParallelBond => {
                let fnl = linear::normal_force(self.kn, overlap);
                self.fs = linear::shear_update(self.fs, self.ks, dus, laws.pb.mu, fnl).0;
                self.fn_ = fnl;
                self.fbn = self.kbn * (dist - self.d0);
                self.fbs -= self.kbs * dus;
                self.mb -= self.kbm * dtheta;
                if let Some(mode) =
                    parallel_bond::check(self.fbn, self.fbs, self.mb, &self.sec, &laws.pb.strength)
                {
                    let before = self.strain_energy();
                    self.break_bond(mode, overlap, s.ri, s.rj, laws);
                    self.released = before - self.strain_energy();
                    (self.fn_, self.fs, self.mr)
                } else {
                    (fnl - self.fbn, self.fs + self.fbs, self.mb)
                }
            }
            Model::FlatJoint => {
                let fnj = flat_joint::normal_force(self.kn, self.d0, dist);
                self.fs -= self.ks * dus;
                self.fn_ = fnj;
                self.fbn = 0.0;
                if let Some(mode) = flat_joint::check(fnj, self.fs, &self.sec, &laws.fj.strength) {
                    let before = self.strain_energy();
                    self.break_bond(mode, overlap, s.ri, s.rj, laws);
                    self.released = before - self.strain_energy();
                    (self.fn_, self.fs, self.mr)
                } else {
                    (fnj, self.fs, 0.0)
                }
            }
            // evaluated above (a Hooke contact without its law carries nothing)
            Model::Hooke | Model::HookeBond => {
                self.clear_output();
                return;
            }
        };
        let f = n * fn_total + t * fs_total;
        self.force_j = f;
        self.mom_j = cj.cross(f) + m_j;
        self.mom_i = ci.cross(-f) - m_j;
    }

    /// The bond failed: the contact continues as rolling-resistance linear with that model's
    /// stiffness; the normal force is recomputed from the overlap, the shear force of the
    /// linear part (or interface) is carried over and capped at the new friction limit.
    fn break_bond(&mut self, mode: CrackMode, overlap: f64, ri: f64, rj: f64, laws: &Laws) {
        self.failed = Some(mode);
        let fs = self.fs;
        self.set_rolling(ri, rj, laws);
        let fnl = linear::normal_force(self.kn, overlap);
        let cap = laws.rr.mu * laws.friction_scale * fnl;
        self.fs = fs.clamp(-cap, cap);
        self.fn_ = fnl;
    }

    fn clear_output(&mut self) {
        self.fn_ = 0.0;
        self.fbn = 0.0;
        self.force_j = Vec2::ZERO;
        self.mom_i = 0.0;
        self.mom_j = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Material;

    fn pair(d: f64, r: f64) -> PairState {
        PairState {
            xi: Vec2::new(0.0, 0.0),
            xj: Vec2::new(d, 0.0),
            vi: Vec2::ZERO,
            vj: Vec2::ZERO,
            wi: 0.0,
            wj: 0.0,
            ri: r,
            rj: r,
        }
    }

    #[test]
    fn flat_joint_carries_no_moment() {
        let laws = Laws::new(&Material::default());
        let r = 1e-4;
        let mut c = Contact::new(0, 1, ContactType::SS, r, r, &laws);
        c.install_bond(2.0 * r, r, r, &laws);
        assert_eq!(c.model, Model::FlatJoint);
        // rotate j relative to i: the joint resists with no moment at all
        let mut s = pair(2.0 * r, r);
        s.wj = 10.0;
        for _ in 0..100 {
            c.evaluate(&s, 1e-6, &laws);
            assert_eq!(c.failed, None);
        }
        // the rolling of j about its centre moves the contact point: shear resists it, and the
        // only moments are those of that shear force about each centre
        let fs = c.force_j.dot(Vec2::new(0.0, 1.0));
        // the shear force is the joint's shear stiffness times the contact point's slip,
        // r*wj*dt a step over 100 steps
        let slip = r * 10.0 * 100.0 * 1e-6;
        assert!(
            (fs.abs() - c.ks * slip).abs() < 1e-9 * c.ks * slip,
            "shear force {fs:e}, ks*slip {:e}",
            c.ks * slip
        );
        assert!((c.mom_j - (-r) * fs).abs() < 1e-12 * fs.abs().max(1e-30));
        assert!((c.mom_i - (-(r * fs))).abs() < 1e-12 * fs.abs().max(1e-30));
        assert_eq!(c.mb, 0.0);
        assert_eq!(c.mr, 0.0);
        // a parallel bond under the same motion builds a bond moment
        let mut b = Contact::new(0, 1, ContactType::HH, r, r, &laws);
        b.install_bond(2.0 * r, r, r, &laws);
        b.evaluate(&s, 1e-6, &laws);
        assert!(b.mb.abs() > 0.0);
    }

    #[test]
    fn flat_joint_installation_keeps_compression_and_adds_no_tension() {
        let laws = Laws::new(&Material::default());
        let r = 1e-4;
        // across a gap: zero force at installation
        let mut c = Contact::new(0, 1, ContactType::SS, r, r, &laws);
        let gap = 8e-6;
        c.install_bond(2.0 * r + gap, r, r, &laws);
        c.evaluate(&pair(2.0 * r + gap, r), 1e-7, &laws);
        assert_eq!(c.fn_, 0.0);
        assert_eq!(c.force_j, Vec2::ZERO);
        // on an overlap: the compressive force of the contact is kept
        let ov = 2e-6;
        let mut c = Contact::new(0, 1, ContactType::SS, r, r, &laws);
        c.evaluate(&pair(2.0 * r - ov, r), 1e-7, &laws);
        let before = c.fn_;
        c.install_bond(2.0 * r - ov, r, r, &laws);
        c.evaluate(&pair(2.0 * r - ov, r), 1e-7, &laws);
        assert!(
            (c.fn_ - before).abs() < 1e-9 * before,
            "{} vs {before}",
            c.fn_
        );
        // a parallel bond starts at zero bond force whatever the gap
        let mut b = Contact::new(0, 1, ContactType::SH, r, 0.4 * r, &laws);
        let mut s = pair(1.4 * r + gap, r);
        s.rj = 0.4 * r;
        b.install_bond(1.4 * r + gap, r, 0.4 * r, &laws);
        b.evaluate(&s, 1e-7, &laws);
        assert_eq!(b.fbn, 0.0);
        assert_eq!(b.force_j, Vec2::ZERO);
    }

    #[test]
    fn broken_flat_joint_becomes_rolling_and_releases_energy() {
        let laws = Laws::new(&Material::default());
        let r = 1e-4;
        let mut c = Contact::new(0, 1, ContactType::SS, r, r, &laws);
        c.install_bond(2.0 * r, r, r, &laws);
        // tension just past sigma_c
        let stretch = 1.0001 * laws.fj.strength.sigma_c * c.sec.area / c.kn;
        let s = pair(2.0 * r + stretch, r);
        c.evaluate(&s, 1e-7, &laws);
        assert_eq!(c.failed, Some(CrackMode::Tensile));
        assert_eq!(c.model, Model::Rolling);
        assert!(c.force_j.norm() == 0.0);
        let e = 0.5 * (c.kn * stretch).powi(2) / c.kn;
        assert!((c.released - e).abs() < 1e-9 * e, "{} {}", c.released, e);
    }

    #[test]
    fn pair_forces_balance() {
        let laws = Laws::new(&Material::default());
        let r = 1e-4;
        let mut c = Contact::new(0, 1, ContactType::SH, r, 0.4 * r, &laws);
        let mut s = pair(1.35 * r, r);
        s.rj = 0.4 * r;
        s.vj = Vec2::new(0.1, 0.3);
        s.wi = 3.0;
        c.install_bond(1.36 * r, r, 0.4 * r, &laws);
        for _ in 0..10 {
            c.evaluate(&s, 1e-7, &laws);
        }
        // angular momentum balance about the origin: sum of moments + r x F = 0
        let tot = c.mom_i + c.mom_j + s.xj.cross(c.force_j) + s.xi.cross(-c.force_j);
        assert!(
            tot.abs() < 1e-12 * (c.force_j.norm() * r).max(1e-30),
            "{tot}"
        );
    }
}

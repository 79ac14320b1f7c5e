//! Microcrack records and counts. The hydraulic-fracturing scene reuses this monitor.

use crate::engine::BondFailure;
use crate::model::{ContactType, CrackMode};
use serde::{Deserialize, Serialize};

/// One bond failure.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CrackRecord {
    pub time: f64,
    pub x: f64,
    pub y: f64,
    /// Crack length: the pipe length of the contact, Lp = 4*r1*r2/(r1 + r2) (SPEC section 3).
    pub length: f64,
    /// Orientation of the crack (perpendicular to the line of centres), degrees from x in
    /// [0, 180).
    pub orientation_deg: f64,
    pub mode: CrackMode,
    pub contact_type: ContactType,
    /// Strain energy released by the failure (J per metre).
    pub energy: f64,
}

impl CrackRecord {
    pub fn from_failure(time: f64, f: &BondFailure) -> Self {
        let t = f.normal.perp();
        let mut ang = libm::atan2(t.y, t.x).to_degrees();
        if ang < 0.0 {
            ang += 180.0;
        }
        if ang >= 180.0 {
            ang -= 180.0;
        }
        CrackRecord {
            time,
            x: f.point.x,
            y: f.point.y,
            length: 4.0 * f.ri * f.rj / (f.ri + f.rj),
            orientation_deg: ang,
            mode: f.mode,
            contact_type: f.ctype,
            energy: f.energy,
        }
    }
}

/// Crack counts by mode and contact type.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct CrackCounts {
    pub total: u64,
    pub tensile: u64,
    pub shear: u64,
    pub ss: u64,
    pub sh: u64,
    pub hh: u64,
    pub ss_tensile: u64,
    pub ss_shear: u64,
    pub sh_tensile: u64,
    pub sh_shear: u64,
    pub hh_tensile: u64,
    pub hh_shear: u64,
}

impl CrackCounts {
    pub fn add(&mut self, mode: CrackMode, t: ContactType) {
        self.total += 1;
        let tens = mode == CrackMode::Tensile;
        if tens {
            self.tensile += 1;
        } else {
            self.shear += 1;
        }
        let (n, nt, ns) = match t {
            ContactType::SS => (&mut self.ss, &mut self.ss_tensile, &mut self.ss_shear),
            ContactType::SH => (&mut self.sh, &mut self.sh_tensile, &mut self.sh_shear),
            ContactType::HH => (&mut self.hh, &mut self.hh_tensile, &mut self.hh_shear),
        };
        *n += 1;
        if tens {
            *nt += 1;
        } else {
            *ns += 1;
        }
    }
}

/// Keeps the cracks of the current stage; preparation damage is kept apart.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CrackMonitor {
    pub records: Vec<CrackRecord>,
    pub counts: CrackCounts,
    pub energy: f64,
}

impl CrackMonitor {
    /// One cycle of `w`, with its bond failures recorded here (the recording counted as the
    /// `monitors` stage; the cycle counts its own stages).
    pub fn step(&mut self, w: &mut crate::engine::World) {
        w.step();
        self.take_failures(w);
    }

    /// The end of a cycle begun with `World::contact_phase`: `World::finish_cycle`, then
    /// the cycle's failures recorded as in [`Self::step`].
    pub fn finish(&mut self, w: &mut crate::engine::World) {
        w.finish_cycle(true);
        self.take_failures(w);
    }

    /// Record the failures of `w`'s last contact pass (the next pass clears them).
    pub fn take_failures(&mut self, w: &mut crate::engine::World) {
        if !w.failures.is_empty() {
            let clock = std::time::Instant::now();
            self.record(w.time, &w.failures);
            w.times.monitors += clock.elapsed().as_secs_f64();
        }
    }

    pub fn record(&mut self, time: f64, failures: &[BondFailure]) {
        for f in failures {
            let r = CrackRecord::from_failure(time, f);
            self.counts.add(r.mode, r.contact_type);
            self.energy += r.energy;
            self.records.push(r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec2;

    fn failure(normal: Vec2, mode: CrackMode, ctype: ContactType) -> BondFailure {
        BondFailure {
            i: 0,
            j: 1,
            mode,
            ctype,
            point: Vec2::new(1.0, 2.0),
            normal,
            ri: 1e-4,
            rj: 4e-5,
            energy: 3.0,
        }
    }

    #[test]
    fn record_geometry_and_counts() {
        let mut m = CrackMonitor::default();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        m.record(
            0.5,
            &[
                failure(Vec2::new(1.0, 0.0), CrackMode::Tensile, ContactType::SS),
                failure(Vec2::new(s, s), CrackMode::Shear, ContactType::SH),
                failure(Vec2::new(0.0, -1.0), CrackMode::Tensile, ContactType::HH),
            ],
        );
        let r = &m.records;
        // perpendicular to the line of centres, in [0, 180)
        assert!((r[0].orientation_deg - 90.0).abs() < 1e-12);
        assert!((r[1].orientation_deg - 135.0).abs() < 1e-12);
        assert!(r[2].orientation_deg.abs() < 1e-12);
        assert!((r[0].length - 4.0 * 1e-4 * 4e-5 / 1.4e-4).abs() < 1e-18);
        assert_eq!((r[0].x, r[0].y, r[0].time), (1.0, 2.0, 0.5));
        let c = &m.counts;
        assert_eq!((c.total, c.tensile, c.shear), (3, 2, 1));
        assert_eq!((c.ss, c.sh, c.hh), (1, 1, 1));
        assert_eq!((c.ss_tensile, c.sh_shear, c.hh_tensile), (1, 1, 1));
        assert_eq!(m.energy, 9.0);
    }
}

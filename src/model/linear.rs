//! The linear contact: normal spring without tension and an incremental shear spring with
//! Coulomb slip (PFC's linear model). It is the compressive part of the parallel-bond contact
//! and the translational part of the rolling-resistance linear model.

/// kn = Ec*A/L with A = 2*rmin*t (t = 1) and L = r1 + r2.
#[inline]
pub fn normal_stiffness(ec: f64, r1: f64, r2: f64) -> f64 {
    ec * 2.0 * r1.min(r2) / (r1 + r2)
}

/// Normal force (compression positive) from the overlap; no tension.
#[inline]
pub fn normal_force(kn: f64, overlap: f64) -> f64 {
    if overlap > 0.0 {
        kn * overlap
    } else {
        0.0
    }
}

/// Incremental shear update `fs -= ks*dus`, capped by `mu*fn`. Returns the new force and
/// whether the contact slid.
#[inline]
pub fn shear_update(fs: f64, ks: f64, dus: f64, mu: f64, fn_: f64) -> (f64, bool) {
    let trial = fs - ks * dus;
    let cap = mu * fn_.max(0.0);
    if trial.abs() > cap {
        (cap * trial.signum(), true)
    } else {
        (trial, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn stiffness_matches_ec_a_over_l() {
        // equal disks: kn = Ec*2r/(2r) = Ec
        assert_eq!(normal_stiffness(3.8e7, 1e-4, 1e-4), 3.8e7);
        // unequal: A from the smaller radius
        let k = normal_stiffness(4.2e8, 4e-5, 1.2e-4);
        assert!((k - 4.2e8 * 8e-5 / 1.6e-4).abs() < 1e-6 * k);
    }
    #[test]
    fn normal_force_is_linear_without_tension() {
        assert_eq!(normal_force(2e7, 1e-6), 20.0);
        assert_eq!(normal_force(2e7, -1e-6), 0.0);
    }
    #[test]
    fn coulomb_slip_caps_the_shear_force() {
        let (kn, ks, mu) = (1e7, 1e7 / 1.5, 0.5);
        let fn_ = normal_force(kn, 1e-6); // 10 N
        let mut fs = 0.0;
        let mut slid = false;
        // push in small increments: elastic until |fs| = mu*fn, then sliding at mu*fn
        for k in 1..=40 {
            let (f, s) = shear_update(fs, ks, 1e-7, mu, fn_);
            fs = f;
            let elastic = -ks * 1e-7 * k as f64;
            if elastic.abs() <= mu * fn_ {
                assert!((fs - elastic).abs() < 1e-9, "step {k}: {fs} vs {elastic}");
                assert!(!s);
            } else {
                slid |= s;
                assert!((fs + mu * fn_).abs() < 1e-12);
            }
        }
        assert!(slid);
        // reversing unloads elastically from the cap
        let (f, s) = shear_update(fs, ks, -1e-7, mu, fn_);
        assert!(!s);
        assert!((f - (-mu * fn_ + ks * 1e-7)).abs() < 1e-9);
    }
}

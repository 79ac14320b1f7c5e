//! Rolling-resistance linear model: the linear contact plus a rolling spring
//! `k_roll = ks*Rbar^2`, `Rbar = r1*r2/(r1 + r2)`, whose moment is capped at `mu_r*Rbar*Fn`.
//! Every unbonded contact and every contact whose bond broke uses it.

#[inline]
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    r1 * r2 / (r1 + r2)
}

#[inline]
pub fn rolling_stiffness(ks: f64, rbar: f64) -> f64 {
    ks * rbar * rbar
}

/// Incremental rolling moment `mr -= k_roll*dtheta` (dtheta the relative rotation increment
/// of the second particle against the first), capped at `mu_r*Rbar*Fn`.
#[inline]
pub fn moment_update(mr: f64, k_roll: f64, dtheta: f64, mu_r: f64, rbar: f64, fn_: f64) -> f64 {
    let trial = mr - k_roll * dtheta;
    let cap = mu_r * rbar * fn_.max(0.0);
    if trial.abs() > cap {
        cap * trial.signum()
    } else {
        trial
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn rolling_moment_is_capped_at_mu_r_rbar_fn() {
        let (r1, r2) = (1e-4, 1.5e-4);
        let rbar = effective_radius(r1, r2);
        assert!((rbar - 6e-5).abs() < 1e-18);
        let ks = 2e7;
        let kr = rolling_stiffness(ks, rbar);
        let (mu_r, fn_) = (1.0, 5.0);
        let cap = mu_r * rbar * fn_;
        let mut m = 0.0;
        for k in 1..=1000 {
            m = moment_update(m, kr, 1e-5, mu_r, rbar, fn_);
            let elastic = kr * 1e-5 * k as f64;
            if elastic <= cap {
                assert!((m + elastic).abs() < 1e-12 * cap.max(1.0));
            } else {
                assert!((m + cap).abs() < 1e-15, "{m} vs {cap}");
            }
        }
        assert!((m + cap).abs() < 1e-15);
        // no normal force, no rolling moment
        assert_eq!(moment_update(m, kr, 0.0, mu_r, rbar, 0.0), 0.0);
    }
}

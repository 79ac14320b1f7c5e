//! Sediment grain-size distribution: log-normal in r, truncated to [r_min, r_max], with its
//! location solved so that the median of the truncated distribution is exactly r_median.

use crate::math::Rng;
use crate::params::SizeDistribution;

/// Upper tail Q(z) = 1 - Phi(z), accurate far into the tail.
fn q(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// Inverse of Q by bisection (deterministic, ~1e-15).
fn q_inv(p: f64) -> f64 {
    let (mut lo, mut hi) = (-40.0f64, 40.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if q(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-15 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// A sampler for the truncated log-normal.
#[derive(Clone, Debug)]
pub struct Psd {
    mu: f64,
    sigma: f64,
    qa: f64,
    qb: f64,
}

impl Psd {
    pub fn new(d: &SizeDistribution) -> Self {
        let (la, lb, lm, s) = (
            libm::log(d.r_min),
            libm::log(d.r_max),
            libm::log(d.r_median),
            d.log_sigma,
        );
        // the truncated median is at lm when Q(zm) = (Q(za) + Q(zb))/2; g is monotone in mu
        // on the bracket, positive below the root
        let g = |mu: f64| 0.5 * (q((la - mu) / s) + q((lb - mu) / s)) - q((lm - mu) / s);
        let (mut lo, mut hi) = (la - 6.0 * s, lb + 6.0 * s);
        let glo = g(lo);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if (g(mid) > 0.0) == (glo > 0.0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mu = 0.5 * (lo + hi);
        Psd {
            mu,
            sigma: s,
            qa: q((la - mu) / s),
            qb: q((lb - mu) / s),
        }
    }
    /// Quantile function of the truncated distribution.
    pub fn quantile(&self, u: f64) -> f64 {
        let p = self.qa + u * (self.qb - self.qa);
        libm::exp(self.mu + self.sigma * q_inv(p))
    }
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        self.quantile(rng.uniform())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn honours_min_max_and_median() {
        let d = SizeDistribution::default();
        let psd = Psd::new(&d);
        assert!((psd.quantile(0.5) - d.r_median).abs() < 1e-12 * d.r_median);
        assert!((psd.quantile(0.0) - d.r_min).abs() < 1e-9 * d.r_min);
        assert!((psd.quantile(1.0) - d.r_max).abs() < 1e-9 * d.r_max);
        let mut rng = Rng::new(11);
        let mut v: Vec<f64> = (0..20001).map(|_| psd.sample(&mut rng)).collect();
        assert!(v.iter().all(|&r| r >= d.r_min && r <= d.r_max));
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let med = v[10000];
        assert!((med - d.r_median).abs() < 0.01 * d.r_median, "{med}");
    }
}

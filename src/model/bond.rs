//! What the two bond laws share: the bond section and the failure criterion.

use serde::{Deserialize, Serialize};

/// Tensile or shear microcrack.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CrackMode {
    Tensile,
    Shear,
}

/// Cross-section of a bond of radius Rb = lambda*rmin in 2D with thickness t = 1:
/// area Ab = 2*Rb*t, second moment Ib = (2/3)*Rb^3*t.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    pub rb: f64,
    pub area: f64,
    pub inertia: f64,
}

impl Section {
    pub fn new(lambda: f64, r1: f64, r2: f64) -> Self {
        let rb = lambda * r1.min(r2);
        Section {
            rb,
            area: 2.0 * rb,
            inertia: 2.0 / 3.0 * rb * rb * rb,
        }
    }
}

/// Strength of a bond: tensile strength, cohesion, friction angle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Strength {
    pub sigma_c: f64,
    pub cohesion: f64,
    pub tan_phi: f64,
}

impl Strength {
    pub fn new(sigma_c: f64, cohesion: f64, phi_deg: f64) -> Self {
        Strength {
            sigma_c,
            cohesion,
            tan_phi: libm::tan(phi_deg.to_radians()),
        }
    }
    /// Shear strength tau_c = c - sigma*tan(phi), sigma tension-positive (so compression
    /// raises it). Never below zero.
    #[inline]
    pub fn shear_strength(&self, sigma_avg: f64) -> f64 {
        (self.cohesion - sigma_avg * self.tan_phi).max(0.0)
    }
    /// The failure test: tensile when `sigma > sigma_c`, else shear when `tau > tau_c`
    /// evaluated with the average normal stress `sigma_avg` (no moment term).
    #[inline]
    pub fn check(&self, sigma: f64, sigma_avg: f64, tau: f64) -> Option<CrackMode> {
        if sigma > self.sigma_c {
            Some(CrackMode::Tensile)
        } else if tau > self.shear_strength(sigma_avg) {
            Some(CrackMode::Shear)
        } else {
            None
        }
    }
}

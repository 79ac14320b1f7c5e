//! Flat joint between two sediment grains, in the paper's no-moment form: an interface of
//! width 2*Rb (area A = 2*Rb*t) that is the whole contact, carrying normal force (tension
//! allowed while bonded) and shear force with the stiffness of the Ec/kr row, and no moment.
//! Its tensile stress is `sigma = Fn_tensile/A` (no moment term); the shear strength is
//! `tau_c = c - sigma*tan(phi)`.
//!
//! PFC's own flat joint splits the interface into elements that break one at a time and carry
//! moment through their force distribution (Potyondy 2012); that form is not implemented.

use super::bond::{CrackMode, Section, Strength};

/// Normal and shear stiffness of the interface: `kn = Ec*A/L`, `ks = kn/kr`.
pub fn stiffness(ec: f64, kr: f64, r1: f64, r2: f64, sec: &Section) -> (f64, f64) {
    let kn = ec * sec.area / (r1 + r2);
    (kn, kn / kr)
}

/// Normal force of the interface, compression positive (tension negative), from the change of
/// the centre distance since installation: `Fn = kn*(d0 - d)`.
#[inline]
pub fn normal_force(kn: f64, d0: f64, d: f64) -> f64 {
    kn * (d0 - d)
}

/// Failure check; `fn_` is compression positive, `fs` the interface shear force.
#[inline]
pub fn check(fn_: f64, fs: f64, sec: &Section, s: &Strength) -> Option<CrackMode> {
    let sigma = -fn_ / sec.area; // tension positive
    s.check(sigma.max(0.0), sigma, fs.abs() / sec.area)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn tension_and_shear_thresholds() {
        let sec = Section::new(1.0, 1e-4, 1.3e-4);
        let st = Strength::new(2.1e6, 2.1e6, 10.0);
        let fc = st.sigma_c * sec.area;
        assert_eq!(check(-fc * 0.999_999, 0.0, &sec, &st), None);
        assert_eq!(
            check(-fc * 1.000_001, 0.0, &sec, &st),
            Some(CrackMode::Tensile)
        );
        // compression raises the shear strength
        let comp = 1e6 * sec.area;
        let tau_c = st.cohesion + 1e6 * st.tan_phi;
        assert_eq!(check(comp, 0.9999 * tau_c * sec.area, &sec, &st), None);
        assert_eq!(
            check(comp, 1.0001 * tau_c * sec.area, &sec, &st),
            Some(CrackMode::Shear)
        );
        // under compression no tensile failure
        assert_eq!(check(1e3, 0.0, &sec, &st), None);
    }
}

//! Linear parallel bond (Potyondy & Cundall 2004) at sediment-hydrate and hydrate-hydrate
//! contacts. The bond acts in parallel with a linear contact; it carries tension, shear and
//! moment:
//! `kbn = Ecb/L`, `kbs = kbn/krb` (per unit area), `Fbn = kbn*Ab*(d - d0)` (tension positive,
//! the total form of `dFbn = kbn*Ab*dun`), `dFbs = -kbs*Ab*dus`, `dMb = -kbn*Ib*dtheta`.
//! Stresses `sigma = Fbn/Ab + |Mb|*Rb/Ib`, `tau = |Fbs|/Ab`; the shear strength uses the
//! average normal stress `Fbn/Ab`.

use super::bond::{CrackMode, Section, Strength};

/// Stiffnesses of the bond section: normal and shear force per unit displacement and moment
/// per unit rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondStiffness {
    pub kn: f64,
    pub ks: f64,
    pub km: f64,
}

pub fn stiffness(ecb: f64, krb: f64, r1: f64, r2: f64, sec: &Section) -> BondStiffness {
    let kbn = ecb / (r1 + r2);
    BondStiffness {
        kn: kbn * sec.area,
        ks: kbn / krb * sec.area,
        km: kbn * sec.inertia,
    }
}

/// Bond stresses (sigma with the moment term, sigma_avg without, tau).
#[inline]
pub fn stresses(fbn: f64, fbs: f64, mb: f64, sec: &Section) -> (f64, f64, f64) {
    let avg = fbn / sec.area;
    (
        avg + mb.abs() * sec.rb / sec.inertia,
        avg,
        fbs.abs() / sec.area,
    )
}

#[inline]
pub fn check(fbn: f64, fbs: f64, mb: f64, sec: &Section, s: &Strength) -> Option<CrackMode> {
    let (sigma, avg, tau) = stresses(fbn, fbs, mb, sec);
    s.check(sigma, avg, tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Section, Strength, BondStiffness) {
        let sec = Section::new(1.0, 4e-5, 1e-4);
        let st = Strength::new(2.4e7, 2.4e7, 10.0);
        let k = stiffness(4.2e8, 1.5, 4e-5, 1e-4, &sec);
        (sec, st, k)
    }

    #[test]
    fn breaks_in_tension_exactly_at_sigma_c() {
        let (sec, st, k) = setup();
        // the stretch at which Fbn/Ab = sigma_c
        let stretch_c = st.sigma_c * sec.area / k.kn;
        let below = k.kn * stretch_c * (1.0 - 1e-9);
        let above = k.kn * stretch_c * (1.0 + 1e-9);
        assert_eq!(check(below, 0.0, 0.0, &sec, &st), None);
        assert_eq!(check(above, 0.0, 0.0, &sec, &st), Some(CrackMode::Tensile));
        // bending adds |M|*Rb/Ib to the tensile stress
        let m_c = st.sigma_c * sec.inertia / sec.rb;
        assert_eq!(check(0.0, 0.0, m_c * 0.999, &sec, &st), None);
        assert_eq!(
            check(0.0, 0.0, -m_c * 1.001, &sec, &st),
            Some(CrackMode::Tensile)
        );
        // compression offsets bending
        assert_eq!(
            check(-0.5 * st.sigma_c * sec.area, 0.0, m_c * 1.4, &sec, &st),
            None
        );
    }

    #[test]
    fn breaks_in_shear_at_tau_c_higher_under_compression() {
        let (sec, st, _) = setup();
        for sigma_avg in [0.0, -5e6, -2e7, 1e7] {
            let fbn = sigma_avg * sec.area;
            let tau_c = st.cohesion - sigma_avg * st.tan_phi;
            let fs_c = tau_c * sec.area;
            assert_eq!(check(fbn, fs_c * (1.0 - 1e-9), 0.0, &sec, &st), None);
            assert_eq!(
                check(fbn, -fs_c * (1.0 + 1e-9), 0.0, &sec, &st),
                Some(CrackMode::Shear),
                "sigma_avg {sigma_avg}"
            );
        }
        // compression raises the shear strength
        assert!(st.shear_strength(-1e7) > st.shear_strength(0.0));
        assert!(st.shear_strength(1e7) < st.shear_strength(0.0));
        // the shear strength uses the average normal stress, not the bending term
        let tau = 0.99 * st.cohesion;
        let m = 0.5 * st.sigma_c * sec.inertia / sec.rb;
        assert_eq!(check(0.0, tau * sec.area, m, &sec, &st), None);
    }

    #[test]
    fn section_and_stiffness_closed_form() {
        let (sec, _, k) = setup();
        assert!((sec.rb - 4e-5).abs() < 1e-20);
        assert!((sec.area - 8e-5).abs() < 1e-20);
        assert!((sec.inertia - 2.0 / 3.0 * 6.4e-14).abs() < 1e-28);
        let kbn = 4.2e8 / 1.4e-4;
        assert!((k.kn - kbn * 8e-5).abs() < 1e-6 * k.kn);
        assert!((k.ks - k.kn / 1.5).abs() < 1e-6 * k.ks);
        assert!((k.km - kbn * sec.inertia).abs() < 1e-6 * k.km);
    }
}

//! Permeability of consolidated samples against the Tokyo target at aperture factor 1
//! (docs/fluid.md): `cargo run --release --example perm_probe -- SIZE F0 [SEEDS]`
//! (F0 = 0: the default mean normal force; SEEDS: comma-separated, default 1,2,3,4).
use hbsfrac::fluid::permeability::measure;
use hbsfrac::params::Params;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let size: f64 = a[1].parse().expect("SIZE (m)");
    let f0: f64 = a[2].parse().expect("F0 (N/m, 0 = default)");
    let seeds: Vec<u64> = a
        .get(3)
        .map(|s| s.split(',').map(|x| x.parse().expect("seed")).collect())
        .unwrap_or_else(|| vec![1, 2, 3, 4]);
    for sh in [0.0, 0.25, 0.5] {
        for &seed in &seeds {
            let mut p = Params::default();
            p.sample.hydrate_saturation = sh;
            p.seed = seed;
            p.fluid.f0 = f0;
            p.fluid.aperture_factor = 1.0;
            let m = &measure(&p, size, &[1.0]).unwrap()[0];
            println!(
                "size {size} Sh {:.3} seed {seed}: a0 {:.3e} (formula {:.3e}); measured/target x {:.4} y {:.4} sqrt(xy) {:.4}",
                m.hydrate_saturation,
                m.initial_aperture_m,
                m.formula_aperture_m,
                m.measured_x_m2 / m.target_m2,
                m.measured_y_m2 / m.target_m2,
                m.ratio()
            );
        }
    }
}

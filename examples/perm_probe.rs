use hbsfrac::fluid::permeability::measure;
use hbsfrac::params::Params;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let size: f64 = a[1].parse().unwrap();
    let f0: f64 = a[2].parse().unwrap();
    for sh in [0.0, 0.25, 0.5] {
        for seed in [1u64, 3] {
            let mut p = Params::default();
            p.sample.hydrate_saturation = sh;
            p.seed = seed;
            p.fluid.f0 = f0;
            let m = &measure(&p, size, &[1.0]).unwrap()[0];
            println!("size {size} f0 {f0} Sh {:.3} seed {seed} a0 {:.3e} formula {:.3e} k {:.3e} target {:.3e} ratio {:.4}", m.hydrate_saturation, m.initial_aperture_m, m.formula_aperture_m, m.measured_m2, m.target_m2, m.ratio());
        }
    }
}

use hbsfrac::params::Params;
use hbsfrac::sample;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sh: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(0.3);
    let size: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(3e-3);
    let mut p = Params::default();
    p.sample.hydrate_saturation = sh;
    let t = std::time::Instant::now();
    let s = sample::prepare_bonded(&p, size, size).unwrap();
    println!("sh {} n {} n_m {} share {} it {} ns {} nh {} fj {} pb {} steps {} dt {:e} ufr {:e} t {:?} rebuilds {}",
        s.hydrate_saturation, s.porosity, s.mixture_porosity, s.hydrate_share, s.iterations, s.sediment_particles, s.hydrate_particles, s.flat_joints, s.parallel_bonds, s.prep_steps, s.world.dt, s.world.unbalanced_force_ratio(), t.elapsed(), s.world.rebuilds);
}

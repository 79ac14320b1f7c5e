use hbsfrac::params::Params;
use hbsfrac::sample;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sh: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let size: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1e-2);
    let mut p = Params::default();
    p.seed = 1;
    p.sample.hydrate_saturation = sh;
    p.material.flat_joint.tensile_strength = 1.302e6;
    p.material.flat_joint.cohesion = 1.302e6;
    let t = std::time::Instant::now();
    let s = sample::prepare_bonded(&p, size, size).unwrap();
    println!(
        "prep cracks {} t {:?}",
        s.prep_cracks.counts.total,
        t.elapsed()
    );
    for r in s.prep_cracks.records.iter().take(5) {
        println!("{:?}", r);
    }
    let mut w = s.world;
    let mut mon = hbsfrac::monitor::CrackMonitor::default();
    let b = hbsfrac::scenes::Brazilian::setup(&mut w, &p, &mut mon).unwrap();
    println!("after cut+relax {} ; time {:e}", mon.counts.total, w.time);
    for r in mon.records.iter().take(5) {
        println!("{:?}", r);
    }
    let _ = b;
}

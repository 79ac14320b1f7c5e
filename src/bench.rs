//! Benchmarks whose numbers go to docs/ (never timed tests).

use crate::error::Result;
use crate::params::Params;
use crate::sample::{self, cache};
use serde::Serialize;
use std::time::Instant;

#[derive(Serialize)]
pub struct Throughput {
    pub bench: &'static str,
    pub particles: usize,
    pub contacts: usize,
    pub threads: usize,
    pub steps: u64,
    pub wall_time_s: f64,
    pub particle_steps_per_s: f64,
    pub hydrate_saturation: f64,
    pub dt_s: f64,
}

/// Cycles per second of a dry bonded square sample (no walls moving, no failures expected:
/// the sample sits at its installation stress), timed after a short warm-up.
pub fn dem_throughput(p: &Params, size: f64, steps: u64, use_cache: bool) -> Result<Throughput> {
    p.validate()?;
    let mut b = rayon::ThreadPoolBuilder::new();
    if p.numerics.threads > 0 {
        b = b.num_threads(p.numerics.threads);
    }
    let pool = b.build().expect("thread pool");
    pool.install(|| {
        let key = cache::key(p, "bonded", size, size, "");
        let (s, _) = cache::cached(p, &key, use_cache, || sample::prepare_bonded(p, size, size))?;
        let mut w = s.world;
        w.set_density_scaling(false);
        for _ in 0..100 {
            w.step();
        }
        let t0 = Instant::now();
        for _ in 0..steps {
            w.step();
        }
        let dt = t0.elapsed().as_secs_f64();
        Ok(Throughput {
            bench: "dem",
            particles: w.p.len(),
            contacts: w.contacts.len(),
            threads: pool.current_num_threads(),
            steps,
            wall_time_s: dt,
            particle_steps_per_s: w.p.len() as f64 * steps as f64 / dt,
            hydrate_saturation: s.hydrate_saturation,
            dt_s: w.dt,
        })
    })
}

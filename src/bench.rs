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
    pub rebuilds: u64,
}

/// Cycles per second of a dry bonded square sample whose servo walls are driving it from the
/// installation stress toward the paper's in-situ stresses (sigma_x = 1 MPa, sigma_y = 2.5 MPa),
/// so particles move and the neighbour list is rebuilt as in a real stage; no density scaling.
pub fn dem_throughput(p: &Params, size: f64, steps: u64, use_cache: bool) -> Result<Throughput> {
    p.validate()?;
    let mut b = rayon::ThreadPoolBuilder::new();
    if p.numerics.threads > 0 {
        b = b.num_threads(p.numerics.threads);
    }
    let pool = b.build().expect("thread pool");
    pool.install(|| {
        let key = cache::key(p, "bonded", size, size, "");
        let (s, _) = cache::cached(p, &key, use_cache, &[], None, || {
            sample::prepare_bonded(p, size, size)
        })?;
        let mut w = s.world;
        w.set_density_scaling(false);
        w.walls[0].servo = Some(1e6);
        w.walls[1].servo = Some(1e6);
        w.walls[2].servo = Some(2.5e6);
        w.walls[3].servo = Some(2.5e6);
        for _ in 0..100 {
            w.step();
        }
        let r0 = w.rebuilds;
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
            rebuilds: w.rebuilds - r0,
        })
    })
}

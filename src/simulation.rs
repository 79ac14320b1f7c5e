//! The public API both faces (CLI and, later, the FMI unit) drive: `Simulation` built from
//! `Params`, advanced in cycles, summarised in a `Summary`.

use crate::engine::world::MAX_MEAN_OVERLAP;
use crate::engine::World;
use crate::error::{Error, Result};
use crate::fluid::FluidStats;
use crate::math::Vec2;
use crate::monitor::{CrackCounts, CrackMonitor};
use crate::params::{Params, SaturationStage, SceneKind};
use crate::sample::{self, cache, Sample};
use crate::scenes::{hf::EndReason, Biaxial, Brazilian, Hf, SceneState};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Options that change how a run is done but never its numbers.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Read and write the on-disk sample cache.
    pub use_cache: bool,
    /// Read-only directories searched for prepared samples (an FMU's resources).
    pub sample_dirs: Vec<std::path::PathBuf>,
    /// Also write the scene's prepared sample file into this directory (FMU packaging).
    pub export_sample: Option<std::path::PathBuf>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            use_cache: true,
            sample_dirs: Vec::new(),
            export_sample: None,
        }
    }
}

/// What was measured on the prepared sample.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SampleInfo {
    /// Sh = A_h/(A_box - A_s) on the bonded sample in equilibrium at the installation stress:
    /// the composition, set to meet the request there (`sample.saturation_stage =
    /// installation`), or below it by what the consolidation adds (`consolidated`, the
    /// default; docs/model.md).
    pub hydrate_saturation: f64,
    /// Sh on the sample as the scene starts, brought to its stresses: A_h/(A_box - A_hole -
    /// A_s) after the consolidation to (sigma_x, sigma_y) with the hole cut (hf), or to the
    /// confining stress (biaxial); the bonded sample's for the Brazilian test, which is not
    /// consolidated further. The soft contacts' overlaps shrink the box under the stresses
    /// while the disks are counted whole, so this reads above `hydrate_saturation`, most at
    /// low Sh (docs/model.md); it is the one that meets the request by default.
    pub consolidated_saturation: f64,
    pub porosity: f64,
    pub mixture_porosity: f64,
    pub hydrate_share: f64,
    pub composition_iterations: u32,
    pub sediment_particles: usize,
    pub hydrate_particles: usize,
    pub flat_joints: usize,
    pub parallel_bonds: usize,
    pub prep_steps: u64,
    pub from_cache: bool,
}

impl SampleInfo {
    /// The Sh at the stage where the request is met (`sample.saturation_stage`): the one the
    /// Tokyo permeability, the no-breakdown warning and the studies' fits take.
    pub fn met_saturation(&self, params: &Params) -> f64 {
        if params.sample.saturation_stage == SaturationStage::Consolidated {
            self.consolidated_saturation
        } else {
            self.hydrate_saturation
        }
    }
}

/// Provenance of a result.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Provenance {
    pub version: String,
    pub commit: String,
    /// A hash of the sources the build was made from (src/, manifest, lock file, build
    /// script, FMI contract): the same code whatever the commit.
    #[serde(default)]
    pub source: String,
    pub threads: usize,
}

/// The hash of the sources this build was made from (`build.rs`).
pub const SOURCE_HASH: &str = env!("HBSFRAC_SOURCE_HASH");

impl Provenance {
    /// This build's provenance, for a run on `threads` threads.
    pub fn of_this_build(threads: usize) -> Self {
        Provenance {
            version: env!("CARGO_PKG_VERSION").to_string(),
            commit: option_env!("HBSFRAC_GIT_COMMIT")
                .unwrap_or("unknown")
                .to_string(),
            source: SOURCE_HASH.to_string(),
            threads,
        }
    }

    /// Whether the run was made by this code: the same version and source hash (a build
    /// from another commit with the same sources counts as this one).
    pub fn is_this_build(&self) -> bool {
        self.version == env!("CARGO_PKG_VERSION") && self.source == SOURCE_HASH
    }
}

/// The result of a run (written as `summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    pub scene: String,
    pub seed: u64,
    pub params: Params,
    pub provenance: Provenance,
    pub sample: SampleInfo,
    pub particles: usize,
    /// Free fragments thrown far off the specimen and removed from the run.
    pub debris_removed: usize,
    pub steps: u64,
    pub simulated_time_s: f64,
    pub dt_s: f64,
    pub wall_time_s: f64,
    /// Of the wall time: sample preparation or loading and scene setup.
    pub setup_time_s: f64,
    pub finished: bool,
    /// Cracks of the loading stage.
    pub cracks: CrackCounts,
    /// Bonds broken while the sample was brought to its stresses.
    pub prep_cracks: CrackCounts,
    pub crack_energy_j_per_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tensile_strength_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_force_n_per_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_deviatoric_stress_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axial_strain_at_peak: Option<f64>,
    /// Biaxial: whether the deviatoric stress peaked before the end strain (false means the
    /// sample was still hardening and the "peak" is the largest value reached).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_reached: Option<bool>,
    /// Hydraulic fracturing results (scene `hf`).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub hf: Option<HfSummary>,
    pub state_hash: String,
    /// What the run's numbers should be read with: settings the run itself shows to be
    /// outside their measured range (empty for most runs).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Wall-clock seconds by stage of the cycle (docs/performance.md), over this process's
    /// part of the run.
    #[serde(default)]
    pub profile: crate::engine::StageTimes,
}

/// The results of an `hf` run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HfSummary {
    pub breakdown: bool,
    /// Maximum injection pressure before breakdown (null without breakdown).
    pub breakdown_pressure_pa: Option<f64>,
    /// Injection time of that maximum (s).
    pub breakdown_time_s: Option<f64>,
    /// Injection time at which the breakdown flag turned (s; after `breakdown_time_s`, by
    /// the drop and, with `hf.breakdown_hold`, its hold).
    pub breakdown_flag_time_s: Option<f64>,
    /// Largest injection pressure of the run (Pa).
    pub peak_pressure_pa: f64,
    pub final_pressure_pa: f64,
    pub injection_time_s: f64,
    pub end_reason: Option<EndReason>,
    /// Cycles of injection to the pressure maximum (to Pb's time, with breakdown).
    #[serde(default)]
    pub cycles_to_peak: u64,
    /// The largest distance of a microcrack from the hole centre (SPEC section 3).
    pub fracture_extent_m: f64,
    /// The same for the fracture grown from the hole only, whose extent the end rule
    /// follows: the cracks within `hf.hole_crack_distance` of the hole wall, and those within
    /// `hf.crack_link_distance` of one of them, in a chain.
    #[serde(default)]
    pub fracture_connected_extent_m: f64,
    /// Microcracks apart from that fracture.
    #[serde(default)]
    pub cracks_apart: u64,
    /// Principal axis of the crack positions, degrees from x (null without cracks).
    pub fracture_orientation_deg: Option<f64>,
    /// The same for the fracture grown from the hole (null without its cracks).
    #[serde(default)]
    pub fracture_connected_orientation_deg: Option<f64>,
    pub injected_volume_m3: f64,
    pub stored_volume_m3: f64,
    pub drained_volume_m3: f64,
    /// |injected - stored - drained| / injected.
    pub fluid_balance_error: f64,
    /// Microcracks per AE window from the start of injection.
    pub ae_window_s: f64,
    pub ae_counts: Vec<u64>,
    pub initial_aperture_m: f64,
    pub f0_n_per_m: f64,
    pub domains: usize,
    pub fluid: FluidStats,
}

/// The whole state of a simulation but its thread pool: what an FMU state holds. A
/// simulation rebuilt from a snapshot continues bit for bit as the original would.
#[derive(Clone, Serialize, Deserialize)]
pub struct Snapshot {
    pub params: Params,
    pub world: World,
    pub scene: SceneState,
    pub sample: SampleInfo,
    pub monitor: CrackMonitor,
    pub prep_monitor: CrackMonitor,
    pub wall_time: f64,
    pub setup_time: f64,
    pub steps_at_start: u64,
    pub region: (Vec2, Vec2),
    pub debris: usize,
}

/// Watches a run driven by [`Simulation::run_observed`] (checkpoints, pictures).
pub trait Observer {
    /// The scene time the next chunk of cycles stops at (infinity: none).
    fn next_stop(&self) -> f64;
    /// Called after every chunk, the last one included.
    fn after_chunk(&mut self, sim: &Simulation) -> Result<()>;
}

/// Whether a periodic event at `*next` (scene time) is due after this chunk of an unfinished
/// run; if so move `*next` past now by `every` and return it.
pub fn due(sim: &Simulation, next: &mut f64, every: f64) -> Option<f64> {
    let now = sim.scene_time() + 0.5 * sim.world.dt;
    if sim.scene.finished() || now < *next {
        return None;
    }
    while *next <= now {
        *next += every;
    }
    Some(*next)
}

/// Cycles between two health checks of the state.
pub const HEALTH_INTERVAL: u64 = 500;

/// Format tag of serialised snapshots (bumped whenever a serialised type changes).
pub const SNAPSHOT_FORMAT: u32 = 17;

/// The binary encoding of snapshots and FMU states: bincode, fixed-width little-endian
/// integers, every f64 bit for bit (infinities and NaN included), reading at most `limit`
/// bytes (so a damaged length prefix cannot ask for a huge allocation).
pub fn bincode_options(limit: u64) -> impl bincode::Options + Copy {
    use bincode::Options;
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .with_little_endian()
        .allow_trailing_bytes()
        .with_limit(limit)
}

impl Snapshot {
    /// Binary form (see [`bincode_options`]).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        use bincode::Options;
        bincode_options(u64::MAX)
            .serialize(self)
            .map_err(|e| Error::Data {
                path: "snapshot".into(),
                what: e.to_string(),
            })
    }
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        use bincode::Options;
        bincode_options(bytes.len() as u64)
            .deserialize(bytes)
            .map_err(|e| Error::Data {
                path: "snapshot".into(),
                what: format!("not a snapshot of this build: {e}"),
            })
    }
}

/// A simulation: its whole state (a [`Snapshot`], whose fields it derefs to: `sim.world`,
/// `sim.scene`, ...) and its own thread pool.
pub struct Simulation {
    state: Snapshot,
    pool: Pool,
    threads: usize,
}

impl std::ops::Deref for Simulation {
    type Target = Snapshot;
    fn deref(&self) -> &Snapshot {
        &self.state
    }
}

impl std::ops::DerefMut for Simulation {
    fn deref_mut(&mut self) -> &mut Snapshot {
        &mut self.state
    }
}

/// A simulation's own worker threads. Dropping it joins them, so when a simulation (an FMU
/// instance) is dropped no thread of it is left running.
pub struct Pool {
    pool: Option<rayon::ThreadPool>,
    handles: std::sync::Arc<std::sync::Mutex<Vec<std::thread::JoinHandle<()>>>>,
}

impl Pool {
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.as_ref().expect("pool alive").install(f)
    }
    pub fn current_num_threads(&self) -> usize {
        self.pool.as_ref().map_or(0, |p| p.current_num_threads())
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        // dropping the rayon pool tells its threads to exit; then wait for them
        drop(self.pool.take());
        let handles = std::mem::take(&mut *self.handles.lock().unwrap_or_else(|e| e.into_inner()));
        for h in handles {
            let _ = h.join();
        }
    }
}

fn build_pool(threads: usize) -> Result<Pool> {
    let handles: std::sync::Arc<std::sync::Mutex<Vec<std::thread::JoinHandle<()>>>> =
        Default::default();
    let hs = handles.clone();
    let mut b = rayon::ThreadPoolBuilder::new().spawn_handler(move |t| {
        let h = std::thread::Builder::new()
            .name(format!("hbsfrac-{}", t.index()))
            .spawn(|| t.run())?;
        hs.lock().unwrap_or_else(|e| e.into_inner()).push(h);
        Ok(())
    });
    if threads > 0 {
        b = b.num_threads(threads);
    }
    let pool = b
        .build()
        .map_err(|e| Error::param("numerics.threads", threads, e.to_string()))?;
    Ok(Pool {
        pool: Some(pool),
        handles,
    })
}

impl Simulation {
    /// Validate the parameters, prepare (or load) the sample and set up the scene.
    pub fn new(params: Params) -> Result<Self> {
        Self::with_options(params, &RunOptions::default())
    }

    pub fn with_options(params: Params, opts: &RunOptions) -> Result<Self> {
        params.validate()?;
        let pool = build_pool(params.numerics.threads)?;
        let threads = pool.current_num_threads();
        let t0 = Instant::now();
        let (mut world, scene, info, prep) = pool.install(|| -> Result<_> {
            let (w, h) = match params.scene {
                SceneKind::Brazilian => (params.brazilian.diameter, params.brazilian.diameter),
                SceneKind::Biaxial => (params.biaxial.width, params.biaxial.height),
                SceneKind::Hf => (params.hf.width, params.hf.height),
            };
            let consolidated = params.sample.saturation_stage == SaturationStage::Consolidated;
            // whether the scene starts from the bonded sample itself, not one consolidated
            // from it and stored apart
            let scene_is_bonded = match params.scene {
                SceneKind::Hf => false,
                SceneKind::Biaxial => !consolidated,
                SceneKind::Brazilian => true,
            };
            // the bonded sample of `p` (its Sh met at the installation stress); exported
            // where it is the scene's sample
            let bonded = |p: &Params| {
                let key = cache::key(p, "bonded", w, h, "");
                let export = if scene_is_bonded {
                    opts.export_sample.as_deref()
                } else {
                    None
                };
                cache::cached(p, &key, opts.use_cache, &opts.sample_dirs, export, || {
                    sample::prepare_bonded(p, w, h)
                })
            };
            // the scene's own prepared sample, stored under `stage` and `extra`
            let scene_sample = |stage: &str, extra: &str, make: &dyn Fn() -> Result<Sample>| {
                let key = cache::key(&params, stage, w, h, extra);
                cache::cached(
                    &params,
                    &key,
                    opts.use_cache,
                    &opts.sample_dirs,
                    opts.export_sample.as_deref(),
                    make,
                )
            };
            let (s, from_cache) = match params.scene {
                SceneKind::Hf => {
                    // the hole and the in-situ stresses are part of the prepared sample
                    let hp = &params.hf;
                    let extra = format!(
                        "hole {:e} sigma_x {:e} sigma_y {:e}",
                        hp.hole_radius, hp.sigma_x, hp.sigma_y
                    );
                    let hf_stage = |s: &mut Sample| {
                        sample::cut_hole_and_consolidate(s, &params)?;
                        Ok(sample::saturation_with_hole(&s.world, hp.hole_radius))
                    };
                    scene_sample("hf", &extra, &|| {
                        if consolidated {
                            consolidated_to_request(&params, bonded, hf_stage)
                        } else {
                            let (mut s, _) = bonded(&params)?;
                            hf_stage(&mut s)?;
                            Ok(s)
                        }
                    })?
                }
                SceneKind::Biaxial if consolidated => {
                    // the sample consolidated to the confining stress (the scene's setup
                    // then finds it in equilibrium there)
                    let c = params.biaxial.confining_stress;
                    scene_sample("biaxial", &format!("confining {c:e}"), &|| {
                        consolidated_to_request(&params, bonded, |s: &mut Sample| {
                            sample::consolidate_sample(s, &params, c, c)?;
                            Ok(sample::saturation(&s.world))
                        })
                    })?
                }
                // the Brazilian disk is cut from the sample at the installation stress, where
                // both stages meet the request; the biaxial scene with `installation`
                // consolidates the bonded sample in its setup
                _ => bonded(&params)?,
            };
            let info = info_of(&s, from_cache);
            let Sample {
                mut world,
                prep_cracks: mut prep,
                ..
            } = s;
            // Sh on the sample as the hf scene takes it over, consolidated with the hole cut
            // (its setup does not move the particles)
            let info = match params.scene {
                SceneKind::Hf => SampleInfo {
                    consolidated_saturation: sample::saturation_with_hole(
                        &world,
                        params.hf.hole_radius,
                    ),
                    ..info
                },
                _ => info,
            };
            // the scene's own step (each scene's setup recomputes dt)
            world.dt_safety = params.numerics.dt_safety;
            let scene = match params.scene {
                SceneKind::Brazilian => {
                    SceneState::Brazilian(Brazilian::setup(&mut world, &params, &mut prep)?)
                }
                SceneKind::Biaxial => {
                    SceneState::Biaxial(Biaxial::setup(&mut world, &params, &mut prep)?)
                }
                SceneKind::Hf => SceneState::Hf(Box::new(Hf::setup(
                    &mut world,
                    &params,
                    info.met_saturation(&params),
                    &mut prep,
                )?)),
            };
            check_overlap(&world, &params)?;
            // the biaxial scene's setup brings its sample to the confining stress
            let info = match params.scene {
                SceneKind::Biaxial => SampleInfo {
                    consolidated_saturation: sample::saturation(&world),
                    ..info
                },
                _ => info,
            };
            Ok((world, scene, info, prep))
        })?;
        world.failures.clear();
        let (x0, x1) = world.extent(false);
        let (y0, y1) = world.extent(true);
        let steps_at_start = world.steps;
        Ok(Simulation {
            state: Snapshot {
                params,
                world,
                scene,
                sample: info,
                monitor: CrackMonitor::default(),
                prep_monitor: prep,
                wall_time: t0.elapsed().as_secs_f64(),
                setup_time: t0.elapsed().as_secs_f64(),
                steps_at_start,
                region: (Vec2::new(x0, y0), Vec2::new(x1, y1)),
                debris: 0,
            },
            pool,
            threads,
        })
    }

    /// A copy of the whole state (see [`Snapshot`]).
    pub fn snapshot(&self) -> Snapshot {
        self.state.clone()
    }

    /// Put the simulation back into a snapshot's state. The snapshot must come from a
    /// simulation with the same parameters (the caller checks; the thread pool is kept).
    pub fn restore(&mut self, s: &Snapshot) {
        self.state = s.clone();
    }

    /// A simulation from a snapshot, with a new thread pool of `params.numerics.threads`.
    pub fn from_snapshot(mut s: Snapshot) -> Result<Self> {
        s.params.validate()?;
        let pool = build_pool(s.params.numerics.threads)?;
        let threads = pool.current_num_threads();
        s.world.laws = crate::model::Laws::new(&s.params.material);
        Ok(Simulation {
            state: s,
            pool,
            threads,
        })
    }

    /// Move the `hf` scene's longest injection time to `t_max` (s), for a run continued from
    /// a checkpoint: later, to run on, or at or before the present time, to end the run where
    /// it stands, without another cycle (end reason `t-max`), and write its outputs. Refused,
    /// with nothing changed, for another scene, for a run that has already ended, and for a
    /// value out of range.
    pub fn set_t_max(&mut self, t_max: f64) -> Result<()> {
        let mut p = self.state.params.clone();
        p.hf.t_max = t_max;
        match &mut self.state.scene {
            SceneState::Hf(h) if h.finished => Err(Error::param(
                "t_max",
                t_max,
                "cannot be changed: this run has already ended",
            )),
            SceneState::Hf(h) => {
                p.validate()?;
                h.cfg.t_max = t_max;
                self.state.params = p;
                Ok(())
            }
            _ => Err(Error::param("t_max", t_max, "applies to the hf scene only")),
        }
    }

    /// Run `f` on this simulation's own thread pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }

    /// Advance by up to `n` cycles. Returns true when the scene has finished.
    pub fn advance(&mut self, n: u64) -> Result<bool> {
        self.advance_until(n, f64::INFINITY)
    }

    /// Advance by up to `n` cycles; the hf scene also stops at the cycle boundary nearest to
    /// injection time `until`. Returns true when the scene has finished. The health check
    /// (non-finite state, a particle moving too far per step, escaping particles, the fluid
    /// volume balance, debris removal) runs every [`HEALTH_INTERVAL`] cycles of the world's
    /// step count and when the scene finishes, so how a run is cut into calls never changes
    /// its numbers.
    pub fn advance_until(&mut self, n: u64, until: f64) -> Result<bool> {
        let t0 = Instant::now();
        let mut left = n;
        let mut done = self.scene.finished();
        while left > 0 && !done {
            let k = left.min(HEALTH_INTERVAL - self.world.steps % HEALTH_INTERVAL);
            let before = self.world.steps;
            let Simulation { pool, state, .. } = self;
            let Snapshot {
                world,
                scene,
                monitor,
                ..
            } = state;
            done = pool.install(|| scene.advance(world, monitor, k, until))?;
            let ran = self.world.steps - before;
            left -= k;
            // also when the scene has just finished: a run that broke down numerically must not
            // end as a result
            if ran > 0 && (self.world.steps.is_multiple_of(HEALTH_INTERVAL) || done) {
                let st = &mut self.state;
                st.debris += st
                    .world
                    .check_health(st.region.0, st.region.1)
                    .and_then(|n| match &st.scene {
                        SceneState::Hf(h) => h.fluid.check_balance().map(|_| n),
                        _ => Ok(n),
                    })
                    .map_err(|what| Error::Unstable {
                        time: st.world.time,
                        step: st.world.steps,
                        what,
                    })?;
            }
            if ran < k {
                break;
            }
        }
        self.wall_time += t0.elapsed().as_secs_f64();
        Ok(done)
    }

    /// Run to the scene's end rule, calling `progress` with the fraction done.
    pub fn run(&mut self, progress: impl FnMut(f64)) -> Result<Summary> {
        struct Nothing;
        impl Observer for Nothing {
            fn next_stop(&self) -> f64 {
                f64::INFINITY
            }
            fn after_chunk(&mut self, _: &Simulation) -> Result<()> {
                Ok(())
            }
        }
        self.run_observed(&mut Nothing, progress)
    }

    /// Scene time: injection time in the hf scene, simulated time otherwise (s).
    pub fn scene_time(&self) -> f64 {
        match &self.scene {
            SceneState::Hf(h) => h.time(&self.world),
            _ => self.world.time,
        }
    }

    /// Run to the scene's end rule in chunks that stop at `obs.next_stop()` (scene time),
    /// calling `obs.after_chunk` after each.
    pub fn run_observed(
        &mut self,
        obs: &mut dyn Observer,
        mut progress: impl FnMut(f64),
    ) -> Result<Summary> {
        loop {
            let done = self.advance_until(500, obs.next_stop())?;
            progress(self.scene.progress(&self.world));
            obs.after_chunk(self)?;
            if done {
                break;
            }
        }
        progress(1.0);
        Ok(self.summary())
    }

    pub fn state_hash(&self) -> u64 {
        self.world.state_hash()
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// hf: cycles of injection to the pressure maximum (0 in the other scenes).
    pub fn cycles_to_peak(&self) -> u64 {
        match &self.scene {
            SceneState::Hf(h) => h.peak_steps - self.steps_at_start,
            _ => 0,
        }
    }

    /// hf: the warning for a breakdown too few cycles into the injection for the step factor
    /// of density scaling ([`Hf::step_factor_warning`]).
    pub fn step_factor_warning(&self) -> Option<String> {
        match &self.scene {
            SceneState::Hf(h) => h.step_factor_warning(&self.world, self.cycles_to_peak()),
            _ => None,
        }
    }

    pub fn summary(&self) -> Summary {
        let mut s = Summary {
            scene: self.params.scene.name().to_string(),
            seed: self.params.seed,
            params: self.params.clone(),
            provenance: Provenance::of_this_build(self.threads),
            sample: self.sample.clone(),
            particles: self.world.p.len(),
            debris_removed: self.debris,
            steps: self.world.steps - self.steps_at_start,
            simulated_time_s: self.world.time,
            dt_s: self.world.dt,
            wall_time_s: self.wall_time,
            setup_time_s: self.setup_time,
            finished: self.scene.finished(),
            cracks: self.monitor.counts.clone(),
            prep_cracks: self.prep_monitor.counts.clone(),
            crack_energy_j_per_m: self.monitor.energy,
            tensile_strength_pa: None,
            peak_force_n_per_m: None,
            peak_deviatoric_stress_pa: None,
            axial_strain_at_peak: None,
            peak_reached: None,
            hf: None,
            state_hash: format!("{:016x}", self.state_hash()),
            warnings: Vec::new(),
            profile: self.world.times,
        };
        match &self.scene {
            SceneState::Brazilian(b) => {
                s.tensile_strength_pa = Some(b.tensile_strength());
                s.peak_force_n_per_m = Some(b.peak_force);
            }
            SceneState::Biaxial(b) => {
                s.peak_deviatoric_stress_pa = Some(b.peak_q);
                s.axial_strain_at_peak = Some(b.peak_strain);
                s.peak_reached = Some(b.peak_reached());
            }
            SceneState::Hf(h) => {
                let f = &h.fluid;
                s.hf = Some(HfSummary {
                    breakdown: h.breakdown,
                    breakdown_pressure_pa: h.breakdown_pressure,
                    breakdown_time_s: h.breakdown_time,
                    breakdown_flag_time_s: h.breakdown.then_some(h.detected_at - h.t0),
                    peak_pressure_pa: h.peak_pressure,
                    final_pressure_pa: f.hole_pressure(),
                    injection_time_s: h.time(&self.world),
                    end_reason: h.end_reason,
                    cycles_to_peak: self.cycles_to_peak(),
                    fracture_extent_m: h.extent,
                    fracture_connected_extent_m: h.trace.extent,
                    cracks_apart: h.trace.counts().1 as u64,
                    fracture_orientation_deg: Hf::orientation_deg(&self.monitor.records, h.centre),
                    fracture_connected_orientation_deg: h.trace.orientation_deg(),
                    injected_volume_m3: f.injected,
                    stored_volume_m3: f.stored(),
                    drained_volume_m3: f.drained,
                    fluid_balance_error: f.balance_error(),
                    ae_window_s: h.cfg.ae_window,
                    ae_counts: h.ae.clone(),
                    initial_aperture_m: f.a0,
                    f0_n_per_m: f.f0,
                    domains: f.dom.len(),
                    fluid: f.stats.clone(),
                });
                s.warnings.extend(self.step_factor_warning());
                s.warnings.extend(
                    h.no_breakdown_warning(&self.world, self.sample.met_saturation(&self.params)),
                );
            }
        }
        s
    }
}

/// The sample whose Sh, counted on it once `consolidate` has brought it to the scene's
/// stresses (and returned that Sh), meets the request within 2.5 x
/// `sample.saturation_tolerance` (`sample.saturation_stage = consolidated`, the default):
/// the bonded sample is made for a composition chosen by [`next_composition`] from the
/// tries so far, and the consolidation repeated, up to [`CONSOLIDATED_TRIES`] times. The
/// sample's `iterations` and `prep_steps` count the packings and cycles of every try.
fn consolidated_to_request(
    params: &Params,
    bonded: impl Fn(&Params) -> Result<(Sample, bool)>,
    consolidate: impl Fn(&mut Sample) -> Result<f64>,
) -> Result<Sample> {
    let target = params.sample.hydrate_saturation;
    let tol = 2.5 * params.sample.saturation_tolerance;
    let mut aim = target;
    let mut tried = Vec::new();
    let (mut packings, mut cycles) = (0u32, 0u64);
    for _ in 0..CONSOLIDATED_TRIES {
        let mut p = params.clone();
        p.sample.hydrate_saturation = aim;
        let (mut s, _) = bonded(&p)?;
        let sh = consolidate(&mut s)?;
        tried.push((aim, sh));
        // the packings and cycles of every try
        packings += s.iterations;
        cycles += s.prep_steps;
        if target == 0.0 || (sh - target).abs() <= tol {
            return Ok(Sample {
                iterations: packings,
                prep_steps: cycles,
                ..s
            });
        }
        aim = next_composition(target, &tried);
    }
    Err(Error::Saturation {
        requested: target,
        reason: format!(
            "sample.saturation_stage = consolidated: the consolidated sample did not meet it within \
             {tol} (composition Sh -> consolidated Sh: {tried:?})"
        ),
    })
}

/// How many compositions [`consolidated_to_request`] tries.
const CONSOLIDATED_TRIES: usize = 8;

/// The composition Sh to try next for the consolidated Sh `target`, from the tries so far
/// as (composition, consolidated Sh) pairs. Each composition packs a new sample, so the
/// consolidated Sh is a noisy, roughly proportional function of the composition: until a
/// try has fallen on each side of the target, the last try is scaled by target/consolidated
/// (the consolidation adds about the same share at a nearby composition); then the next try
/// interpolates between the closest tries on either side, kept a quarter of the bracket
/// away from its ends so that noise cannot pin it to one of them.
fn next_composition(target: f64, tried: &[(f64, f64)]) -> f64 {
    let below = tried
        .iter()
        .filter(|t| t.1 < target)
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let above = tried
        .iter()
        .filter(|t| t.1 > target)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let aim = match (below, above) {
        // s_hi > target > s_lo, and a preparation is a function of its composition, so
        // the two tries have different compositions
        (Some(&(a_lo, s_lo)), Some(&(a_hi, s_hi))) => {
            let x = a_lo + (target - s_lo) * (a_hi - a_lo) / (s_hi - s_lo);
            let (lo, hi) = (a_lo.min(a_hi), a_lo.max(a_hi));
            let w = 0.25 * (hi - lo);
            x.clamp(lo + w, hi - w)
        }
        _ => {
            let &(a, sh) = tried.last().expect("at least one try");
            if sh > 0.0 {
                a * target / sh
            } else {
                a + target
            }
        }
    };
    aim.clamp(0.0, crate::params::SH_MAX)
}

fn info_of(s: &Sample, from_cache: bool) -> SampleInfo {
    SampleInfo {
        hydrate_saturation: s.hydrate_saturation,
        // the bonded sample's until the scene has brought it to its stresses
        consolidated_saturation: s.hydrate_saturation,
        porosity: s.porosity,
        mixture_porosity: s.mixture_porosity,
        hydrate_share: s.hydrate_share,
        composition_iterations: s.iterations,
        sediment_particles: s.sediment_particles,
        hydrate_particles: s.hydrate_particles,
        flat_joints: s.flat_joints,
        parallel_bonds: s.parallel_bonds,
        prep_steps: s.prep_steps,
        from_cache,
    }
}

/// Refuse stresses beyond the model's validity: the consolidated sample's mean contact
/// overlap at most [`MAX_MEAN_OVERLAP`] of a radius (hf and biaxial, the scenes held at a
/// servo stress).
fn check_overlap(world: &World, params: &Params) -> Result<()> {
    let (field, value) = match params.scene {
        SceneKind::Hf => (
            "hf.sigma_x, hf.sigma_y",
            format!("{:e}, {:e} Pa", params.hf.sigma_x, params.hf.sigma_y),
        ),
        SceneKind::Biaxial => (
            "biaxial.confining_stress",
            format!("{:e} Pa", params.biaxial.confining_stress),
        ),
        SceneKind::Brazilian => return Ok(()),
    };
    let (mean, _) = world.mean_overlap();
    if mean > MAX_MEAN_OVERLAP {
        return Err(Error::param(
            field,
            value,
            format!(
                "beyond the model's validity: the consolidated sample's mean contact overlap is {:.1} % of a radius, at most {:.0} % (about 6 MPa isotropic for the default sediment; docs/performance.md)",
                100.0 * mean,
                100.0 * MAX_MEAN_OVERLAP
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::next_composition;

    /// Before a bracket the last try is scaled by target/consolidated; with one the next try
    /// lies inside it, away from its ends.
    #[test]
    fn the_next_composition_scales_then_stays_in_the_bracket() {
        let a = next_composition(0.3, &[(0.3, 0.362)]);
        assert!((a - 0.3 * 0.3 / 0.362).abs() < 1e-15, "{a}");
        // the 3 mm sample of 2026-12-24 that the additive update failed on
        let tried = [(0.3, 0.362), (0.2379, 0.2874), (0.2506, 0.3133)];
        let a = next_composition(0.3, &tried);
        assert!(a > 0.2379 + 0.25 * 0.0127 - 1e-12 && a < 0.2506 - 0.25 * 0.0127 + 1e-12);
        // zero consolidated Sh: step up by the target
        assert_eq!(next_composition(0.2, &[(0.0, 0.0)]), 0.2);
    }

    /// On a noisy, proportional consolidation (the consolidated Sh 1.05-1.25 times the
    /// composition, with a jitter of +-0.008 that does not follow the composition smoothly),
    /// the tries reach every target from 0.05 to 0.65 within 0.01 in at most eight.
    #[test]
    fn the_composition_search_meets_a_noisy_consolidation() {
        for gain in [1.05, 1.25] {
            let f = |a: f64| gain * a + 0.008 * (2500.0 * a).sin();
            for k in 1..=13 {
                let target = 0.05 * k as f64;
                let mut tried = vec![];
                let mut aim = target;
                let met = (0..8).any(|_| {
                    let sh = f(aim);
                    tried.push((aim, sh));
                    aim = next_composition(target, &tried);
                    (sh - target).abs() <= 0.01
                });
                assert!(met, "gain {gain}, target {target}: {tried:?}");
            }
        }
    }
}

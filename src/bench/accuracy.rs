//! `hbsfrac bench accuracy` (SPEC section 6, issue 5): run time against error for the `hf`
//! scene. A reference setting at the accurate end of every numerical knob, then one point per
//! setting that trades accuracy for time, each an ensemble over seeds (a fractured sample is
//! chaotic: single runs cannot be compared), each reporting its cost and the error of its
//! ensemble means against the reference ensemble beside the seed-to-seed spread.
//!
//! Every point runs on the same prepared samples (preparation has its own time-step safety,
//! `numerics.prep_dt_safety`), so the differences are the knob's, not the packing's.

use crate::error::{Error, Result};
use crate::params::{FluidMethod, Knobs, Params, Preset, SceneKind};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One setting of the knobs.
pub struct Point {
    pub name: &'static str,
    pub what: &'static str,
    pub knobs: Knobs,
}

impl Point {
    /// The parameters of this point at saturation `sh` and `seed`.
    pub fn params(&self, base: &Params, sh: f64, seed: u64) -> Params {
        let mut p = base.clone();
        p.sample.hydrate_saturation = sh;
        p.seed = seed;
        p.preset = Preset::Reference;
        self.knobs.set(&mut p);
        // provenance: the preset these knobs are, if any (the reference's name otherwise)
        if let Some(q) = p.matching_preset() {
            p.preset = q;
        }
        p
    }
}

/// The scene the benchmark runs: the `hf` scene on the 4 mm tight-sediment sample that breaks
/// down within milliseconds (k0 = 1e-15, Q = 1e-4 m^3/s; the paper's defaults leak off
/// without breaking down, docs/fluid.md), at the paper's stresses, one thread per run.
pub fn base() -> Params {
    let mut p = Params {
        scene: SceneKind::Hf,
        ..Default::default()
    };
    p.hf.width = 4e-3;
    p.hf.height = 4e-3;
    p.fluid.k0 = 1e-15;
    p.hf.injection_rate = 1e-4;
    p.numerics.threads = 1;
    p
}

/// The reference: every knob at its accurate end (the `reference` preset). The time-step
/// safety of the scene stage is 0.5 (a quarter without density scaling was not affordable on
/// the Sh = 0.55 ensemble; the `ds_dt0.25` point measures what halving it does), no density
/// scaling, the true fluid bulk modulus, the implicit pressure solve every cycle to a relative
/// residual of 1e-10, the network rebuilt whenever its contact set changes, with the default
/// hysteresis. The points, the reference first, each change some knobs from it.
pub fn points() -> Vec<Point> {
    let r = Knobs::preset(Preset::Reference);
    let ds = Knobs {
        density_scaling: true,
        ..r
    };
    vec![
        Point {
            name: "reference",
            what: "dt safety 0.5, no density scaling, true Kf, implicit every cycle (tol 1e-10)",
            knobs: r,
        },
        Point {
            name: "dt0.8",
            what: "dt safety 0.8",
            knobs: Knobs {
                dt_safety: 0.8,
                ..r
            },
        },
        Point {
            name: "ds",
            what: "density scaling",
            knobs: ds,
        },
        Point {
            name: "ds_dt0.25",
            what: "density scaling, dt safety 0.25",
            knobs: Knobs {
                dt_safety: 0.25,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.1",
            what: "density scaling, Kf x 0.1",
            knobs: Knobs {
                kf_scale: 0.1,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01",
            what: "density scaling, Kf x 0.01",
            knobs: Knobs {
                kf_scale: 0.01,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.001",
            what: "density scaling, Kf x 0.001",
            knobs: Knobs {
                kf_scale: 0.001,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_dt0.8",
            what: "density scaling, Kf x 0.01, dt safety 0.8",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.01,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_dt0.8_k2",
            what: "density scaling, Kf x 0.01, dt safety 0.8, solve every 2 cycles",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.01,
                solve_interval: 2,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.03_dt0.8",
            what: "density scaling, Kf x 0.03, dt safety 0.8",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.03,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.1_dt0.8",
            what: "density scaling, Kf x 0.1, dt safety 0.8",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.1,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.1_dt0.8_tol1e-6",
            what: "density scaling, Kf x 0.1, dt safety 0.8, solver tolerance 1e-6",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.1,
                solver_tolerance: 1e-6,
                ..ds
            },
        },
        Point {
            name: "ds_q0.9_kf0.1_dt0.8",
            what: "balanced with density scaling to the 0.9 quantile of the grains' critical steps",
            knobs: Knobs {
                dt_safety: 0.8,
                ds_quantile: 0.9,
                kf_scale: 0.1,
                ..ds
            },
        },
        Point {
            name: "ds_q1_kf0.1_dt0.8",
            what:
                "density scaling to the slowest grain's step, Kf x 0.1, dt safety 0.8 (tol 1e-10)",
            knobs: Knobs {
                dt_safety: 0.8,
                ds_quantile: 1.0,
                kf_scale: 0.1,
                ..ds
            },
        },
        Point {
            name: "ds_q1_kf0.1_dt0.8_tol1e-8",
            what: "density scaling to the slowest grain's step, Kf x 0.1, dt safety 0.8, tol 1e-8",
            knobs: Knobs {
                dt_safety: 0.8,
                ds_quantile: 1.0,
                kf_scale: 0.1,
                solver_tolerance: 1e-8,
                ..ds
            },
        },
        Point {
            name: "ds_q1_kf0.1_dt0.8_tol1e-6",
            what: "density scaling to the slowest grain's step, Kf x 0.1, dt safety 0.8, tol 1e-6",
            knobs: Knobs {
                dt_safety: 0.8,
                ds_quantile: 1.0,
                kf_scale: 0.1,
                solver_tolerance: 1e-6,
                ..ds
            },
        },
        Point {
            name: "ds_q1_kf0.1_dt0.8_tol1e-6_f3",
            what: "balanced with the step factor 3 (a knob for slow injections; this one is fast)",
            knobs: Knobs {
                ds_step_factor: 3.0,
                ..Knobs::preset(Preset::Balanced)
            },
        },
        Point {
            name: "ds_q1_kf0.1_dt0.8_tol1e-6_f10",
            what: "balanced with the step factor 10 (a knob for slow injections; this one is fast)",
            knobs: Knobs {
                ds_step_factor: 10.0,
                ..Knobs::preset(Preset::Balanced)
            },
        },
        Point {
            name: "ds_q1_kf0.1_dt0.95",
            what: "density scaling to the slowest grain's step, Kf x 0.1, dt safety 0.95",
            knobs: Knobs {
                dt_safety: 0.95,
                ds_quantile: 1.0,
                kf_scale: 0.1,
                ..ds
            },
        },
        Point {
            name: "ds_q1_kf0.03_dt0.8",
            what: "density scaling to the slowest grain's step, Kf x 0.03, dt safety 0.8",
            knobs: Knobs {
                dt_safety: 0.8,
                ds_quantile: 1.0,
                kf_scale: 0.03,
                ..ds
            },
        },
        Point {
            name: "ds_q1_kf0.03_dt0.95_tol1e-6",
            what: "fast with density scaling to the slowest grain's critical step",
            knobs: Knobs {
                dt_safety: 0.95,
                ds_quantile: 1.0,
                kf_scale: 0.03,
                solver_tolerance: 1e-6,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.003_dt0.8",
            what: "density scaling, Kf x 0.003, dt safety 0.8",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.003,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_dt0.95",
            what: "density scaling, Kf x 0.01, dt safety 0.95",
            knobs: Knobs {
                dt_safety: 0.95,
                kf_scale: 0.01,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.03_dt0.95_tol1e-6",
            what: "density scaling, Kf x 0.03, dt safety 0.95, solver tolerance 1e-6",
            knobs: Knobs {
                dt_safety: 0.95,
                kf_scale: 0.03,
                solver_tolerance: 1e-6,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_dt0.95_tol1e-6",
            what: "density scaling, Kf x 0.01, dt safety 0.95, solver tolerance 1e-6",
            knobs: Knobs {
                dt_safety: 0.95,
                kf_scale: 0.01,
                solver_tolerance: 1e-6,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_k2",
            what: "density scaling, Kf x 0.01, pressure solve every 2 cycles",
            knobs: Knobs {
                kf_scale: 0.01,
                solve_interval: 2,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_k4",
            what: "density scaling, Kf x 0.01, pressure solve every 4 cycles",
            knobs: Knobs {
                kf_scale: 0.01,
                solve_interval: 4,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_tol1e-6",
            what: "density scaling, Kf x 0.01, solver tolerance 1e-6",
            knobs: Knobs {
                kf_scale: 0.01,
                solver_tolerance: 1e-6,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_explicit",
            what: "density scaling, Kf x 0.01, explicit sub-cycled fluid update",
            knobs: Knobs {
                kf_scale: 0.01,
                method: FluidMethod::Explicit,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.01_gap3",
            what: "density scaling, Kf x 0.01, network hysteresis 3 a0 (fewer rebuilds)",
            knobs: Knobs {
                kf_scale: 0.01,
                separation_gap: 3.0,
                ..ds
            },
        },
        Point {
            name: "ds_kf0.001_dt0.8_k2",
            what: "density scaling, Kf x 0.001, dt safety 0.8, solve every 2 cycles",
            knobs: Knobs {
                dt_safety: 0.8,
                kf_scale: 0.001,
                solve_interval: 2,
                ..ds
            },
        },
    ]
}

/// What one run gives the benchmark.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunResult {
    pub point: String,
    pub hydrate_saturation: f64,
    pub seed: u64,
    pub params: Params,
    pub breakdown: bool,
    pub breakdown_pressure_pa: Option<f64>,
    pub breakdown_time_s: Option<f64>,
    pub peak_pressure_pa: f64,
    pub cracks: u64,
    /// Why the run ended (the end rule that fired).
    #[serde(default)]
    pub end_reason: Option<String>,
    pub steps: u64,
    pub dt_s: f64,
    /// The run's own thread's CPU time (s): one thread per run, so this is its cost
    /// whatever else shares the machine.
    pub cpu_time_s: f64,
    pub wall_time_s: f64,
    /// (injection time s, injection pressure Pa) at the scene's record interval.
    pub pressure: Vec<(f64, f64)>,
}

/// CPU time of the calling thread (s).
fn thread_cpu_time() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid out pointer; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Run one point to its end rule. The CPU time is that of the simulation's own worker thread
/// (the run's parameters ask for one), where the whole run executes.
pub fn run(point: &str, p: Params) -> Result<RunResult> {
    let t0 = std::time::Instant::now();
    let mut sim = crate::Simulation::new(p.clone())?;
    // the run executes on the simulation's single worker thread: its CPU clock before and after
    let c0 = sim.install(thread_cpu_time);
    let r = sim.run(|_| {});
    let cpu = sim.install(thread_cpu_time) - c0;
    let s = r?;
    let h = s.hf.as_ref().ok_or_else(|| Error::Data {
        path: point.into(),
        what: "not an hf run".into(),
    })?;
    let pressure = match &sim.scene {
        crate::scenes::SceneState::Hf(hf) => hf
            .series
            .iter()
            .map(|q| (q.time_s, q.injection_pressure_pa))
            .collect(),
        _ => Vec::new(),
    };
    Ok(RunResult {
        point: point.into(),
        hydrate_saturation: p.sample.hydrate_saturation,
        seed: p.seed,
        params: p,
        breakdown: h.breakdown,
        breakdown_pressure_pa: h.breakdown_pressure_pa,
        breakdown_time_s: h.breakdown_time_s,
        peak_pressure_pa: h.peak_pressure_pa,
        cracks: s.cracks.total,
        end_reason: h.end_reason.map(|e| e.name().to_string()),
        steps: s.steps,
        dt_s: s.dt_s,
        cpu_time_s: cpu,
        wall_time_s: t0.elapsed().as_secs_f64(),
        pressure,
    })
}

/// Mean and sample standard deviation (0 for fewer than two values).
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd)
}

/// A run's pressure at `t`, linearly interpolated (held at the ends).
fn pressure_at(series: &[(f64, f64)], t: f64) -> f64 {
    crate::scenes::hf::interpolate(series, t)
}

/// Grid points of the curve comparison.
const CURVE_POINTS: usize = 200;

/// The ensemble-mean pressure curve on `grid`; with `normalise`, each run's time is divided
/// by its own breakdown time first (runs that did not break down are left out then).
fn mean_curve(runs: &[RunResult], grid: &[f64], normalise: bool) -> Vec<f64> {
    let used: Vec<&RunResult> = runs
        .iter()
        .filter(|r| !normalise || r.breakdown_time_s.is_some())
        .collect();
    grid.iter()
        .map(|&g| {
            let v: Vec<f64> = used
                .iter()
                .map(|r| {
                    let t = if normalise {
                        g * r.breakdown_time_s.unwrap()
                    } else {
                        g
                    };
                    pressure_at(&r.pressure, t)
                })
                .collect();
            mean_sd(&v).0
        })
        .collect()
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

/// One point's ensemble against the reference ensemble at one saturation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PointStats {
    pub point: String,
    pub what: String,
    pub hydrate_saturation: f64,
    pub runs: usize,
    pub broke_down: usize,
    pub breakdown_pressure_mean_pa: f64,
    pub breakdown_pressure_sd_pa: f64,
    /// (mean - reference mean) / reference mean.
    pub breakdown_pressure_error: f64,
    pub cracks_mean: f64,
    pub cracks_sd: f64,
    pub cracks_error: f64,
    pub breakdown_time_mean_s: f64,
    /// Normalised L2 distance of the ensemble-mean injection-pressure curve from the
    /// reference's, over [0, the reference's mean breakdown time].
    pub curve_error: f64,
    /// The same with each run's time divided by its own breakdown time, over [0, 1]: the
    /// curve's shape, whatever the time axis does.
    pub curve_shape_error: f64,
    pub cpu_time_mean_s: f64,
    pub steps_mean: f64,
    /// Reference CPU time over this point's (ensemble means).
    pub speedup: f64,
    /// The preset whose knobs this point's are, if any.
    #[serde(default)]
    pub preset: Option<String>,
}

/// The seed-to-seed spread of the reference ensemble, which the errors are read against.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Spread {
    pub hydrate_saturation: f64,
    /// sd / mean of the breakdown pressure.
    pub breakdown_pressure: f64,
    /// Standard error of a difference of two ensemble means of this size, relative: the
    /// error below which two settings cannot be told apart.
    pub breakdown_pressure_difference: f64,
    pub cracks: f64,
    /// Mean over the runs of each curve's normalised L2 distance from the ensemble mean.
    pub curve: f64,
    pub curve_shape: f64,
}

/// Compare `runs` (one point, one saturation) with `reference` (same saturation).
pub fn compare(point: &Point, reference: &[RunResult], runs: &[RunResult]) -> PointStats {
    let pb = |rs: &[RunResult]| {
        mean_sd(
            &rs.iter()
                .filter_map(|r| r.breakdown_pressure_pa)
                .collect::<Vec<_>>(),
        )
    };
    let cr = |rs: &[RunResult]| mean_sd(&rs.iter().map(|r| r.cracks as f64).collect::<Vec<_>>());
    let tb = |rs: &[RunResult]| {
        mean_sd(
            &rs.iter()
                .filter_map(|r| r.breakdown_time_s)
                .collect::<Vec<_>>(),
        )
        .0
    };
    let (pb_ref, _) = pb(reference);
    let (cr_ref, _) = cr(reference);
    let t_ref = tb(reference);
    let grid: Vec<f64> = (0..CURVE_POINTS)
        .map(|k| t_ref * k as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    let unit: Vec<f64> = (0..CURVE_POINTS)
        .map(|k| k as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    let (pbm, pbs) = pb(runs);
    let (crm, crs) = cr(runs);
    let cpu = mean_sd(&runs.iter().map(|r| r.cpu_time_s).collect::<Vec<_>>()).0;
    let cpu_ref = mean_sd(&reference.iter().map(|r| r.cpu_time_s).collect::<Vec<_>>()).0;
    PointStats {
        point: point.name.into(),
        what: point.what.into(),
        hydrate_saturation: runs.first().map_or(f64::NAN, |r| r.hydrate_saturation),
        runs: runs.len(),
        broke_down: runs.iter().filter(|r| r.breakdown).count(),
        breakdown_pressure_mean_pa: pbm,
        breakdown_pressure_sd_pa: pbs,
        breakdown_pressure_error: (pbm - pb_ref) / pb_ref,
        cracks_mean: crm,
        cracks_sd: crs,
        cracks_error: (crm - cr_ref) / cr_ref,
        breakdown_time_mean_s: tb(runs),
        curve_error: rel_l2(
            &mean_curve(runs, &grid, false),
            &mean_curve(reference, &grid, false),
        ),
        curve_shape_error: rel_l2(
            &mean_curve(runs, &unit, true),
            &mean_curve(reference, &unit, true),
        ),
        cpu_time_mean_s: cpu,
        steps_mean: mean_sd(&runs.iter().map(|r| r.steps as f64).collect::<Vec<_>>()).0,
        speedup: cpu_ref / cpu,
        preset: runs
            .first()
            .and_then(|r| r.params.matching_preset())
            .map(|q| q.name().to_string()),
    }
}

/// The reference ensemble's own spread.
pub fn spread(reference: &[RunResult]) -> Spread {
    let pbs: Vec<f64> = reference
        .iter()
        .filter_map(|r| r.breakdown_pressure_pa)
        .collect();
    let (m, sd) = mean_sd(&pbs);
    let (cm, csd) = mean_sd(
        &reference
            .iter()
            .map(|r| r.cracks as f64)
            .collect::<Vec<_>>(),
    );
    let t_ref = mean_sd(
        &reference
            .iter()
            .filter_map(|r| r.breakdown_time_s)
            .collect::<Vec<_>>(),
    )
    .0;
    let grid: Vec<f64> = (0..CURVE_POINTS)
        .map(|k| t_ref * k as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    let unit: Vec<f64> = (0..CURVE_POINTS)
        .map(|k| k as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    let curve_spread = |g: &[f64], norm: bool| {
        let mean = mean_curve(reference, g, norm);
        let d: Vec<f64> = reference
            .iter()
            .filter(|r| !norm || r.breakdown_time_s.is_some())
            .map(|r| {
                let one = mean_curve(std::slice::from_ref(r), g, norm);
                rel_l2(&one, &mean)
            })
            .collect();
        mean_sd(&d).0
    };
    Spread {
        hydrate_saturation: reference.first().map_or(f64::NAN, |r| r.hydrate_saturation),
        breakdown_pressure: sd / m,
        breakdown_pressure_difference: sd / m * (2.0 / pbs.len().max(1) as f64).sqrt(),
        cracks: csd / cm,
        curve: curve_spread(&grid, false),
        curve_shape: curve_spread(&unit, true),
    }
}

/// Indices of the points on the Pareto front of (cost, error): no other point is both cheaper
/// and more accurate.
pub fn pareto_front(cost_error: &[(f64, f64)]) -> Vec<usize> {
    let mut front = Vec::new();
    for (i, &(c, e)) in cost_error.iter().enumerate() {
        let dominated = cost_error
            .iter()
            .enumerate()
            .any(|(j, &(c2, e2))| j != i && c2 <= c && e2 <= e && (c2 < c || e2 < e));
        if !dominated && c.is_finite() && e.is_finite() {
            front.push(i);
        }
    }
    front
}

/// The whole benchmark's result file.
#[derive(Serialize, Deserialize)]
pub struct Report {
    pub command: String,
    pub seeds: u64,
    pub base: String,
    pub reference: String,
    pub spread: Vec<Spread>,
    pub points: Vec<PointStats>,
}

/// The stored result of one run, if it exists and was made with exactly these parameters
/// (the `preset` field, a provenance label, aside).
pub fn load_run(path: &Path, p: &Params) -> Option<RunResult> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut r: RunResult = serde_json::from_str(&text).ok()?;
    let mut stored = r.params.clone();
    stored.preset = p.preset;
    if stored != *p {
        return None;
    }
    r.params = p.clone();
    Some(r)
}

pub fn store_run(path: &Path, r: &RunResult) -> Result<()> {
    let text = serde_json::to_string(r).expect("a run result serialises");
    crate::io::write_atomic(path, text.as_bytes())
}

/// One job of the benchmark.
pub struct Job {
    pub point: usize,
    pub params: Params,
    pub file: std::path::PathBuf,
}

/// The jobs of `points` (indices into [`points`]) at each saturation and seed, point by point
/// (the reference first), each with its result file under `runs_dir`.
pub fn jobs(which: &[usize], shs: &[f64], seeds: u64, runs_dir: &Path) -> Vec<Job> {
    let all = points();
    let b = base();
    let mut out = Vec::new();
    for &k in which {
        for &sh in shs {
            for seed in 1..=seeds {
                out.push(Job {
                    point: k,
                    params: all[k].params(&b, sh, seed),
                    file: runs_dir.join(format!("{}_sh{sh}_seed{seed}.json", all[k].name)),
                });
            }
        }
    }
    out
}

/// Run the jobs on `workers` threads (each run single-threaded), a stored result of the same
/// parameters being reused (an interrupted benchmark resumes). Each result is stored as soon
/// as it is made; `log` hears of each.
pub fn run_jobs(
    jobs: &[Job],
    workers: usize,
    run_missing: bool,
    log: &(dyn Fn(&Job, &Result<RunResult>) + Sync),
) -> Vec<Result<RunResult>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<RunResult>>>> =
        jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let all = points();
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if k >= jobs.len() {
                    break;
                }
                let j = &jobs[k];
                let r = match load_run(&j.file, &j.params) {
                    Some(r) => Ok(r),
                    None if run_missing => run(all[j.point].name, j.params.clone())
                        .and_then(|r| store_run(&j.file, &r).map(|_| r)),
                    None => Err(Error::Data {
                        path: j.file.display().to_string(),
                        what: "not run yet".into(),
                    }),
                };
                log(j, &r);
                *slots[k].lock().unwrap() = Some(r);
            });
        }
    });
    slots
        .into_iter()
        .map(|m| m.into_inner().unwrap().expect("every job ran"))
        .collect()
}

/// The report from the results of [`run_jobs`] (failed runs are left out and listed by the
/// caller): per saturation, the reference's spread and every other point against it.
pub fn report(command: &str, seeds: u64, results: &[RunResult]) -> Report {
    let all = points();
    let mut shs: Vec<f64> = results.iter().map(|r| r.hydrate_saturation).collect();
    shs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    shs.dedup();
    let mut spreads = Vec::new();
    let mut stats = Vec::new();
    for &sh in &shs {
        let of = |name: &str| -> Vec<RunResult> {
            results
                .iter()
                .filter(|r| r.point == name && r.hydrate_saturation == sh)
                .cloned()
                .collect()
        };
        let reference = of(all[0].name);
        if reference.is_empty() {
            continue;
        }
        spreads.push(spread(&reference));
        for pt in &all {
            let runs = of(pt.name);
            if !runs.is_empty() {
                stats.push(compare(pt, &reference, &runs));
            }
        }
    }
    Report {
        command: command.into(),
        seeds,
        base: "hf scene, 4 mm x 4 mm, hole 0.3 mm, sigma_x 1 MPa, sigma_y 2.5 MPa, k0 1e-15 m^2, \
               Q 1e-4 m^3/s, one thread per run, the same prepared samples for every point"
            .into(),
        reference: all[0].what.into(),
        spread: spreads,
        points: stats,
    }
}

/// The report as a markdown table.
pub fn table(r: &Report) -> String {
    let mut s = String::from(
        "| Sh | point | preset | runs (broke down) | Pb mean (MPa) | Pb sd | Pb error | cracks mean | cracks error | t_b mean (ms) | curve L2 | shape L2 | CPU per run (s) | speed-up |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for p in &r.points {
        s.push_str(&format!(
            "| {} | {} | {} | {} ({}) | {:.3} | {:.3} | {:+.1} % | {:.1} | {:+.0} % | {:.2} | {:.3} | {:.3} | {:.1} | {:.1} |\n",
            p.hydrate_saturation,
            p.point,
            p.preset.as_deref().unwrap_or(""),
            p.runs,
            p.broke_down,
            p.breakdown_pressure_mean_pa / 1e6,
            p.breakdown_pressure_sd_pa / 1e6,
            100.0 * p.breakdown_pressure_error,
            p.cracks_mean,
            100.0 * p.cracks_error,
            p.breakdown_time_mean_s * 1e3,
            p.curve_error,
            p.curve_shape_error,
            p.cpu_time_mean_s,
            p.speedup
        ));
    }
    s.push_str("\nSeed-to-seed spread of the reference ensembles:\n\n| Sh | Pb sd/mean | difference of two means | cracks sd/mean | curve L2 | shape L2 |\n|---|---|---|---|---|---|\n");
    for sp in &r.spread {
        s.push_str(&format!(
            "| {} | {:.1} % | {:.1} % | {:.0} % | {:.3} | {:.3} |\n",
            sp.hydrate_saturation,
            100.0 * sp.breakdown_pressure,
            100.0 * sp.breakdown_pressure_difference,
            100.0 * sp.cracks,
            sp.curve,
            sp.curve_shape
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fake(pb: f64, tb: f64, cracks: u64, cpu: f64) -> RunResult {
        let pressure = (0..=100)
            .map(|k| {
                let t = 2.0 * tb * k as f64 / 100.0;
                (t, pb * (t / tb).min(1.0))
            })
            .collect();
        RunResult {
            point: "x".into(),
            hydrate_saturation: 0.0,
            seed: 1,
            params: Params::default(),
            breakdown: true,
            breakdown_pressure_pa: Some(pb),
            breakdown_time_s: Some(tb),
            peak_pressure_pa: pb,
            cracks,
            end_reason: None,
            steps: 1,
            dt_s: 1.0,
            cpu_time_s: cpu,
            wall_time_s: cpu,
            pressure,
        }
    }

    #[test]
    fn identical_ensembles_have_no_error_and_a_stretched_time_axis_only_a_curve_error() {
        let pts = points();
        let r = vec![fake(2e6, 1e-3, 10, 10.0), fake(2.2e6, 1.2e-3, 12, 12.0)];
        let s = compare(&pts[0], &r, &r);
        assert_eq!(s.breakdown_pressure_error, 0.0);
        assert_eq!(s.cracks_error, 0.0);
        assert!(s.curve_error < 1e-15 && s.curve_shape_error < 1e-15);
        assert!((s.speedup - 1.0).abs() < 1e-15);
        // the same curves, twice as slow in time and five times cheaper: same Pb and shape
        let slow = vec![fake(2e6, 2e-3, 10, 2.0), fake(2.2e6, 2.4e-3, 12, 2.4)];
        let s = compare(&pts[0], &r, &slow);
        assert!(s.breakdown_pressure_error.abs() < 1e-15);
        assert!(s.curve_shape_error < 1e-12);
        assert!(s.curve_error > 0.2, "{}", s.curve_error);
        assert!((s.speedup - 5.0).abs() < 1e-12);
        // Pb 10 % higher everywhere: errors of 10 %
        let hi = vec![fake(2.2e6, 1e-3, 10, 10.0), fake(2.42e6, 1.2e-3, 12, 12.0)];
        let s = compare(&pts[0], &r, &hi);
        assert!((s.breakdown_pressure_error - 0.1).abs() < 1e-12);
        assert!((s.curve_shape_error - 0.1).abs() < 1e-9);
    }

    #[test]
    fn pareto_front_keeps_the_undominated() {
        let f = pareto_front(&[
            (10.0, 0.0),
            (5.0, 0.01),
            (6.0, 0.02),
            (1.0, 0.1),
            (2.0, 0.1),
        ]);
        assert_eq!(f, vec![0, 1, 3]);
    }

    #[test]
    fn points_differ_from_the_reference_and_keep_the_physics() {
        let b = base();
        let r = points()[0].params(&b, 0.55, 3);
        for pt in points().iter().skip(1) {
            let p = pt.params(&b, 0.55, 3);
            assert_ne!(p, r, "{}", pt.name);
            p.validate().unwrap();
            assert_eq!(p.material, r.material);
            assert_eq!(p.sample, r.sample);
            assert_eq!(p.fluid.k0, r.fluid.k0);
            assert_eq!(p.numerics.prep_dt_safety, r.numerics.prep_dt_safety);
        }
    }
}

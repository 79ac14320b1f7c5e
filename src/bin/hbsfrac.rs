//! The hbsfrac command line: `run`, `resume`, `study`, `calibrate`, `bench`, `fmu`. With no arguments it runs the main
//! job (the default scene on its embedded defaults) and writes `out/`.

use clap::{Args, Parser, Subcommand};
use hbsfrac::params::{Params, SceneKind};
use hbsfrac::{Error, RunOptions, Simulation, Summary};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "hbsfrac",
    version,
    about = "2D bonded-disk DEM of hydrate-bearing sediments"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one scene and write its outputs: summary.json and cracks.csv; hf also
    /// timeseries.csv, ae.csv, PNG plots and VTK files; brazilian and biaxial curve.csv.
    Run(RunArgs),
    /// Brazilian tensile strength against hydrate saturation over several seeds.
    Calibrate(CalArgs),
    /// One of the paper's parameter studies (saturation, stress, rate), runs in parallel.
    Study(StudyArgs),
    /// Benchmarks (numbers for docs/, not tests).
    Bench(BenchArgs),
    /// Package the FMI 2.0 Co-Simulation unit (.fmu).
    Fmu(FmuArgs),
    /// Continue a run from its checkpoint (bitwise the same result as an uninterrupted run).
    Resume(ResumeArgs),
    /// Print the parameter reference (markdown: every scene-file key with its default under
    /// each preset, its allowed values and its meaning; docs/parameters.md).
    Params,
}

#[derive(Args)]
struct FmuArgs {
    /// Where to write the FMU.
    #[arg(long, default_value = "target/fmu/hbsfrac.fmu")]
    out: PathBuf,
    /// The cdylib to ship (default: libhbsfrac.so next to this executable, the native build;
    /// scripts/fmu-portable passes the glibc-2.17 build of cargo-zigbuild).
    #[arg(long)]
    lib: Option<PathBuf>,
    /// Do not ship the default scene's prepared sample in resources/ (instances then
    /// prepare or read it from the user cache at initialisation).
    #[arg(long)]
    no_sample: bool,
}

fn cmd_fmu(a: FmuArgs) -> Result<(), Error> {
    let lib = match a.lib {
        Some(l) => l,
        None => hbsfrac::fmi::package::find_library()?,
    };
    let t0 = std::time::Instant::now();
    if !a.no_sample {
        eprintln!("preparing the default scene's sample (once; cached afterwards)...");
    }
    let p = hbsfrac::fmi::package::build(&a.out, &lib, !a.no_sample)?;
    println!(
        "wrote {} (library {}; {:.1} MB, sample {}) in {:.1} s",
        p.path.display(),
        lib.display(),
        p.bytes as f64 / 1e6,
        p.shipped_sample.as_deref().unwrap_or("not shipped"),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct StudyArgs {
    /// saturation, stress or rate.
    which: String,
    #[command(flatten)]
    p: ParamArgs,
    /// Seeds per point (1..=N, or from --first-seed).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// The first seed: the runs take seeds first-seed..first-seed+N-1, so that more seeds
    /// can be added to a study already run (each run's folder is named by its seed; study.csv
    /// holds this command's runs).
    #[arg(long, default_value_t = 1)]
    first_seed: u64,
    #[arg(long, default_value = "out/study")]
    out: PathBuf,
    /// Runs in parallel (0 = one per core); each run uses one thread.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Tensile strength against Sh for the Kirsch form, sigma_t = a*exp(b*Sh) (Pa): the
    /// model's own Brazilian fit (docs/calibration.md).
    #[arg(long, default_value_t = 0.594e6)]
    sigma_t_a: f64,
    #[arg(long, default_value_t = 1.700)]
    sigma_t_b: f64,
    /// Multiply every injection rate of the study by this factor (1: the paper's rates;
    /// docs/studies.md runs a scaled configuration with it).
    #[arg(long, default_value_t = 1.0)]
    rate_scale: f64,
    /// Each run writes a checkpoint (`runs/<name>/checkpoint.bin`) every this much injection
    /// time (s). The same command run again skips the runs this code has finished (a run
    /// finished by a build of other sources is run again) and continues the interrupted ones
    /// from their checkpoints, to the same numbers; a finished run's checkpoint is removed.
    #[arg(long)]
    checkpoint_every: Option<f64>,
    /// One density-scaling step factor per point of the study, in its order (saturation:
    /// 6 values, stress and rate: 3), e.g. `--step-factors 30,10,10` for the rate study at
    /// the paper's rates: each point's runs take its value of
    /// `numerics.density_scaling_step_factor` (a slower injection leaves more cycles before
    /// breakdown and takes a larger factor; docs/accuracy.md). Default: the parameters'.
    #[arg(long, value_delimiter = ',')]
    step_factors: Vec<f64>,
}

#[derive(Args, Clone, Default)]
struct ParamArgs {
    /// Scene: hf (hydraulic fracturing, the default), brazilian or biaxial.
    #[arg(long)]
    scene: Option<String>,
    /// Numerical preset: fast, balanced (the default; `default` is accepted), accurate or
    /// reference (docs/accuracy.md). It sets the numerical knobs numerics.dt_safety,
    /// hf.density_scaling, numerics.density_scaling_quantile,
    /// numerics.density_scaling_step_factor, fluid.kf_scale, fluid.method,
    /// fluid.solver_tolerance, fluid.solve_interval and fluid.separation_gap, over a scene
    /// file's values; --set and the other flags apply after it.
    #[arg(long)]
    preset: Option<String>,
    /// hf: in-situ stress on the walls normal to x (Pa).
    #[arg(long)]
    sigma_x: Option<f64>,
    /// hf: in-situ stress on the walls normal to y (Pa).
    #[arg(long)]
    sigma_y: Option<f64>,
    /// hf: injection rate (m^3/s per metre of thickness); a constant rate, in place of a
    /// scene file's hf.rate_schedule.
    #[arg(long)]
    rate: Option<f64>,
    /// hf: injection-rate schedule, linearly interpolated and constant beyond its ends:
    /// "t1:q1,t2:q2,..." (injection time s : rate m^3/s), or a CSV file of time,rate rows
    /// (a header line is allowed). Replaces --rate.
    #[arg(long, value_name = "POINTS|FILE")]
    rate_schedule: Option<String>,
    /// hf: radius of the injection hole (m).
    #[arg(long)]
    hole_radius: Option<f64>,
    /// hf: longest injection time (s).
    #[arg(long)]
    t_max: Option<f64>,
    /// Hydrate saturation Sh.
    #[arg(long)]
    sh: Option<f64>,
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (0 = all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Time-step safety factor.
    #[arg(long)]
    dt_safety: Option<f64>,
    /// Density scaling in the loading stage of the scene (true/false).
    #[arg(long)]
    density_scaling: Option<bool>,
    /// Brazilian disk diameter (m).
    #[arg(long)]
    diameter: Option<f64>,
    /// Brazilian platen velocity (m/s).
    #[arg(long)]
    platen_velocity: Option<f64>,
    /// Sample width (m) of the hf or biaxial scene.
    #[arg(long)]
    width: Option<f64>,
    /// Sample height (m) of the hf or biaxial scene.
    #[arg(long)]
    height: Option<f64>,
    /// Biaxial confining stress (Pa).
    #[arg(long)]
    confining: Option<f64>,
    /// Biaxial axial strain rate (1/s).
    #[arg(long)]
    strain_rate: Option<f64>,
    /// Biaxial end strain.
    #[arg(long)]
    max_strain: Option<f64>,
    /// A scene file, TOML or JSON (any subset of the full set; unknown keys are refused);
    /// the same as `run FILE`.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Set any parameter by its path, e.g. --set material.flat_joint.tensile_strength=3e6
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<String>,
    /// Do not read or write the sample cache.
    #[arg(long)]
    no_cache: bool,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct RunArgs {
    /// A scene file (TOML, or JSON): every parameter of a run, as `--print-scene` writes it;
    /// flags on the command line override it.
    scene_file: Option<PathBuf>,
    #[command(flatten)]
    p: ParamArgs,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// No progress bar and no table.
    #[arg(long)]
    quiet: bool,
    /// Print the resolved parameters as JSON and exit.
    #[arg(long)]
    print_params: bool,
    /// Print the full resolved scene (every parameter, defaults included) as a TOML scene
    /// file and exit; `hbsfrac run FILE` repeats the run exactly.
    #[arg(long)]
    print_scene: bool,
    /// Write a checkpoint (the whole simulation state) every this much scene time (s;
    /// injection time in hf); `hbsfrac resume` continues from it.
    #[arg(long, value_name = "SECONDS")]
    checkpoint_every: Option<f64>,
    /// Checkpoint file (default OUT/checkpoint.bin), replaced atomically at each checkpoint.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// hf: also draw the force chains and pressure field (PNG and VTK,
    /// OUT/force_chains_t<ms>ms.*) at these scene times (s, comma-separated); the state at
    /// breakdown is always drawn (OUT/force_chains_breakdown.*).
    #[arg(long, value_delimiter = ',', value_name = "T1,T2,...")]
    pictures_at: Vec<f64>,
}

/// Checkpoints and pictures during a run.
struct Watch {
    checkpoint: Option<(f64, f64, PathBuf)>,
    pictures: Vec<f64>,
    next_picture: usize,
    breakdown_drawn: bool,
    out: PathBuf,
}

impl Watch {
    /// A watch over `sim` from where it stands: `checkpoint` is (interval, next time, file),
    /// and the breakdown picture counts as drawn if the run has already broken down.
    fn new(
        sim: &Simulation,
        checkpoint: Option<(f64, f64, PathBuf)>,
        pictures: Vec<f64>,
        out: PathBuf,
    ) -> Watch {
        let breakdown_drawn =
            matches!(&sim.scene, hbsfrac::scenes::SceneState::Hf(h) if h.breakdown);
        // absolute, so that a checkpoint resumed from another folder writes where the run
        // would have
        let out = std::path::absolute(&out).unwrap_or(out);
        Watch {
            checkpoint,
            pictures,
            next_picture: 0,
            breakdown_drawn,
            out,
        }
    }
}

impl hbsfrac::simulation::Observer for Watch {
    fn next_stop(&self) -> f64 {
        let c = self.checkpoint.as_ref().map_or(f64::INFINITY, |c| c.1);
        let p = self
            .pictures
            .get(self.next_picture)
            .copied()
            .unwrap_or(f64::INFINITY);
        c.min(p)
    }
    fn after_chunk(&mut self, sim: &Simulation) -> Result<(), Error> {
        let now = sim.scene_time() + 0.5 * sim.world.dt;
        if let hbsfrac::scenes::SceneState::Hf(h) = &sim.scene {
            if h.breakdown && !self.breakdown_drawn {
                hbsfrac::io::write_force_chains(&self.out, sim, "breakdown")?;
                self.breakdown_drawn = true;
            }
        }
        while let Some(&t) = self.pictures.get(self.next_picture) {
            if t > now {
                break;
            }
            hbsfrac::io::write_force_chains(&self.out, sim, &format!("t{}ms", t * 1e3))?;
            self.next_picture += 1;
        }
        if let Some((every, next, path)) = &mut self.checkpoint {
            if let Some(n) = hbsfrac::simulation::due(sim, next, *every) {
                hbsfrac::checkpoint::write(
                    path,
                    &hbsfrac::checkpoint::Checkpoint {
                        snapshot: sim.snapshot(),
                        every: *every,
                        next: n,
                        out: self.out.clone(),
                        source: String::new(),
                    },
                )?;
            }
        }
        Ok(())
    }
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct ResumeArgs {
    /// A checkpoint written by `run --checkpoint-every`.
    checkpoint: PathBuf,
    /// Output directory (default: the one of the interrupted run).
    #[arg(long)]
    out: Option<PathBuf>,
    /// hf: a new longest injection time (s): later than the checkpoint's to run on past the
    /// interrupted run's end, or at or before its time to end the run now and write its
    /// outputs
    #[arg(long)]
    t_max: Option<f64>,
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct CalArgs {
    #[command(flatten)]
    p: ParamArgs,
    /// Saturations to test.
    #[arg(long, value_delimiter = ',', default_value = "0,0.2,0.4,0.6")]
    sh_list: Vec<f64>,
    /// Seeds per saturation: seeds 1..=N (N in [1, 1000]).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    #[arg(long, default_value = "out/calibration")]
    out: PathBuf,
    /// Runs in parallel (0 = one per core); each run uses one thread.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct BenchArgs {
    /// Which benchmark: dem (dry bonded sample throughput), stability (the long stress
    /// cases; writes --out, default docs/bench/stability.json), accuracy (run time against
    /// error, docs/accuracy.md; writes --out, default docs/bench/accuracy.json, and --figure),
    /// lammps-2d (the peer benchmark of ../shared/bench/lammps-2d, docs/performance.md),
    /// main (the main job timed: the scene the flags give, by default the default `hf` scene
    /// on its embedded defaults, run as `hbsfrac run` runs it, outputs included; writes
    /// --out, default docs/bench/main.json).
    which: String,
    #[command(flatten)]
    p: ParamArgs,
    /// Cycles to time.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Side of the square sample (m).
    #[arg(long, default_value_t = 0.01)]
    size: f64,
    /// stability, accuracy: where the results go (default docs/bench/<which>.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// accuracy: seeds per point and saturation.
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// accuracy: the saturations.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.55])]
    saturations: Vec<f64>,
    /// accuracy: the points to run (names, comma-separated; default all), in this order. The
    /// reference is always included (then last).
    #[arg(long, value_delimiter = ',')]
    points: Vec<String>,
    /// accuracy: runs in parallel, one thread each (0 = one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// accuracy: where each run's result is kept (a rerun reuses them).
    #[arg(long, default_value = "out/accuracy")]
    runs: PathBuf,
    /// accuracy: the Pareto plot.
    #[arg(long, default_value = "docs/figures/accuracy_pareto.png")]
    figure: PathBuf,
    /// accuracy: report from the stored runs only (those not run yet are left out).
    #[arg(long)]
    report_only: bool,
    /// lammps-2d: the benchmark's folder.
    #[arg(long, default_value = "../shared/bench/lammps-2d")]
    dir: PathBuf,
    /// lammps-2d: the state (N4000 or N20000).
    #[arg(long, default_value = "N4000")]
    tag: String,
    /// lammps-2d: the bonded variant.
    #[arg(long)]
    bonded: bool,
    /// lammps-2d: also run LAMMPS (`lmp`, `mpirun` for more threads than one) on the same
    /// work in this invocation and report the ratio.
    #[arg(long)]
    lammps: bool,
    /// lammps-2d: skip the check against LAMMPS's reference trajectory.
    #[arg(long)]
    no_check: bool,
    /// lammps-2d: time the run this many times (1 to 50), each time followed by LAMMPS's
    /// with --lammps, and report the medians (the ratio: the median of the rounds' ratios).
    /// On a machine whose speed drifts, one pair of runs is one sample of that drift.
    #[arg(long, default_value_t = 1)]
    rounds: u32,
    /// main: where the timed run writes its outputs (those of `hbsfrac run --out`).
    #[arg(long, default_value = "out/bench_main")]
    run_out: PathBuf,
}

fn set_path(v: &mut serde_json::Value, path: &str, value: serde_json::Value) -> Result<(), Error> {
    let mut cur = v;
    let parts: Vec<&str> = path.split('.').collect();
    for (k, part) in parts.iter().enumerate() {
        let obj = cur.as_object_mut().ok_or_else(|| {
            Error::param(
                path,
                "",
                format!("`{}` is not a group of parameters", parts[..k].join(".")),
            )
        })?;
        if !obj.contains_key(*part) {
            let known: Vec<&String> = obj.keys().collect();
            return Err(Error::param(
                path,
                "",
                format!("unknown key `{part}`; known here: {known:?}"),
            ));
        }
        if k + 1 == parts.len() {
            obj.insert(part.to_string(), value);
            return Ok(());
        }
        cur = obj.get_mut(*part).unwrap();
    }
    Ok(())
}

/// "t:q,t:q" points, or a CSV file of time,rate rows.
fn parse_schedule(spec: &str) -> Result<Vec<(f64, f64)>, Error> {
    let path = std::path::Path::new(spec);
    let (text, sep, what) = if path.is_file() {
        let t = std::fs::read_to_string(path).map_err(|e| Error::io(spec, e))?;
        (t, ',', "CSV rows time,rate")
    } else {
        (
            spec.replace(',', "\n"),
            ':',
            "points t:q separated by commas",
        )
    };
    let mut pts = Vec::new();
    for (k, line) in text.lines().map(str::trim).enumerate() {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let parsed = line.split_once(sep).and_then(|(t, q)| {
            Some((t.trim().parse::<f64>().ok()?, q.trim().parse::<f64>().ok()?))
        });
        match parsed {
            Some(pq) => pts.push(pq),
            // a CSV header
            None if k == 0 && sep == ',' => continue,
            None => {
                return Err(Error::param(
                    "--rate-schedule",
                    line,
                    format!("must be {what}, e.g. 0:0,1e-3:1e-4"),
                ))
            }
        }
    }
    if pts.is_empty() {
        return Err(Error::param(
            "--rate-schedule",
            spec,
            format!("needs at least one point ({what})"),
        ));
    }
    Ok(pts)
}

fn resolve(a: &ParamArgs) -> Result<Params, Error> {
    let mut p = match &a.params {
        Some(f) => Params::from_file(f)?,
        None => Params::default(),
    };
    if let Some(s) = &a.scene {
        p.scene = s.parse::<SceneKind>()?;
    }
    if let Some(s) = &a.preset {
        p.apply_preset(s.parse::<hbsfrac::params::Preset>()?);
    }
    if let Some(v) = a.sigma_x {
        p.hf.sigma_x = v;
    }
    if let Some(v) = a.sigma_y {
        p.hf.sigma_y = v;
    }
    if let Some(v) = a.rate {
        // a constant rate: a scene file's schedule would otherwise override it
        p.hf.injection_rate = v;
        p.hf.rate_schedule.clear();
    }
    if let Some(v) = &a.rate_schedule {
        p.hf.rate_schedule = parse_schedule(v)?;
    }
    if let Some(v) = a.hole_radius {
        p.hf.hole_radius = v;
    }
    if let Some(v) = a.t_max {
        p.hf.t_max = v;
    }
    if let Some(v) = a.sh {
        p.sample.hydrate_saturation = v;
    }
    if let Some(v) = a.seed {
        p.seed = v;
    }
    if let Some(v) = a.threads {
        p.numerics.threads = v;
    }
    if let Some(v) = a.dt_safety {
        p.numerics.dt_safety = v;
    }
    if let Some(v) = a.density_scaling {
        p.brazilian.density_scaling = v;
        p.biaxial.density_scaling = v;
        p.hf.density_scaling = v;
    }
    if let Some(v) = a.diameter {
        p.brazilian.diameter = v;
    }
    if let Some(v) = a.platen_velocity {
        p.brazilian.platen_velocity = v;
    }
    if let Some(v) = a.width {
        p.biaxial.width = v;
        p.hf.width = v;
    }
    if let Some(v) = a.height {
        p.biaxial.height = v;
        p.hf.height = v;
    }
    if let Some(v) = a.confining {
        p.biaxial.confining_stress = v;
    }
    if let Some(v) = a.strain_rate {
        p.biaxial.strain_rate = v;
    }
    if let Some(v) = a.max_strain {
        p.biaxial.max_strain = v;
    }
    if !a.sets.is_empty() {
        let mut v = serde_json::to_value(&p).expect("params serialise");
        for s in &a.sets {
            let (path, val) = s.split_once('=').ok_or_else(|| {
                Error::param(
                    "--set",
                    s,
                    "must be PATH=VALUE, e.g. sample.install_stress=2e5",
                )
            })?;
            let parsed = serde_json::from_str(val).unwrap_or(serde_json::Value::String(val.into()));
            set_path(&mut v, path, parsed)?;
            // each value checked as it is set, so that a value of the wrong type is named by
            // its key
            if let Err(e) = serde_json::from_value::<Params>(v.clone()) {
                return Err(Error::param(
                    path,
                    val,
                    format!("a value of this key's type (--set): {e}"),
                ));
            }
        }
        p = serde_json::from_value(v)
            .map_err(|e| Error::param("--set", a.sets.join(" "), e.to_string()))?;
    }
    p.validate()?;
    Ok(p)
}

fn opts(a: &ParamArgs) -> RunOptions {
    RunOptions {
        use_cache: !a.no_cache,
        ..Default::default()
    }
}

/// Run `sim` to its end, watched by `w` (checkpoints, pictures).
fn run_watched(
    mut sim: Simulation,
    w: &mut Watch,
    quiet: bool,
) -> Result<(Simulation, Summary), Error> {
    let bar = progress_bar(quiet, &sim.params);
    run_watched_with(&mut sim, w, bar).map(|s| (sim, s))
}

/// [`run_watched`] with a progress bar made before the simulation (which shows while the
/// sample is prepared).
fn run_watched_with(
    sim: &mut Simulation,
    w: &mut Watch,
    bar: ProgressBar,
) -> Result<Summary, Error> {
    bar.set_message(format!("{}: loading", sim.params.scene.name()));
    let summary = sim.run_observed(w, |f| bar.set_position((f * 1000.0) as u64))?;
    bar.finish_and_clear();
    Ok(summary)
}

fn progress_bar(quiet: bool, p: &Params) -> ProgressBar {
    if quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent}% {elapsed} (eta {eta})",
            )
            .unwrap()
            .progress_chars("=> "),
        );
        b.set_message(format!("{}: preparing sample", p.scene.name()));
        b.enable_steady_tick(std::time::Duration::from_millis(200));
        b
    }
}

fn print_table(s: &Summary) {
    println!("scene                 {}", s.scene);
    println!("seed                  {}", s.seed);
    println!(
        "particles             {} ({} sediment, {} hydrate)",
        s.particles, s.sample.sediment_particles, s.sample.hydrate_particles
    );
    let met = s.sample.met_saturation(&s.params);
    if met == s.sample.hydrate_saturation {
        println!(
            "hydrate saturation    {:.4} (requested {}; {:.4} under the scene's stresses)",
            s.sample.hydrate_saturation,
            s.params.sample.hydrate_saturation,
            s.sample.consolidated_saturation
        );
    } else {
        println!(
            "hydrate saturation    {:.4} under the scene's stresses (requested {}; composition {:.4} at the installation stress)",
            met,
            s.params.sample.hydrate_saturation,
            s.sample.hydrate_saturation
        );
    }
    println!(
        "porosity              {:.4} (mixture {:.4})",
        s.sample.porosity, s.sample.mixture_porosity
    );
    println!(
        "bonds                 {} flat joints, {} parallel bonds",
        s.sample.flat_joints, s.sample.parallel_bonds
    );
    if let Some(t) = s.tensile_strength_pa {
        println!("tensile strength      {:.4} MPa", t / 1e6);
    }
    if let Some(q) = s.peak_deviatoric_stress_pa {
        println!(
            "peak deviatoric       {:.4} MPa at axial strain {:.4}{}",
            q / 1e6,
            s.axial_strain_at_peak.unwrap_or(0.0),
            if s.peak_reached == Some(false) {
                " (no peak: still hardening at the end strain)"
            } else {
                ""
            }
        );
    }
    if let Some(h) = &s.hf {
        println!(
            "in-situ stress        sigma_x {:.3} MPa, sigma_y {:.3} MPa; Q {:e} m^3/s",
            s.params.hf.sigma_x / 1e6,
            s.params.hf.sigma_y / 1e6,
            s.params.hf.injection_rate
        );
        match (h.breakdown_pressure_pa, h.breakdown_time_s) {
            (Some(pb), Some(tb)) => println!(
                "breakdown             yes: Pb {:.4} MPa at t = {:.4e} s ({} cycles)",
                pb / 1e6,
                tb,
                h.cycles_to_peak
            ),
            _ => println!(
                "breakdown             no (peak injection pressure {:.4} MPa)",
                h.peak_pressure_pa / 1e6
            ),
        }
        println!(
            "injection             {:.4e} s, {:.4e} m^3 injected, end: {}",
            h.injection_time_s,
            h.injected_volume_m3,
            h.end_reason.map_or("running", |r| r.name())
        );
        let deg = |a: Option<f64>| a.map_or("-".into(), |a| format!("{a:.1} deg from x"));
        println!(
            "fracture              extent {:.4} mm, orientation {} (all cracks)",
            h.fracture_extent_m * 1e3,
            deg(h.fracture_orientation_deg)
        );
        println!(
            "  from the hole       extent {:.4} mm, orientation {}; {} cracks apart",
            h.fracture_connected_extent_m * 1e3,
            deg(h.fracture_connected_orientation_deg),
            h.cracks_apart
        );
        println!(
            "fluid balance         {:.2e} relative (stored {:.4e}, drained {:.4e} m^3)",
            h.fluid_balance_error, h.stored_volume_m3, h.drained_volume_m3
        );
    }
    let c = &s.cracks;
    println!(
        "cracks                {} ({} tensile, {} shear; s_s {}, s_h {}, h_h {})",
        c.total, c.tensile, c.shear, c.ss, c.sh, c.hh
    );
    println!("preparation damage    {} bonds", s.prep_cracks.total);
    println!("steps                 {} (dt {:.3e} s)", s.steps, s.dt_s);
    println!("wall time             {:.1} s", s.wall_time_s);
    let pr = &s.profile;
    let tot = pr.total();
    if tot > 0.0 {
        let pc = |v: f64| 100.0 * v / tot;
        println!(
            "time by stage         neighbours {:.0} %, contacts {:.0} %, gather {:.0} %, walls {:.0} %, integration {:.0} %, fluid network {:.0} %, pressure solve {:.0} %, fluid forces {:.0} %, monitors {:.0} %",
            pc(pr.neighbour_search),
            pc(pr.contact_forces),
            pc(pr.force_gather),
            pc(pr.walls),
            pc(pr.integration),
            pc(pr.fluid_network),
            pc(pr.pressure_solve),
            pc(pr.fluid_forces),
            pc(pr.monitors)
        );
    }
}

fn cmd_run(mut a: RunArgs) -> Result<(), Error> {
    if let Some(f) = a.scene_file.take() {
        if let Some(other) = &a.p.params {
            return Err(Error::param(
                "--params",
                other.display(),
                "give the scene file either as `run FILE` or with --params, not both",
            ));
        }
        a.p.params = Some(f);
    }
    let p = resolve(&a.p)?;
    if a.print_params {
        println!("{}", serde_json::to_string_pretty(&p).unwrap());
        return Ok(());
    }
    if a.print_scene {
        print!("{}", p.to_toml());
        return Ok(());
    }
    let checkpoint = match checkpoint_interval(a.checkpoint_every)? {
        None => None,
        Some(every) => {
            let path = a
                .checkpoint
                .clone()
                .unwrap_or_else(|| a.out.join("checkpoint.bin"));
            Some((every, path))
        }
    };
    let mut pictures = a.pictures_at.clone();
    if let Some(t) = pictures.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
        return Err(Error::param(
            "--pictures-at",
            t,
            "must be non-negative scene times in seconds",
        ));
    }
    pictures.sort_by(f64::total_cmp);
    // where the outputs (and the checkpoints) go is checked before the run, not found
    // unwritable at its end
    hbsfrac::io::check_writable(&a.out)?;
    if let Some((_, path)) = &checkpoint {
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            hbsfrac::io::check_writable(d)?;
        }
    }
    run_job(p, &opts(&a.p), checkpoint, pictures, &a.out, a.quiet).map(|_| ())
}

/// A run of `p` to its end with its outputs written to `out` (`hbsfrac run`, and the run
/// `bench main` times): checkpoints every `checkpoint.0` scene seconds into `checkpoint.1`,
/// pictures at the scene times `pictures`.
fn run_job(
    p: Params,
    ro: &RunOptions,
    checkpoint: Option<(f64, PathBuf)>,
    pictures: Vec<f64>,
    out: &std::path::Path,
    quiet: bool,
) -> Result<Summary, Error> {
    // always watched: the hf state at breakdown is drawn in every run (the bar shows while
    // the sample is prepared)
    let bar = progress_bar(quiet, &p);
    let mut sim = Simulation::with_options(p, ro)?;
    let t = sim.scene_time();
    let checkpoint = checkpoint.map(|(every, path)| (every, t + every, path));
    let mut w = Watch::new(&sim, checkpoint, pictures, out.to_path_buf());
    let s = run_watched_with(&mut sim, &mut w, bar)?;
    finish(out, &sim, &s, quiet)?;
    Ok(s)
}

fn cmd_resume(a: ResumeArgs) -> Result<(), Error> {
    let c = hbsfrac::checkpoint::read(&a.checkpoint)?;
    if !c.is_this_build() {
        eprintln!(
            "warning: {} was written by a build of other sources ({}); the run continues with \
             this build's code on the state that one made",
            a.checkpoint.display(),
            or_none(&c.source)
        );
    }
    let out = a.out.unwrap_or(c.out.clone());
    let mut sim = Simulation::from_snapshot(c.snapshot)?;
    if let Some(t) = a.t_max {
        sim.set_t_max(t).map_err(|e| match e {
            Error::Param { value, allowed, .. } => Error::param("--t-max", value, allowed),
            other => other,
        })?;
    }
    if !a.quiet {
        let until = if sim.params.scene == SceneKind::Hf {
            format!(", to t_max = {} s", sim.params.hf.t_max)
        } else {
            String::new()
        };
        eprintln!(
            "resuming {} at scene time {:.6e} s (step {}){until}",
            sim.params.scene.name(),
            sim.scene_time(),
            sim.world.steps,
        );
    }
    let checkpoint = Some((c.every, c.next, a.checkpoint.clone()));
    let mut w = Watch::new(&sim, checkpoint, Vec::new(), out.clone());
    let (sim, s) = run_watched(sim, &mut w, a.quiet)?;
    finish(&out, &sim, &s, a.quiet)
}

fn finish(out: &std::path::Path, sim: &Simulation, s: &Summary, quiet: bool) -> Result<(), Error> {
    let a_out = out;
    hbsfrac::io::write_outputs(a_out, sim, s)?;
    if !quiet {
        print_table(s);
        let files = if s.hf.is_some() {
            "summary.json, timeseries.csv, ae.csv, cracks.csv, pressure_ae.png, crack_map.png, force_chains.png, particles.vtk, cracks.vtk, force_chains.vtk, network.vtk"
        } else {
            "summary.json, cracks.csv, curve.csv"
        };
        println!("wrote {}/{files}", a_out.display());
    }
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// Refuse a `--scene` other than `kind` for a command that runs that scene only.
fn only_scene(p: &ParamArgs, kind: SceneKind, allowed: &str) -> Result<(), Error> {
    match &p.scene {
        Some(s) if s.parse::<SceneKind>()? != kind => Err(Error::param("--scene", s, allowed)),
        _ => Ok(()),
    }
}

fn cmd_calibrate(a: CalArgs) -> Result<(), Error> {
    // the calibration sets the scene, Sh and the seed of each run; the other scenes' flags
    // would set nothing the Brazilian test uses
    let p = &a.p;
    let fixed = [
        ("--sh", p.sh.is_some(), "the saturations are --sh-list"),
        ("--seed", p.seed.is_some(), "the seeds are 1..=--seeds"),
        ("--sigma-x", p.sigma_x.is_some(), "an hf flag"),
        ("--sigma-y", p.sigma_y.is_some(), "an hf flag"),
        ("--rate", p.rate.is_some(), "an hf flag"),
        ("--rate-schedule", p.rate_schedule.is_some(), "an hf flag"),
        ("--hole-radius", p.hole_radius.is_some(), "an hf flag"),
        ("--t-max", p.t_max.is_some(), "an hf flag"),
        ("--width", p.width.is_some(), "an hf and biaxial flag"),
        ("--height", p.height.is_some(), "an hf and biaxial flag"),
        ("--confining", p.confining.is_some(), "a biaxial flag"),
        ("--strain-rate", p.strain_rate.is_some(), "a biaxial flag"),
        ("--max-strain", p.max_strain.is_some(), "a biaxial flag"),
    ];
    if let Some((flag, _, why)) = fixed.iter().find(|f| f.1) {
        return Err(Error::param(
            flag,
            "given",
            format!(
                "not a flag of `calibrate` ({why}): it runs the Brazilian test at each Sh of \
                 --sh-list for seeds 1..=--seeds; use `hbsfrac run` for other values"
            ),
        ));
    }
    only_scene(
        p,
        SceneKind::Brazilian,
        "brazilian: the calibration is of the Brazilian test",
    )?;
    if !(1..=1000).contains(&a.seeds) {
        return Err(Error::param("--seeds", a.seeds, "an integer in [1, 1000]"));
    }
    if a.sh_list.is_empty() {
        return Err(Error::param("--sh-list", "empty", "at least one Sh"));
    }
    let mut base = resolve(&a.p)?;
    base.scene = SceneKind::Brazilian;
    std::fs::create_dir_all(&a.out).map_err(|e| Error::io(a.out.display().to_string(), e))?;
    // the runs go in parallel, one thread each (a run's numbers do not depend on it)
    let jobs: Vec<(f64, u64)> = a
        .sh_list
        .iter()
        .flat_map(|&sh| (1..=a.seeds).map(move |seed| (sh, seed)))
        .collect();
    let named: Vec<(String, Params)> = jobs
        .iter()
        .map(|&(sh, seed)| {
            let mut p = base.clone();
            p.sample.hydrate_saturation = sh;
            p.seed = seed;
            (format!("sh{sh}_seed{seed}"), p)
        })
        .collect();
    let results = run_jobs(named, &opts(&a.p), &a.out, a.jobs, None, |name, s| {
        eprintln!(
            "{name}: sigma_t = {:.4} MPa ({} cracks, {:.0} s)",
            s.tensile_strength_pa.unwrap_or(f64::NAN) / 1e6,
            s.cracks.total,
            s.wall_time_s
        )
    });
    let (results, failed) = split_results(
        results,
        jobs.iter()
            .map(|&(sh, seed)| (format!("sh{sh}_seed{seed}"), (sh, seed))),
    );
    let mut rows = Vec::new();
    let mut csv = String::from("hydrate_saturation,seed,measured_sh,porosity,particles,tensile_strength_pa,cracks,cracks_tensile,cracks_shear,prep_cracks,wall_time_s\n");
    for ((sh, seed), s) in results {
        let st = s.tensile_strength_pa.unwrap_or(f64::NAN);
        csv.push_str(&format!(
            "{sh},{seed},{:.5},{:.5},{},{:e},{},{},{},{},{:.2}\n",
            s.sample.hydrate_saturation,
            s.sample.porosity,
            s.particles,
            st,
            s.cracks.total,
            s.cracks.tensile,
            s.cracks.shear,
            s.prep_cracks.total,
            s.wall_time_s
        ));
        rows.push((sh, st));
    }
    hbsfrac::io::write_atomic(&a.out.join("calibration.csv"), csv.as_bytes())?;
    // table of means and spreads, and the exponential fit sigma_t = a*exp(b*Sh)
    let paper = [(0.0, 0.59e6), (0.2, 0.80e6), (0.4, 1.17e6), (0.6, 1.71e6)];
    let mut md = String::from("| Sh | mean sigma_t (MPa) | std (MPa) | seeds | paper (MPa) | error |\n|---|---|---|---|---|---|\n");
    let mut fit_pts = Vec::new();
    for &sh in &a.sh_list {
        let v: Vec<f64> = rows.iter().filter(|r| r.0 == sh).map(|r| r.1).collect();
        if v.is_empty() {
            md.push_str(&format!("| {sh} | - | - | 0 | - | - |\n"));
            continue;
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = if v.len() > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let pv = paper.iter().find(|p| (p.0 - sh).abs() < 1e-9).map(|p| p.1);
        md.push_str(&format!(
            "| {sh} | {:.3} | {:.3} | {} | {} | {} |\n",
            mean / 1e6,
            sd / 1e6,
            v.len(),
            pv.map(|x| format!("{:.2}", x / 1e6)).unwrap_or("-".into()),
            pv.map(|x| format!("{:+.1}%", 100.0 * (mean - x) / x))
                .unwrap_or("-".into())
        ));
        fit_pts.push((sh, mean));
    }
    let (pa, pb) = hbsfrac::study::fit_exponential(&paper).expect("four distinct points");
    if let Some((fa, fb)) = hbsfrac::study::fit_exponential(&fit_pts) {
        md.push_str(&format!(
            "\nFit: sigma_t = {:.3} MPa * exp({:.3} * Sh) (the paper's four points: {:.3} MPa * exp({:.3} * Sh))\n",
            fa / 1e6,
            fb,
            pa / 1e6,
            pb
        ));
    }
    md.push_str(&failed.markdown());
    hbsfrac::io::write_atomic(&a.out.join("calibration.md"), md.as_bytes())?;
    println!("{md}");
    failed.result()
}

/// The runs of a set (a study, a calibration) that failed: their names and errors, of
/// `total` runs.
struct Failed {
    runs: Vec<(String, String)>,
    total: usize,
}

impl Failed {
    /// The section of the set's markdown that lists the failed runs ("" when none failed).
    fn markdown(&self) -> String {
        if self.runs.is_empty() {
            return String::new();
        }
        let mut md = format!(
            "\n{} of {} runs failed and are not in the table:\n\n",
            self.runs.len(),
            self.total
        );
        for (name, e) in &self.runs {
            md.push_str(&format!("- {name}: {e}\n"));
        }
        md
    }

    /// Ok when every run finished, else the error naming the failed ones.
    fn result(self) -> Result<(), Error> {
        if self.runs.is_empty() {
            return Ok(());
        }
        Err(Error::Runs {
            failed: self.runs.len(),
            total: self.total,
            what: self
                .runs
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })
    }
}

/// [`run_jobs`]'s results beside their jobs' (name, tag): the finished runs with their tags,
/// and the failed ones.
fn split_results<T>(
    results: Vec<Result<Summary, Error>>,
    jobs: impl IntoIterator<Item = (String, T)>,
) -> (Vec<(T, Summary)>, Failed) {
    let total = results.len();
    let mut done = Vec::new();
    let mut runs = Vec::new();
    for (r, (name, tag)) in results.into_iter().zip(jobs) {
        match r {
            Ok(s) => done.push((tag, s)),
            Err(e) => runs.push((name, e.to_string())),
        }
    }
    (done, Failed { runs, total })
}

/// Check a `--checkpoint-every` value.
fn checkpoint_interval(every: Option<f64>) -> Result<Option<f64>, Error> {
    match every {
        Some(e) if !(e.is_finite() && e > 0.0) => Err(Error::param(
            "--checkpoint-every",
            e,
            "must be a positive number of seconds",
        )),
        other => Ok(other),
    }
}

/// A source hash for a message ("(none)" for files written before builds recorded one).
fn or_none(source: &str) -> &str {
    if source.is_empty() {
        "(none)"
    } else {
        source
    }
}

/// Run `jobs` (name, parameters) on `workers` threads, one thread per run (a run's numbers do
/// not depend on it), writing each run's outputs into `out/<name>/`. A run whose directory
/// already holds a finished summary of the same parameters made by this code (source hash) is
/// read back instead of run, so an interrupted study resumes (one made by other code is run
/// again). With `checkpoint_every`, each run writes
/// `out/<name>/checkpoint.bin` at that interval of scene time, a run with a checkpoint of the
/// same parameters continues from it, and the checkpoint is removed once the run's outputs
/// are written. Results in job order.
fn run_jobs(
    jobs: Vec<(String, Params)>,
    o: &RunOptions,
    out: &std::path::Path,
    workers: usize,
    checkpoint_every: Option<f64>,
    report: impl Fn(&str, &Summary) + Sync,
) -> Vec<Result<Summary, Error>> {
    let total = jobs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // each run's line is prefixed with the count of runs finished so far
    let report = |name: &str, s: &Summary| {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        report(&format!("[{k}/{total}] {name}"), s);
    };
    let failed = |name: &str, e: &Error| {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        eprintln!("[{k}/{total}] {name}: failed: {e}");
    };
    let workers = if workers == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        workers
    };
    // plain worker threads take jobs from a shared counter: a rayon pool would start further
    // jobs while one waits on its own simulation's pool, running them all at once
    let next = std::sync::atomic::AtomicUsize::new(0);
    type Slot = std::sync::Mutex<Option<Result<Summary, Error>>>;
    let slots: Vec<Slot> = jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers.min(jobs.len()).max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if k >= jobs.len() {
                    break;
                }
                let (name, p) = &jobs[k];
                let r = (|| {
                    let mut p = p.clone();
                    p.numerics.threads = 1;
                    p.validate()?;
                    // a finished run of the same parameters by this code is not run again
                    // (resume); one by other code (another source hash) is, so that a table
                    // never mixes the numbers of two versions of the model
                    let dir = out.join(name);
                    if let Some(s) = std::fs::read_to_string(dir.join("summary.json"))
                        .ok()
                        .and_then(|t| serde_json::from_str::<Summary>(&t).ok())
                        .filter(|s| s.params == p && s.finished)
                    {
                        if s.provenance.is_this_build() {
                            report(name, &s);
                            return Ok(s);
                        }
                        eprintln!(
                            "{name}: finished by another build (version {}, commit {}, sources {}); running it again",
                            s.provenance.version,
                            s.provenance.commit,
                            or_none(&s.provenance.source)
                        );
                    }
                    let Some(every) = checkpoint_every else {
                        // watched for the picture at breakdown, as in `run`
                        let sim = Simulation::with_options(p, o)?;
                        let mut w = Watch::new(&sim, None, Vec::new(), dir.clone());
                        let (sim, s) = run_watched(sim, &mut w, true)?;
                        hbsfrac::io::write_outputs(&dir, &sim, &s)?;
                        report(name, &s);
                        return Ok(s);
                    };
                    let path = dir.join("checkpoint.bin");
                    // a checkpoint of other parameters, another format or other code (source
                    // hash) is not continued: the run starts again
                    let resumed = hbsfrac::checkpoint::read(&path)
                        .ok()
                        .filter(|c| c.snapshot.params == p)
                        .filter(|c| {
                            let mine = c.is_this_build();
                            if !mine {
                                eprintln!(
                                    "{name}: its checkpoint was written by a build of other sources ({}); starting the run again",
                                    or_none(&c.source)
                                );
                            }
                            mine
                        });
                    let (sim, next) = match resumed {
                        Some(c) => {
                            eprintln!("{name}: continuing from its checkpoint");
                            (Simulation::from_snapshot(c.snapshot)?, c.next)
                        }
                        None => {
                            let sim = Simulation::with_options(p, o)?;
                            let next = sim.scene_time() + every;
                            (sim, next)
                        }
                    };
                    let checkpoint = Some((every, next, path.clone()));
                    let mut w = Watch::new(&sim, checkpoint, Vec::new(), dir.clone());
                    let (sim, s) = run_watched(sim, &mut w, true)?;
                    hbsfrac::io::write_outputs(&dir, &sim, &s)?;
                    if path.exists() {
                        std::fs::remove_file(&path)
                            .map_err(|e| Error::io(path.display().to_string(), e))?;
                    }
                    report(name, &s);
                    Ok(s)
                })();
                if let Err(e) = &r {
                    failed(name, e);
                }
                *slots[k].lock().unwrap() = Some(r);
            });
        }
    });
    slots
        .into_iter()
        .map(|m| m.into_inner().unwrap().expect("every job ran"))
        .collect()
}

fn cmd_study(a: StudyArgs) -> Result<(), Error> {
    use hbsfrac::study::{fit_exponential, fit_linear3, kirsch, Row, Study};
    let which: Study = a.which.parse()?;
    // what the study sets at each of its points is not taken from the flags
    let fixed = [
        ("--sh", a.p.sh.is_some()),
        ("--sigma-x", a.p.sigma_x.is_some()),
        ("--sigma-y", a.p.sigma_y.is_some()),
        ("--rate", a.p.rate.is_some()),
        ("--rate-schedule", a.p.rate_schedule.is_some()),
        ("--seed", a.p.seed.is_some()),
    ];
    if let Some((flag, _)) = fixed.iter().find(|f| f.1) {
        return Err(Error::param(
            flag,
            "given",
            "not a flag of `study`: the study sets Sh, sigma_x, sigma_y and the rate at each of \
             its points (SPEC section 4; --rate-scale scales the rates) and the seeds by --seeds \
             and --first-seed; use `hbsfrac run` for other values",
        ));
    }
    only_scene(
        &a.p,
        SceneKind::Hf,
        "hf: the studies are of the hydraulic-fracturing scene",
    )?;
    let base = resolve(&a.p)?;
    if !base.hf.rate_schedule.is_empty() {
        return Err(Error::param(
            "hf.rate_schedule",
            format!("{} points", base.hf.rate_schedule.len()),
            "empty in a study: each point injects at its own constant rate",
        ));
    }
    if !(a.rate_scale.is_finite() && a.rate_scale > 0.0 && a.rate_scale <= 1e6) {
        return Err(Error::param(
            "--rate-scale",
            a.rate_scale,
            "must be a finite number in (0, 1e6]",
        ));
    }
    let every = checkpoint_interval(a.checkpoint_every)?;
    if !(1..=1000).contains(&a.seeds) {
        return Err(Error::param("--seeds", a.seeds, "an integer in [1, 1000]"));
    }
    let Some(last) = a.first_seed.checked_add(a.seeds - 1) else {
        return Err(Error::param(
            "--first-seed",
            a.first_seed,
            format!(
                "at most {} with --seeds {}",
                u64::MAX - (a.seeds - 1),
                a.seeds
            ),
        ));
    };
    let runs = which.runs(&base, a.first_seed..=last, a.rate_scale, &a.step_factors)?;
    // every run's parameters checked before any runs (a per-point value may not suit them)
    for p in &runs {
        p.validate()?;
    }
    // the folder made (and found writable) once the command is known to be good
    hbsfrac::io::check_writable(&a.out)?;
    let named: Vec<(String, Params)> = runs
        .into_iter()
        .map(|p| {
            (
                format!(
                    "sh{}_sx{:e}_sy{:e}_q{:e}_seed{}",
                    p.sample.hydrate_saturation,
                    p.hf.sigma_x,
                    p.hf.sigma_y,
                    p.hf.injection_rate,
                    p.seed
                ),
                p,
            )
        })
        .collect();
    eprintln!("{} study: {} runs", which.name(), named.len());
    let names: Vec<String> = named.iter().map(|(n, _)| n.clone()).collect();
    let results = run_jobs(
        named,
        &opts(&a.p),
        &a.out.join("runs"),
        a.jobs,
        every,
        |name, s| {
            let h = s.hf.as_ref().unwrap();
            eprintln!(
                "{name}: breakdown {} Pb {} ({} cracks, {:.0} s)",
                h.breakdown,
                h.breakdown_pressure_pa
                    .map(|v| format!("{:.4} MPa", v / 1e6))
                    .unwrap_or("-".into()),
                s.cracks.total,
                s.wall_time_s
            );
            for w in &s.warnings {
                eprintln!("{name}: warning: {w}");
            }
        },
    );
    let (done, failed) = split_results(results, names.into_iter().map(|n| (n, ())));
    let rows: Vec<Row> = done.iter().map(|(_, s)| Row::of(s)).collect();
    let mut csv = String::from(Row::HEADER);
    csv.push('\n');
    for r in &rows {
        csv.push_str(&r.csv());
        csv.push('\n');
    }
    hbsfrac::io::write_atomic(&a.out.join("study.csv"), csv.as_bytes())?;
    // fits over the runs that broke down
    let broke: Vec<&Row> = rows.iter().filter(|r| r.breakdown).collect();
    let sigma_t = |sh: f64| a.sigma_t_a * (a.sigma_t_b * sh).exp();
    let mut md = format!(
        "# {} study\n\n{} runs, {} broke down.\n\n",
        which.name(),
        rows.len(),
        broke.len()
    );
    if a.rate_scale != 1.0 {
        md.push_str(&format!(
            "The study's injection rates are multiplied by {} (`--rate-scale`).\n\n",
            a.rate_scale
        ));
    }
    if !a.step_factors.is_empty() {
        let pts = which.points();
        let each: Vec<String> = pts
            .iter()
            .zip(&a.step_factors)
            .map(|(&(sh, sx, _, q), f)| match which {
                Study::Saturation => format!("{f} at Sh = {sh}"),
                Study::Stress => format!("{f} at sigma_x = {} MPa", sx / 1e6),
                Study::Rate => format!("{f} at Q = {:e} m^3/s", q * a.rate_scale),
            })
            .collect();
        md.push_str(&format!(
            "Density scaling's step factor per point (`--step-factors`): {}.\n\n",
            each.join(", ")
        ));
    }
    md.push_str("| Sh | sigma_x (MPa) | sigma_y (MPa) | Q (m^3/s) | seed | breakdown | Pb (MPa) | peak (MPa) | Kirsch (MPa) | cracks | tensile | shear | s_s | s_h | h_h | extent (mm) | from the hole (mm) | end |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {} | {:e} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {} |\n",
            r.hydrate_saturation,
            r.sigma_x_pa / 1e6,
            r.sigma_y_pa / 1e6,
            r.injection_rate_m3s,
            r.seed,
            r.breakdown,
            r.breakdown_pressure_pa
                .map(|v| format!("{:.3}", v / 1e6))
                .unwrap_or("-".into()),
            r.peak_pressure_pa / 1e6,
            kirsch(sigma_t(r.measured_saturation), r.sigma_x_pa, r.sigma_y_pa) / 1e6,
            r.cracks_total,
            r.cracks_tensile,
            r.cracks_shear,
            r.cracks_ss,
            r.cracks_sh,
            r.cracks_hh,
            r.fracture_extent_m * 1e3,
            r.fracture_connected_extent_m * 1e3,
            r.end_reason
        ));
    }
    let pts: Vec<(f64, f64)> = broke
        .iter()
        .map(|r| (r.measured_saturation, r.breakdown_pressure_pa.unwrap()))
        .collect();
    match fit_exponential(&pts) {
        Some((fa, fb)) if which == Study::Saturation => md.push_str(&format!(
            "\nFit: Pb = {:.4} MPa * exp({:.4} * Sh)\n",
            fa / 1e6,
            fb
        )),
        _ => {}
    }
    let kp: Vec<([f64; 3], f64)> = broke
        .iter()
        .map(|r| {
            let (s1, s2) = if r.sigma_x_pa >= r.sigma_y_pa {
                (r.sigma_x_pa, r.sigma_y_pa)
            } else {
                (r.sigma_y_pa, r.sigma_x_pa)
            };
            (
                [sigma_t(r.measured_saturation), s1, s2],
                r.breakdown_pressure_pa.unwrap(),
            )
        })
        .collect();
    match fit_linear3(&kp) {
        Some(c) => md.push_str(&format!(
            "\nFit: Pb = {:.4}*sigma_t + {:.4}*sigma_1 + {:.4}*sigma_2 (classical Kirsch: 1, -1, 3)\n",
            c[0], c[1], c[2]
        )),
        None => md.push_str(
            "\nKirsch-form fit: not determined by this study alone (sigma_t, sigma_1 and sigma_2 do not vary independently over its runs that broke down)\n",
        ),
    }
    md.push_str(&format!(
        "\nsigma_t(Sh) = {:.4} MPa * exp({:.4} * Sh), the model's Brazilian calibration (docs/calibration.md)\n",
        a.sigma_t_a / 1e6,
        a.sigma_t_b
    ));
    let (label, xs): (&str, Vec<f64>) = match which {
        Study::Saturation => (
            "hydrate saturation Sh",
            rows.iter().map(|r| r.measured_saturation).collect(),
        ),
        Study::Stress => (
            "sigma_x (MPa)",
            rows.iter().map(|r| r.sigma_x_pa / 1e6).collect(),
        ),
        Study::Rate => (
            "injection rate (1e-7 m^3/s)",
            rows.iter().map(|r| r.injection_rate_m3s / 1e-7).collect(),
        ),
    };
    let plot_pts: Vec<(f64, Option<f64>, f64, f64)> = rows
        .iter()
        .zip(&xs)
        .map(|(r, &x)| {
            (
                x,
                r.breakdown_pressure_pa,
                r.peak_pressure_pa,
                kirsch(sigma_t(r.measured_saturation), r.sigma_x_pa, r.sigma_y_pa),
            )
        })
        .collect();
    let fit = if which == Study::Saturation {
        fit_exponential(&pts)
    } else {
        None
    };
    md.push_str(&failed.markdown());
    hbsfrac::io::write_atomic(&a.out.join("study.md"), md.as_bytes())?;
    println!("{md}");
    if !rows.is_empty() {
        hbsfrac::io::write_png_atomic(&a.out.join("study.png"), |p| {
            hbsfrac::plot::study(p, label, &plot_pts, fit)
        })?;
    }
    failed.result()
}

fn cmd_bench(a: BenchArgs) -> Result<(), Error> {
    match a.which.as_str() {
        "dem" => {
            let mut p = resolve(&a.p)?;
            if a.p.sh.is_none() {
                p.sample.hydrate_saturation = 0.55;
            }
            let s = hbsfrac::bench::dem_throughput(&p, a.size, a.steps, !a.p.no_cache)?;
            println!("{}", serde_json::to_string(&s).unwrap());
            Ok(())
        }
        "stability" => {
            let mut rows = Vec::new();
            for (case, what, p) in hbsfrac::bench::stability_cases() {
                let r = hbsfrac::bench::run_stability_case(case, what, p);
                println!("{}", serde_json::to_string(&r).unwrap());
                rows.push(r);
            }
            let text = serde_json::to_string_pretty(&rows).unwrap();
            let out = a
                .out
                .unwrap_or_else(|| PathBuf::from("docs/bench/stability.json"));
            hbsfrac::io::write_atomic(&out, text.as_bytes())?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        "accuracy" => bench_accuracy(a),
        "lammps-2d" => bench_lammps(a),
        "main" => bench_main(a),
        other => Err(Error::param(
            "bench",
            other,
            "one of: dem, stability, accuracy, lammps-2d, main",
        )),
    }
}

/// The wall time the main job may take through breakdown (issue 5).
const MAIN_JOB_TARGET_S: f64 = 60.0;

/// Whether the parameters `p` are the main job's (the embedded defaults), the thread count
/// aside (it changes no result).
fn is_main_job(p: &Params) -> Result<bool, Error> {
    let mut main_job = resolve(&ParamArgs::default())?;
    main_job.numerics.threads = p.numerics.threads;
    Ok(*p == main_job)
}

/// `bench main`: the main job (or the run the flags give) timed from start to its outputs
/// written, through `hbsfrac run`'s own [`run_job`] (the sample from the cache unless
/// --no-cache; no progress bar and no table printed), and whether it went through breakdown within
/// [`MAIN_JOB_TARGET_S`]. The target is the main job's: for another run the report says so
/// and leaves the verdict on it out, and such a run needs its own --out (the default file
/// holds the main job's).
fn bench_main(a: BenchArgs) -> Result<(), Error> {
    let started = std::time::Instant::now();
    let p = resolve(&a.p)?;
    let is_main = is_main_job(&p)?;
    let out = match (&a.out, is_main) {
        (Some(f), _) => f.clone(),
        (None, true) => PathBuf::from("docs/bench/main.json"),
        (None, false) => {
            return Err(Error::param(
                "--out",
                "not given",
                "a file for the report of a run other than the main job (the default, \
                 docs/bench/main.json, holds the main job's: `hbsfrac bench main` with no \
                 scene flags)",
            ))
        }
    };
    // where the report and the run's outputs go is checked before the run
    hbsfrac::io::check_writable(&a.run_out)?;
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        hbsfrac::io::check_writable(d)?;
    }
    // quiet: no progress bar and no table; the warnings are printed
    let s = run_job(p, &opts(&a.p), None, Vec::new(), &a.run_out, true)?;
    let wall = started.elapsed().as_secs_f64();
    let hf = s.hf.as_ref();
    let breakdown = hf.is_some_and(|h| h.breakdown);
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_default();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let threads = s.provenance.threads;
    let sample = if s.sample.from_cache {
        "the sample from the cache"
    } else {
        "the sample prepared in the run"
    };
    let how = format!("{threads} thread(s) on {cores} core(s), {sample}");
    let what = if is_main {
        "The main job"
    } else {
        "This run (not the main job, whose parameters are the embedded defaults)"
    };
    let within = is_main.then_some(breakdown && wall <= MAIN_JOB_TARGET_S);
    let verdict = match (hf, breakdown) {
        (None, _) => format!("{what} is not an hf run: no breakdown to time"),
        (Some(h), false) => format!(
            "{what} did not break down (end: {} at {:.4e} s of injection; peak {:.4e} Pa, \
             final {:.4e} Pa); it ran to its outputs in {wall:.1} s ({how}){}",
            h.end_reason.map_or("-", |r| r.name()),
            h.injection_time_s,
            h.peak_pressure_pa,
            h.final_pressure_pa,
            if is_main {
                format!(
                    ". The {MAIN_JOB_TARGET_S} s target is for a run through breakdown \
                     (docs/fluid.md: at the default k0 = 1e-13 the default scene leaks off)"
                )
            } else {
                String::new()
            }
        ),
        (Some(_), true) => format!(
            "{what} ran through breakdown to its outputs in {wall:.1} s ({how}){}",
            match within {
                Some(true) => format!(", within the {MAIN_JOB_TARGET_S} s target"),
                Some(false) => format!(", over the {MAIN_JOB_TARGET_S} s target"),
                None => String::new(),
            }
        ),
    };
    let report = serde_json::json!({
        "bench": "main",
        "main_job": is_main,
        "scene": s.scene,
        "params": a.p.params.as_ref().map(|f| f.display().to_string()),
        "preset": s.params.preset,
        "seed": s.seed,
        "threads": threads,
        "cores": cores,
        "cpu": cpu,
        "sample_from_cache": s.sample.from_cache,
        "particles": s.particles,
        "cycles": s.steps,
        "simulated_time_s": s.simulated_time_s,
        "wall_time_s": wall,
        "run_wall_time_s": s.wall_time_s,
        "setup_time_s": s.setup_time_s,
        "breakdown": breakdown,
        "breakdown_pressure_pa": hf.and_then(|h| h.breakdown_pressure_pa),
        "breakdown_time_s": hf.and_then(|h| h.breakdown_time_s),
        "peak_pressure_pa": hf.map(|h| h.peak_pressure_pa),
        "final_pressure_pa": hf.map(|h| h.final_pressure_pa),
        "target_wall_time_s": MAIN_JOB_TARGET_S,
        "through_breakdown_within_target": within,
        "verdict": verdict,
        "state_hash": s.state_hash,
        "profile": s.profile,
        "warnings": s.warnings,
        "commit": s.provenance.commit,
    });
    hbsfrac::io::write_atomic(
        &out,
        (serde_json::to_string_pretty(&report).unwrap() + "\n").as_bytes(),
    )?;
    eprintln!("{verdict}");
    eprintln!("wrote {} and {}", out.display(), a.run_out.display());
    println!("{}", serde_json::to_string(&report).unwrap());
    Ok(())
}

fn bench_lammps(a: BenchArgs) -> Result<(), Error> {
    use hbsfrac::bench::lammps;
    if !["N4000", "N20000"].contains(&a.tag.as_str()) {
        return Err(Error::param("tag", &a.tag, "N4000 or N20000"));
    }
    if !(1..=50).contains(&a.rounds) {
        return Err(Error::param("rounds", a.rounds, "1 to 50"));
    }
    if !a.no_check {
        let c = lammps::check(&a.dir, "N4000", a.bonded)?;
        eprintln!(
            "trajectory against LAMMPS's reference (N4000, {}, {} steps; relative differences):",
            if a.bonded { "bonded" } else { "plain" },
            c.steps
        );
        eprintln!("  step  KE           rot KE       contacts     bond E       y_cm");
        for p in &c.points {
            eprintln!(
                "  {:5} {:.3e}    {:.3e}    {:.3e}    {:.3e}    {:.3e}   ({} contacts; LAMMPS {})",
                p.step,
                p.ke_rel,
                p.erot_rel,
                p.contacts_rel,
                p.ebond_rel,
                p.ycm_rel,
                p.hbsfrac.contacts,
                p.lammps.contacts
            );
        }
        if let Some(d) = &c.dump {
            eprintln!(
                "  final state: positions within {:.2e} of the smallest radius; velocity, spin, force \
                 within {:.2e}, {:.2e}, {:.2e} of their RMS",
                d.position_over_rmin, d.velocity_over_rms, d.omega_over_rms, d.force_over_rms
            );
        }
        println!("{}", serde_json::to_string(&c).unwrap());
    }
    let threads = a.p.threads.unwrap_or(1);
    let mut runs = Vec::new();
    for k in 0..a.rounds {
        let t = lammps::timed(&a.dir, &a.tag, a.bonded, a.steps, threads)?;
        let l = if a.lammps {
            let l = lammps::run_lammps(&a.dir, &a.tag, a.bonded, a.steps, threads)?;
            eprintln!(
                "round {}: hbsfrac {:.3e} particle-steps/s, LAMMPS {:.3e}: ratio {:.2}",
                k + 1,
                t.particle_steps_per_s,
                l,
                t.particle_steps_per_s / l
            );
            Some(l)
        } else {
            None
        };
        runs.push((t, l));
    }
    let t = lammps::summarise(runs)?;
    if let (Some(l), Some(r), true) = (
        t.lammps_particle_steps_per_s,
        t.ratio_to_lammps,
        a.rounds > 1,
    ) {
        eprintln!(
            "medians over {} rounds: hbsfrac {:.3e}, LAMMPS {:.3e}, ratio {:.2}",
            a.rounds, t.particle_steps_per_s, l, r
        );
    }
    println!("{}", serde_json::to_string(&t).unwrap());
    Ok(())
}

fn bench_accuracy(a: BenchArgs) -> Result<(), Error> {
    use hbsfrac::bench::accuracy as acc;
    let all = acc::points();
    let mut which = vec![0usize];
    if a.points.is_empty() {
        which.extend(1..all.len());
    } else {
        // the named points first, the reference last (another process may be running it)
        which.clear();
        for name in &a.points {
            let k = all.iter().position(|p| p.name == name).ok_or_else(|| {
                let known: Vec<&str> = all.iter().map(|p| p.name).collect();
                Error::param("points", name, format!("one of: {}", known.join(", ")))
            })?;
            if !which.contains(&k) {
                which.push(k);
            }
        }
        if !which.contains(&0) {
            which.push(0);
        }
    }
    for &sh in &a.saturations {
        if !(0.0..=hbsfrac::params::SH_MAX).contains(&sh) {
            return Err(Error::param(
                "saturations",
                sh,
                format!("each in [0, {}]", hbsfrac::params::SH_MAX),
            ));
        }
    }
    if !(1..=100).contains(&a.seeds) {
        return Err(Error::param("seeds", a.seeds, "an integer in [1, 100]"));
    }
    let jobs = acc::jobs(&which, &a.saturations, a.seeds, &a.runs);
    let workers = if a.jobs == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        a.jobs
    };
    eprintln!(
        "accuracy: {} points x {} saturations x {} seeds = {} runs on {workers} workers (results kept in {})",
        which.len(),
        a.saturations.len(),
        a.seeds,
        jobs.len(),
        a.runs.display()
    );
    let done = std::sync::atomic::AtomicUsize::new(0);
    let report_only = a.report_only;
    let results = acc::run_jobs(&jobs, workers, !report_only, &|j, r| {
        if report_only && r.is_err() {
            return;
        }
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        match r {
            Ok(r) => eprintln!(
                "[{n}/{}] {} Sh {} seed {}: Pb {} cracks {} ({} steps, {:.1} s CPU)",
                jobs.len(),
                r.point,
                r.hydrate_saturation,
                r.seed,
                r.breakdown_pressure_pa
                    .map(|v| format!("{:.4} MPa", v / 1e6))
                    .unwrap_or("-".into()),
                r.cracks,
                r.steps,
                r.cpu_time_s
            ),
            Err(e) => eprintln!(
                "[{n}/{}] {} Sh {} seed {}: failed: {e}",
                jobs.len(),
                all[j.point].name,
                j.params.sample.hydrate_saturation,
                j.params.seed
            ),
        }
    });
    let mut ok = Vec::new();
    let mut failed = 0;
    for r in results {
        match r {
            Ok(r) => ok.push(r),
            Err(_) => failed += 1,
        }
    }
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let report = acc::report(&command, a.seeds, &ok);
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("docs/bench/accuracy.json"));
    hbsfrac::io::write_atomic(
        &out,
        serde_json::to_string_pretty(&report).unwrap().as_bytes(),
    )?;
    if let Some(dir) = a.figure.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), e))?;
    }
    hbsfrac::plot::pareto(&a.figure, &report)?;
    println!("{}", acc::table(&report));
    eprintln!("wrote {} and {}", out.display(), a.figure.display());
    if failed > 0 && !report_only {
        return Err(Error::Data {
            path: a.runs.display().to_string(),
            what: format!("{failed} runs failed (listed above); the report leaves them out"),
        });
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        None => cmd_run(RunArgs {
            p: ParamArgs::default(),
            out: PathBuf::from("out"),
            scene_file: None,
            quiet: false,
            print_params: false,
            print_scene: false,
            checkpoint_every: None,
            checkpoint: None,
            pictures_at: Vec::new(),
        }),
        Some(Cmd::Run(a)) => cmd_run(a),
        Some(Cmd::Calibrate(a)) => cmd_calibrate(a),
        Some(Cmd::Study(a)) => cmd_study(a),
        Some(Cmd::Bench(a)) => cmd_bench(a),
        Some(Cmd::Fmu(a)) => cmd_fmu(a),
        Some(Cmd::Resume(a)) => cmd_resume(a),
        Some(Cmd::Params) => {
            print!("{}", hbsfrac::reference::markdown());
            Ok(())
        }
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_main_job_is_known_by_its_parameters() {
        let main_job = |f: fn(&mut ParamArgs)| {
            let mut a = ParamArgs::default();
            f(&mut a);
            is_main_job(&resolve(&a).unwrap()).unwrap()
        };
        assert!(main_job(|_| {}));
        assert!(
            main_job(|a| a.threads = Some(1)),
            "the thread count changes no result"
        );
        assert!(main_job(|a| a.preset = Some("balanced".into())));
        assert!(
            main_job(|a| a.no_cache = true),
            "the same job, with its sample made anew"
        );
        assert!(!main_job(|a| a.t_max = Some(1e-3)));
        assert!(!main_job(|a| a.preset = Some("fast".into())));
        assert!(!main_job(|a| a.seed = Some(7)));
    }
}

//! `hbsfrac bench lammps-2d` (issue 5): the peer benchmark of `../shared/bench/lammps-2d`, a 2D
//! dry granular pack that LAMMPS runs with `gran/hooke/history`, reproduced through this
//! engine (its broad phase, contact pass and integrator; LAMMPS's law is one more contact
//! law, `model::hooke`, its walls `fix wall/gran`, plus gravity and `fix viscous`), checked
//! against LAMMPS's reference trajectory and timed.
//!
//! The correspondence: LAMMPS's velocity Verlet computes the forces of step n from x_n and the
//! half-kicked velocities v_{n-1/2}; this engine's leapfrog does the same, so the two are the
//! same scheme once the first velocity update is a half step from rest (`World::half_kick`).
//! LAMMPS reports full-step velocities, `v_n = v_{n-1/2} + F_n*dt/(2m)`, computed here from
//! the forces of the cycle.

use crate::engine::World;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::model::hooke::HookeLaw;
use crate::model::{Axis, Kind, Laws, Particles, Wall};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// The benchmark's constants (README of the folder, `common.lmp`).
pub const LAW: HookeLaw = HookeLaw {
    kn: 1.0e8,
    kt: 0.5e8,
    gamma_n: 4.0e5,
    mu: 0.25,
    bond_k: 1.0e8,
};
pub const DENSITY: f64 = 2650.0;
pub const GRAVITY: f64 = 1.0e4;
pub const VISCOUS: f64 = 0.2;
pub const DT: f64 = 9.0e-8;
pub const SKIN: f64 = 5.0e-5;

fn data_err(path: &Path, what: impl Into<String>) -> Error {
    Error::Data {
        path: path.display().to_string(),
        what: what.into(),
    }
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path.display().to_string(), e))
}

/// The start state `bench_<tag>.csv` (and, bonded, `bonds_<tag>.csv`) of `dir` as a world with
/// LAMMPS's law, walls, gravity, viscous damping and time step, at rest.
pub fn load(dir: &Path, tag: &str, bonded: bool) -> Result<World> {
    let path = dir.join(format!("bench_{tag}.csv"));
    let text = read(&path)?;
    let mut lines = text.lines();
    let head = lines.next().ok_or_else(|| data_err(&path, "empty"))?;
    // "# W=0.020705000000000001 H=0.032799999999999996 walls ..."
    let field = |key: &str| -> Result<f64> {
        head.split_whitespace()
            .find_map(|t| t.strip_prefix(key))
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| data_err(&path, format!("no `{key}` in the first line")))
    };
    let (w, h) = (field("W=")?, field("H=")?);
    let mut p = Particles::default();
    for (k, line) in lines.enumerate() {
        if line.starts_with('#') || line.starts_with("id") || line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| data_err(&path, format!("line {}: {e}", k + 2)))?;
        if v.len() != 4 || v[0] as usize != p.len() + 1 {
            return Err(data_err(
                &path,
                format!("line {}: expected id,x,y,r with ids 1, 2, ...", k + 2),
            ));
        }
        p.push(Vec2::new(v[1], v[2]), v[3], DENSITY, Kind::Sediment);
        // LAMMPS's `set density/disc`: rmass = PI*r*r*rho, in that order
        let i = p.len() - 1;
        let m = std::f64::consts::PI * v[3] * v[3] * DENSITY;
        p.mass[i] = m;
        p.inertia[i] = 0.5 * m * v[3] * v[3];
        p.imass[i] = m;
        p.iinertia[i] = p.inertia[i];
    }
    let mut laws = Laws::new(&crate::params::Material::default());
    laws.hooke = Some(LAW);
    let mut world = World::new(p, laws, 1.0, 0.0, SKIN);
    world.fixed_dt = Some(DT);
    world.viscous = VISCOUS;
    world.walls = vec![
        Wall::new(Axis::X, 0.0, 1.0),
        Wall::new(Axis::X, w, -1.0),
        Wall::new(Axis::Y, 0.0, 1.0),
        Wall::new(Axis::Y, h, -1.0),
    ];
    for i in 0..world.p.len() {
        world.p.ext_force[i] = Vec2::new(0.0, -world.p.mass[i] * GRAVITY);
    }
    world.invalidate();
    world.prepare();
    if bonded {
        let path = dir.join(format!("bonds_{tag}.csv"));
        let text = read(&path)?;
        let mut n = 0;
        for (k, line) in text.lines().enumerate() {
            if line.starts_with('#') || line.starts_with("bond") || line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let bad = || data_err(&path, format!("line {}: expected bond,i,j,r0", k + 1));
            if f.len() != 4 {
                return Err(bad());
            }
            let i: u32 = f[1].trim().parse().map_err(|_| bad())?;
            let j: u32 = f[2].trim().parse().map_err(|_| bad())?;
            let r0: f64 = f[3].trim().parse().map_err(|_| bad())?;
            let (a, b) = (i.min(j) - 1, i.max(j) - 1);
            let c = world
                .contacts
                .binary_search_by(|c| (c.i, c.j).cmp(&(a, b)))
                .map_err(|_| {
                    data_err(
                        &path,
                        format!("line {}: {i}-{j} is no neighbour pair", k + 1),
                    )
                })?;
            world.contacts[c].install_spring(&LAW, r0);
            n += 1;
        }
        if n == 0 {
            return Err(data_err(&path, "no bonds"));
        }
    }
    world.half_kick = true;
    Ok(world)
}

/// LAMMPS's thermo quantities at one step.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Thermo {
    pub step: u64,
    pub ke: f64,
    pub erot: f64,
    pub contacts: f64,
    pub ebond: f64,
    pub ycm: f64,
}

/// Full-step state of step n, taken around the cycle that computes the forces of step n.
pub struct FullStep {
    pub pos: Vec<Vec2>,
    pub vel: Vec<Vec2>,
    pub omega: Vec<f64>,
    /// Total force of step n as LAMMPS reports it (contacts, walls, gravity, viscous).
    pub force: Vec<Vec2>,
}

/// Run the cycle of step n and return the full-step state of step n (positions x_n, the
/// velocities v_n, the forces F_n).
pub fn step_full(w: &mut World) -> FullStep {
    let first = w.half_kick;
    let pos = w.p.pos.clone();
    let v_half = w.p.vel.clone();
    let w_half = w.p.omega.clone();
    w.step();
    let hdt = 0.5 * DT;
    let n = w.p.len();
    let mut vel = Vec::with_capacity(n);
    let mut omega = Vec::with_capacity(n);
    let mut force = Vec::with_capacity(n);
    for i in 0..n {
        let f = w.p.force[i] - v_half[i] * w.viscous;
        force.push(f);
        if first {
            // the start state: at rest
            vel.push(v_half[i]);
            omega.push(w_half[i]);
        } else {
            vel.push(v_half[i] + f * (hdt / w.p.mass[i]));
            omega.push(w_half[i] + w.p.moment[i] * (hdt / w.p.inertia[i]));
        }
    }
    FullStep {
        pos,
        vel,
        omega,
        force,
    }
}

/// The thermo quantities of a full step (contacts: pairs with r^2 <= (ri + rj)^2, as LAMMPS's
/// `compute contact/atom`; bond energy K*(r - r0)^2 with LAMMPS's harmonic K = k/2).
pub fn thermo(w: &World, s: &FullStep, step: u64) -> Thermo {
    let p = &w.p;
    let mut t = Thermo {
        step,
        ..Default::default()
    };
    let (mut my, mut m) = (0.0, 0.0);
    for i in 0..p.len() {
        t.ke += 0.5 * p.mass[i] * s.vel[i].norm2();
        t.erot += 0.25 * p.mass[i] * p.radius[i] * p.radius[i] * s.omega[i] * s.omega[i];
        my += p.mass[i] * s.pos[i].y;
        m += p.mass[i];
    }
    t.ycm = my / m;
    for c in &w.contacts {
        let (i, j) = (c.i as usize, c.j as usize);
        let d = s.pos[i] - s.pos[j];
        let rsq = d.norm2();
        let rs = p.radius[i] + p.radius[j];
        if rsq <= rs * rs {
            t.contacts += 1.0;
        }
        if c.model == crate::model::Model::HookeBond {
            let dr = rsq.sqrt() - c.d0;
            t.ebond += c.kbn * dr * dr;
        }
    }
    t
}

/// LAMMPS's thermo lines of a reference log (`Step KinEng c_erdisc v_ncont E_bond v_ycm`).
pub fn read_reference_log(path: &Path) -> Result<Vec<Thermo>> {
    let text = read(path)?;
    let mut out = Vec::new();
    let mut on = false;
    for line in text.lines() {
        if line.trim_start().starts_with("Step") {
            on = true;
            continue;
        }
        if !on {
            continue;
        }
        if line.starts_with("Loop time") {
            break;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if v.len() == 6 {
            out.push(Thermo {
                step: v[0] as u64,
                ke: v[1],
                erot: v[2],
                contacts: v[3],
                ebond: v[4],
                ycm: v[5],
            });
        }
    }
    if out.is_empty() {
        return Err(data_err(path, "no thermo lines after `Step`"));
    }
    Ok(out)
}

/// One reference point: LAMMPS's value, ours, and their relative difference.
#[derive(Clone, Debug, Serialize)]
pub struct Agreement {
    pub step: u64,
    pub lammps: Thermo,
    pub hbsfrac: Thermo,
    pub ke_rel: f64,
    pub erot_rel: f64,
    pub contacts_rel: f64,
    pub ebond_rel: f64,
    pub ycm_rel: f64,
}

/// The final dump against LAMMPS's: the largest differences over all particles.
#[derive(Clone, Debug, Serialize)]
pub struct DumpAgreement {
    /// Largest position difference over the smallest radius.
    pub position_over_rmin: f64,
    /// Largest velocity difference over the RMS velocity (LAMMPS's).
    pub velocity_over_rms: f64,
    pub omega_over_rms: f64,
    pub force_over_rms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub tag: String,
    pub bonded: bool,
    pub steps: u64,
    pub points: Vec<Agreement>,
    pub dump: Option<DumpAgreement>,
    pub max_contacts_rel: f64,
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(a.abs())
    }
}

/// Follow LAMMPS's reference run (`reference/reference_<tag>_b<0|1>_M<steps>.log` and `.dump`)
/// and compare at each of its thermo points and at the end.
pub fn check(dir: &Path, tag: &str, bonded: bool) -> Result<Check> {
    let b = if bonded { 1 } else { 0 };
    let reference = dir.join("reference");
    let logs: Vec<_> = std::fs::read_dir(&reference)
        .map_err(|e| Error::io(reference.display().to_string(), e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n.starts_with(&format!("reference_{tag}_b{b}_M")) && n.ends_with(".log")
            })
        })
        .collect();
    let log = logs
        .first()
        .ok_or_else(|| data_err(&reference, format!("no reference_{tag}_b{b}_M*.log")))?;
    let lref = read_reference_log(log)?;
    let steps = lref.last().unwrap().step;
    let mut w = load(dir, tag, bonded)?;
    let mut points = Vec::new();
    let mut k = 0;
    let mut last = None;
    for n in 0..=steps {
        let s = step_full(&mut w);
        if k < lref.len() && lref[k].step == n {
            let t = thermo(&w, &s, n);
            let l = lref[k];
            points.push(Agreement {
                step: n,
                lammps: l,
                hbsfrac: t,
                ke_rel: rel(t.ke, l.ke),
                erot_rel: rel(t.erot, l.erot),
                contacts_rel: rel(t.contacts, l.contacts),
                ebond_rel: rel(t.ebond, l.ebond),
                ycm_rel: rel(t.ycm, l.ycm),
            });
            k += 1;
        }
        if n == steps {
            last = Some(s);
        }
    }
    let dump_path = log.with_extension("dump");
    let dump = match (std::fs::read_to_string(&dump_path), last) {
        (Ok(text), Some(s)) => Some(compare_dump(&dump_path, &text, &w, &s)?),
        _ => None,
    };
    let max_contacts_rel = points.iter().map(|p| p.contacts_rel).fold(0.0, f64::max);
    Ok(Check {
        tag: tag.into(),
        bonded,
        steps,
        points,
        dump,
        max_contacts_rel,
    })
}

fn compare_dump(path: &Path, text: &str, w: &World, s: &FullStep) -> Result<DumpAgreement> {
    let mut rows = Vec::new();
    let mut on = false;
    for line in text.lines() {
        if line.starts_with("ITEM: ATOMS") {
            on = true;
            continue;
        }
        if on {
            let v: Vec<f64> = line
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            if v.len() == 8 {
                rows.push(v);
            }
        }
    }
    if rows.len() != w.p.len() {
        return Err(data_err(
            path,
            format!("{} atoms in the dump, {} here", rows.len(), w.p.len()),
        ));
    }
    let rmin = w.p.radius.iter().cloned().fold(f64::MAX, f64::min);
    let rms = |f: &dyn Fn(&Vec<f64>) -> f64| {
        (rows.iter().map(|r| f(r) * f(r)).sum::<f64>() / rows.len() as f64).sqrt()
    };
    let (vr, wr, fr) = (
        rms(&|r| r[3].hypot(r[4])),
        rms(&|r| r[5]),
        rms(&|r| r[6].hypot(r[7])),
    );
    let mut out = DumpAgreement {
        position_over_rmin: 0.0,
        velocity_over_rms: 0.0,
        omega_over_rms: 0.0,
        force_over_rms: 0.0,
    };
    for r in &rows {
        let i = r[0] as usize - 1;
        let dx = (s.pos[i] - Vec2::new(r[1], r[2])).norm();
        let dv = (s.vel[i] - Vec2::new(r[3], r[4])).norm();
        let dw = (s.omega[i] - r[5]).abs();
        let df = (s.force[i] - Vec2::new(r[6], r[7])).norm();
        out.position_over_rmin = out.position_over_rmin.max(dx / rmin);
        out.velocity_over_rms = out.velocity_over_rms.max(dv / vr);
        out.omega_over_rms = out.omega_over_rms.max(dw / wr);
        out.force_over_rms = out.force_over_rms.max(df / fr);
    }
    Ok(out)
}

/// The timed run's result (printed as the last line, JSON).
#[derive(Clone, Debug, Serialize)]
pub struct Timed {
    pub bench: &'static str,
    pub tag: String,
    pub bonded: bool,
    pub particles: usize,
    pub threads: usize,
    pub steps: u64,
    pub wall_time_s: f64,
    pub particle_steps_per_s: f64,
    pub rebuilds: u64,
    pub contacts_end: usize,
    /// Neighbour pairs the contact pass evaluates (touching or within the skin) at the end.
    pub neighbour_pairs_end: usize,
    /// LAMMPS's particle-steps per second on the same work in the same invocation
    /// (`--lammps`; threads = MPI ranks), and ours over it.
    pub lammps_particle_steps_per_s: Option<f64>,
    pub ratio_to_lammps: Option<f64>,
    /// Seconds by stage of the cycle over the timed steps.
    pub profile: crate::engine::StageTimes,
    /// The hash of the final state (`World::state_hash`, hex): the same at any thread count
    /// and for any change to the code that keeps the bits.
    pub state_hash: String,
    /// Whether the contact passes prefetched their records after the run's trial of both
    /// (`World::prefetch_choice`; none if the run was too short to decide).
    pub prefetch: Option<bool>,
    /// Each round of a run in rounds (`--rounds R`: hbsfrac, then LAMMPS, R times in turn),
    /// in order. With more than one, `particle_steps_per_s`, `lammps_particle_steps_per_s`
    /// and `ratio_to_lammps` above are the medians over the rounds (the ratio: of the
    /// rounds' own ratios, each of two runs made one after the other), `wall_time_s` is the
    /// median rate's, and the profile is that of the round nearest it.
    pub rounds: Vec<Round>,
}

/// One round of a run in rounds: both programs' throughput, one run each, one after the
/// other.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Round {
    pub particle_steps_per_s: f64,
    pub lammps_particle_steps_per_s: Option<f64>,
    pub ratio_to_lammps: Option<f64>,
}

/// The median of `v` (the mean of the two middle values for an even count; NaN for none).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// The timed run `runs` made in rounds (each [`timed`]'s result with its round's LAMMPS
/// throughput, if LAMMPS ran), summarised as [`Timed::rounds`] says. Every round must end
/// in the same state (the same hash): a round that does not is an error, since the runs are
/// deterministic.
pub fn summarise(runs: Vec<(Timed, Option<f64>)>) -> Result<Timed> {
    let first = runs
        .first()
        .ok_or_else(|| data_err(Path::new("rounds"), "no round was run"))?;
    let hash = first.0.state_hash.clone();
    if let Some((t, _)) = runs.iter().find(|(t, _)| t.state_hash != hash) {
        return Err(data_err(
            Path::new("rounds"),
            format!(
                "the rounds ended in different states ({} and {}): the run is not deterministic",
                hash, t.state_hash
            ),
        ));
    }
    let rounds: Vec<Round> = runs
        .iter()
        .map(|(t, l)| Round {
            particle_steps_per_s: t.particle_steps_per_s,
            lammps_particle_steps_per_s: *l,
            ratio_to_lammps: l.map(|l| t.particle_steps_per_s / l),
        })
        .collect();
    let ours = median(
        &rounds
            .iter()
            .map(|r| r.particle_steps_per_s)
            .collect::<Vec<_>>(),
    );
    let theirs: Vec<f64> = rounds
        .iter()
        .filter_map(|r| r.lammps_particle_steps_per_s)
        .collect();
    let ratios: Vec<f64> = rounds.iter().filter_map(|r| r.ratio_to_lammps).collect();
    let nearest = runs
        .iter()
        .min_by(|a, b| {
            let d = |t: &Timed| (t.particle_steps_per_s - ours).abs();
            d(&a.0).total_cmp(&d(&b.0))
        })
        .map(|(t, _)| t.clone())
        .expect("at least one round");
    Ok(Timed {
        wall_time_s: nearest.particles as f64 * nearest.steps as f64 / ours,
        particle_steps_per_s: ours,
        lammps_particle_steps_per_s: (!theirs.is_empty()).then(|| median(&theirs)),
        ratio_to_lammps: (!ratios.is_empty()).then(|| median(&ratios)),
        rounds,
        ..nearest
    })
}

/// Time `steps` cycles of the benchmark (set-up excluded, as LAMMPS's loop time).
pub fn timed(dir: &Path, tag: &str, bonded: bool, steps: u64, threads: usize) -> Result<Timed> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if threads > 0 {
        b = b.num_threads(threads);
    }
    let pool = b.build().map_err(|e| Error::Data {
        path: "threads".into(),
        what: e.to_string(),
    })?;
    pool.install(|| {
        let mut w = load(dir, tag, bonded)?;
        let r0 = w.rebuilds;
        w.times = Default::default();
        let t0 = Instant::now();
        for _ in 0..steps {
            w.step();
        }
        let dt = t0.elapsed().as_secs_f64();
        let touching = w.contacts.iter().filter(|c| c.fn_ != 0.0).count();
        Ok(Timed {
            bench: "lammps-2d",
            tag: tag.into(),
            bonded,
            particles: w.p.len(),
            threads: pool.current_num_threads(),
            steps,
            wall_time_s: dt,
            particle_steps_per_s: w.p.len() as f64 * steps as f64 / dt,
            rebuilds: w.rebuilds - r0,
            contacts_end: touching,
            neighbour_pairs_end: w.contacts.len(),
            lammps_particle_steps_per_s: None,
            ratio_to_lammps: None,
            profile: w.times,
            state_hash: format!("{:016x}", w.state_hash()),
            prefetch: w.prefetch_choice(),
            rounds: Vec::new(),
        })
    })
}

/// LAMMPS's own run of the same work, in the same invocation: `lmp` (with `ranks` > 1, under
/// `mpirun -np ranks`) on the folder's input; its throughput from the "Loop time" line, as the
/// folder's README defines it (N*M over the loop time, set-up excluded).
pub fn run_lammps(dir: &Path, tag: &str, bonded: bool, steps: u64, ranks: usize) -> Result<f64> {
    let input = if bonded {
        "in.bench_bonded.lmp"
    } else {
        "in.bench.lmp"
    };
    let log = std::env::temp_dir().join(format!(
        "hbsfrac-lammps-{}-{tag}-{bonded}.log",
        std::process::id()
    ));
    let lmp_args = [
        "-in".to_string(),
        input.to_string(),
        "-var".into(),
        "tag".into(),
        tag.into(),
        "-var".into(),
        "M".into(),
        steps.to_string(),
        "-screen".into(),
        "none".into(),
        "-log".into(),
        log.display().to_string(),
    ];
    let mut cmd = if ranks > 1 {
        let mut c = std::process::Command::new("mpirun");
        c.args(["--allow-run-as-root", "-np", &ranks.to_string(), "lmp"]);
        c
    } else {
        std::process::Command::new("lmp")
    };
    cmd.args(lmp_args).current_dir(dir);
    let out = cmd.output().map_err(|e| Error::Data {
        path: "lmp".into(),
        what: format!(
            "cannot run LAMMPS ({e}); install it with `apt-get install -y lammps openmpi-bin`"
        ),
    })?;
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    let _ = std::fs::remove_file(&log);
    if !out.status.success() {
        return Err(Error::Data {
            path: "lmp".into(),
            what: format!(
                "LAMMPS failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .chain(text.lines().rev().take(5))
                    .collect::<Vec<_>>()
                    .join(" | ")
            ),
        });
    }
    // "Loop time of 1.022 on 1 procs for 2000 steps with 4000 atoms"
    let line = text
        .lines()
        .find(|l| l.starts_with("Loop time of"))
        .ok_or_else(|| data_err(&log, "no `Loop time` line in LAMMPS's log"))?;
    let w: Vec<&str> = line.split_whitespace().collect();
    let (t, m, n): (f64, f64, f64) = match (
        w.get(3).and_then(|x| x.parse().ok()),
        w.get(8).and_then(|x| x.parse().ok()),
        w.get(11).and_then(|x| x.parse().ok()),
    ) {
        (Some(t), Some(m), Some(n)) => (t, m, n),
        _ => return Err(data_err(&log, format!("cannot read `{line}`"))),
    };
    Ok(n * m / t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rate: f64, hash: &str) -> Timed {
        Timed {
            bench: "lammps-2d",
            tag: "N4000".into(),
            bonded: false,
            particles: 4000,
            threads: 1,
            steps: 100,
            wall_time_s: 4e5 / rate,
            particle_steps_per_s: rate,
            rebuilds: 0,
            contacts_end: 0,
            neighbour_pairs_end: 0,
            lammps_particle_steps_per_s: None,
            ratio_to_lammps: None,
            profile: Default::default(),
            state_hash: hash.into(),
            prefetch: None,
            rounds: Vec::new(),
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn rounds_give_the_medians_and_the_median_of_the_paired_ratios() {
        // the machine's speed drifts: round 2 is slow for both programs
        let runs = vec![
            (run(20e6, "a"), Some(10e6)),
            (run(10e6, "a"), Some(4e6)),
            (run(22e6, "a"), Some(10e6)),
        ];
        let t = summarise(runs).unwrap();
        assert_eq!(t.particle_steps_per_s, 20e6);
        assert_eq!(t.lammps_particle_steps_per_s, Some(10e6));
        // ratios 2.0, 2.5, 2.2: their median, not the ratio of the medians
        assert_eq!(t.ratio_to_lammps, Some(2.2));
        assert_eq!(t.rounds.len(), 3);
        assert_eq!(t.wall_time_s, 4e5 / 20e6);
        // rounds that end in different states are refused
        let bad = vec![(run(1e6, "a"), None), (run(1e6, "b"), None)];
        assert!(summarise(bad).is_err());
        // one round without LAMMPS: our rate, no ratio
        let one = summarise(vec![(run(5e6, "a"), None)]).unwrap();
        assert_eq!(one.particle_steps_per_s, 5e6);
        assert_eq!(one.ratio_to_lammps, None);
    }
}

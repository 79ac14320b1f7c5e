//! The command line as a user meets it: outputs, the sample cache, and refused input.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hbsfrac"))
}

/// The resolved parameters `hbsfrac ARGS` prints (ARGS ending in `--print-params`).
fn printed_params(args: &[&str]) -> serde_json::Value {
    let o = bin().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hbsfrac-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn brazilian_run_writes_summary_and_reuses_the_cached_sample() {
    let cache = tmp("cache");
    let out1 = tmp("b1");
    let out2 = tmp("b2");
    for out in [&out1, &out2] {
        let st = bin()
            .args(["run", "--scene", "brazilian", "--sh", "0.4", "--seed", "1"])
            .args(["--diameter", "3e-3", "--quiet", "--out"])
            .arg(out)
            .env("HBSFRAC_CACHE_DIR", &cache)
            .status()
            .unwrap();
        assert!(st.success());
    }
    let a = summary(&out1);
    let b = summary(&out2);
    for key in [
        "scene",
        "params",
        "seed",
        "tensile_strength_pa",
        "cracks",
        "particles",
        "steps",
        "wall_time_s",
        "provenance",
    ] {
        assert!(a.get(key).is_some(), "summary lacks {key}");
    }
    for key in ["total", "tensile", "shear", "ss", "sh", "hh"] {
        assert!(a["cracks"].get(key).is_some(), "cracks lack {key}");
    }
    assert_eq!(a["scene"], "brazilian");
    assert_eq!(a["seed"], 1);
    assert!(a["tensile_strength_pa"].as_f64().unwrap() > 0.0);
    assert!(a["cracks"]["total"].as_u64().unwrap() > 0);
    assert_eq!(a["sample"]["from_cache"], false);
    assert_eq!(b["sample"]["from_cache"], true);
    // the cached sample gives the same numbers
    assert_eq!(a["tensile_strength_pa"], b["tensile_strength_pa"]);
    assert_eq!(a["state_hash"], b["state_hash"]);
    let curve = std::fs::read_to_string(out1.join("curve.csv")).unwrap();
    assert!(curve.lines().count() > 10);
    let cracks = std::fs::read_to_string(out1.join("cracks.csv")).unwrap();
    assert_eq!(
        cracks.lines().count() as u64 - 1,
        a["cracks"]["total"].as_u64().unwrap()
    );
}

#[test]
fn biaxial_run_writes_curve_and_peak() {
    let out = tmp("x");
    let st = bin()
        .args([
            "run", "--scene", "biaxial", "--sh", "0.2", "--width", "2e-3",
        ])
        .args([
            "--height",
            "4e-3",
            "--max-strain",
            "0.03",
            "--quiet",
            "--no-cache",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let s = summary(&out);
    assert!(s["peak_deviatoric_stress_pa"].as_f64().unwrap() > 0.0);
    assert!(s["peak_reached"].is_boolean());
    let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    assert!(curve.starts_with("time_s,axial_strain"));
    assert!(curve.lines().count() > 100);
}

fn refused(args: &[&str], needles: &[&str]) {
    let o = bin()
        .args(args)
        .env("HBSFRAC_CACHE_DIR", "off")
        .output()
        .unwrap();
    assert!(!o.status.success(), "{args:?} was accepted");
    let err = String::from_utf8_lossy(&o.stderr);
    for n in needles {
        assert!(err.contains(n), "{args:?}: message `{err}` lacks `{n}`");
    }
}

#[test]
fn bad_input_is_refused_with_field_and_range() {
    refused(
        &["run", "--sh", "0.9"],
        &["sample.hydrate_saturation", "[0, 0.75]"],
    );
    refused(&["run", "--sh", "-0.1"], &["sample.hydrate_saturation"]);
    refused(
        &["run", "--dt-safety", "1.5"],
        &["numerics.dt_safety", "(0, 1]"],
    );
    refused(
        &["run", "--scene", "hf2"],
        &["scene", "hf, brazilian, biaxial"],
    );
    refused(
        &["run", "--set", "material.flat_joint.tensil_strength=3e6"],
        &["tensil_strength", "unknown key"],
    );
    refused(
        &["run", "--set", "material.flat_joint.tensile_strength=-1"],
        &["material.flat_joint.tensile_strength"],
    );
    refused(
        &["run", "--confining", "NaN"],
        &["biaxial.confining_stress"],
    );
    refused(&["run", "--diameter", "1e-4"], &["brazilian.diameter"]);
    refused(
        &["run", "--set", "numerics.density_scaling_quantile=0"],
        &["numerics.density_scaling_quantile", "(0, 1]"],
    );
    // the default preset's density scaling to the slowest grain needs a scaled fluid
    refused(
        &["run", "--set", "fluid.kf_scale=1"],
        &["numerics.density_scaling_quantile", "fluid.kf_scale", "0.5"],
    );
    refused(
        &["study", "rate", "--rate-scale", "-2"],
        &["--rate-scale", "(0, 1e6]"],
    );
    // a value of the wrong type is named by its key, among several --set
    refused(
        &["run", "--set", "fluid.k0=1e-15", "--set", "hf.t_max=abc"],
        &["hf.t_max", "abc", "invalid type"],
    );
    // what a study sets at its points is not a flag of it; its step factors one per point
    let study_cases: [(&[&str], &[&str]); 6] = [
        (&["rate", "--sh", "0.3"], &["--sh", "each of its points"]),
        (&["saturation", "--seed", "4"], &["--seed", "--first-seed"]),
        (
            &["stress", "--scene", "brazilian"],
            &["--scene", "hydraulic-fracturing"],
        ),
        (
            &["rate", "--rate-schedule", "0:1e-7,1:1e-6"],
            &["--rate-schedule"],
        ),
        (
            &["rate", "--step-factors", "10,10"],
            &["--step-factors", "3 values"],
        ),
        (
            &["stress", "--step-factors", "10,0.5,10"],
            &["--step-factors", "[1, 100]"],
        ),
    ];
    for (args, needles) in study_cases {
        let mut all = vec!["study"];
        all.extend_from_slice(args);
        refused(&all, needles);
    }
    // nor is what the calibration sets, or another scene's flag; its seeds count from 1
    let calibration_cases: [(&[&str], &[&str]); 5] = [
        (&["--sh", "0.3"], &["--sh", "--sh-list"]),
        (&["--seed", "2"], &["--seed", "--seeds"]),
        (&["--sigma-x", "1e6"], &["--sigma-x", "an hf flag"]),
        (&["--scene", "biaxial"], &["--scene", "brazilian"]),
        (&["--seeds", "0"], &["--seeds", "[1, 1000]"]),
    ];
    for (args, needles) in calibration_cases {
        let mut all = vec!["calibrate"];
        all.extend_from_slice(args);
        refused(&all, needles);
    }
    // an output folder that cannot be written is refused before the run, not at its end
    refused(
        &["run", "--out", "/proc/hbsfrac-no-such-folder"],
        &["/proc/hbsfrac-no-such-folder"],
    );
    refused(
        &["study", "rate", "--out", "/proc/hbsfrac-no-such-folder"],
        &["/proc/hbsfrac-no-such-folder"],
    );
    // a per-point factor the run's parameters do not allow is refused before any run
    refused(
        &[
            "study",
            "rate",
            "--step-factors",
            "30,10,10",
            "--density-scaling",
            "false",
        ],
        &["numerics.density_scaling_step_factor", "density scaling"],
    );
}

#[test]
fn print_params_shows_the_resolved_set() {
    let v = printed_params(&[
        "run",
        "--sh",
        "0.35",
        "--set",
        "sample.install_stress=2e5",
        "--print-params",
    ]);
    assert_eq!(v["sample"]["hydrate_saturation"], 0.35);
    assert_eq!(v["sample"]["install_stress"], 2e5);
    assert_eq!(v["material"]["flat_joint"]["tensile_strength"], 1.18e6);
}

/// The shipped strength set of docs/calibration.md (examples/strengths_uniform.toml, the
/// defaults before 2026-12-24) is a valid scene file that sets the four strengths it documents
/// and leaves the rest at the defaults.
#[test]
fn the_uniform_strength_set_loads() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/strengths_uniform.toml"
    );
    let v = printed_params(&["run", "--params", file, "--print-params"]);
    let (fj, pb) = (
        &v["material"]["flat_joint"],
        &v["material"]["parallel_bond"],
    );
    assert_eq!(fj["tensile_strength"], 1.5e6);
    assert_eq!(fj["cohesion"], 1.5e6);
    assert_eq!(pb["tensile_strength"], 1.7e7);
    assert_eq!(pb["cohesion"], 1.7e7);
    // the friction angles and everything else stay the defaults
    assert_eq!(fj["friction_angle_deg"], 10.0);
    assert_eq!(pb["friction_angle_deg"], 10.0);
    assert_eq!(v["scene"], "hf");
}

/// Flags override a scene file: `--rate` is a constant rate also where the file has a rate
/// schedule, and `--rate-schedule` replaces the file's.
#[test]
fn a_rate_flag_replaces_a_scene_files_schedule() {
    let dir = tmp("rate_over_schedule");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scene.toml");
    std::fs::write(&file, "[hf]\nrate_schedule = [[0.0, 1e-7], [1.0, 1e-6]]\n").unwrap();
    let file = file.to_str().unwrap();
    let v = printed_params(&["run", "--params", file, "--print-params"]);
    assert_eq!(v["hf"]["rate_schedule"].as_array().unwrap().len(), 2);
    let v = printed_params(&["run", "--params", file, "--rate", "3e-7", "--print-params"]);
    assert_eq!(v["hf"]["injection_rate"], 3e-7);
    assert!(v["hf"]["rate_schedule"].as_array().unwrap().is_empty());
    let v = printed_params(&[
        "run",
        "--params",
        file,
        "--rate-schedule",
        "0:2e-7,2:4e-7,3:5e-7",
        "--print-params",
    ]);
    assert_eq!(v["hf"]["rate_schedule"].as_array().unwrap().len(), 3);
}

/// `examples/paper_tight.toml` is the configuration of docs/studies.md's runs at the paper's
/// rate: the same parameters as the flags its command lines there give.
#[test]
fn the_paper_tight_configuration_is_the_documented_flags() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper_tight.toml");
    let from_file = printed_params(&["run", "--params", file, "--print-params"]);
    let from_flags = printed_params(&[
        "run",
        "--set",
        "fluid.k0=1e-18",
        "--set",
        "hf.breakdown_hold=5e-3",
        "--set",
        "hf.after_breakdown_volume=1e-8",
        "--t-max",
        "0.4",
        "--print-params",
    ]);
    assert_eq!(from_file, from_flags);
    assert_eq!(from_file["fluid"]["k0"], 1e-18);
    // and a study's runs keep it, varying only what the study varies
    let base = hbsfrac::Params::from_file(std::path::Path::new(file)).unwrap();
    let runs = hbsfrac::study::Study::Saturation
        .runs(&base, 1..=2, 1.0, &[])
        .unwrap();
    assert_eq!(runs.len(), 12);
    for r in &runs {
        assert_eq!(r.fluid.k0, 1e-18);
        assert_eq!(r.hf.breakdown_hold, 5e-3);
        assert_eq!(r.hf.after_breakdown_volume, 1e-8);
        assert_eq!(r.hf.t_max, 0.4);
        assert_eq!(r.hf.injection_rate, 5e-7);
    }
}

/// The paper's configuration with the longer step is paper_tight.toml plus the step factor.
#[test]
fn the_paper_step10_configuration_is_paper_tight_with_the_step_factor() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/");
    let fast = format!("{dir}paper_tight_step10.toml");
    let tight = format!("{dir}paper_tight.toml");
    let from_file = printed_params(&["run", "--params", &fast, "--print-params"]);
    let from_flags = printed_params(&[
        "run",
        "--params",
        &tight,
        "--set",
        "numerics.density_scaling_step_factor=10",
        "--print-params",
    ]);
    assert_eq!(from_file, from_flags);
    assert_eq!(from_file["numerics"]["density_scaling_step_factor"], 10.0);
}

/// `hbsfrac run --scene hf` with the study flags writes every output with the keys the
/// summary promises; a run ended by t_max is reported as such.
#[test]
fn hf_run_writes_its_outputs() {
    let out = tmp("hf");
    let st = bin()
        .args(["run", "--scene", "hf", "--sh", "0.3", "--seed", "2"])
        .args(["--sigma-x", "1e6", "--sigma-y", "2e6", "--rate", "1e-4"])
        .args(["--width", "3e-3", "--height", "3e-3", "--t-max", "2e-4"])
        .args(["--preset", "default", "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let a = summary(&out);
    for key in [
        "scene",
        "params",
        "seed",
        "breakdown",
        "breakdown_pressure_pa",
        "breakdown_time_s",
        "cracks",
        "fracture_extent_m",
        "fracture_orientation_deg",
        "injected_volume_m3",
        "particles",
        "steps",
        "wall_time_s",
    ] {
        assert!(a.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(a["scene"], "hf");
    assert_eq!(a["end_reason"], "t-max");
    assert_eq!(a["params"]["hf"]["sigma_y"], 2e6);
    assert_eq!(a["params"]["hf"]["injection_rate"], 1e-4);
    let inj = a["injected_volume_m3"].as_f64().unwrap();
    let t = a["injection_time_s"].as_f64().unwrap();
    // the injection time is the world clock minus its value at the start (round-off ~1e-9)
    assert!((inj - 1e-4 * t).abs() < 1e-6 * inj, "{inj} vs {}", 1e-4 * t);
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let head = ts.lines().next().unwrap();
    for col in [
        "time_s",
        "injection_pressure_pa",
        "injected_volume_m3",
        "cracks_tensile",
        "cracks_hh",
        "ae",
    ] {
        assert!(head.split(',').any(|c| c == col), "timeseries lacks {col}");
    }
    assert!(ts.lines().count() > 10);
    for f in [
        "cracks.csv",
        "ae.csv",
        "particles.vtk",
        "cracks.vtk",
        "network.vtk",
    ] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        if f.ends_with(".vtk") {
            assert!(text.starts_with("# vtk DataFile Version 3.0"), "{f}");
        }
    }
    crack_files_hold_the_cracks(&out, &a);
}

#[test]
fn bench_main_times_a_run_and_says_whether_it_went_through_breakdown() {
    // a small sample that breaks down after about a millisecond of injection (the accuracy
    // benchmark's setting), and the same stopped before it can
    let flags = [
        "--width",
        "4e-3",
        "--height",
        "4e-3",
        "--sh",
        "0.55",
        "--seed",
        "1",
        "--rate",
        "1e-4",
        "--set",
        "fluid.k0=1e-15",
        "--threads",
        "1",
    ];
    let run = |t_max: &str, name: &str| -> (serde_json::Value, serde_json::Value, String) {
        let (json, out) = (tmp(&format!("{name}.json")), tmp(name));
        let o = bin()
            .args(["bench", "main"])
            .args(flags)
            .args(["--t-max", t_max, "--out"])
            .arg(&json)
            .arg("--run-out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        // the last line printed is the same report
        let line = String::from_utf8_lossy(&o.stdout)
            .lines()
            .last()
            .unwrap()
            .to_string();
        assert_eq!(
            serde_json::from_str::<serde_json::Value>(&line).unwrap(),
            report
        );
        (
            report,
            summary(&out),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (r, s, said) = run("0.01", "bench_main_bd");
    assert_eq!(r["bench"], "main");
    assert_eq!(r["main_job"], false, "a 4 mm run is not the main job");
    assert_eq!(r["breakdown"], true);
    assert_eq!(r["target_wall_time_s"], 60.0);
    let wall = r["wall_time_s"].as_f64().unwrap();
    assert!(wall >= r["run_wall_time_s"].as_f64().unwrap() && wall > 0.0);
    // the run's own outputs, and the numbers the report takes from them
    for key in ["breakdown_pressure_pa", "breakdown_time_s", "state_hash"] {
        assert_eq!(r[key], s[key], "{key}");
    }
    assert_eq!(r["cycles"], s["steps"]);
    assert!(said.contains("ran through breakdown"), "{said}");
    // the target is the main job's: no verdict on it for another run
    assert!(r["through_breakdown_within_target"].is_null());
    // the same run as `hbsfrac run` makes
    let plain = tmp("bench_main_run");
    let st = bin()
        .arg("run")
        .args(flags)
        .args(["--t-max", "0.01", "--quiet", "--out"])
        .arg(&plain)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(summary(&plain)["state_hash"], r["state_hash"]);
    let (r, _, said) = run("1e-4", "bench_main_nobd");
    assert_eq!(r["breakdown"], false);
    assert!(r["through_breakdown_within_target"].is_null());
    assert!(said.contains("did not break down"), "{said}");
    // a run other than the main job does not overwrite the main job's report
    refused(
        &["bench", "main", "--t-max", "1e-4"],
        &["--out", "main job"],
    );
}

/// cracks.csv has one row per crack of the summary's count, ae.csv's windows sum to it.
fn crack_files_hold_the_cracks(out: &std::path::Path, a: &serde_json::Value) {
    let total = a["cracks"]["total"].as_u64().unwrap();
    let cracks = std::fs::read_to_string(out.join("cracks.csv")).unwrap();
    let mut lines = cracks.lines();
    assert!(lines.next().unwrap().starts_with("time_s,x_m,y_m"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len() as u64, total);
    let tensile = rows.iter().filter(|r| r.contains(",tensile,")).count() as u64;
    assert_eq!(tensile, a["cracks"]["tensile"].as_u64().unwrap());
    let ae = std::fs::read_to_string(out.join("ae.csv")).unwrap();
    let mut lines = ae.lines();
    assert_eq!(
        lines.next().unwrap(),
        "window_start_s,window_end_s,ae_count"
    );
    let sum: u64 = lines
        .map(|l| l.rsplit(',').next().unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(sum, total);
}

/// A run whose breakdown came too few cycles into the injection for its step factor ends
/// normally, with the warning on stderr and in summary.json.
#[test]
fn a_step_factor_too_long_for_the_injection_is_warned_of() {
    let out = tmp("hf_step_warning");
    let o = bin()
        .args(["run", "--scene", "hf", "--sh", "0", "--rate", "1e-4"])
        .args([
            "--width",
            "4e-3",
            "--height",
            "4e-3",
            "--set",
            "fluid.k0=1e-15",
        ])
        .args(["--set", "numerics.density_scaling_step_factor=10"])
        .args(["--threads", "1", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let a = summary(&out);
    assert_eq!(a["breakdown"], true);
    // the state at breakdown is drawn without --pictures-at or --checkpoint-every
    for f in ["force_chains_breakdown.png", "force_chains_breakdown.vtk"] {
        assert!(out.join(f).exists(), "no {f}");
    }
    assert!(a["cracks"]["total"].as_u64().unwrap() > 0);
    crack_files_hold_the_cracks(&out, &a);
    let n = a["cycles_to_peak"].as_u64().unwrap();
    let w = a["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    let text = w[0].as_str().unwrap();
    assert!(text.contains(&format!(" {n} cycles")), "{text}");
    assert!(err.contains(&format!("warning: {text}")), "stderr: {err}");
}

/// The rate study on 3 mm samples for 5e-5 s into `out`, with `extra` flags.
fn small_rate_study(out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    bin()
        .args(["study", "rate", "--seeds", "1", "--jobs", "2"])
        .args(["--width", "3e-3", "--height", "3e-3", "--t-max", "5e-5"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// `hbsfrac study rate` runs its three runs and writes study.csv with the promised columns,
/// one row per run.
#[test]
fn study_writes_one_row_per_run() {
    let out = tmp("study");
    let study = || {
        let o = small_rate_study(&out, &[]);
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    study();
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "hydrate_saturation",
        "sigma_x_pa",
        "sigma_y_pa",
        "injection_rate_m3s",
        "seed",
        "breakdown",
        "breakdown_pressure_pa",
        "cracks_total",
        "cracks_tensile",
        "cracks_shear",
        "cracks_ss",
        "cracks_sh",
        "cracks_hh",
        "fracture_extent_m",
    ] {
        assert!(head.contains(&col), "study.csv lacks {col}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3);
    let qi = head
        .iter()
        .position(|c| *c == "injection_rate_m3s")
        .unwrap();
    let rates: Vec<f64> = rows.iter().map(|r| r[qi].parse().unwrap()).collect();
    assert_eq!(rates, vec![1e-7, 5e-7, 1e-6]);
    // the end reason by summary.json's name for it
    let ei = head.iter().position(|c| *c == "end_reason").unwrap();
    assert!(rows.iter().all(|r| r[ei] == "t-max"), "{csv}");
    // Sh where it is met, by default on the consolidated sample (SPEC section 1), within
    // 0.01 of the request
    let col = |name: &str| head.iter().position(|c| *c == name).unwrap();
    let (mi, ci) = (col("measured_saturation"), col("consolidated_saturation"));
    for r in &rows {
        let (m, c): (f64, f64) = (r[mi].parse().unwrap(), r[ci].parse().unwrap());
        assert!((m - 0.55).abs() <= 0.01 && c == m, "{m} {c}");
    }
    assert!(out.join("study.md").exists());
    assert!(std::fs::read(out.join("study.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    // run again: the finished runs are read back, not rerun, and give the same table (its
    // wall_time_s column would differ for a rerun)
    study();
    assert_eq!(std::fs::read_to_string(out.join("study.csv")).unwrap(), csv);
    // a run finished by another build is run again, and says so
    let run = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let mut v = summary(&run);
    let mine = v["provenance"]["source"].clone();
    assert_eq!(mine.as_str().map(str::len), Some(16), "{v}");
    v["provenance"]["source"] = "0123456789abcdef".into();
    std::fs::write(run.join("summary.json"), v.to_string()).unwrap();
    let err = study();
    assert!(err.contains("finished by another build"), "{err}");
    assert_eq!(summary(&run)["provenance"]["source"], mine);
    // more seeds added to the same study: seed 2's runs beside seed 1's, and its table
    let o = bin()
        .args([
            "study",
            "rate",
            "--seeds",
            "1",
            "--first-seed",
            "2",
            "--jobs",
            "2",
        ])
        .args(["--width", "3e-3", "--height", "3e-3", "--t-max", "5e-5"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv2 = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let si = head.iter().position(|c| *c == "seed").unwrap();
    let seeds: Vec<&str> = csv2
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(si).unwrap())
        .collect();
    assert_eq!(seeds, ["2", "2", "2"], "{csv2}");
    let names: Vec<String> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.iter().filter(|n| n.ends_with("_seed1")).count(), 3);
    assert_eq!(names.iter().filter(|n| n.ends_with("_seed2")).count(), 3);
    // a seed range past the last seed is refused, naming the flag
    let o = bin()
        .args([
            "study",
            "rate",
            "--seeds",
            "2",
            "--first-seed",
            "18446744073709551615",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--first-seed"));
    // a step factor per point: each point's runs take its own, and their parameters being
    // other than the finished runs', they are run again
    let o = small_rate_study(&out, &["--step-factors", "3,2,1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (q, f) in [("1e-7", 3.0), ("5e-7", 2.0), ("1e-6", 1.0)] {
        let run = names
            .iter()
            .find(|n| n.ends_with("_seed1") && n.contains(&format!("_q{q}_")))
            .unwrap_or_else(|| panic!("no run at {q} in {names:?}"));
        let v = summary(&out.join("runs").join(run));
        assert_eq!(
            v["params"]["numerics"]["density_scaling_step_factor"].as_f64(),
            Some(f),
            "{run}"
        );
    }
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(
        md.contains("step factor per point (`--step-factors`): 3 at Q = 1e-7 m^3/s, 2 at Q = 5e-7 m^3/s, 1 at Q = 1e-6 m^3/s"),
        "{md}"
    );
}

/// A run of a study that fails (here its output folder cannot be made: a file is in the way)
/// is reported when it fails, and the study still writes the table of the others, lists the
/// failed run in study.md and exits non-zero naming it.
#[test]
fn a_study_with_a_failed_run_keeps_the_others() {
    let out = tmp("study_failed_run");
    std::fs::create_dir_all(out.join("runs")).unwrap();
    let blocked = "sh0.55_sx1e6_sy2.5e6_q5e-7_seed1";
    std::fs::write(out.join("runs").join(blocked), "not a folder").unwrap();
    let o = small_rate_study(&out, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{blocked}: failed:")), "{err}");
    assert!(
        err.contains("1 of 3 runs failed") && err.contains(blocked),
        "{err}"
    );
    // the finished runs' lines count the runs done
    assert!(err.contains("/3] sh0.55"), "{err}");
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(!csv.contains(",5e-7,"), "{csv}");
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(
        md.contains("1 of 3 runs failed") && md.contains(blocked),
        "{md}"
    );
}

/// The same for a calibration: the failed run is listed, the other's strength is in the table.
#[test]
fn a_calibration_with_a_failed_run_keeps_the_others() {
    let out = tmp("calibration_failed_run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("sh0_seed1"), "not a folder").unwrap();
    let o = bin()
        .args([
            "calibrate",
            "--sh-list",
            "0",
            "--seeds",
            "2",
            "--diameter",
            "3e-3",
        ])
        .args(["--jobs", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("[1/2] sh0_seed1: failed:"), "{err}");
    assert!(err.contains("1 of 2 runs failed (sh0_seed1)"), "{err}");
    let csv = std::fs::read_to_string(out.join("calibration.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    assert!(csv.lines().nth(1).unwrap().starts_with("0,2,"), "{csv}");
    let md = std::fs::read_to_string(out.join("calibration.md")).unwrap();
    assert!(md.contains("| 0 | ") && md.contains("| 1 | 0.59 |"), "{md}");
    assert!(
        md.contains("1 of 2 runs failed") && md.contains("sh0_seed1"),
        "{md}"
    );
}

/// A study run with `--checkpoint-every`, killed part-way and started again with the same
/// command, continues its interrupted run from the checkpoint and skips the finished ones; its
/// table is the uninterrupted study's (but for the wall times), and no checkpoint is left.
#[test]
fn an_interrupted_study_continues_from_its_checkpoints() {
    let cache = tmp("stcache");
    let args = [
        "study", "rate", "--seeds", "1", "--jobs", "1", "--width", "3e-3", "--height", "3e-3",
        "--t-max", "1e-3",
    ];
    let straight = tmp("st_straight");
    let st = bin()
        .args(args)
        .arg("--out")
        .arg(&straight)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .output()
        .unwrap();
    assert!(st.status.success());
    let cut = tmp("st_cut");
    let ck_args = ["--checkpoint-every", "2e-4", "--out"];
    let mut child = bin()
        .args(args)
        .args(ck_args)
        .arg(&cut)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let checkpoints = || -> Vec<PathBuf> {
        std::fs::read_dir(cut.join("runs"))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path().join("checkpoint.bin"))
            .filter(|p| p.exists())
            .collect()
    };
    let t0 = std::time::Instant::now();
    while checkpoints().is_empty() && t0.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(!checkpoints().is_empty(), "no checkpoint written");
    assert!(
        !cut.join("study.csv").exists(),
        "the study finished before it was killed"
    );
    let again = bin()
        .args(args)
        .args(ck_args)
        .arg(&cut)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .output()
        .unwrap();
    assert!(again.status.success());
    let log = String::from_utf8_lossy(&again.stderr);
    assert!(log.contains("continuing from its checkpoint"), "{log}");
    assert!(checkpoints().is_empty(), "a checkpoint was left behind");
    // the tables agree but for the wall-time column
    let table = |dir: &std::path::Path| -> Vec<Vec<String>> {
        let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let wt = head.iter().position(|c| *c == "wall_time_s").unwrap();
        lines
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(k, _)| *k != wt)
                    .map(|(_, v)| v.to_string())
                    .collect()
            })
            .collect()
    };
    let (a, b) = (table(&straight), table(&cut));
    assert_eq!(a.len(), 3);
    assert_eq!(a, b);
    // the interrupted run's state too
    for e in std::fs::read_dir(straight.join("runs")).unwrap().flatten() {
        let name = e.file_name();
        assert_eq!(
            summary(&e.path())["state_hash"],
            summary(&cut.join("runs").join(&name))["state_hash"],
            "{name:?}"
        );
    }
}

/// A run killed after a checkpoint and resumed from it ends in the same state (hash and
/// summary numbers) as the run straight through; a truncated or foreign checkpoint is
/// refused with a message, and the good one is still usable afterwards.
#[test]
fn checkpoint_resume_is_bitwise_and_bad_checkpoints_are_refused() {
    let cache = tmp("ckcache");
    let args = [
        "run",
        "--scene",
        "hf",
        "--width",
        "3e-3",
        "--height",
        "3e-3",
        "--sh",
        "0",
        "--rate",
        "1e-4",
        "--set",
        "fluid.k0=1e-15",
        "--t-max",
        "1.5e-3",
        "--threads",
        "1",
        "--quiet",
    ];
    let straight = tmp("straight");
    let st = bin()
        .args(args)
        .args(["--pictures-at", "5e-4,1e-3", "--out"])
        .arg(&straight)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .status()
        .unwrap();
    assert!(st.success());
    let a = summary(&straight);
    // the pictures of an hf run
    // the pictures of an hf run (at the end and at the chosen times; they do not change the
    // run, whose state hash the resumed run below must reproduce)
    for png in [
        "pressure_ae.png",
        "crack_map.png",
        "force_chains.png",
        "force_chains_t0.5ms.png",
        "force_chains_t1ms.png",
    ] {
        let b = std::fs::read(straight.join(png)).unwrap();
        assert!(b.starts_with(b"\x89PNG") && b.len() > 10_000, "{png}");
    }
    let vtk = std::fs::read_to_string(straight.join("force_chains_t1ms.vtk")).unwrap();
    assert!(vtk.contains("LINES") && vtk.contains("force_n_per_m"));
    let net = std::fs::read_to_string(straight.join("network_t1ms.vtk")).unwrap();
    assert!(net.contains("POLYGONS") && net.contains("pressure_pa"));
    if a["breakdown"] == true {
        assert!(straight.join("force_chains_breakdown.png").exists());
    }

    // the interrupted run is given its --out relative to its own folder; the resume below
    // runs from another one and still writes there (the checkpoint holds the absolute path)
    let cut = tmp("cut");
    let ck = cut.join("checkpoint.bin");
    let mut child = bin()
        .args(args)
        .args(["--checkpoint-every", "3e-4", "--out"])
        .arg(cut.file_name().unwrap())
        .current_dir(cut.parent().unwrap())
        .env("HBSFRAC_CACHE_DIR", &cache)
        .spawn()
        .unwrap();
    // kill it once a checkpoint exists (or let it finish if it is faster than the poll)
    let t0 = std::time::Instant::now();
    while !ck.exists() && t0.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(ck.exists(), "no checkpoint written");
    let _ = std::fs::remove_file(cut.join("summary.json"));
    let st = bin()
        .args(["resume", "--quiet"])
        .arg(&ck)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .status()
        .unwrap();
    assert!(st.success());
    let b = summary(&cut);
    assert_eq!(a["state_hash"], b["state_hash"]);
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["final_pressure_pa"], b["final_pressure_pa"]);
    assert_eq!(a["cracks"], b["cracks"]);

    // damaged and foreign files
    let bytes = std::fs::read(&ck).unwrap();
    let bad = cut.join("truncated.bin");
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let out = bin()
        .args(["resume", "--quiet"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("damaged or truncated"), "{msg}");
    let foreign = cut.join("foreign.bin");
    std::fs::write(&foreign, b"{\"not\": \"a checkpoint\"}").unwrap();
    let out = bin()
        .args(["resume", "--quiet"])
        .arg(&foreign)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an hbsfrac checkpoint"));
    // the good checkpoint is untouched and still resumes
    assert_eq!(std::fs::read(&ck).unwrap(), bytes);
    let again = tmp("again");
    let st = bin()
        .args(["resume", "--quiet", "--out"])
        .arg(&again)
        .arg(&ck)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(summary(&again)["state_hash"], a["state_hash"]);
    // a checkpoint written by other sources (its header's source hash changed) resumes
    // with a warning that says so
    let src = a["provenance"]["source"]
        .as_str()
        .unwrap()
        .as_bytes()
        .to_vec();
    let at = bytes
        .windows(src.len())
        .position(|w| w == &src[..])
        .expect("the header carries the source hash");
    let mut other = bytes.clone();
    other[at..at + src.len()].copy_from_slice(b"0123456789abcdef");
    let other_ck = cut.join("other_sources.bin");
    std::fs::write(&other_ck, &other).unwrap();
    let out = bin()
        .args(["resume", "--quiet", "--out"])
        .arg(tmp("other_sources"))
        .arg(&other_ck)
        .env("HBSFRAC_CACHE_DIR", &cache)
        .output()
        .unwrap();
    assert!(out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("a build of other sources (0123456789abcdef)"),
        "{msg}"
    );

    // a new t_max on resuming: at or before the checkpoint's time the run ends at once,
    // with the outputs of that moment; a bad value is refused and names the flag
    let resume_to = |t_max: &str, name: &str| -> serde_json::Value {
        let dir = tmp(name);
        let st = bin()
            .args(["resume", "--quiet", "--t-max", t_max, "--out"])
            .arg(&dir)
            .arg(&ck)
            .env("HBSFRAC_CACHE_DIR", &cache)
            .status()
            .unwrap();
        assert!(st.success());
        summary(&dir)
    };
    let c = resume_to("1e-9", "now");
    assert_eq!(c["end_reason"], "t-max");
    assert_eq!(c["params"]["hf"]["t_max"], 1e-9);
    let t_cut = c["injection_time_s"].as_f64().unwrap();
    // (the checkpoint falls at the cycle boundary nearest 3e-4 s, and the run ends there)
    assert!(t_cut > 2.9e-4 && t_cut < a["injection_time_s"].as_f64().unwrap());
    assert!(c["steps"].as_u64().unwrap() < a["steps"].as_u64().unwrap());
    // a later t_max runs on past the straight run's end (which was by t_max: it follows the
    // same trajectory up to there, so it cannot end sooner)
    assert_eq!(a["end_reason"], "t-max");
    let d = resume_to("2e-3", "on");
    assert_eq!(d["params"]["hf"]["t_max"], 2e-3);
    assert!(d["steps"].as_u64().unwrap() > a["steps"].as_u64().unwrap());
    assert!(d["injection_time_s"].as_f64().unwrap() > a["injection_time_s"].as_f64().unwrap());
    let out = bin()
        .args(["resume", "--quiet", "--t-max", "-1", "--out"])
        .arg(tmp("neg"))
        .arg(&ck)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("--t-max"), "{msg}");
}

/// A scene file round-trips: `--print-scene` of a command line, run from that file (the
/// summary records the same parameters), and `run FILE --print-scene` gives the same file
/// back. A misspelt key, a value of the wrong type and a value out of range are refused with
/// the key's path; the shipped study files are valid scenes.
#[test]
fn scene_files_round_trip_and_bad_ones_name_the_key() {
    let dir = tmp("scene");
    std::fs::create_dir_all(&dir).unwrap();
    let out = bin()
        .args([
            "run",
            "--scene",
            "brazilian",
            "--sh",
            "0.2",
            "--diameter",
            "3e-3",
        ])
        .args([
            "--set",
            "material.flat_joint.tensile_strength=2e6",
            "--print-scene",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let file = dir.join("b.toml");
    std::fs::write(&file, &out.stdout).unwrap();
    let again = bin()
        .arg("run")
        .arg(&file)
        .arg("--print-scene")
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&again.stdout),
        String::from_utf8_lossy(&out.stdout)
    );
    let params = bin()
        .arg("run")
        .arg(&file)
        .arg("--print-params")
        .output()
        .unwrap();
    let params: serde_json::Value = serde_json::from_slice(&params.stdout).unwrap();
    assert_eq!(params["material"]["flat_joint"]["tensile_strength"], 2e6);
    let run = dir.join("run");
    let st = bin()
        .arg("run")
        .arg(&file)
        .args(["--quiet", "--out"])
        .arg(&run)
        .env("HBSFRAC_CACHE_DIR", dir.join("cache"))
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(summary(&run)["params"], params);

    let text = String::from_utf8_lossy(&out.stdout).to_string();
    for (bad, key) in [
        (
            text.replace("hydrate_saturation = 0.2", "hydrate_saturaton = 0.2"),
            "sample.hydrate_saturaton",
        ),
        (
            text.replace("hydrate_saturation = 0.2", "hydrate_saturation = \"lots\""),
            "sample.hydrate_saturation",
        ),
        (
            text.replace("hydrate_saturation = 0.2", "hydrate_saturation = 2.0"),
            "sample.hydrate_saturation",
        ),
    ] {
        let f = dir.join("bad.toml");
        std::fs::write(&f, bad).unwrap();
        let o = bin().arg("run").arg(&f).output().unwrap();
        assert!(!o.status.success());
        let msg = String::from_utf8_lossy(&o.stderr);
        assert!(msg.contains(key), "{msg}");
    }
    let e = bin().arg("run").arg(dir.join("bad.toml")).output().unwrap();
    assert!(String::from_utf8_lossy(&e.stderr).contains("[0, 0.75]"));

    let studies = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut n = 0;
    for sub in ["saturation", "stress", "rate"] {
        for f in std::fs::read_dir(studies.join(sub)).unwrap() {
            let f = f.unwrap().path();
            let o = bin()
                .arg("run")
                .arg(&f)
                .arg("--print-scene")
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", f.display());
            assert_eq!(
                String::from_utf8_lossy(&o.stdout),
                std::fs::read_to_string(&f).unwrap(),
                "{} (studies/README.md regenerates it)",
                f.display()
            );
            // and it is what this build's defaults give for that point (studies/README.md
            // regenerates them), so a changed default cannot leave the files behind
            let stem = f.file_stem().unwrap().to_str().unwrap();
            let (flag, value) = match sub {
                "saturation" => ("--sh", stem.trim_start_matches("sh")),
                "stress" => ("--sigma-x", stem.trim_start_matches("sigma_x")),
                _ => ("--rate", stem.trim_start_matches('q')),
            };
            let fresh = bin()
                .args(["run", flag, value, "--print-scene"])
                .output()
                .unwrap();
            assert_eq!(
                String::from_utf8_lossy(&fresh.stdout),
                String::from_utf8_lossy(&o.stdout),
                "{} is not this build's scene for {flag} {value}",
                f.display()
            );
            n += 1;
        }
    }
    assert_eq!(n, 12);
}

//! The packaged FMU loaded by the `fmi` crate (rust-fmi), as a Rust co-simulation master
//! would: instantiate, set parameters, initialise, step, read outputs, roll back with an FMU
//! state, and see a wrong communication point refused. The Python tests (tests/python) cover
//! fmpy, the validators and bad input in depth.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::fmi2::Fmi2Error;
use fmi::traits::{FmiImport, FmiStatus};
use std::path::PathBuf;
use std::process::Command;

/// Build the cdylib (cargo test does not link it) and package an FMU without the shipped
/// sample (this test uses a small sample of its own).
fn package() -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let st = Command::new(cargo)
        .args(["build", "--release", "--lib"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("cargo runs");
    assert!(st.success(), "cargo build --release --lib failed");
    let dir = std::env::temp_dir().join(format!("hbsfrac-fmu-rs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("hbsfrac.fmu");
    let st = Command::new(env!("CARGO_BIN_EXE_hbsfrac"))
        .args(["fmu", "--no-sample", "--out"])
        .arg(&fmu)
        .status()
        .unwrap();
    assert!(st.success(), "hbsfrac fmu failed");
    fmu
}

#[test]
fn the_fmu_runs_under_the_fmi_crate() {
    let path = package();
    let import: Fmi2Import = fmi::import::from_path(&path).expect("the FMU imports");
    let md = import.model_description();
    let vr = |n: &str| md.model_variable_by_name(n).unwrap().value_reference;
    let cs = md.co_simulation.as_ref().unwrap();
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));

    let mut inst = import.instantiate_cs("rust-master", false, true).unwrap();
    assert_eq!(inst.get_version(), "2.0");
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.set_real(
        &[
            vr("width"),
            vr("height"),
            vr("k0"),
            vr("hydrate_saturation"),
        ],
        &[3e-3, 3e-3, 1e-15, 0.0],
    )
    .unwrap();
    inst.set_integer(&[vr("threads")], &[1]).unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.set_real(&[vr("injection_rate")], &[1e-4]).unwrap();

    let outs = [
        vr("injection_pressure"),
        vr("injected_volume"),
        vr("wall_stress_x"),
        vr("wall_stress_y"),
    ];
    let read = |inst: &mut fmi::fmi2::instance::InstanceCS| {
        let mut r = [0.0; 4];
        inst.get_real(&outs, &mut r).unwrap();
        let mut n = [0i32; 1];
        inst.get_integer(&[vr("crack_count")], &mut n).unwrap();
        let mut b = [0i32; 1];
        inst.get_boolean(&[vr("breakdown")], &mut b).unwrap();
        (r, n[0], b[0])
    };

    let h = 1e-4;
    let mut t = 0.0;
    for _ in 0..3 {
        inst.do_step(t, h, true).unwrap();
        t += h;
    }
    let saved = inst.get_fmu_state().unwrap();
    let t_saved = t;
    for _ in 0..5 {
        inst.do_step(t, h, true).unwrap();
        t += h;
    }
    let (r, cracks, _) = read(&mut inst);
    assert!(r[0] > 1e5, "the injection pressure rises: {r:?}");
    // injected volume = Q*t (constant rate)
    assert!((r[1] / (1e-4 * t) - 1.0).abs() < 1e-3, "{r:?}");
    assert!((r[2] / 1e6 - 1.0).abs() < 0.1 && (r[3] / 2.5e6 - 1.0).abs() < 0.1);

    // roll back and repeat: the same numbers
    inst.set_fmu_state(&saved).ok().unwrap();
    let mut t2 = t_saved;
    for _ in 0..5 {
        inst.do_step(t2, h, true).unwrap();
        t2 += h;
    }
    let (r2, cracks2, _) = read(&mut inst);
    assert_eq!(r, r2);
    assert_eq!(cracks, cracks2);

    // a wrong communication point is an error, and the instance goes on
    assert!(matches!(
        inst.do_step(t2 + 1.0, h, true),
        Err(Fmi2Error::Error)
    ));
    inst.do_step(t2, h, true).unwrap();
    // a parameter cannot change after initialisation; a NaN input is refused
    assert!(inst.set_real(&[vr("k0")], &[1e-14]).is_err());
    assert!(inst.set_real(&[vr("sigma_x")], &[f64::NAN]).is_err());
    inst.terminate().unwrap();
    drop(inst);
    drop(import);
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}

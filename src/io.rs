//! Output files: summary.json, cracks.csv and the scene's curve.

use crate::error::{Error, Result};
use crate::scenes::SceneState;
use crate::simulation::{Simulation, Summary};
use std::fmt::Write as _;
use std::path::Path;

fn write(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, text.as_bytes())
}

/// Write `bytes` to `path` so that a reader never sees a partial file and a good file is never
/// replaced by a partial one: the parent directory is created, the bytes go to a temporary
/// name unique to this process, are synced, and the file is renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    if let Some(d) = path.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(|e| Error::io(d.display().to_string(), e))?;
        }
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    replace(
        &tmp,
        path,
        written.map_err(|e| Error::io(tmp.display().to_string(), e)),
    )
}

/// Rename the temporary file `tmp`, written with the outcome `written`, over `path`; on
/// failure remove it, so that no partial temporary file is left behind (a full disk stays
/// no fuller).
fn replace(tmp: &Path, path: &Path, written: Result<()>) -> Result<()> {
    if let Err(e) = written {
        let _ = std::fs::remove_file(tmp);
        return Err(e);
    }
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        Error::io(path.display().to_string(), e)
    })
}

/// Draw a PNG with `draw` so that `path` is never left half written: into a temporary name
/// in the same folder (ending in `.png`, which the drawing backend reads the format from),
/// then renamed over `path`.
pub fn write_png_atomic(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!("{stem}.tmp{}.png", std::process::id()));
    let drawn = draw(&tmp);
    replace(&tmp, path, drawn)
}

/// The check that `dir` can hold a run's outputs, made before the run rather than found at
/// its end: the folder is created and a file written into it and removed.
pub fn check_writable(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), e))?;
    let probe = dir.join(format!(".hbsfrac-write-test{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| Error::io(dir.display().to_string(), e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Write a run's outputs into `dir` (created if needed): cracks.csv and the scene's curve
/// or time series, its plots and VTK files, and summary.json last, so that a run folder
/// with a summary has all its files (a study run again skips the runs whose summary says
/// they finished).
pub fn write_outputs(dir: &Path, sim: &Simulation, summary: &Summary) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), e))?;
    write_scene_outputs(dir, sim)?;
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    write(&dir.join("summary.json"), &(json + "\n"))
}

/// Everything of [`write_outputs`] but summary.json.
fn write_scene_outputs(dir: &Path, sim: &Simulation) -> Result<()> {
    let mut s =
        String::from("time_s,x_m,y_m,length_m,orientation_deg,mode,contact_type,energy_j_per_m\n");
    for c in &sim.monitor.records {
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{:.3},{},{},{:e}",
            c.time,
            c.x,
            c.y,
            c.length,
            c.orientation_deg,
            match c.mode {
                crate::model::CrackMode::Tensile => "tensile",
                crate::model::CrackMode::Shear => "shear",
            },
            c.contact_type.name(),
            c.energy
        );
    }
    write(&dir.join("cracks.csv"), &s)?;
    let mut s = String::new();
    match &sim.scene {
        SceneState::Brazilian(b) => {
            s.push_str("time_s,closure_m,force_n_per_m,stress_pa,cracks\n");
            for p in &b.curve {
                let _ = writeln!(
                    s,
                    "{:e},{:e},{:e},{:e},{}",
                    p.time_s, p.closure_m, p.force_n_per_m, p.stress_pa, p.cracks
                );
            }
        }
        SceneState::Biaxial(b) => {
            s.push_str("time_s,axial_strain,volumetric_strain,axial_stress_pa,lateral_stress_pa,deviatoric_stress_pa,cracks\n");
            for p in &b.curve {
                let _ = writeln!(
                    s,
                    "{:e},{:e},{:e},{:e},{:e},{:e},{}",
                    p.time_s,
                    p.axial_strain,
                    p.volumetric_strain,
                    p.axial_stress_pa,
                    p.lateral_stress_pa,
                    p.deviatoric_stress_pa,
                    p.cracks
                );
            }
        }
        SceneState::Hf(h) => {
            s.push_str("time_s,injection_pressure_pa,injected_volume_m3,stored_volume_m3,drained_volume_m3,hole_volume_m3,hole_wall_displacement_m,cracks_total,cracks_tensile,cracks_shear,cracks_ss,cracks_sh,cracks_hh,ae,sigma_x_pa,sigma_y_pa,domains\n");
            for p in &h.series {
                let c = &p.cracks;
                let _ = writeln!(
                    s,
                    "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{},{},{},{},{},{:e},{:e},{}",
                    p.time_s,
                    p.injection_pressure_pa,
                    p.injected_volume_m3,
                    p.stored_volume_m3,
                    p.drained_volume_m3,
                    p.hole_volume_m3,
                    p.hole_wall_displacement_m,
                    c.total,
                    c.tensile,
                    c.shear,
                    c.ss,
                    c.sh,
                    c.hh,
                    p.ae,
                    p.sigma_x_pa,
                    p.sigma_y_pa,
                    p.domains
                );
            }
            write(&dir.join("timeseries.csv"), &s)?;
            let mut a = String::from("window_start_s,window_end_s,ae_count\n");
            for (k, n) in h.ae.iter().enumerate() {
                let w = h.cfg.ae_window;
                let _ = writeln!(a, "{:e},{:e},{}", k as f64 * w, (k + 1) as f64 * w, n);
            }
            write(&dir.join("ae.csv"), &a)?;
            write(&dir.join("network.vtk"), &vtk_network(sim, h))?;
            write(&dir.join("particles.vtk"), &vtk_particles(sim))?;
            write_png_atomic(&dir.join("pressure_ae.png"), |p| {
                crate::plot::pressure_ae(p, h)
            })?;
            write_png_atomic(&dir.join("crack_map.png"), |p| {
                crate::plot::crack_map(p, sim)
            })?;
            write_png_atomic(&dir.join("force_chains.png"), |p| {
                crate::plot::force_chains(p, sim, h)
            })?;
            write(&dir.join("force_chains.vtk"), &vtk_force_chains(sim))?;
            return write(&dir.join("cracks.vtk"), &vtk_cracks(sim));
        }
    }
    write(&dir.join("curve.csv"), &s)
}

/// Legacy-VTK polydata header, the points as vertices, and the POINT_DATA line.
fn vtk_point_cloud(title: &str, pts: &[(f64, f64)]) -> String {
    let n = pts.len();
    let mut s = format!("# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA\n");
    let _ = writeln!(s, "POINTS {n} double");
    for (x, y) in pts {
        let _ = writeln!(s, "{x:e} {y:e} 0");
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    s
}

/// One SCALARS block of a legacy-VTK data section.
fn vtk_scalars<T: std::fmt::Display>(
    s: &mut String,
    name: &str,
    ty: &str,
    v: impl Iterator<Item = T>,
) {
    let _ = writeln!(s, "SCALARS {name} {ty} 1\nLOOKUP_TABLE default");
    for x in v {
        let _ = writeln!(s, "{x}");
    }
}

/// Legacy-VTK points of the particles with their radius and kind (1 = hydrate), for
/// ParaView: glyph the points with spheres scaled by `radius`.
pub fn vtk_particles(sim: &Simulation) -> String {
    let p = &sim.world.p;
    let pts: Vec<(f64, f64)> = p.pos.iter().map(|x| (x.x, x.y)).collect();
    let mut s = vtk_point_cloud("hbsfrac particles", &pts);
    vtk_scalars(
        &mut s,
        "radius",
        "double",
        p.radius.iter().map(|r| format!("{r:e}")),
    );
    vtk_scalars(
        &mut s,
        "hydrate",
        "int",
        p.kind
            .iter()
            .map(|k| (*k == crate::model::Kind::Hydrate) as i32),
    );
    s
}

/// Legacy-VTK points of the microcracks with their mode (0 tensile, 1 shear), contact type
/// (0 s_s, 1 s_h, 2 h_h) and time.
pub fn vtk_cracks(sim: &Simulation) -> String {
    let r = &sim.monitor.records;
    let pts: Vec<(f64, f64)> = r.iter().map(|c| (c.x, c.y)).collect();
    let mut s = vtk_point_cloud("hbsfrac microcracks", &pts);
    vtk_scalars(
        &mut s,
        "mode",
        "int",
        r.iter()
            .map(|c| (c.mode == crate::model::CrackMode::Shear) as i32),
    );
    vtk_scalars(
        &mut s,
        "contact_type",
        "int",
        r.iter().map(|c| match c.contact_type {
            crate::model::ContactType::SS => 0,
            crate::model::ContactType::SH => 1,
            crate::model::ContactType::HH => 2,
        }),
    );
    vtk_scalars(
        &mut s,
        "time_s",
        "double",
        r.iter().map(|c| format!("{:e}", c.time)),
    );
    s
}

/// Legacy-VTK polygons of the pore network's domains (their loops of vertices), with the
/// pressure, volume and drained flag as cell data.
pub fn vtk_network(sim: &Simulation, h: &crate::scenes::Hf) -> String {
    let f = &h.fluid;
    let t = &f.topo;
    let w = &sim.world;
    let nd = t.domains();
    let np = t.entries.len();
    let mut s =
        String::from("# vtk DataFile Version 3.0\nhbsfrac pore network\nASCII\nDATASET POLYDATA\n");
    let _ = writeln!(s, "POINTS {np} double");
    for e in &t.entries {
        let x = e.v.pos(w);
        let _ = writeln!(s, "{:e} {:e} 0", x.x, x.y);
    }
    let _ = writeln!(s, "POLYGONS {} {}", nd, nd + np);
    for d in 0..nd {
        let (a, b) = (t.start[d] as usize, t.start[d + 1] as usize);
        let _ = write!(s, "{}", b - a);
        for k in a..b {
            let _ = write!(s, " {k}");
        }
        s.push('\n');
    }
    let _ = writeln!(s, "CELL_DATA {nd}");
    let e = |v: &f64| format!("{v:e}");
    vtk_scalars(
        &mut s,
        "pressure_pa",
        "double",
        f.dom.pressure.iter().map(e),
    );
    vtk_scalars(&mut s, "volume_m3", "double", f.dom.volume.iter().map(e));
    vtk_scalars(
        &mut s,
        "drained",
        "int",
        f.dom.drained.iter().map(|&b| b as i32),
    );
    s
}

/// Legacy-VTK lines of the contact-force chains: one line per contact carrying force, between
/// the particle centres, with the force magnitude (N per metre) and whether it is bonded as
/// cell data; and the fluid-pressure force on each particle as point vectors.
pub fn vtk_force_chains(sim: &Simulation) -> String {
    let w = &sim.world;
    let n = w.p.len();
    let mut s =
        String::from("# vtk DataFile Version 3.0\nhbsfrac force chains\nASCII\nDATASET POLYDATA\n");
    let _ = writeln!(s, "POINTS {n} double");
    for x in &w.p.pos {
        let _ = writeln!(s, "{:e} {:e} 0", x.x, x.y);
    }
    let lines: Vec<&crate::model::Contact> = w
        .contacts
        .iter()
        .filter(|c| c.force_j.norm() > 0.0)
        .collect();
    let _ = writeln!(s, "LINES {} {}", lines.len(), 3 * lines.len());
    for c in &lines {
        let _ = writeln!(s, "2 {} {}", c.i, c.j);
    }
    let _ = writeln!(s, "CELL_DATA {}", lines.len());
    vtk_scalars(
        &mut s,
        "force_n_per_m",
        "double",
        lines.iter().map(|c| format!("{:e}", c.force_j.norm())),
    );
    vtk_scalars(
        &mut s,
        "bonded",
        "int",
        lines.iter().map(|c| c.is_bonded() as i32),
    );
    let _ = writeln!(s, "POINT_DATA {n}\nVECTORS fluid_force_n_per_m double");
    for i in 0..n {
        let f = w.p.ext_force.get(i).copied().unwrap_or_default();
        let _ = writeln!(s, "{:e} {:e} 0", f.x, f.y);
    }
    s
}

/// The force-chain picture (PNG), its VTK and the pore network's pressures (VTK) of the
/// current state of an hf run: `force_chains_{tag}.png`, `force_chains_{tag}.vtk` and
/// `network_{tag}.vtk` in `dir` (pictures at chosen times and at breakdown).
pub fn write_force_chains(dir: &Path, sim: &Simulation, tag: &str) -> Result<()> {
    if let crate::scenes::SceneState::Hf(h) = &sim.scene {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), e))?;
        write_png_atomic(&dir.join(format!("force_chains_{tag}.png")), |p| {
            crate::plot::force_chains(p, sim, h)
        })?;
        write(
            &dir.join(format!("force_chains_{tag}.vtk")),
            &vtk_force_chains(sim),
        )?;
        write(
            &dir.join(format!("network_{tag}.vtk")),
            &vtk_network(sim, h),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("hbsfrac-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// An atomic write replaces the file whole; a failed one leaves the old file and no
    /// temporary file behind.
    #[test]
    fn atomic_writes_leave_whole_files_and_no_temporaries() {
        let d = dir("atomic");
        let f = d.join("a.json");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        assert_eq!(names(&d), ["a.json"]);
        // a drawing that fails part way leaves neither its temporary nor a target
        let png = d.join("p.png");
        let e = write_png_atomic(&png, |tmp| {
            std::fs::write(tmp, b"half a picture").unwrap();
            Err(Error::io(
                tmp.display().to_string(),
                std::io::Error::other("x"),
            ))
        });
        assert!(e.is_err());
        assert_eq!(names(&d), ["a.json"]);
        // one that succeeds lands under its name
        write_png_atomic(&png, |tmp| {
            assert!(tmp.extension().is_some_and(|x| x == "png"));
            std::fs::write(tmp, b"\x89PNG").map_err(|e| Error::io("tmp", e))
        })
        .unwrap();
        assert_eq!(names(&d), ["a.json", "p.png"]);
        // a folder that cannot be made is found at once, by name
        let bad = Path::new("/proc/hbsfrac-no-such-folder");
        let e = check_writable(bad).unwrap_err().to_string();
        assert!(e.contains("/proc/hbsfrac-no-such-folder"), "{e}");
        check_writable(&d).unwrap();
        assert_eq!(names(&d), ["a.json", "p.png"]);
        let _ = std::fs::remove_dir_all(&d);
    }
}

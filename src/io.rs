//! Output files: summary.json, cracks.csv and the scene's curve.

use crate::error::{Error, Result};
use crate::scenes::SceneState;
use crate::simulation::{Simulation, Summary};
use std::fmt::Write as _;
use std::path::Path;

fn write(path: &Path, text: &str) -> Result<()> {
    // write, then rename: a reader never sees a partial file
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, text).map_err(|e| Error::io(tmp.display().to_string(), e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path.display().to_string(), e))
}

/// Write summary.json, cracks.csv and curve.csv into `dir` (created if needed).
pub fn write_outputs(dir: &Path, sim: &Simulation, summary: &Summary) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), e))?;
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    write(&dir.join("summary.json"), &(json + "\n"))?;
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
            s.push_str("time_s,injection_pressure_pa,injected_volume_m3,stored_volume_m3,drained_volume_m3,hole_volume_m3,cracks_total,cracks_tensile,cracks_shear,cracks_ss,cracks_sh,cracks_hh,ae,sigma_x_pa,sigma_y_pa,domains\n");
            for p in &h.series {
                let c = &p.cracks;
                let _ = writeln!(
                    s,
                    "{:e},{:e},{:e},{:e},{:e},{:e},{},{},{},{},{},{},{},{:e},{:e},{}",
                    p.time_s,
                    p.injection_pressure_pa,
                    p.injected_volume_m3,
                    p.stored_volume_m3,
                    p.drained_volume_m3,
                    p.hole_volume_m3,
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
            return write(&dir.join("ae.csv"), &a);
        }
    }
    write(&dir.join("curve.csv"), &s)
}

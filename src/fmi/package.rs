//! `hbsfrac fmu`: the `.fmu` archive (modelDescription.xml, binaries/linux64/hbsfrac.so,
//! resources/ with the prepared sample of the default scene).

use super::model;
use crate::error::{Error, Result};
use crate::params::{Params, SceneKind};
use crate::simulation::{RunOptions, Simulation};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What went into a packaged FMU.
#[derive(Debug)]
pub struct Packaged {
    pub path: PathBuf,
    pub bytes: u64,
    pub shipped_sample: Option<String>,
}

/// The cdylib next to the running executable (`target/release/hbsfrac` and
/// `target/release/libhbsfrac.so`), or in its parent (test executables live in `deps/`).
pub fn find_library() -> Result<PathBuf> {
    let exe = std::env::current_exe().map_err(|e| Error::io("current executable", e))?;
    let name = format!("lib{}.so", model::MODEL_IDENTIFIER);
    let mut dir = exe.parent();
    for _ in 0..2 {
        if let Some(d) = dir {
            let p = d.join(&name);
            if p.is_file() {
                return Ok(p);
            }
            dir = d.parent();
        }
    }
    Err(Error::Data {
        path: name,
        what: format!(
            "not found next to {}; build the library first (cargo build --release) or pass --lib",
            exe.display()
        ),
    })
}

/// Write the FMU to `out`. With `ship_sample` the default scene's prepared sample (hole cut,
/// consolidated; made once and taken from the sample cache afterwards) goes into resources/.
pub fn build(out: &Path, lib: &Path, ship_sample: bool) -> Result<Packaged> {
    let so = std::fs::read(lib).map_err(|e| Error::io(lib.display().to_string(), e))?;
    let mut files: Vec<(String, Vec<u8>)> = vec![
        (
            "modelDescription.xml".into(),
            model::XML.as_bytes().to_vec(),
        ),
        (
            format!("binaries/linux64/{}.so", model::MODEL_IDENTIFIER),
            so,
        ),
    ];
    let mut shipped = None;
    let tmp = std::env::temp_dir().join(format!("hbsfrac-fmu-{}", std::process::id()));
    if ship_sample {
        let _ = std::fs::remove_dir_all(&tmp);
        let p = Params {
            scene: SceneKind::Hf,
            ..Default::default()
        };
        let opts = RunOptions {
            export_sample: Some(tmp.clone()),
            ..Default::default()
        };
        Simulation::with_options(p, &opts)?;
        for e in std::fs::read_dir(&tmp).map_err(|e| Error::io(tmp.display().to_string(), e))? {
            let e = e.map_err(|e| Error::io(tmp.display().to_string(), e))?;
            let name = e.file_name().to_string_lossy().into_owned();
            let bytes = std::fs::read(e.path()).map_err(|er| Error::io(name.clone(), er))?;
            files.push((format!("resources/{name}"), bytes));
            shipped = Some(name);
        }
        let _ = std::fs::remove_dir_all(&tmp);
    }
    files.push((
        "resources/README.txt".into(),
        format!(
            "hbsfrac {} ({}) FMI 2.0 Co-Simulation unit.\nThe sample-*.json file is the prepared sample of the default parameters; samples for other\nparameters are prepared at initialisation and cached in the user cache directory\n($HBSFRAC_CACHE_DIR, else $XDG_CACHE_HOME/hbsfrac, else ~/.cache/hbsfrac), never here.\n",
            env!("CARGO_PKG_VERSION"),
            option_env!("HBSFRAC_GIT_COMMIT").unwrap_or("unknown")
        )
        .into_bytes(),
    ));
    // the archive is built in memory and written atomically
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opt = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let zerr = |e: zip::result::ZipError| Error::Data {
        path: out.display().to_string(),
        what: e.to_string(),
    };
    for (name, bytes) in &files {
        let o = if name.ends_with(".so") {
            opt.unix_permissions(0o755)
        } else {
            opt
        };
        z.start_file(name.as_str(), o).map_err(zerr)?;
        z.write_all(bytes)
            .map_err(|e| Error::io(out.display().to_string(), e))?;
    }
    let archive = z.finish().map_err(zerr)?.into_inner();
    crate::io::write_atomic(out, &archive)?;
    let bytes = archive.len() as u64;
    Ok(Packaged {
        path: out.to_path_buf(),
        bytes,
        shipped_sample: shipped,
    })
}

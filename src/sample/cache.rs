//! On-disk cache of prepared samples, keyed by everything a sample depends on.
//!
//! The cache lives in `$HBSFRAC_CACHE_DIR`, else `$XDG_CACHE_HOME/hbsfrac`, else
//! `$HOME/.cache/hbsfrac`; set `HBSFRAC_CACHE_DIR=off` to disable it. Files are written to a
//! temporary name and renamed, so a reader never sees a partial file; a file whose stored key
//! differs from the requested one (a hash collision, another package version or sample
//! format) is ignored. The key holds `SAMPLE_FORMAT`, not the sources' hash: a change to the
//! preparation must bump that format, and a build whose other code changed reads the same
//! samples (a 10 mm sample takes minutes to prepare; the FMU ships one).

use super::{Sample, SAMPLE_FORMAT};
use crate::error::{Error, Result};
use crate::math::fnv1a;
use crate::model::Laws;
use crate::params::Params;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Everything that determines a prepared sample.
#[derive(Serialize)]
struct Key<'a> {
    format: &'a str,
    version: &'a str,
    stage: &'a str,
    width: f64,
    height: f64,
    seed: u64,
    sample: &'a crate::params::SampleParams,
    material: &'a crate::params::Material,
    prep_dt_safety: f64,
    damping: f64,
    skin_fraction: f64,
    prep_density_scaling: bool,
    extra: &'a str,
}

#[derive(Serialize, Deserialize)]
struct Stored {
    key: String,
    sample: Sample,
}

/// The cache directory, or None when caching is off or no location is known.
pub fn cache_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("HBSFRAC_CACHE_DIR") {
        if d == "off" || d.is_empty() {
            return None;
        }
        return Some(PathBuf::from(d));
    }
    if let Ok(d) = std::env::var("XDG_CACHE_HOME") {
        if !d.is_empty() {
            return Some(PathBuf::from(d).join("hbsfrac"));
        }
    }
    std::env::var("HOME")
        .ok()
        .filter(|h| !h.is_empty())
        .map(|h| PathBuf::from(h).join(".cache").join("hbsfrac"))
}

/// The lock of the sample file `name` while this process reads or prepares it.
fn preparing(name: &str) -> std::sync::Arc<std::sync::Mutex<()>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static LOCKS: OnceLock<Mutex<HashMap<String, Arc<Mutex<()>>>>> = OnceLock::new();
    let mut m = LOCKS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    m.entry(name.to_string()).or_default().clone()
}

/// The key string of a sample preparation stage.
pub fn key(params: &Params, stage: &str, width: f64, height: f64, extra: &str) -> String {
    let k = Key {
        format: SAMPLE_FORMAT,
        version: env!("CARGO_PKG_VERSION"),
        stage,
        width,
        height,
        seed: params.seed,
        sample: &params.sample,
        material: &params.material,
        prep_dt_safety: params.numerics.prep_dt_safety,
        damping: params.numerics.damping,
        skin_fraction: params.numerics.skin_fraction,
        prep_density_scaling: params.numerics.prep_density_scaling,
        extra,
    };
    serde_json::to_string(&k).expect("key serialises")
}

/// The file name of the sample stored under `key`.
pub fn file_name(key: &str) -> String {
    format!("sample-{:016x}.json", fnv1a(key.as_bytes()))
}

fn read_stored(path: &std::path::Path, key: &str) -> Option<(Stored, Vec<u8>)> {
    let bytes = std::fs::read(path).ok()?;
    let stored = serde_json::from_slice::<Stored>(&bytes).ok()?;
    (stored.key == key).then_some((stored, bytes))
}

/// Load the sample for `key` from the cache (or from one of the read-only `shipped`
/// directories, such as an FMU's resources), or make it with `make` and store it in the
/// cache. Returns the sample and whether it was read rather than made. A freshly made sample
/// is returned as it would be read back (serialised and restored, whether or not the cache
/// is on), so a run continues from the same state either way: what serialisation drops
/// (the neighbour list) is rebuilt at the same point in both cases. With `export`, the
/// stored file is also written into that directory.
pub fn cached(
    params: &Params,
    key: &str,
    use_cache: bool,
    shipped: &[PathBuf],
    export: Option<&std::path::Path>,
    make: impl FnOnce() -> Result<Sample>,
) -> Result<(Sample, bool)> {
    let dir = if use_cache { cache_dir() } else { None };
    let name = file_name(key);
    let path = dir.as_ref().map(|d| d.join(&name));
    // one preparation of a sample at a time in this process: a second run asking for the
    // same sample meanwhile (the runs of one seed in a study) waits and reads it from the
    // cache instead of preparing it again
    let slot = path.as_ref().map(|_| preparing(&name));
    let _held = slot
        .as_ref()
        .map(|m| m.lock().unwrap_or_else(|e| e.into_inner()));
    let found = path
        .iter()
        .cloned()
        .chain(shipped.iter().map(|d| d.join(&name)))
        .find_map(|p| read_stored(&p, key));
    let (stored, bytes, from_file) = match found {
        Some((stored, bytes)) => (stored, bytes, true),
        None => {
            let sample = make()?;
            let stored = Stored {
                key: key.to_string(),
                sample,
            };
            let bytes = serde_json::to_vec(&stored).map_err(|e| Error::Data {
                path: key.to_string(),
                what: e.to_string(),
            })?;
            if let Some(p) = &path {
                // a cache that cannot be written is not an error: the run goes on without it,
                // said once a process on stderr (every later run prepares its sample again)
                if let Err(e) = crate::io::write_atomic(p, &bytes) {
                    static WARNED: std::sync::Once = std::sync::Once::new();
                    WARNED.call_once(|| {
                        eprintln!(
                            "warning: the sample cache cannot be written ({e}); samples are \
                             prepared again each run (set HBSFRAC_CACHE_DIR to a writable \
                             folder, or to `off`)"
                        )
                    });
                }
            }
            let back: Stored = serde_json::from_slice(&bytes).map_err(|e| Error::Data {
                path: key.to_string(),
                what: e.to_string(),
            })?;
            (back, bytes, false)
        }
    };
    if let Some(e) = export {
        crate::io::write_atomic(&e.join(&name), &bytes)?;
    }
    let mut s = stored.sample;
    s.world.restore(Laws::new(&params.material));
    Ok((s, from_file))
}

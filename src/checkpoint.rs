//! Checkpoints of a run: the whole simulation (the same [`Snapshot`] serialisation the FMU's
//! states use) with what is needed to continue it (`hbsfrac resume`). Written atomically
//! (a temporary file, synced, then renamed over the old one), so a good checkpoint is never
//! replaced by a partial one; a truncated or foreign file is refused with a message.

use crate::error::{Error, Result};
use crate::simulation::{bincode_options, Snapshot, SNAPSHOT_FORMAT, SOURCE_HASH};
use bincode::Options as _;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const MAGIC: &str = "hbsfrac checkpoint";
const FORMAT: u32 = SNAPSHOT_FORMAT * 100 + 2;

#[derive(Serialize, Deserialize)]
struct Header {
    magic: String,
    format: u32,
    version: String,
    /// The source hash of the build that wrote it ([`crate::simulation::Provenance`]).
    source: String,
}

/// A checkpoint: the simulation, the checkpoint interval and the next checkpoint time (scene
/// time, s), and where the run writes its outputs.
#[derive(Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub snapshot: Snapshot,
    pub every: f64,
    pub next: f64,
    pub out: PathBuf,
    /// The source hash of the build that wrote it, as read from the header (`write` always
    /// writes this build's, whatever this field holds).
    #[serde(skip)]
    pub source: String,
}

impl Checkpoint {
    /// Whether this code wrote it (the same source hash): a checkpoint of other code holds
    /// state that code made (the network's a0, for one), so continuing it would mix two
    /// versions of the model.
    pub fn is_this_build(&self) -> bool {
        self.source == SOURCE_HASH
    }
}

fn data(path: &Path, what: impl Into<String>) -> Error {
    Error::Data {
        path: path.display().to_string(),
        what: what.into(),
    }
}

/// Write atomically ([`crate::io::write_atomic`]).
pub fn write(path: &Path, c: &Checkpoint) -> Result<()> {
    let o = bincode_options(u64::MAX);
    let header = Header {
        magic: MAGIC.into(),
        format: FORMAT,
        version: env!("CARGO_PKG_VERSION").into(),
        source: SOURCE_HASH.into(),
    };
    let mut bytes = o
        .serialize(&header)
        .map_err(|e| data(path, e.to_string()))?;
    o.serialize_into(&mut bytes, c)
        .map_err(|e| data(path, e.to_string()))?;
    crate::io::write_atomic(path, &bytes)
}

/// Read and check a checkpoint.
pub fn read(path: &Path) -> Result<Checkpoint> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path.display().to_string(), e))?;
    let o = bincode_options(bytes.len() as u64);
    let mut cur = std::io::Cursor::new(&bytes[..]);
    let header: Header = match o.deserialize_from::<_, Header>(&mut cur) {
        Ok(h) if h.magic == MAGIC => h,
        _ => return Err(data(path, "not an hbsfrac checkpoint")),
    };
    if header.format != FORMAT {
        return Err(data(
            path,
            format!(
                "a checkpoint of hbsfrac {} (format {}); this is hbsfrac {} (format {FORMAT}) and cannot continue it",
                header.version,
                header.format,
                env!("CARGO_PKG_VERSION")
            ),
        ));
    }
    let mut c: Checkpoint = o.deserialize_from(&mut cur).map_err(|e| {
        data(
            path,
            format!("the checkpoint is damaged or truncated ({e}); the run cannot resume from it"),
        )
    })?;
    if cur.position() as usize != bytes.len() {
        return Err(data(path, "the checkpoint has trailing bytes (damaged)"));
    }
    c.source = header.source;
    Ok(c)
}

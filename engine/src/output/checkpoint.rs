//! Restart checkpoints (docs/architecture.md#checkpoint): `checkpoint.bin` in the run's output directory holds
//! the simulation's dynamic state ([`SimState`]) and where each output file stood, so that
//! a continued run is bit-identical to one that never stopped.
//!
//! Format: the magic `THERMOGRAN-CKPT`, a little-endian u32 format version, then the
//! [`Checkpoint`] encoded with `postcard` (floats as their exact IEEE bytes). The file is
//! written beside the old one, synced and renamed over it, so a kill at any moment leaves
//! the previous checkpoint or the new one, never a torn file.

use crate::sim::SimState;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the checkpoint file in the run's output directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
const MAGIC: &[u8; 15] = b"THERMOGRAN-CKPT";
/// Format 2: particles carry 1/m and 1/I. Format 3: the reverse pair list holds only pairs
/// across blocks of the pair pass (`neighbor::NEWTON_BLOCK`). Format 4: rolling springs
/// (pair and wall histories) and the rolling dissipation. Format 6: the live contacts'
/// states by ids (`contact::history::ContactHistory`) and where and when the neighbour list
/// was built (no list, no list positions: a restart builds the list again); the vertex
/// temperatures of tracked walls with in-plane conduction. Format 7: the per-particle worn
/// mass of `history/attrition` and the run's worn mass and the energy it took.
/// Format 8: the heat tally's rolling-resistance heat (`heating_rolling`).
/// Format 9: the per-particle compaction state of `history/powder`; the per-particle
/// breakage state of `hertz/fragmentation/bruchmueller`, the run's breakage totals, and
/// whether a removed particle broke.
/// Format 10: no neighbour-build count (a counter of the run, not state a continued run
/// needs; the run summary counts the builds of each part).
pub const FORMAT: u32 = 10;

/// A checkpoint: the simulation's state and where each output file stood when it was written.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// thermogran version that wrote it.
    pub version: String,
    /// The case text of the run.
    pub case_text: String,
    /// The simulation's dynamic state (particles, walls, contact histories, counters).
    pub sim: SimState,
    /// Number of the next HDF5 frame, and the time of the last one written.
    pub next_frame: usize,
    /// Time of the last HDF5 frame written (s).
    pub last_frame_time: f64,
    /// The status time series so far (for the HDF5 status datasets).
    pub rows: Vec<Vec<f64>>,
    /// Byte lengths of `status.csv`, `probes.csv`, `removed.csv` at the checkpoint; rows
    /// written after it are cut off on restart.
    pub csv_len: [u64; 3],
    /// Removed particles already written to `removed.csv`.
    pub written_removed: usize,
}

/// A [`Checkpoint`] of borrowed parts, written as a [`Checkpoint`] is (the same fields in
/// the same order, read back by [`read`]): the state of a running simulation written
/// without a copy of it.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CheckpointRef<'a> {
    /// thermogran version that writes it.
    pub version: &'a str,
    /// The case text of the run.
    pub case_text: &'a str,
    /// The simulation's dynamic state.
    pub sim: &'a SimState,
    /// Number of the next HDF5 frame.
    pub next_frame: usize,
    /// Time of the last HDF5 frame written (s).
    pub last_frame_time: f64,
    /// The status time series so far.
    pub rows: &'a [Vec<f64>],
    /// Byte lengths of `status.csv`, `probes.csv`, `removed.csv`.
    pub csv_len: [u64; 3],
    /// Removed particles already written to `removed.csv`.
    pub written_removed: usize,
}

impl Checkpoint {
    /// The checkpoint's parts, borrowed.
    pub fn parts(&self) -> CheckpointRef<'_> {
        CheckpointRef {
            version: &self.version,
            case_text: &self.case_text,
            sim: &self.sim,
            next_frame: self.next_frame,
            last_frame_time: self.last_frame_time,
            rows: &self.rows,
            csv_len: self.csv_len,
            written_removed: self.written_removed,
        }
    }
}

/// Errors of reading or writing a checkpoint; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read or written
    /// (`cause` is in the message, not the error chain: printed once)
    #[error("{path}: {cause}")]
    Io {
        /// The checkpoint file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The file is not a checkpoint (wrong magic) or cannot be decoded.
    #[error("{path}: not a thermogran checkpoint, or a damaged one ({why})")]
    Damaged {
        /// The checkpoint file.
        path: PathBuf,
        /// What could not be read (signature, encoding, decoding).
        why: Damage,
    },
    /// The checkpoint was written in another format version than [`FORMAT`].
    #[error("{path}: checkpoint format {found}; this thermogran reads format {expected} only (the file was written by another version of thermogran: continue the run with that version, or start it again from the case)")]
    Format {
        /// The checkpoint file.
        path: PathBuf,
        /// The format version found in the file.
        found: u32,
        /// The format version this build reads ([`FORMAT`]).
        expected: u32,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> CheckpointError + '_ {
    move |cause| CheckpointError::Io {
        path: path.to_path_buf(),
        cause,
    }
}

/// Why a checkpoint cannot be encoded or read (postcard's reason is in the message, not
/// in the error chain: printed once).
#[derive(Debug, thiserror::Error)]
pub enum Damage {
    /// The file does not begin with the checkpoint signature and format number.
    #[error("it does not start with the checkpoint signature")]
    Signature,
    /// The state could not be serialised.
    #[error("cannot encode: {0}")]
    Encode(postcard::Error),
    /// The body does not decode as a checkpoint of this format.
    #[error("{0}")]
    Decode(postcard::Error),
}

/// Write `dir/checkpoint.bin` atomically (temporary file, fsync, rename, fsync of the
/// directory). The state is encoded straight into the file through a buffer, so that the
/// encoded bytes are never held in memory whole beside the state.
pub fn write(dir: &Path, ck: &Checkpoint) -> Result<(), CheckpointError> {
    write_parts(dir, &ck.parts())
}

/// [`write`] of a checkpoint of borrowed parts.
pub fn write_parts(dir: &Path, ck: &CheckpointRef<'_>) -> Result<(), CheckpointError> {
    let path = dir.join(CHECKPOINT_FILE);
    let tmp = dir.join(format!("{CHECKPOINT_FILE}.tmp"));
    {
        let f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        let mut w = Kept {
            inner: std::io::BufWriter::new(f),
            error: None,
        };
        w.write_all(MAGIC).map_err(io(&tmp))?;
        w.write_all(&FORMAT.to_le_bytes()).map_err(io(&tmp))?;
        let encoded = postcard::to_io(ck, &mut w).map(|_| ());
        // postcard reports a failed write as a full buffer: the writer kept the cause
        if let Some(e) = w.error.take() {
            return Err(io(&tmp)(e));
        }
        encoded.map_err(|e| CheckpointError::Damaged {
            path: path.clone(),
            why: Damage::Encode(e),
        })?;
        let f = w.inner.into_inner().map_err(|e| io(&tmp)(e.into_error()))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    std::fs::rename(&tmp, &path).map_err(io(&path))?;
    if let Ok(d) = std::fs::File::open(dir) {
        // the rename itself must survive a power loss; not all systems allow syncing a
        // directory, and the checkpoint is complete either way
        let _ = d.sync_all();
    }
    Ok(())
}

/// A writer that keeps the first error of its writes (postcard passes only that a write
/// failed, not why).
struct Kept<W: Write> {
    inner: W,
    error: Option<std::io::Error>,
}

impl<W: Write> Kept<W> {
    /// `r`, its error kept if it is the first (a retried interruption is not one).
    fn keep<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        r.inspect_err(|e| {
            if self.error.is_none() && e.kind() != std::io::ErrorKind::Interrupted {
                self.error = Some(std::io::Error::new(e.kind(), e.to_string()));
            }
        })
    }
}

impl<W: Write> Write for Kept<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.keep(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.keep(r)
    }
}

/// Read `dir/checkpoint.bin`.
pub fn read(dir: &Path) -> Result<Checkpoint, CheckpointError> {
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&path).map_err(io(&path))?;
    let damaged = |why: Damage| CheckpointError::Damaged {
        path: path.clone(),
        why,
    };
    let n = MAGIC.len();
    if bytes.len() < n + 4 || &bytes[..n] != MAGIC {
        return Err(damaged(Damage::Signature));
    }
    let format = u32::from_le_bytes(bytes[n..n + 4].try_into().expect("4 bytes"));
    if format != FORMAT {
        return Err(CheckpointError::Format {
            path,
            found: format,
            expected: FORMAT,
        });
    }
    postcard::from_bytes(&bytes[n + 4..]).map_err(|e| damaged(Damage::Decode(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garbage_and_truncated_files_are_clear_errors() {
        let dir = std::env::temp_dir().join(format!("tg-ckpt-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(CHECKPOINT_FILE);
        std::fs::write(&p, b"hello").unwrap();
        let e = read(&dir).unwrap_err().to_string();
        assert!(e.contains("not a thermogran checkpoint"), "{e}");
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&FORMAT.to_le_bytes());
        b.extend_from_slice(&[1, 2, 3]);
        std::fs::write(&p, &b).unwrap();
        let e = read(&dir).unwrap_err().to_string();
        assert!(e.contains("damaged"), "{e}");
        // a checkpoint of format 9 (with the neighbour-build count) is refused by its
        // format
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&9u32.to_le_bytes());
        b.extend_from_slice(&[0; 64]);
        std::fs::write(&p, &b).unwrap();
        let e = read(&dir).unwrap_err().to_string();
        assert!(e.contains(&p.display().to_string()), "{e}");
        assert!(
            e.contains(&format!(
                "checkpoint format 9; this thermogran reads format {FORMAT} only"
            )),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

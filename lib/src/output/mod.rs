//! Output files: atomic writes (temp file, then rename) so that nothing already written is lost.
//!
//! ```
//! use granvdf::output::{claim_dir, csv_head, write_atomic};
//! # fn main() -> granvdf::Result {
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-output-{}", std::process::id()));
//! let _lock = claim_dir(&dir)?; // another process writing here now is refused
//! let csv = csv_head("a table", &[("t", "time, sqrt(d/g)")]) + "0.5\n";
//! write_atomic(&dir.join("t.csv"), csv.as_bytes())?; // a temporary file renamed into place
//! assert_eq!(std::fs::read_to_string(dir.join("t.csv"))?, "# a table\n#   t: time, sqrt(d/g)\nt\n0.5\n");
//! # drop(_lock);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

pub mod csv;
pub mod lock;
pub mod provenance;
pub mod run_folder;
pub mod runs;

use crate::Result;
pub use lock::{FolderBusy, FolderLock, LockError, LOCK_FILE};
use std::path::Path;

/// Writes `bytes` to `path` atomically (the engine's temporary file, fsync and rename); an
/// error names the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    granvdf_dem::checkpoint::write_atomic(path, bytes).map_err(|e| match e {
        granvdf_dem::DemError::Io { source, path } => {
            std::io::Error::new(source.kind(), format!("{path}: {source}"))
        }
        other => std::io::Error::other(other.to_string()),
    })
}

/// Writes a JSON value, pretty-printed, atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> std::io::Result<()> {
    let mut s = serde_json::to_string_pretty(value).expect("JSON values always serialise");
    s.push('\n');
    write_atomic(path, s.as_bytes())
}

/// Refuses an output folder that already holds results (its `marker` file), so that nothing
/// already written is lost, unless `force`; called before any work.
pub fn refuse_existing(dir: &Path, marker: &str, force: bool) -> Result {
    if !force && dir.join(marker).exists() {
        return Err(format!(
            "{} already holds results ({marker}); choose another --out, or --force to replace them (nothing was overwritten)",
            dir.display()
        )
        .into());
    }
    Ok(())
}

/// With `force`, empties an output folder of an earlier run of the same command (one that holds
/// one of `markers`), after the caller has checked its inputs; anything else is left alone. The
/// folder is locked first (a folder another process writes is refused, not emptied) and the lock
/// is returned for the caller to hold while it writes.
pub fn replace_existing(dir: &Path, markers: &[&str], force: bool) -> Result<Option<FolderLock>> {
    if !(force && markers.iter().any(|m| dir.join(m).exists())) {
        return Ok(None);
    }
    let lock = FolderLock::acquire(dir)?;
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        if e.file_name() == LOCK_FILE {
            continue;
        }
        if e.file_type()?.is_dir() {
            std::fs::remove_dir_all(e.path())?;
        } else {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(Some(lock))
}

/// Writes a summary.json with its `provenance` block (version, commit, command line; the
/// scene's fingerprint when `scene_toml` is given).
pub fn write_summary_json(
    path: &Path,
    mut value: serde_json::Value,
    scene_toml: Option<&str>,
) -> Result {
    crate::output::provenance::Provenance::current(scene_toml).stamp(&mut value);
    Ok(write_json(path, &value)?)
}

/// Creates the output folder (and parents) and locks it for this process, refusing a folder
/// that another process writes; hold the lock while writing.
pub fn claim_dir(dir: &Path) -> Result<FolderLock, LockError> {
    std::fs::create_dir_all(dir).map_err(|source| LockError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    FolderLock::acquire(dir)
}

/// The head of a self-describing CSV: `# ` lines saying what the table is and what each column
/// means (with its unit), then the header row (none without columns: the caller writes it). Readers skip the `#` lines (granvdf's reader,
/// numpy's loadtxt and pandas with comment='#').
pub fn csv_head(about: &str, columns: &[(&str, &str)]) -> String {
    let mut s = String::new();
    for line in about.lines() {
        s.push_str("# ");
        s.push_str(line);
        s.push('\n');
    }
    for (name, meaning) in columns {
        s.push_str(&format!("#   {name}: {meaning}\n"));
    }
    if !columns.is_empty() {
        let names: Vec<&str> = columns.iter().map(|c| c.0).collect();
        s.push_str(&names.join(","));
        s.push('\n');
    }
    s
}

/// Reads a number that JSON wrote as null because it was NaN (serde_json writes NaN as null):
/// `#[serde(deserialize_with = "crate::output::nan_or_number")]` on an f64 field, so that a
/// record with an undefined error reads back instead of being dropped.
pub fn nan_or_number<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

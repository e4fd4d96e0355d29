//! Output files: atomic writes (temp file, then rename) so that nothing already written is lost.

use crate::Result;
use std::path::Path;

/// Writes `bytes` to `path` atomically (the engine's temporary file, fsync and rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    granvdf_dem::checkpoint::write_atomic(path, bytes).map_err(|e| match e {
        granvdf_dem::DemError::Io { source, .. } => source,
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
/// already written is lost; called before any work.
pub fn refuse_existing(dir: &Path, marker: &str) -> Result {
    if dir.join(marker).exists() {
        return Err(format!(
            "{} already holds results ({marker}); choose another --out or remove the folder (nothing was overwritten)",
            dir.display()
        )
        .into());
    }
    Ok(())
}

/// Creates the output folder (and parents).
pub fn ensure_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)
}

/// A progress bar with rate and ETA, hidden when stderr is not a terminal.
pub fn progress_bar(total: u64, unit: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(total);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} ({{per_sec}}, ETA {{eta}})"
    ))
    .expect("valid progress template");
    pb.set_style(style);
    pb
}

//! Output files: atomic writes (temp file, then rename) so that nothing already written is lost.

pub mod lock;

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

/// Creates the output folder (and parents) and locks it for this process, refusing a folder
/// that another process writes; hold the lock while writing.
pub fn claim_dir(dir: &Path) -> Result<FolderLock, LockError> {
    std::fs::create_dir_all(dir).map_err(|source| LockError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    FolderLock::acquire(dir)
}

/// Progress of a long command: a bar with rate and ETA on a terminal; otherwise (a log file, a
/// batch job) a plain line on stderr at most every `GRANVDF_PROGRESS_EVERY` seconds (default 30).
#[derive(Clone)]
pub struct Progress {
    bar: indicatif::ProgressBar,
    plain: Option<std::sync::Arc<std::sync::Mutex<Plain>>>,
}

struct Plain {
    unit: String,
    message: String,
    len: u64,
    pos: u64,
    start: std::time::Instant,
    last: std::time::Instant,
    every: f64,
}

impl Plain {
    fn report(&mut self, force: bool) {
        let now = std::time::Instant::now();
        if !force && now.duration_since(self.last).as_secs_f64() < self.every {
            return;
        }
        self.last = now;
        let el = now.duration_since(self.start).as_secs_f64();
        let rate = self.pos as f64 / el.max(1e-9);
        let eta = if rate > 0.0 && self.len > self.pos {
            format!(", ETA {:.0} s", (self.len - self.pos) as f64 / rate)
        } else {
            String::new()
        };
        let pct = if self.len > 0 {
            format!("{:.1} % ", 100.0 * self.pos as f64 / self.len as f64)
        } else {
            String::new()
        };
        let rate = if rate >= 10.0 {
            format!("{rate:.0}")
        } else {
            format!("{rate:.3}")
        };
        eprintln!(
            "granvdf: {pct}({} / {} {}), {rate} {}/s after {:.1} s{eta}{}",
            self.pos,
            self.len,
            self.unit,
            self.unit,
            el,
            if self.message.is_empty() {
                String::new()
            } else {
                format!("; {}", self.message)
            }
        );
    }
}

impl Progress {
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        if let Some(p) = &self.plain {
            let mut p = p.lock().expect("progress lock");
            p.pos += n;
            p.report(false);
        }
    }

    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        if let Some(p) = &self.plain {
            let mut p = p.lock().expect("progress lock");
            p.pos = pos;
            p.report(false);
        }
    }

    /// A short state shown beside the bar (the current T, say).
    pub fn set_message(&self, m: String) {
        if let Some(p) = &self.plain {
            p.lock().expect("progress lock").message = m.clone();
        }
        self.bar.set_message(m);
    }

    pub fn set_length(&self, len: u64) {
        self.bar.set_length(len);
        if let Some(p) = &self.plain {
            p.lock().expect("progress lock").len = len;
        }
    }

    /// Clears the bar; the plain form ends with a last line.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
        if let Some(p) = &self.plain {
            let mut p = p.lock().expect("progress lock");
            if p.start.elapsed().as_secs_f64() >= p.every {
                p.report(true);
            }
        }
    }
}

/// The progress of `total` units (steps, runs, points).
pub fn progress_bar(total: u64, unit: &str) -> Progress {
    use std::io::IsTerminal;
    let pb = indicatif::ProgressBar::new(total);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} ({{per_sec}}, ETA {{eta}}) {{msg}}"
    ))
    .expect("valid progress template");
    pb.set_style(style);
    let plain = (!std::io::stderr().is_terminal()).then(|| {
        let every = std::env::var("GRANVDF_PROGRESS_EVERY")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| *v >= 0.0)
            .unwrap_or(30.0);
        let now = std::time::Instant::now();
        std::sync::Arc::new(std::sync::Mutex::new(Plain {
            unit: unit.to_string(),
            message: String::new(),
            len: total,
            pos: 0,
            start: now,
            last: now,
            every,
        }))
    });
    Progress { bar: pb, plain }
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

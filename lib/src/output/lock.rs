//! One writer per output folder: an OS advisory lock (flock) on `.granvdf.lock` inside the
//! folder, held for the life of the writer, so that a second process never writes into a running
//! run and a killed one leaves no lock behind (the kernel drops it with the process). The file
//! names the holder (pid, when it took the lock, its command line) for the refusal message.
//! Readers never take it.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};

/// The lock file inside a locked folder (removed when the writer ends normally).
pub const LOCK_FILE: &str = ".granvdf.lock";

/// Who holds a folder, as its lock file says.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Holder {
    pub pid: Option<u32>,
    /// When the holder took the lock (UTC, ISO 8601).
    pub since: Option<String>,
    pub command: Option<String>,
    /// The holder's start time in clock ticks after boot (/proc/PID/stat), to tell a live holder
    /// from a reused pid.
    pub start_ticks: Option<u64>,
}

impl Holder {
    fn of_this_process() -> Holder {
        Holder {
            pid: Some(std::process::id()),
            since: Some(utc_now()),
            command: Some(std::env::args().collect::<Vec<_>>().join(" ")),
            start_ticks: start_ticks(std::process::id()),
        }
    }

    fn to_text(&self) -> String {
        let mut s = String::new();
        if let Some(p) = self.pid {
            s.push_str(&format!("pid {p}\n"));
        }
        if let Some(t) = self.start_ticks {
            s.push_str(&format!("start_ticks {t}\n"));
        }
        if let Some(t) = &self.since {
            s.push_str(&format!("since {t}\n"));
        }
        if let Some(c) = &self.command {
            s.push_str(&format!("command {}\n", c.replace('\n', " ")));
        }
        s
    }

    fn parse(text: &str) -> Holder {
        let mut h = Holder::default();
        for line in text.lines() {
            let (k, v) = line.split_once(' ').unwrap_or((line, ""));
            match k {
                "pid" => h.pid = v.trim().parse().ok(),
                "start_ticks" => h.start_ticks = v.trim().parse().ok(),
                "since" => h.since = Some(v.trim().to_string()),
                "command" => h.command = Some(v.to_string()),
                _ => {}
            }
        }
        h
    }

    /// Reads the lock file of `dir` (without locking it); None when there is none.
    pub fn read(dir: &Path) -> Option<Holder> {
        std::fs::read_to_string(dir.join(LOCK_FILE))
            .ok()
            .map(|t| Holder::parse(&t))
    }

    /// Whether the process the file names is still running (the same pid with the same start
    /// time); false where /proc cannot tell.
    pub fn is_alive(&self) -> bool {
        match (self.pid, self.start_ticks) {
            (Some(p), Some(t)) => start_ticks(p) == Some(t),
            _ => false,
        }
    }

    /// "pid 123 (`granvdf dem run ...`, since 2026-12-19T01:30:12Z)".
    pub fn describe(&self) -> String {
        let mut s = match self.pid {
            Some(p) => format!("pid {p}"),
            None => "a process that has not yet written its name".to_string(),
        };
        let mut extra = Vec::new();
        if let Some(c) = &self.command {
            extra.push(format!("`{c}`"));
        }
        if let Some(t) = &self.since {
            extra.push(format!("since {t}"));
        }
        if !extra.is_empty() {
            s.push_str(&format!(" ({})", extra.join(", ")));
        }
        s
    }
}

/// A folder another process is writing.
#[derive(Debug, thiserror::Error)]
#[error("{} is in use: another granvdf process writes it, {}; wait for it to end, or stop it (kill {}) and continue the run afterwards (nothing was written)", dir.display(), holder.describe(), holder.pid.map_or("PID".to_string(), |p| p.to_string()))]
pub struct FolderBusy {
    pub dir: PathBuf,
    pub holder: Holder,
}

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error(transparent)]
    Busy(#[from] FolderBusy),
    #[error("{}: {source} (cannot lock the folder for writing)", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// The lock of one folder, shared by every holder in this process (a run's resume and its
/// closing outputs take it in turn without refusing each other).
#[derive(Clone, Debug)]
pub struct FolderLock(#[allow(dead_code)] Arc<Held>);

#[derive(Debug)]
struct Held {
    path: PathBuf,
    file: File,
}

impl Drop for Held {
    fn drop(&mut self) {
        // remove the file while still holding the lock: a process that opened it meanwhile finds
        // on locking that the path no longer names its file, and starts again
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
        let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
        // ours is dead by now; a lock of the same folder taken since then stays
        held.retain(|(_, w)| w.strong_count() > 0);
    }
}

/// The folders this process holds, by canonical path.
static HELD: Mutex<Vec<(PathBuf, Weak<Held>)>> = Mutex::new(Vec::new());

impl FolderLock {
    /// Locks the existing folder `dir` for writing, or says who holds it. Never blocks.
    pub fn acquire(dir: &Path) -> Result<FolderLock, LockError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LockError::Io { path, source }
        };
        let canon = dir.canonicalize().map_err(io(dir))?;
        let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(h) = held
            .iter()
            .find(|(d, _)| d == &canon)
            .and_then(|(_, w)| w.upgrade())
        {
            return Ok(FolderLock(h));
        }
        let path = canon.join(LOCK_FILE);
        loop {
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io(&path))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => {
                    let mut text = String::new();
                    let _ = file.read_to_string(&mut text);
                    return Err(FolderBusy {
                        dir: dir.to_path_buf(),
                        holder: Holder::parse(&text),
                    }
                    .into());
                }
                Err(TryLockError::Error(e)) => return Err(io(&path)(e)),
            }
            // the holder before us may have removed the file between our open and our lock
            if !same_file(&file, &path) {
                continue;
            }
            file.set_len(0).map_err(io(&path))?;
            file.write_all(Holder::of_this_process().to_text().as_bytes())
                .map_err(io(&path))?;
            let _ = file.sync_all();
            let h = Arc::new(Held { path, file });
            held.retain(|(_, w)| w.strong_count() > 0);
            held.push((canon, Arc::downgrade(&h)));
            return Ok(FolderLock(h));
        }
    }
}

/// Whether the open `file` is the file now at `path`.
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Field 22 of /proc/PID/stat: the process's start time in clock ticks after boot.
fn start_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // the command name (field 2) is in parentheses and may hold spaces
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// The current time as UTC ISO 8601, to the second.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // civil date from days since 1970-01-01 (H. Hinnant's algorithm)
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granvdf-lock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_lock_names_this_process_and_is_shared_within_it() {
        let d = tmp("shared");
        let a = FolderLock::acquire(&d).unwrap();
        let h = Holder::read(&d).expect("the lock file names the holder");
        assert_eq!(h.pid, Some(std::process::id()));
        assert!(h.is_alive(), "{h:?}");
        // a second holder in this process shares the lock instead of refusing itself
        let b = FolderLock::acquire(&d).unwrap();
        drop(a);
        assert!(d.join(LOCK_FILE).exists(), "still held by b");
        drop(b);
        assert!(
            !d.join(LOCK_FILE).exists(),
            "the last holder removes the file"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn another_open_file_description_is_refused_with_the_holder() {
        let d = tmp("busy");
        let _held = FolderLock::acquire(&d).unwrap();
        // what another process would do: its own open file and flock
        let f = File::open(d.join(LOCK_FILE)).unwrap();
        assert!(matches!(f.try_lock(), Err(TryLockError::WouldBlock)));
        let e = FolderBusy {
            dir: d.clone(),
            holder: Holder::read(&d).unwrap(),
        }
        .to_string();
        assert!(
            e.contains("is in use") && e.contains(&format!("pid {}", std::process::id())),
            "{e}"
        );
    }

    #[test]
    fn a_stale_file_of_a_dead_process_does_not_block() {
        let d = tmp("stale");
        std::fs::write(d.join(LOCK_FILE), "pid 999999999\nstart_ticks 1\n").unwrap();
        assert!(!Holder::read(&d).unwrap().is_alive());
        let l = FolderLock::acquire(&d).expect("nobody holds the flock");
        assert_eq!(Holder::read(&d).unwrap().pid, Some(std::process::id()));
        drop(l);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn utc_dates_come_out_in_iso_form() {
        let t = utc_now();
        assert_eq!(t.len(), 20, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z'), "{t}");
    }
}

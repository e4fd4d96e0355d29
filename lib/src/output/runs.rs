//! The run folders under a folder (`granvdf runs`): each finished DEM run with its scene, N,
//! cycles, T, K and its steady and life verdicts, found up to three levels down (a sweep's
//! points, a reproduction's runs).

use crate::jobs::dem::RunSummary;
use std::path::{Path, PathBuf};

/// One finished run folder.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    pub dir: PathBuf,
    pub scene: String,
    pub particles: usize,
    /// Drive cycles run (simulated time times the drive frequency; NaN without a drive).
    pub cycles: f64,
    pub temperature: f64,
    pub flatness: f64,
    pub flatness_err: f64,
    pub steady: String,
    pub life: String,
}

/// How deep below the folder runs are looked for.
const DEPTH: usize = 3;

/// The finished runs (folders with a summary.json of `dem run`) under `dir`, `dir` included,
/// in path order. Folders of other results (analyses, ensembles) are passed over.
pub fn list(dir: &Path) -> crate::Result<Vec<RunRow>> {
    if !dir.is_dir() {
        return Err(format!("{}: no such folder", dir.display()).into());
    }
    let mut out = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), 0)];
    while let Some((d, depth)) = stack.pop() {
        if let Some(row) = row_of(&d) {
            out.push(row);
        }
        if depth < DEPTH {
            if let Ok(entries) = std::fs::read_dir(&d) {
                for e in entries.flatten() {
                    if e.file_type().is_ok_and(|t| t.is_dir()) {
                        stack.push((e.path(), depth + 1));
                    }
                }
            }
        }
    }
    out.sort_by(|a, b| a.dir.cmp(&b.dir));
    Ok(out)
}

/// The row of a run folder, None for anything else.
fn row_of(d: &Path) -> Option<RunRow> {
    if !d.join("summary.json").is_file() || !d.join("scene.toml").is_file() {
        return None;
    }
    let s = RunSummary::read(d).ok()?;
    // the frequency as the scene built it; a scene this version no longer reads: cycles unknown
    let text = std::fs::read_to_string(d.join("scene.toml")).ok()?;
    let f = granvdf_dem::scene::Scene::from_toml(&text).map_or(f64::NAN, |sc| sc.drive_frequency());
    let m = &s.measure;
    Some(RunRow {
        dir: d.to_path_buf(),
        scene: s.scene,
        particles: s.particles,
        cycles: if f > 0.0 {
            s.simulated_time * f
        } else {
            f64::NAN
        },
        temperature: m.temperature,
        flatness: m.flatness,
        flatness_err: m.flatness_err,
        steady: m.steady_verdict.name().to_string(),
        life: m.life.name().to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_without_runs_lists_none_and_a_missing_one_is_named() {
        let d = std::env::temp_dir().join(format!("granvdf-runs-{}", std::process::id()));
        std::fs::create_dir_all(d.join("a/b")).unwrap();
        std::fs::write(d.join("a/summary.json"), "{}").unwrap(); // no scene.toml: not a run
        assert!(list(&d).unwrap().is_empty());
        let e = list(&d.join("nothing")).unwrap_err().to_string();
        assert!(e.contains("no such folder"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}

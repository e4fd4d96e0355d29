//! The same bed timed in LAMMPS: `granvdf bench dem --lammps` exports the scene for the
//! benchmark's steps, runs the deck without its dump in 1 rank and, with mpirun, in N ranks,
//! and reads LAMMPS's own loop time of the main run.

use super::export;
use crate::output::{claim_dir, write_atomic};
use crate::Result;
use granvdf_dem::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::Command;

/// Whether `program arg` runs and succeeds (a binary present on the PATH).
pub fn runs(program: &str, arg: &str) -> bool {
    Command::new(program)
        .arg(arg)
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The first LAMMPS binary on the PATH: lmp, lmp_serial, lmp_stable or lmp_mpi.
pub fn find_lammps() -> Option<std::path::PathBuf> {
    ["lmp", "lmp_serial", "lmp_stable", "lmp_mpi"]
        .into_iter()
        .find(|n| runs(n, "-h"))
        .map(std::path::PathBuf::from)
}

/// One LAMMPS run of the benchmark deck.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LammpsRun {
    pub ranks: usize,
    pub steps: u64,
    /// LAMMPS's "Loop time" of the main run (the pre-roll apart), s.
    pub seconds: f64,
    pub steps_per_second: f64,
    pub particle_steps_per_second: f64,
}

/// Runs in.bench in `dir` with LAMMPS `lmp` on `r` ranks (through `mpirun` when more than one)
/// and returns the loop time of its `main_steps`-step run (s), read from its log.
fn time_lammps(lmp: &Path, r: usize, dir: &Path, main_steps: u64) -> Result<f64> {
    let log = format!("log.{r}");
    let mut cmd = if r == 1 {
        Command::new(lmp)
    } else {
        let mut c = Command::new("mpirun");
        c.args([
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
            &r.to_string(),
        ])
        .arg(lmp);
        c
    };
    cmd.args(["-in", "in.bench", "-log", &log, "-screen", "none"])
        .current_dir(dir);
    let o = cmd
        .output()
        .map_err(|e| format!("{}: {e}", lmp.display()))?;
    if !o.status.success() {
        return Err(format!(
            "LAMMPS ({r} ranks) failed: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )
        .into());
    }
    let text = std::fs::read_to_string(dir.join(&log))?;
    // "Loop time of 2.08 on 1 procs for 10000 steps with 7596 atoms": the main run's line
    text.lines()
        .filter_map(|l| l.strip_prefix("Loop time of "))
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let s: f64 = w.first()?.parse().ok()?;
            let k: u64 = w.get(5)?.parse().ok()?;
            (k == main_steps).then_some(s)
        })
        .next_back()
        .ok_or_else(|| {
            format!(
                "{}: no loop time of the {main_steps}-step run",
                dir.join(&log).display()
            )
            .into()
        })
}

/// Runs `scene`, cut to `steps` steps after the pre-roll, in LAMMPS `lmp` with each rank count
/// of `ranks` (more than 1 through `mpirun`), in the folder `dir`.
pub fn bench_lammps(
    scene: &Scene,
    steps: u64,
    lmp: &Path,
    ranks: &[usize],
    dir: &Path,
) -> Result<Vec<LammpsRun>> {
    let mut scene = scene.clone();
    let built = scene.build()?;
    let (dt, f) = (built.config.dt, built.config.container.drive.frequency);
    if !(f > 0.0) {
        return Err("bench dem --lammps needs a driven scene (drive.frequency > 0)".into());
    }
    let cycles = steps as f64 * dt * f;
    scene.set_cycles(cycles);
    // the deck is timed without its dump: a short benchmark run only needs a sampling interval
    // that fits its window
    let out = scene.output.get_or_insert_with(Default::default);
    let window = (2.0 / 3.0) * cycles / f;
    out.sample_interval = Some(out.sample_interval.unwrap_or(0.05).min(0.5 * window));
    let built = scene.build()?;
    let main_steps = (built.t_end / dt).round() as u64;
    let _lock = claim_dir(dir)?;
    write_atomic(
        &dir.join(export::DATA_NAME),
        export::data_file(&built).as_bytes(),
    )?;
    // the benchmark times the dynamics alone: no dump
    let deck: String = export::deck(&built)?
        .lines()
        .filter(|l| !l.starts_with("dump"))
        .map(|l| format!("{l}\n"))
        .collect();
    write_atomic(&dir.join("in.bench"), deck.as_bytes())?;
    let mut out = Vec::new();
    for &r in ranks {
        let seconds = time_lammps(lmp, r, dir, main_steps)?;
        let sps = main_steps as f64 / seconds;
        out.push(LammpsRun {
            ranks: r,
            steps: main_steps,
            seconds,
            steps_per_second: sps,
            particle_steps_per_second: sps * built.spheres.len() as f64,
        });
    }
    Ok(out)
}

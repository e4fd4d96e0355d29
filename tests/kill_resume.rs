//! Nothing lost, nothing half-done: real child processes are killed with SIGKILL at random moments
//! and at exact stages (a checkpoint's temporary file written but not renamed, a checkpoint in
//! place, each closing output, every output but the summary), across AB2 and Verlet, 1 and 2
//! threads, and a sweep; every output file of the resumed run must be byte-identical to an
//! unbroken run's (the summary's wall-clock fields excepted). Bad checkpoints (another scene,
//! another format version, truncated) are refused and leave the folder as it was.

mod common;
use common::{bin, tmp};

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn run_ok(c: &mut Command) {
    let out = c.output().expect("granvdf runs");
    assert!(
        out.status.success(),
        "granvdf failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A short scene of the letter's bed (scatterers, rotation, a dump frame every time unit,
/// checkpoints every 0.5 time units): about 0.4 s of work.
fn scene(dir: &Path, scheme: &str) -> PathBuf {
    let p = dir.join(format!("scene-{scheme}.toml"));
    let text = format!(
        "name = \"kill-{scheme}\"\nseed = 7\nscheme = \"{scheme}\"\n[run]\ncycles = 3\nmeasure_from_cycles = 1\n\
         [particles]\ncount = 150\narea_fraction = 0.2\n[scatterers]\nfraction = 0.23\n\
         [output]\ncheckpoint_interval = 0.5\ndump_interval = 1.0\nphase_bins = 4\n\
         structure_interval = 0.5\n"
    );
    std::fs::write(&p, text).unwrap();
    p
}

/// Summary keys that depend on the wall clock or on how the run was split.
const VOLATILE: [&str; 7] = [
    "provenance",
    "wall_seconds",
    "steps_per_second",
    "particle_steps_per_second",
    "steps_this_run",
    "resumed_from_step",
    "threads",
];

/// Every file of a run folder (recursively), the summaries without their volatile keys.
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let rel = p.strip_prefix(dir).unwrap().display().to_string();
            let mut bytes = std::fs::read(&p).unwrap();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if name == "summary.json" || name == "table.json" {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                drop_volatile(&mut v);
                bytes = serde_json::to_vec(&v).unwrap();
            } else if name == "table.csv" {
                bytes = csv_without_volatile(&bytes);
            }
            out.insert(rel, bytes);
        }
    }
    out
}

fn drop_volatile(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            VOLATILE.iter().for_each(|k| {
                m.remove(*k);
            });
            m.values_mut().for_each(drop_volatile);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_volatile),
        _ => {}
    }
}

/// A sweep table without its volatile columns (the last ones, by the header).
fn csv_without_volatile(bytes: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(bytes);
    let comments: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
    let mut lines = text.lines().skip(comments.len());
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let keep = header.iter().take_while(|h| !VOLATILE.contains(h)).count();
    assert!(
        header[keep..].iter().all(|h| VOLATILE.contains(h)),
        "volatile columns come last: {header:?}"
    );
    if keep == header.len() {
        return bytes.to_vec();
    }
    let mut out = comments.join("\n");
    out.push('\n');
    out.push_str(&header[..keep].join(","));
    for l in lines {
        // the kept columns are before the volatile ones, which are numbers (no quoted commas)
        let cut = l
            .rmatch_indices(',')
            .nth(header.len() - keep - 1)
            .map_or(l.len(), |(i, _)| i);
        out.push('\n');
        out.push_str(&l[..cut]);
    }
    out.into_bytes()
}

fn assert_same(reference: &Path, resumed: &Path, what: &str) {
    let (a, b) = (contents(reference), contents(resumed));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{what}: other files"
    );
    for (k, v) in &a {
        assert!(
            v == &b[k],
            "{what}: {k} differs from the unbroken run's ({} against {} bytes)",
            b[k].len(),
            v.len()
        );
    }
}

/// Spawns `dem run` (or a resume) with stderr piped.
fn spawn(args: &[&str], threads: usize, pause: Option<&str>) -> Child {
    let mut c = bin();
    c.args(args)
        .args(["--threads", &threads.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(p) = pause {
        c.env("GRANVDF_PAUSE_AT", p);
    }
    c.spawn().expect("granvdf starts")
}

/// SIGKILL (std's kill sends SIGKILL on Unix).
fn kill(mut child: Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// Waits until the child says it paused (or ends), then kills it; true if it paused.
fn kill_when_paused(mut child: Child) -> bool {
    let err = child.stderr.take().unwrap();
    let paused = BufReader::new(err)
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("granvdf: paused at"));
    kill(child);
    paused
}

/// A small deterministic generator for the kill moments.
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An unbroken run of `scene` into `out` on `threads` threads, with `extra` arguments.
fn unbroken(scene: &str, out: &Path, threads: &str, extra: &[&str]) {
    run_ok(
        bin()
            .args([
                "dem",
                "run",
                scene,
                "--threads",
                threads,
                "--out",
                out.to_str().unwrap(),
            ])
            .args(extra),
    );
}

fn resume(dir: &Path, threads: usize) {
    run_ok(bin().args([
        "dem",
        "run",
        "--resume",
        dir.to_str().unwrap(),
        "--threads",
        &threads.to_string(),
    ]));
}

#[test]
fn sigkill_at_any_moment_then_resume_gives_the_unbroken_run_byte_for_byte() {
    let d = tmp("random");
    let mut rng = Lcg(20261216);
    let mut trials = 0;
    for scheme in ["ab2", "verlet"] {
        let sc = scene(&d, scheme);
        let sc = sc.to_str().unwrap();
        let reference = d.join(format!("ref-{scheme}"));
        let t0 = Instant::now();
        unbroken(sc, &reference, "1", &[]);
        let wall = t0.elapsed().as_secs_f64();
        // the reference does not depend on the thread count
        let two = d.join(format!("ref2-{scheme}"));
        unbroken(sc, &two, "2", &[]);
        assert_same(&reference, &two, &format!("{scheme}, 2 threads against 1"));
        for k in 0..12 {
            let run = d.join(format!("{scheme}-{k}"));
            let (t_kill, t_resume) = (1 + k % 2, 1 + (k / 2) % 2);
            let child = spawn(
                &["dem", "run", sc, "--out", run.to_str().unwrap()],
                t_kill,
                None,
            );
            // from the set-up to past the end (the closing outputs)
            std::thread::sleep(Duration::from_secs_f64(rng.uniform() * 1.15 * wall));
            kill(child);
            if !run.join("scene.toml").exists() {
                continue; // killed before it wrote anything: nothing to resume
            }
            if k % 3 == 2 {
                // killed again while resuming
                let child = spawn(
                    &["dem", "run", "--resume", run.to_str().unwrap()],
                    t_resume,
                    None,
                );
                std::thread::sleep(Duration::from_secs_f64(rng.uniform() * 0.6 * wall));
                kill(child);
            }
            resume(&run, t_resume);
            assert_same(&reference, &run, &format!("{scheme}, trial {k}"));
            trials += 1;
        }
    }
    assert!(trials >= 20, "only {trials} trials had a folder to resume");
}

#[test]
fn sigkill_at_each_stage_of_checkpoints_and_closing_outputs_loses_nothing() {
    let d = tmp("stages");
    for scheme in ["ab2", "verlet"] {
        let sc = scene(&d, scheme);
        let sc = sc.to_str().unwrap();
        let reference = d.join(format!("ref-{scheme}"));
        unbroken(sc, &reference, "1", &[]);
        // checkpoint-written:1 is the step-0 checkpoint: the run stops before it has one
        for stage in [
            "checkpoint-written:1",
            "checkpoint-written:4",
            "checkpoint-done:3",
            "finished-0",
            "finished-1",
            "finished-2",
            "outputs-written",
        ] {
            let run = d.join(format!("{scheme}-{}", stage.replace(':', "-")));
            let child = spawn(
                &["dem", "run", sc, "--out", run.to_str().unwrap()],
                2,
                Some(stage),
            );
            assert!(
                kill_when_paused(child),
                "{scheme}: the run never reached {stage}"
            );
            resume(&run, 1);
            assert_same(&reference, &run, &format!("{scheme}, killed at {stage}"));
        }
    }
}

#[test]
fn a_sweep_killed_and_run_again_gives_the_unbroken_sweep() {
    let d = tmp("sweep");
    let sc = scene(&d, "ab2");
    let sweep = d.join("sweep.toml");
    std::fs::write(
        &sweep,
        format!("name = \"kill\"\nbase = \"{}\"\n[[axis]]\nkey = \"contact.bottom.mu\"\nvalues = [0.05, 0.8]\n", sc.display()),
    )
    .unwrap();
    let reference = d.join("ref");
    let t0 = Instant::now();
    run_ok(bin().args([
        "sweep",
        "run",
        sweep.to_str().unwrap(),
        "--jobs",
        "2",
        "--out",
        reference.to_str().unwrap(),
    ]));
    let wall = t0.elapsed().as_secs_f64();
    let mut rng = Lcg(7);
    for k in 0..3 {
        let out = d.join(format!("killed-{k}"));
        let child = bin()
            .args([
                "sweep",
                "run",
                sweep.to_str().unwrap(),
                "--jobs",
                "2",
                "--out",
                out.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64((0.2 + 0.7 * rng.uniform()) * wall));
        kill(child);
        run_ok(bin().args([
            "sweep",
            "run",
            sweep.to_str().unwrap(),
            "--jobs",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]));
        assert_same(&reference, &out, &format!("sweep killed at trial {k}"));
    }
}

/// Every file of a folder with its bytes (no key dropped), but the lock file: a killed run
/// leaves its own, which the next process to open the folder takes over.
fn raw(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && !p.ends_with(".granvdf.lock"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

fn refused_and_untouched(run: &Path, expect: &str) {
    let before = raw(run);
    let out = bin()
        .args(["dem", "run", "--resume", run.to_str().unwrap()])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a bad checkpoint was accepted");
    assert!(e.contains(expect), "the error should say `{expect}`: {e}");
    assert!(raw(run) == before, "the refused resume changed the folder");
}

#[test]
fn a_checkpoint_of_another_scene_version_or_length_is_refused_and_the_folder_kept() {
    let d = tmp("refuse");
    let sc = scene(&d, "ab2");
    let sc = sc.to_str().unwrap();
    let (a, b) = (d.join("a"), d.join("b"));
    // two runs stopped half-way, at their third checkpoint
    for (dir, seed) in [(&a, "1"), (&b, "2")] {
        let child = spawn(
            &[
                "dem",
                "run",
                sc,
                "--seed",
                seed,
                "--out",
                dir.to_str().unwrap(),
            ],
            1,
            Some("checkpoint-done:3"),
        );
        assert!(kill_when_paused(child));
    }
    let good = std::fs::read(b.join("checkpoint.bin")).unwrap();
    std::fs::copy(a.join("checkpoint.bin"), b.join("checkpoint.bin")).unwrap();
    refused_and_untouched(&b, "written for a different scene");
    let mut old = good.clone();
    old[6..8].copy_from_slice(b"01");
    std::fs::write(b.join("checkpoint.bin"), &old).unwrap();
    refused_and_untouched(&b, "format version 01");
    std::fs::write(b.join("checkpoint.bin"), &good[..good.len() / 2]).unwrap();
    refused_and_untouched(&b, "truncated or damaged");
    let mut flipped = good.clone();
    flipped[good.len() / 3] ^= 1;
    std::fs::write(b.join("checkpoint.bin"), &flipped).unwrap();
    refused_and_untouched(&b, "truncated or damaged");
    // a streamed file cut shorter than the checkpoint recorded
    std::fs::write(b.join("checkpoint.bin"), &good).unwrap();
    let energy = std::fs::read(b.join("energy.csv")).unwrap();
    std::fs::write(b.join("energy.csv"), &energy[..100]).unwrap();
    refused_and_untouched(&b, "shorter");
    // a scene.toml edited after the stop (other output settings) is refused too
    std::fs::write(b.join("energy.csv"), &energy).unwrap();
    let scene_text = std::fs::read_to_string(b.join("scene.toml")).unwrap();
    std::fs::write(
        b.join("scene.toml"),
        scene_text.replace("phase_bins = 4", "phase_bins = 8"),
    )
    .unwrap();
    refused_and_untouched(&b, "other output or measurement settings");
    std::fs::write(b.join("scene.toml"), &scene_text).unwrap();
    // and the intact checkpoint still resumes
    resume(&b, 1);
}

#[test]
fn ctrl_c_writes_a_checkpoint_of_the_current_step_and_the_resume_is_exact() {
    let d = tmp("sigint");
    let sc = scene(&d, "ab2");
    let sc = sc.to_str().unwrap();
    // 20 cycles (a few seconds): long enough that the interrupt lands mid-run on any machine
    let reference = d.join("ref");
    unbroken(sc, &reference, "1", &["--cycles", "20"]);
    let run = d.join("run");
    // wait for the step-0 checkpoint (the run is under way), then interrupt it
    let child = spawn(
        &[
            "dem",
            "run",
            sc,
            "--cycles",
            "20",
            "--out",
            run.to_str().unwrap(),
        ],
        1,
        None,
    );
    let t0 = Instant::now();
    while !run.join("checkpoint.bin").exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(200));
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted at step") && err.contains("--resume"),
        "{err}"
    );
    let step: u64 = err
        .split("interrupted at step ")
        .nth(1)
        .unwrap()
        .split(';')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    resume(&run, 2);
    // the resume started from the step the run stopped at, not from a periodic checkpoint
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["resumed_from_step"], step);
    assert_same(&reference, &run, "interrupted with SIGINT");
}

#[test]
fn a_full_disk_stops_the_run_with_a_clear_error_and_the_resume_loses_nothing() {
    let d = tmp("enospc");
    let sc = scene(&d, "ab2");
    let sc = sc.to_str().unwrap();
    let reference = d.join("ref");
    unbroken(sc, &reference, "1", &[]);
    let mut failed = 0;
    // the N-th write of the run (a streamed flush, a checkpoint, a closing output) finds the
    // disk full after half its bytes: from the step-0 checkpoint to the closing outputs
    for n in [1, 2, 3, 5, 8, 13, 21, 34, 55, 89] {
        let run = d.join(format!("full-{n}"));
        let out = bin()
            .args(["dem", "run", sc, "--threads", "1", "--out"])
            .arg(&run)
            .env("GRANVDF_FAIL_WRITE", n.to_string())
            .output()
            .unwrap();
        if out.status.success() {
            continue; // the run had fewer writes than n
        }
        failed += 1;
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(
            e.contains("No space left on device") && e.contains(&run.display().to_string()),
            "write {n}: the error should name the disk and the file: {e}"
        );
        assert!(
            !run.join("summary.json").exists(),
            "write {n}: a failed run left a summary"
        );
        // the space is freed: the resume ends as the unbroken run (a run stopped before it
        // wrote its scene.toml has nothing to resume: the same command starts it again)
        if run.join("scene.toml").exists() {
            resume(&run, 2);
        } else {
            unbroken(sc, &run, "2", &[]);
        }
        assert_same(&reference, &run, &format!("disk full at write {n}"));
    }
    assert!(failed >= 6, "only {failed} runs met the full disk");
}

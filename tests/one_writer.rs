//! One writer per run folder: while a run is in progress (held at a checkpoint by the test hook),
//! a resume, a fresh run, a forced fresh run and a second sweep over its folder are refused or
//! skipped, naming the process that holds it, and no file in the folder changes; a holder killed
//! with SIGKILL leaves no lock behind.

mod common;
use common::{bin, tmp};

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("granvdf runs")
}

/// A 40-sphere bed of one drive cycle (20,000 steps) with checkpoints every 0.2.
fn scene(dir: &Path) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(
        &p,
        "name = \"writer\"\nseed = 5\n[run]\ncycles = 1\nmeasure_from_cycles = 0.5\n\
         [particles]\ncount = 40\narea_fraction = 0.3\n[output]\ncheckpoint_interval = 0.2\n",
    )
    .unwrap();
    p
}

/// `dem run ARGS` held at its second checkpoint (the test hook), returned once it says so.
fn held_run(args: &[&str]) -> Child {
    let mut child = bin()
        .args(["dem", "run", "--threads", "1"])
        .args(args)
        .env("GRANVDF_PAUSE_AT", "checkpoint-done:2")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("granvdf starts");
    let err = child.stderr.take().unwrap();
    let mut lines = BufReader::new(err).lines();
    assert!(
        lines
            .by_ref()
            .map_while(Result::ok)
            .any(|l| l.contains("granvdf: paused at")),
        "the run did not reach its pause"
    );
    // keep draining stderr so that the child never blocks on a full pipe
    std::thread::spawn(move || lines.for_each(drop));
    child
}

/// Every file under `dir` (hidden ones too) with its bytes.
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn kill(mut c: Child) {
    let _ = c.kill();
    let _ = c.wait();
}

fn assert_refused_as_busy(o: &Output, pid: u32) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "accepted: {e}");
    assert!(
        e.contains("is in use") && e.contains(&format!("pid {pid}")) && e.contains("since"),
        "{e}"
    );
}

#[test]
fn a_running_run_refuses_a_second_writer_and_a_killed_one_resumes() {
    let d = tmp("run");
    let sc = scene(&d);
    let r = d.join("r");
    let (ss, rs) = (sc.to_str().unwrap(), r.to_str().unwrap());
    let child = held_run(&[ss, "--out", rs]);
    let pid = child.id();
    let before = contents(&r);
    assert!(before.contains_key(".granvdf.lock") && before.contains_key("checkpoint.bin"));
    for args in [
        vec!["dem", "run", "--resume", rs],
        vec!["dem", "run", ss, "--out", rs],
        vec!["dem", "run", ss, "--out", rs, "--force"],
    ] {
        assert_refused_as_busy(&run(&args), pid);
        assert_eq!(contents(&r), before, "{args:?} changed the folder");
    }
    // a killed holder leaves its lock file, but not its lock
    kill(child);
    let o = run(&["dem", "run", "--resume", rs, "--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(r.join("summary.json").exists());
    assert!(
        !r.join(".granvdf.lock").exists(),
        "a finished run removes its lock file"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

const SWEEP: &str = r#"
name = "writers"
base = "paper/steady-1000-20"
set = { "particles.count" = 20, "run.cycles" = 0.1, "run.measure_from_cycles" = 0.02 }
[[axis]]
key = "seed"
values = [1, 2]
"#;

#[test]
fn a_sweep_skips_a_point_running_elsewhere_and_a_later_one_picks_it_up() {
    let d = tmp("sweep");
    let f = d.join("s.toml");
    std::fs::write(&f, SWEEP).unwrap();
    let out = d.join("o");
    let (fs, os) = (f.to_str().unwrap(), out.to_str().unwrap());
    let names: Vec<String> = String::from_utf8(run(&["sweep", "list", fs]).stdout)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().nth(1).unwrap().to_string())
        .collect();
    assert_eq!(names.len(), 2);
    // another process writes the first point's folder
    let busy = out.join(&names[0]);
    std::fs::create_dir_all(&out).unwrap();
    let sc = scene(&d);
    let child = held_run(&[sc.to_str().unwrap(), "--out", busy.to_str().unwrap()]);
    let held = contents(&busy);
    let o = run(&["sweep", "run", fs, "--out", os, "--jobs", "1"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("running elsewhere") && e.contains(&names[0]) && e.contains("1 running now"),
        "{e}"
    );
    assert_eq!(
        contents(&busy),
        held,
        "the sweep wrote into a running folder"
    );
    assert!(out.join(&names[1]).join("summary.json").exists());
    let table = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert!(
        table.contains(&names[1]) && !table.contains(&names[0]),
        "{table}"
    );
    // merge alone says the same
    let o = run(&["sweep", "merge", os]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 running now"));
    // once the holder is gone (here: killed, its folder cleared), a later sweep runs the point
    kill(child);
    std::fs::remove_dir_all(&busy).unwrap();
    let o = run(&["sweep", "run", fs, "--out", os, "--jobs", "1"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && !e.contains("running elsewhere"),
        "{e}"
    );
    assert!(busy.join("summary.json").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_second_analysis_into_a_folder_in_use_is_refused() {
    let d = tmp("fp");
    let out = d.join("fp");
    std::fs::create_dir_all(&out).unwrap();
    // hold the folder as a writer would: this test process takes its lock
    let lock = std::fs::File::create(out.join(".granvdf.lock")).unwrap();
    std::fs::write(
        out.join(".granvdf.lock"),
        format!("pid {}\n", std::process::id()),
    )
    .unwrap();
    lock.try_lock().unwrap();
    let o = run(&[
        "fp",
        "steady",
        "--dim",
        "1",
        "--grid",
        "line",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused_as_busy_without_since(&o);
    assert!(!out.join("summary.json").exists());
    drop(lock);
    let o = run(&[
        "fp",
        "steady",
        "--dim",
        "1",
        "--grid",
        "line",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_dir_all(&d).unwrap();
}

fn assert_refused_as_busy_without_since(o: &Output) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "accepted: {e}");
    assert!(
        e.contains("is in use") && e.contains(&format!("pid {}", std::process::id())),
        "{e}"
    );
}

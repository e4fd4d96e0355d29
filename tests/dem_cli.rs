//! End-to-end tests of `granvdf dem run`: outputs, exact resume from a checkpoint, independence
//! of the thread count, and the errors a user meets with bad input.

mod common;
use common::{granvdf, ok, refused, tmp};

use std::path::{Path, PathBuf};

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_short_preset_run_writes_every_output_with_the_summary_keys() {
    let d = tmp("outputs");
    let out = d.join("run");
    ok(granvdf(&[
        "dem",
        "run",
        "paper/steady-1000-6.5",
        "--particles",
        "60",
        "--cycles",
        "0.15",
        "--out",
        out.to_str().unwrap(),
    ]));
    for f in [
        "summary.json",
        "energy.csv",
        "dump.lammpstrj",
        "checkpoint.bin",
        "scene.toml",
        "vdf_h.csv",
        "vdf_z.csv",
        "cycles.csv",
        "series.csv",
        "msd.csv",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let s: serde_json::Value = serde_json::from_slice(&bytes(&out.join("summary.json"))).unwrap();
    check_provenance(&s, &out);
    for k in [
        "steps",
        "simulated_time",
        "wall_seconds",
        "steps_per_second",
        "particles",
        "threads",
        "seed",
        "temperature",
        "flatness",
        "flatness_err",
        "speed_flatness",
        "diffusion",
        "diffusion_err",
        "moving_fraction",
        "steady",
        "steady_reason",
    ] {
        assert!(s.get(k).is_some(), "summary.json lacks {k}");
    }
    assert_eq!(s["steps"], 3000);
    assert!(s["temperature"].as_f64().unwrap() > 0.0 && s["flatness"].as_f64().unwrap() > 1.0);
    assert_eq!(s["particles"], 60);
    check_runs_list(&d, &s);
    check_energy_and_dump(&out);
    // the run folder is not overwritten
    let e = refused(granvdf(&[
        "dem",
        "run",
        "paper/steady-1000-6.5",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(
        e.contains("already holds a run") && e.contains("--resume"),
        "{e}"
    );
}

/// energy.csv names each column and its unit, then its header and a row per energy interval;
/// the dump holds the first and the last frame.
fn check_energy_and_dump(out: &Path) {
    let csv = String::from_utf8(bytes(&out.join("energy.csv"))).unwrap();
    // comment lines name each column and its unit, then the header row and the rows
    assert!(csv.starts_with("# granvdf energy.csv"));
    assert!(csv.contains("#   translational: sum of m v^2 / 2"));
    let table: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(table[0].starts_with("step,time,"));
    assert_eq!(table.len(), 1 + 1 + 3000 / 500);
    let dump = String::from_utf8(bytes(&out.join("dump.lammpstrj"))).unwrap();
    assert_eq!(
        dump.matches("ITEM: ATOMS id type x y z vx vy vz wx wy wz radius")
            .count(),
        2,
        "first and last frame"
    );
}

/// Provenance in summary.json: the version, the commit of a checkout, this command line and the
/// scene's hashes.
fn check_provenance(s: &serde_json::Value, out: &Path) {
    // provenance: version, the commit of a checkout, this command line, the scene's hashes
    let p = &s["provenance"];
    assert_eq!(p["granvdf_version"], env!("CARGO_PKG_VERSION"), "{p}");
    let cmd: Vec<&str> = p["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert!(
        cmd[1..].starts_with(&["dem", "run", "paper/steady-1000-6.5"]),
        "{cmd:?}"
    );
    if std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(".git")
        .exists()
    {
        let c = p["git_commit"].as_str().unwrap_or_default();
        assert!(
            c.len() == 40 && c.chars().all(|x| x.is_ascii_hexdigit()),
            "{p}"
        );
    }
    let scene = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    let (f, i) = granvdf::output::provenance::scene_hashes(&scene);
    assert_eq!(
        (
            p["scene_fingerprint"].as_str(),
            p["scene_identity"].as_str()
        ),
        (Some(&f[..]), Some(&i[..]))
    );
}

/// `granvdf runs` finds the run one level down, with its scene, N, cycles and verdicts; the
/// completions and the man page.
fn check_runs_list(d: &Path, s: &serde_json::Value) {
    // `granvdf runs` finds it one level down, with its scene, N, cycles and verdicts
    let list = ok(granvdf(&["runs", d.to_str().unwrap()]));
    let line = list
        .lines()
        .find(|l| l.contains("paper/steady-1000-6.5"))
        .unwrap_or_else(|| panic!("{list}"));
    let cols: Vec<&str> = line.split_whitespace().collect();
    assert!(
        cols[0].ends_with("run") && cols[2] == "60" && cols[3] == "0.1",
        "{line}"
    );
    assert!(
        line.contains(s["steady_verdict"].as_str().unwrap())
            && line.contains(s["life"].as_str().unwrap()),
        "{line}"
    );
    // completions and the man page
    assert!(ok(granvdf(&["completions", "bash"])).contains("_granvdf()"));
    assert!(ok(granvdf(&["man"])).contains(".TH granvdf 1"));
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one_byte_for_byte() {
    let d = tmp("resume");
    let (a, b) = (d.join("a"), d.join("b"));
    let common = ["--particles", "80", "--threads", "1"];
    let run = |dir: &Path, steps: &str| {
        let mut args = vec![
            "dem",
            "run",
            "paper/steady-1000-6.5",
            "--steps",
            steps,
            "--out",
            dir.to_str().unwrap(),
        ];
        args.extend(common);
        ok(granvdf(&args));
    };
    let resume = |dir: &Path, steps: &str| {
        ok(granvdf(&[
            "dem",
            "run",
            "--resume",
            dir.to_str().unwrap(),
            "--steps",
            steps,
            "--threads",
            "1",
        ]))
    };
    run(&a, "4000");
    run(&b, "2000");
    // keep the checkpoint at 2000, run on to 2600, then resume from the kept one as after a crash:
    // the outputs written after it must be cut back
    let keep = bytes(&b.join("checkpoint.bin"));
    resume(&b, "2600");
    std::fs::write(b.join("checkpoint.bin"), keep).unwrap();
    resume(&b, "4000");
    for f in ["checkpoint.bin", "energy.csv", "dump.lammpstrj"] {
        assert!(
            bytes(&a.join(f)) == bytes(&b.join(f)),
            "{f} differs after resume"
        );
    }
}

#[test]
fn the_result_does_not_depend_on_the_thread_count_or_the_vector_unit() {
    // a team of 1, 2 and 3 threads (800 spheres: at least 256 a thread), dilute and dense, on
    // the CPU's widest vector unit, and one and two threads on the narrower ones (GRANVDF_SIMD
    // caps the unit; where the CPU lacks one the run takes the widest it has, and still must agree)
    let d = tmp("threads");
    for preset in ["paper/steady-1000-20", "paper/steady-1000-40"] {
        let mut states = Vec::new();
        for (t, unit) in [
            ("1", ""),
            ("2", ""),
            ("3", ""),
            ("1", "baseline"),
            ("2", "avx2"),
        ] {
            let dir = d.join(format!("{}-{t}-{unit}", preset.replace('/', "-")));
            let out = common::bin()
                .env("GRANVDF_SIMD", unit)
                .args([
                    "dem",
                    "run",
                    preset,
                    "--particles",
                    "800",
                    "--steps",
                    "4000",
                    "--threads",
                    t,
                    "--out",
                    dir.to_str().unwrap(),
                ])
                .output()
                .expect("granvdf runs");
            ok(out);
            states.push(bytes(&dir.join("checkpoint.bin")));
        }
        assert!(
            states.iter().all(|s| *s == states[0]),
            "{preset}: the state differs between thread counts or vector units"
        );
    }
}

fn scene_file(dir: &Path, text: &str) -> String {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

const TWO: &str =
    "[box]\nlx = 10.0\nly = 10.0\nheight = 1.8\n[drive]\namplitude = 0.0\n[run]\ntime = 0.1\n";

#[test]
fn a_wrong_number_a_near_preset_name_and_a_driveless_cycle_get_the_range_or_the_fix() {
    let d = tmp("messages");
    let o = d.join("o");
    let run = |scene: &str, extra: &[&str]| {
        let mut a = vec!["dem", "run", scene, "--out", o.to_str().unwrap()];
        a.extend_from_slice(extra);
        refused(granvdf(&a))
    };
    // a negative count in a file: its range, not only "expected usize"
    let f = scene_file(&d, "[particles]\ncount = -5\narea_fraction = 0.2\n");
    let e = run(&f, &[]);
    assert!(e.contains("`particles.count` takes 1 to 10^7"), "{e}");
    // and on the command line
    let e = run("paper/steady-1000-6.5", &["--particles", "-5"]);
    assert!(e.contains("must be a whole number >= 1"), "{e}");
    // a near miss of a preset name: the nearest names, not all of them
    let e = run("paper/steady-1000-6.x", &[]);
    assert!(e.contains("did you mean paper/steady-1000-6.5"), "{e}");
    assert!(
        e.lines().count() <= 2 && e.contains("granvdf dem presets"),
        "{e}"
    );
    // cycles without a drive: the key to give instead
    let f = scene_file(
        &d,
        "[particles]\ncount = 5\narea_fraction = 0.2\n[drive]\nfrequency = 0.0\n",
    );
    let e = run(&f, &[]);
    assert!(
        e.contains("run.cycles") && e.contains("give run.time"),
        "{e}"
    );
    assert!(!o.exists(), "nothing is written");
}

#[test]
fn a_typo_in_a_scene_file_names_the_key_and_the_allowed_ones() {
    let d = tmp("typo");
    let f = scene_file(
        &d,
        &format!("{TWO}[scatterers]\nfraction = 0.2\ncentre_offset = 0.1\n"),
    );
    let e = refused(granvdf(&[
        "dem",
        "run",
        &f,
        "--out",
        d.join("o").to_str().unwrap(),
    ]));
    assert!(
        e.contains("centre_offset") && e.contains("center_offset") && e.contains("line"),
        "{e}"
    );
    assert!(!d.join("o").exists(), "nothing is written for a bad scene");
}

#[test]
fn set_changes_any_scene_key_and_is_checked_like_the_file() {
    let d = tmp("set");
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut a = vec!["dem", "run", "paper/steady-1000-40", "--particles", "40"];
        a.extend_from_slice(&["--cycles", "0.1", "--out", o, "--quiet"]);
        a.extend_from_slice(extra);
        granvdf(&a)
    };
    // a typo names the key and the allowed ones; a wrong type names the key; a bad range too
    let e = refused(run(&["--set", "box.heigth=2"]));
    assert!(e.contains("box.heigth") && e.contains("`height`"), "{e}");
    let e = refused(run(&["--set", "contact.bottom.mu=abc"]));
    assert!(e.contains("contact.bottom.mu") && e.contains("f64"), "{e}");
    let e = refused(run(&["--set", "box.height=-2"]));
    assert!(e.contains("box.height") && e.contains("> 0"), "{e}");
    let e = refused(run(&["--set", "box.height"]));
    assert!(e.contains("KEY=VALUE"), "{e}");
    assert!(!out.exists(), "nothing is written for a refused --set");
    // a good one lands in the run's scene.toml, as the same scene file would
    ok(run(&[
        "--set",
        "contact.bottom.mu=0.3",
        "--set",
        "drive.amplitude=1.1",
    ]));
    let scene = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    let t: toml::Table = toml::from_str(&scene).unwrap_or_else(|e| panic!("{e}\n{scene}"));
    assert_eq!(
        t["contact"]["bottom"]["mu"].as_float(),
        Some(0.3),
        "{scene}"
    );
    assert_eq!(t["drive"]["amplitude"].as_float(), Some(1.1), "{scene}");
    // and it cannot change a run on --resume
    let e = refused(granvdf(&[
        "dem",
        "run",
        "--resume",
        o,
        "--set",
        "drive.amplitude=1",
    ]));
    assert!(e.contains("--set"), "{e}");
}

#[test]
fn a_too_large_time_step_is_refused_with_the_computed_limit() {
    let d = tmp("dt");
    let f = scene_file(
        &d,
        &format!("dt = 5e-3\n{TWO}[[sphere]]\nx = [5.0, 5.0, 0.5]\n"),
    );
    let e = refused(granvdf(&[
        "dem",
        "run",
        &f,
        "--out",
        d.join("o").to_str().unwrap(),
    ]));
    assert!(
        e.contains("dt = 5e-3") && e.contains("t_c/10 = 1.41"),
        "{e}"
    );
}

#[test]
fn overlapping_initial_spheres_are_refused_with_their_indices() {
    let d = tmp("overlap");
    let f = scene_file(&d, &format!("{TWO}[[sphere]]\nx = [5.0, 5.0, 0.5]\n[[sphere]]\nx = [3.0, 3.0, 0.5]\n[[sphere]]\nx = [5.6, 5.0, 0.5]\n"));
    let e = refused(granvdf(&[
        "dem",
        "run",
        &f,
        "--out",
        d.join("o").to_str().unwrap(),
    ]));
    assert!(e.contains("spheres 0 and 2 overlap"), "{e}");
}

#[test]
fn every_preset_prints_as_a_scene_file_that_runs() {
    let d = tmp("show");
    let out = ok(granvdf(&["scene", "show", "paper/no-slip-1000-6.5"]));
    assert!(out.contains("slip = false"));
    let f = scene_file(&d, &out);
    ok(granvdf(&[
        "dem",
        "run",
        &f,
        "--particles",
        "30",
        "--steps",
        "200",
        "--out",
        d.join("o").to_str().unwrap(),
    ]));
    let e = refused(granvdf(&["scene", "show", "paper/steady-1000-6.6"]));
    assert!(
        e.contains("unknown preset") && e.contains("paper/steady-1000-6.5"),
        "{e}"
    );
}

/// A reader that stops early (`granvdf scene keys | head -1`) ends the program quietly, with no
/// panic from a print into the closed pipe.
#[test]
fn a_closed_output_pipe_ends_the_program_without_a_panic() {
    for args in [
        &["scene", "keys"][..],
        &["scene", "show", "paper/steady-1000-6.5"],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader); // the reader is gone before the first line is written
        let out = common::bin()
            .args(args)
            .stdout(writer)
            .output()
            .expect("granvdf runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        #[cfg(unix)]
        {
            use std::os::unix::process::ExitStatusExt;
            let sigpipe = 13;
            assert_eq!(out.status.signal(), Some(sigpipe), "{args:?}: {err}");
        }
    }
}

#[test]
fn bad_values_and_cross_field_errors_name_the_key_and_write_nothing() {
    let d = tmp("cross");
    let bed = ok(granvdf(&["scene", "show", "paper/steady-1000-6.5"]));
    let cases: Vec<(String, Vec<&str>, Vec<&str>)> = vec![
        (
            bed.replace("height = 1.8", "height = 0.8"),
            vec![],
            vec!["box.height = 0.8", "largest sphere diameter 1"],
        ),
        (
            bed.replace("measure_from_cycles = 25.0", "measure_from_cycles = 80.0"),
            vec![],
            vec![
                "run.measure_from_cycles = 80",
                "before the end of the run",
                "run.cycles = 75",
            ],
        ),
        (
            bed.clone(),
            vec!["--cycles", "0.01"],
            vec!["output.sample_interval = 0.05", "measurement window"],
        ),
        (
            bed.replace("amplitude = 1.2", "amplitude = 0.05"),
            vec![],
            vec!["Gamma", "never lifts a sphere", "drive.amplitude"],
        ),
        (
            bed.replace("count = 1000", "count = 20000000"),
            vec![],
            vec!["particles.count = 20000000", "[1, 10000000]"],
        ),
        (
            bed.clone(),
            vec!["--threads", "0"],
            vec!["--threads = 0", "[1, 1024]"],
        ),
        (
            bed.replace("[output]", "[output]\nphase_bins = 100000"),
            vec![],
            vec!["output.phase_bins = 100000"],
        ),
    ];
    for (k, (text, extra, want)) in cases.iter().enumerate() {
        let f = d.join(format!("bad{k}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = d.join(format!("o{k}"));
        let mut args = vec![
            "dem",
            "run",
            f.to_str().unwrap(),
            "--particles",
            "30",
            "--out",
            out.to_str().unwrap(),
        ];
        if want[0] == "particles.count = 20000000" {
            args.truncate(3);
            args.extend(["--out", out.to_str().unwrap()]);
        }
        args.extend(extra.iter().copied());
        let e = refused(granvdf(&args));
        for w in want {
            assert!(e.contains(w), "case {k}: the error should say `{w}`: {e}");
        }
        assert!(
            !out.exists(),
            "case {k}: a refused run wrote {}",
            out.display()
        );
    }
}

/// A small driven bed that keeps a dump at every sample.
const DUMPED_BED: &str = r#"
name = "dumped-bed"
seed = 2
[run]
cycles = 12.0
measure_from_cycles = MEASURE_FROM
[particles]
count = 100
area_fraction = 0.4
[box]
height = 1.8
[drive]
amplitude = 1.2
frequency = 0.5
[scatterers]
fraction = 0.21
[output]
sample_interval = 0.05
dump_interval = 0.05
structure_interval = 0.05
"#;

/// Data rows of a granvdf CSV (comment lines and the header left out).
fn data_rows(csv: &str) -> usize {
    csv.lines().filter(|l| !l.starts_with('#')).count() - 1
}

fn rel(a: &serde_json::Value, b: &serde_json::Value, k: &str) -> f64 {
    let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
    (x - y).abs() / y.abs().max(1e-300)
}

#[test]
fn analyze_of_a_run_folder_reproduces_the_run_and_another_window_a_run_measured_there() {
    let d = tmp("reanalyze");
    let run = |from: &str, name: &str| -> (PathBuf, serde_json::Value) {
        let scene = d.join(format!("{name}.toml"));
        std::fs::write(&scene, DUMPED_BED.replace("MEASURE_FROM", from)).unwrap();
        let out = d.join(name);
        let text = ok(granvdf(&[
            "dem",
            "run",
            scene.to_str().unwrap(),
            "--threads",
            "1",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ]));
        (out, serde_json::from_str(&text).unwrap())
    };
    let (a, sa) = run("4.0", "from4");
    let (b, sb) = run("8.0", "from8");
    let analyze = |extra: &[&str], name: &str| -> serde_json::Value {
        let out = d.join(name);
        let mut args = vec![
            "analyze",
            a.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(granvdf(&args))).unwrap()
    };
    let same = analyze(&[], "same");
    let moved = analyze(
        &[
            "--window",
            "8:12",
            "--structure",
            "--velocity-space",
            "--shape",
            "--vz-phases",
            "4",
            "--side-view",
            "4",
        ],
        "moved",
    );
    check_side_view(&d, &a);
    check_shape(&d);
    check_vz_phases(&d, &a);
    check_velocity_space(&d);
    check_compare(&d, &a);
    check_structure(&d, &b, &sa, &sb);
    check_same_numbers(&same, &moved, &sa, &sb);
    check_refusals(&d, &a);
    check_plot(&d, &a);
}

/// The vertical VDF by drive phase of the moved window: four phases, each a density that
/// integrates to 1, every frame of the window in one of them; the bed moves with the sine
/// drive, so its mean v_z is positive in the first quarter of the cycle and negative in the
/// third; no phase bins, or a bin count out of range, is refused.
fn check_vz_phases(d: &Path, a: &Path) {
    let csv = std::fs::read_to_string(d.join("moved/vdf_z_phase.csv")).unwrap();
    assert!(d.join("moved/vdf_z_phase.png").exists());
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("phase_lo"))
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let (mut frames, mut means) = (0.0, Vec::new());
    for p in 0..4 {
        let lo = p as f64 / 4.0;
        let ph: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == lo).collect();
        let mass: f64 = ph.iter().map(|r| r[3] * 0.1).sum();
        assert!((mass - 1.0).abs() < 1e-9, "phase {p}: {mass}");
        means.push(ph.iter().map(|r| r[2] * r[3] * 0.1).sum::<f64>());
        frames += ph[0][4];
    }
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("moved/structure.json")).unwrap())
            .unwrap();
    assert_eq!(frames, st["frames"].as_f64().unwrap(), "{means:?}");
    assert!(means[0] > 0.5 && means[2] < -0.5, "{means:?}");
    let out = d.join("vz0").to_string_lossy().into_owned();
    let e = refused(granvdf(&[
        "analyze",
        a.to_str().unwrap(),
        "--vz-phases",
        "0",
        "--out",
        &out,
    ]));
    assert!(e.contains("--vz-phases 0 is out of range"), "{e}");
}

/// The side view of the moved window and the correlation decay of its structure: a figure of
/// four phases; the decay fitted over the window's cycles; 9 phases refused by name.
fn check_side_view(d: &Path, a: &Path) {
    assert!(d.join("moved/side_view.png").exists());
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("moved/structure.json")).unwrap())
            .unwrap();
    let v = &st["correlation_decay"]["velocity"];
    // the window 8:12 holds the cycles 8 to 11 and the last frame's block
    let blocks = v["blocks"].as_u64().unwrap();
    assert!((4..=5).contains(&blocks), "{v}");
    assert!(v["length_err"].as_f64().unwrap() > 0.0, "{v}");
    let out = d.join("side9").to_string_lossy().into_owned();
    let e = refused(granvdf(&[
        "analyze",
        a.to_str().unwrap(),
        "--side-view",
        "9",
        "--out",
        &out,
    ]));
    assert!(e.contains("--side-view 9 is out of range: 1 to 8"), "{e}");
}

/// The VDF's shape of the moved window: both maximum-likelihood fits with errors, a verdict,
/// alpha inside the fit's range.
fn check_shape(d: &Path) {
    // the VDF's shape: both maximum-likelihood fits with errors, a verdict, alpha inside the
    // fit's range
    let sh: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("moved/shape.json")).unwrap())
            .unwrap();
    let alpha = sh["stretched"]["params"][1].as_f64().unwrap();
    assert!(alpha > 0.2 && alpha < 6.0, "{sh}");
    assert!(sh["stretched"]["errors"][1].as_f64().unwrap() > 0.0, "{sh}");
    assert!(
        ["stretched", "core-tail"].contains(&sh["preferred"].as_str().unwrap()),
        "{sh}"
    );
    assert!(sh["samples"].as_u64().unwrap() > 1000, "{sh}");
}

/// The velocity-space estimators of the moved window: increments, lags, friction, noise and
/// the kicks with the kicked model's prediction.
fn check_velocity_space(d: &Path) {
    let lf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("moved/langevin_fit.json")).unwrap())
            .unwrap();
    // 4 cycles of frames 0.05 apart: the increments are there, and friction slows the movers
    assert!(lf["increments"].as_u64().unwrap() > 1000, "{lf}");
    assert!((lf["lag"].as_f64().unwrap() - 0.05).abs() < 1e-9);
    // and at two and four dump intervals, to show the lag dependence
    let lags: Vec<f64> = lf["by_lag"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["lag"].as_f64().unwrap())
        .collect();
    assert!(lags.len() == 3 && (lags[2] - 0.2).abs() < 1e-9, "{lags:?}");
    assert!(
        lf["gamma_eff"].as_f64().unwrap() > 0.0 && lf["noise_v"].as_f64().unwrap() > 0.0,
        "{lf}"
    );
    // the kicks: a rate falling with the threshold, each with the kicked model's prediction
    let kicks = lf["kicks"].as_array().unwrap();
    assert!(!kicks.is_empty(), "{lf}");
    let rates: Vec<f64> = kicks.iter().map(|k| k["rate"].as_f64().unwrap()).collect();
    assert!(rates.windows(2).all(|w| w[1] <= w[0]), "{rates:?}");
    let p = &kicks[0]["predicted"];
    let phi = p["moving_fraction"].as_f64().unwrap();
    assert!(
        phi > 0.0 && phi <= 1.0 && p["flatness"].as_f64().unwrap() > 1.0,
        "{p}"
    );
    assert!(lf["measured"]["flatness"].as_f64().unwrap() > 1.0, "{lf}");
}

/// compare: both models at the measured coefficients against the run, with a verdict each;
/// a threshold that is not one of the kicks' is refused.
fn check_compare(d: &Path, a: &Path) {
    // compare: both models at the measured coefficients against the run, with a verdict each;
    // the Gaussian-noise model's K is the exact 2D value 5 and its T = 3 (D_v / gamma_eff)^2
    let cmp = d.join("cmp");
    ok(granvdf(&[
        "compare",
        a.to_str().unwrap(),
        "--window",
        "8:12",
        "--out",
        cmp.to_str().unwrap(),
    ]));
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cmp.join("compare.json")).unwrap()).unwrap();
    let rows = c["rows"].as_array().unwrap();
    // the five quantities, and the bed's Green-Kubo D once the speed model is read off it
    assert!(c["inferred"].is_object(), "{}", c["inferred_error"]);
    assert_eq!(rows.len(), 6, "{c}");
    assert!(
        rows.iter().all(|r| r["inferred"].as_f64() > Some(0.0)),
        "{c}"
    );
    assert!(
        (rows[1]["gaussian_noise"].as_f64().unwrap() - 5.0).abs() < 1e-9,
        "{c}"
    );
    let (g, dv) = (
        c["gamma_eff"].as_f64().unwrap(),
        c["noise_v"].as_f64().unwrap(),
    );
    let t = rows[0]["gaussian_noise"].as_f64().unwrap();
    assert!((t - 3.0 * (dv / g).powi(2)).abs() < 1e-9 * t, "{c}");
    // one line per model; then one for the resting model where 1 % or more of the bed rests,
    // and one for the kicked model where the bed has kicks
    let verdict = c["verdict"].as_array().unwrap();
    assert!(
        verdict[2].as_str().unwrap().contains("read off the bed"),
        "{c}"
    );
    let line = |s: &str| {
        verdict
            .iter()
            .filter(|v| v.as_str().unwrap().contains(s))
            .count()
    };
    let at_rest = 1.0 - c["rows"][3]["dem"].as_f64().unwrap();
    if at_rest > 0.02 {
        assert_eq!(line("resting state"), 1, "{c}");
    } else if at_rest < 0.005 {
        assert_eq!(line("resting state"), 0, "{c}");
    }
    assert_eq!(line("kicks by speed"), 1, "{c}");
    assert_eq!(
        verdict.len(),
        3 + line("resting state") + line("kicks by speed"),
        "{c}"
    );
    assert!(cmp.join("compare_vdf.png").exists() && cmp.join("compare.md").exists());
    let e = granvdf(&[
        "compare",
        a.to_str().unwrap(),
        "--threshold",
        "0.3",
        "--out",
        cmp.to_str().unwrap(),
        "--force",
    ]);
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(
        !e.status.success() && msg.contains("--threshold 0.3: must be one of"),
        "{msg}"
    );
}

/// The structure of the moved window, and the same structure streamed by the run measured
/// from cycle 8, in its files and its summary.
fn check_structure(d: &Path, b: &Path, sa: &serde_json::Value, sb: &serde_json::Value) {
    // the structure of the same window: its files, and numbers a bed of 100 spheres can have
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("moved/structure.json")).unwrap())
            .unwrap();
    assert!(st["frames"].as_u64().unwrap() >= 79, "{}", st["frames"]);
    let ratio = st["density_variance_ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio < 10.0, "{ratio}");
    for f in [
        "gr.csv",
        "walls.csv",
        "sk.csv",
        "density_maps.png",
        "gr.png",
        "velocity_correlation.png",
        "walls.png",
        "structure_series.png",
    ] {
        assert!(d.join("moved").join(f).exists(), "no {f}");
    }
    // the series covers every drive cycle of the dump (12 cycles), not only the window
    let series = std::fs::read_to_string(d.join("moved/structure_series.csv")).unwrap();
    let rows = data_rows(&series);
    assert!(rows >= 12, "{rows} blocks in\n{series}");
    // the structure streamed by the run measured from cycle 8 (output.structure_interval: no
    // dump needed) is the dump's of the same frames, which hold the samples to 9 decimals
    let streamed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("structure.json")).unwrap()).unwrap();
    assert_eq!(streamed["frames"], st["frames"]);
    for k in [
        "density_variance_ratio",
        "mean_flow_over_thermal",
        "cell_flow_rms_over_thermal",
        "largest_cluster_fraction",
        "s_k_min",
    ] {
        assert!(
            rel(&streamed, &st, k) < 1e-6,
            "{k}: streamed {} against the dump's {}",
            streamed[k],
            st[k]
        );
    }
    assert_eq!(
        data_rows(&std::fs::read_to_string(b.join("structure_series.csv")).unwrap()),
        rows,
        "the streamed series has a row per block too"
    );
    // and its headline numbers in the run's summary.json
    assert_eq!(sb["structure"]["frames"], streamed["frames"]);
    assert_eq!(
        sb["structure"]["density_variance_ratio"],
        streamed["density_variance_ratio"]
    );
    assert!(
        sa["structure"]["wall_layer_width"].is_number(),
        "{}",
        sa["structure"]
    );
}

/// The re-analysis of a run's dump gives the run's own numbers in its window and in another
/// window the numbers of a run measured there.
fn check_same_numbers(
    same: &serde_json::Value,
    moved: &serde_json::Value,
    sa: &serde_json::Value,
    sb: &serde_json::Value,
) {
    assert_eq!(same["source"], "granvdf");
    // the dump holds every sample at 9 decimals: the same frames give the same statistics
    // the velocity-space estimators and the kicks are streamed by the run itself: the same as
    // the dump's re-analysis of the same samples
    for k in [
        "temperature",
        "flatness",
        "speed_flatness",
        "moving_fraction",
        "diffusion",
        "gamma_eff",
        "noise_v",
        "kick_rate",
    ] {
        assert!(
            rel(same, sa, k) < 1e-6,
            "{k}: {} vs the run's {}",
            same[k],
            sa[k]
        );
        assert!(
            rel(moved, sb, k) < 1e-6,
            "{k} in 8:12: {} vs {}",
            moved[k],
            sb[k]
        );
    }
    assert_eq!(same["sphere_samples"], sa["sphere_samples"]);
    assert_eq!(moved["sphere_samples"], sb["sphere_samples"]);
    assert!(
        rel(same, moved, "temperature") > 1e-6,
        "another window, another T"
    );
}

/// A window beyond the dump, a malformed one and a folder without a dump are refused by name.
fn check_refusals(d: &Path, a: &Path) {
    // a window beyond the dump, a malformed one, a folder without a dump: refused by name
    let e = refused(granvdf(&[
        "analyze",
        a.to_str().unwrap(),
        "--window",
        "8:40",
        "--out",
        d.join("x").to_str().unwrap(),
    ]));
    assert!(e.contains("ends after the dump"), "{e}");
    let e = refused(granvdf(&[
        "analyze",
        a.to_str().unwrap(),
        "--window",
        "8",
        "--out",
        d.join("x").to_str().unwrap(),
    ]));
    assert!(e.contains("START:END"), "{e}");
    let e = refused(granvdf(&[
        "analyze",
        d.to_str().unwrap(),
        "--out",
        d.join("x").to_str().unwrap(),
    ]));
    assert!(e.contains("no dump.lammpstrj"), "{e}");
    assert!(!d.join("x").exists());
}

/// plot of a run and its re-analysis: the same numbers 0 sigma apart, its figures, and the
/// overwrite rule.
fn check_plot(d: &Path, a: &Path) {
    // the run and its re-analysis side by side: the same numbers, 0 sigma apart
    let plots = d.join("plots");
    let table = ok(granvdf(&[
        "plot",
        a.to_str().unwrap(),
        d.join("same").to_str().unwrap(),
        "--labels",
        "run,analysis",
        "--out",
        plots.to_str().unwrap(),
    ]));
    assert!(table.contains("| quantity | run | analysis |"), "{table}");
    let t_row = table.lines().find(|l| l.starts_with("| T |")).unwrap();
    assert!(
        t_row.contains("(+0.0 σ)") || t_row.contains("(-0.0 σ)"),
        "{t_row}"
    );
    for f in [
        "vdf.png",
        "vdf_z.png",
        "temperature.png",
        "flatness.png",
        "msd.png",
        "compare.md",
    ] {
        assert!(plots.join(f).exists(), "plot wrote no {f}");
    }
    assert!(
        table.contains("| steady |") && table.contains("| life |"),
        "{table}"
    );
    // the overwrite rule: the same plot again is refused, --force replaces it
    let again = |force: &[&str]| {
        let mut args = vec![
            "plot",
            a.to_str().unwrap(),
            "--out",
            plots.to_str().unwrap(),
        ];
        args.extend_from_slice(force);
        granvdf(&args)
    };
    let e = refused(again(&[]));
    assert!(e.contains("--force") && e.contains("compare.md"), "{e}");
    ok(again(&["--force"]));
    let e = refused(granvdf(&["plot", d.join("nothing").to_str().unwrap()]));
    assert!(e.contains("summary.json"), "{e}");
}

#[test]
fn force_replaces_an_earlier_run_only_once_the_new_scene_is_checked() {
    let d = tmp("force");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let base = [
        "dem",
        "run",
        "paper/steady-1000-6.5",
        "--particles",
        "40",
        "--cycles",
        "0.05",
        "--threads",
        "1",
        "--out",
        o,
    ];
    ok(granvdf(&base));
    let first = bytes(&out.join("summary.json"));
    // without --force: refused, naming the way out
    let e = refused(granvdf(&base));
    assert!(e.contains("--force"), "{e}");
    // with --force and a bad override: refused, the old run untouched
    let mut bad = base.to_vec();
    bad.extend(["--seed", "3", "--force"]);
    bad[4] = "0"; // --particles 0
    let e = refused(granvdf(&bad));
    assert!(e.contains("particles"), "{e}");
    assert_eq!(bytes(&out.join("summary.json")), first);
    // with --force and a good scene: replaced (another seed, another summary)
    let mut good = base.to_vec();
    good.extend(["--seed", "3", "--force"]);
    ok(granvdf(&good));
    let second: serde_json::Value =
        serde_json::from_slice(&bytes(&out.join("summary.json"))).unwrap();
    assert_eq!(second["seed"], 3);
}

/// With output.phase_bins, phase.csv gives the velocity-space friction and noise by drive phase,
/// and their increment-weighted mean over the phases is the run's own gamma_eff (the same sums).
#[test]
fn phase_bins_give_the_velocity_space_estimators_by_phase() {
    let d = tmp("phase-vs");
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        DUMPED_BED
            .replace("MEASURE_FROM", "4.0")
            .replace("[output]", "[output]\nphase_bins = 4"),
    )
    .unwrap();
    let out = d.join("run");
    let s: serde_json::Value = serde_json::from_str(&ok(granvdf(&[
        "dem",
        "run",
        scene.to_str().unwrap(),
        "--threads",
        "1",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ])))
    .unwrap();
    let c = granvdf::output::csv::read_columns(&out.join("phase.csv"), &["gamma_eff", "noise_v"])
        .unwrap();
    assert_eq!(c[0].len(), 4);
    assert!(
        c[0].iter().chain(&c[1]).all(|x| x.is_finite() && *x > 0.0),
        "{c:?}"
    );
    let g = s["gamma_eff"].as_f64().unwrap();
    let lo = c[0].iter().copied().fold(f64::INFINITY, f64::min);
    let hi = c[0].iter().copied().fold(0.0, f64::max);
    assert!(
        lo <= g && g <= hi,
        "run's gamma_eff {g} outside the phases' [{lo}, {hi}]"
    );
}

/// A run that kept no dump (the default: its first and last frames) has one frame in its window:
/// `analyze` and `compare` refuse it up front, name the cause and write nothing.
#[test]
fn analyze_of_a_run_without_a_fine_dump_is_refused_before_anything_is_written() {
    let d = tmp("nodump");
    let run = d.join("run");
    let r = run.to_string_lossy();
    ok(granvdf(&[
        "dem",
        "run",
        "paper/steady-1000-40",
        "--particles",
        "40",
        "--cycles",
        "3",
        "--out",
        &r,
    ]));
    for args in [
        vec!["analyze"],
        vec!["analyze", "--structure", "--velocity-space"],
        vec!["compare"],
    ] {
        let out = d.join(format!("out-{}", args.len()));
        let o = out.to_string_lossy().into_owned();
        let mut a = args.clone();
        a.extend([&*r, "--out", &o]);
        let e = refused(granvdf(&a));
        assert!(
            e.contains("1 frame(s) in the statistics window") && e.contains("dump_interval = 0.05"),
            "{args:?}: {e}"
        );
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

/// `dem run` ends with the one-line result on stdout; `--json` prints summary.json instead and
/// `--quiet` prints nothing at all when nothing goes wrong.
#[test]
fn a_run_prints_one_result_line_the_summary_with_json_and_nothing_with_quiet() {
    let d = tmp("print");
    let run = |name: &str, extra: &[&str]| {
        let out = d.join(name);
        let o = out.to_string_lossy().into_owned();
        let mut args = vec![
            "dem",
            "run",
            "paper/steady-1000-40",
            "--particles",
            "30",
            "--cycles",
            "0.3",
            "--out",
            &o,
        ];
        args.extend_from_slice(extra);
        granvdf(&args)
    };
    let plain = run("plain", &[]);
    let text = ok(plain);
    assert_eq!(text.lines().count(), 1, "{text}");
    assert!(
        text.starts_with("T = ") && text.contains("steady:"),
        "{text}"
    );
    let j: serde_json::Value = serde_json::from_str(&ok(run("json", &["--json"]))).unwrap();
    assert!(j["temperature"].as_f64().is_some(), "{j}");
    let q = run("quiet", &["--quiet"]);
    assert!(q.status.success());
    assert!(
        q.stdout.is_empty() && q.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&q.stderr)
    );
    assert!(d.join("quiet/summary.json").exists());
}

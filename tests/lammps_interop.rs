//! LAMMPS interoperability against the real LAMMPS: scenes exported with `granvdf export lammps`,
//! run by `lmp`, read back by the same code as granvdf's own runs. `.ci/run` installs Debian's
//! `lammps` when no binary is found; `LAMMPS_BIN` names another one.

mod common;
use common::tmp;

use std::path::{Path, PathBuf};
use std::process::Command;

const GRANVDF: &str = env!("CARGO_BIN_EXE_granvdf");

/// The LAMMPS binary: $LAMMPS_BIN, else the first of the usual names on the PATH.
fn lammps() -> PathBuf {
    if let Ok(p) = std::env::var("LAMMPS_BIN") {
        return PathBuf::from(p);
    }
    for name in ["lmp", "lmp_serial", "lmp_stable", "lmp_mpi"] {
        if let Ok(o) = Command::new(name).arg("-h").output() {
            if o.status.success() {
                let help = String::from_utf8_lossy(&o.stdout);
                assert!(
                    help.contains("granular") && help.contains("wall/gran"),
                    "{name} has no `pair_style granular` or `fix wall/gran` (its GRANULAR package is missing); the export needs both (LAMMPS >= 2019)"
                );
                return PathBuf::from(name);
            }
        }
    }
    panic!("no LAMMPS binary found (lmp, lmp_serial, lmp_stable, lmp_mpi): install it (apt-get install lammps, as .ci/run does) or set LAMMPS_BIN");
}

fn run(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        o.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exports `scene` into dir/lammps and runs LAMMPS there; returns the dump path.
fn run_lammps(dir: &Path, scene: &Path) -> PathBuf {
    let out = dir.join("lammps");
    run(Command::new(GRANVDF)
        .args(["export", "lammps"])
        .arg(scene)
        .arg("--out")
        .arg(&out));
    run(Command::new(lammps())
        .args(["-in", "in.granvdf", "-log", "none", "-screen", "none"])
        .current_dir(&out));
    out.join("dump.lammpstrj")
}

/// Frames of a text dump: (step, rows of id x y z vx vy vz sorted by id), read by granvdf's own
/// dump reader.
fn frames(path: &Path) -> Vec<(u64, Vec<[f64; 7]>)> {
    let mut out = Vec::new();
    let f = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    granvdf::interop::dump::read_frames(f, |fr| {
        let rows = (0..fr.ids.len())
            .map(|k| {
                [
                    fr.ids[k] as f64,
                    fr.x[k].x,
                    fr.x[k].y,
                    fr.x[k].z,
                    fr.v[k].x,
                    fr.v[k].y,
                    fr.v[k].z,
                ]
            })
            .collect();
        out.push((fr.step, rows));
        Ok(())
    })
    .unwrap();
    out
}

/// Contact duration from the interpolated zero crossings of the overlap series (as in dem/tests/collisions.rs).
fn duration(t: &[f64], d: &[f64]) -> f64 {
    let cross = |from: usize, up: bool| {
        (from..d.len() - 1)
            .find(|&k| {
                if up {
                    d[k] <= 0.0 && d[k + 1] > 0.0
                } else {
                    d[k] > 0.0 && d[k + 1] <= 0.0
                }
            })
            .map(|k| (k, t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])))
    };
    let (k0, t0) = cross(0, true).expect("contact starts");
    let (_, t1) = cross(k0, false).expect("contact ends");
    t1 - t0
}

/// Restitution and duration of (pair, wall, fixed sphere) impacts in one dump at dt = 1e-4.
fn impacts(path: &Path) -> [(f64, f64); 3] {
    let f = frames(path);
    let t: Vec<f64> = f.iter().map(|(s, _)| *s as f64 * 1e-4).collect();
    let last = &f.last().unwrap().1;
    let series = |g: &dyn Fn(&[[f64; 7]]) -> f64| f.iter().map(|(_, r)| g(r)).collect::<Vec<_>>();
    let pair = (
        last[1][4] - last[0][4],
        duration(&t, &series(&|r| 1.0 - (r[1][1] - r[0][1]))),
    );
    let wall = (last[2][6], duration(&t, &series(&|r| 0.5 - r[2][3])));
    let fixed = (
        last[3][6],
        duration(&t, &series(&|r| 1.0 - (r[3][3] - 5.0))),
    );
    [pair, wall, fixed]
}

/// Two spheres head on, one falling on the plate, one falling on a fixed sphere; no gravity.
const IMPACTS: &str = r#"
name = "impacts"
gravity = 0.0
[run]
time = 0.05
measure_from_time = 0.0
[box]
lx = 20.0
ly = 20.0
height = 10.0
[drive]
amplitude = 0.0
[output]
sample_interval = 0.0001
dump_interval = 0.0001
[[sphere]]
x = [9.49, 10.0, 5.0]
v = [0.5, 0.0, 0.0]
[[sphere]]
x = [10.51, 10.0, 5.0]
v = [-0.5, 0.0, 0.0]
[[sphere]]
x = [3.0, 3.0, 0.52]
v = [0.0, 0.0, -1.0]
[[sphere]]
x = [15.0, 15.0, 6.02]
v = [0.0, 0.0, -1.0]
[[fixed]]
x = [15.0, 15.0, 5.0]
d = 1.0
"#;

#[test]
fn lammps_reproduces_granvdfs_restitution_and_duration_for_pair_wall_and_fixed_sphere_impacts() {
    let dir = tmp("impacts");
    let scene = dir.join("impacts.toml");
    std::fs::write(&scene, IMPACTS).unwrap();
    let lmp = impacts(&run_lammps(&dir, &scene));
    run(Command::new(GRANVDF)
        .args(["dem", "run"])
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("granvdf"))
        .args(["--threads", "1"]));
    let own = impacts(&dir.join("granvdf/dump.lammpstrj"));
    // the letter's numbers (the letter's contact model): pair e = 0.638, t_c = 0.0100; wall and fixed sphere 0.729, 0.0141
    let letter = [(0.638, 0.0100), (0.729, 0.0141), (0.729, 0.0141)];
    for (k, what) in ["pair", "wall", "fixed sphere"].iter().enumerate() {
        let ((el, tl), (eg, tg), (e0, t0)) = (lmp[k], own[k], letter[k]);
        eprintln!("{what}: LAMMPS e = {el:.5}, t_c = {tl:.6}; granvdf e = {eg:.5}, t_c = {tg:.6}");
        // both schemes (velocity Verlet, AB2) resolve a 100-step impact to better than 0.5 % (dem/tests/collisions.rs)
        assert!(
            (el - eg).abs() < 5e-3 * e0 && (tl - tg).abs() < 5e-3 * t0,
            "{what}: LAMMPS ({el}, {tl}) vs granvdf ({eg}, {tg})"
        );
        // the letter prints three digits
        assert!(
            (el - e0).abs() < 1e-3 && (tl - t0).abs() < 1e-4,
            "{what}: LAMMPS ({el}, {tl}) vs the letter ({e0}, {t0})"
        );
    }
}

/// A bed that stays steady and fluid: 100 spheres at 40 % area fraction under scatterers that reach
/// 0.3-0.4 below the board. The letter's bed with few spheres (and a bed without scatterers) falls into
/// the absorbing state where the horizontal motion dies, so its T drifts to 0 and no window is steady.
const BED: &str = r#"
name = "lammps-compare-bed"
seed = 2
[run]
cycles = 12.0
measure_from_cycles = 4.0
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
center_offset = 0.0
[output]
sample_interval = 0.05
"#;

fn num(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

fn series_tz(path: &Path) -> Vec<f64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn lammps_and_granvdf_agree_on_temperature_and_flatness_of_a_steady_bed_within_their_errors() {
    let dir = tmp("bed");
    let scene = dir.join("bed.toml");
    std::fs::write(&scene, BED).unwrap();
    let dump = run_lammps(&dir, &scene);
    let text = run(Command::new(GRANVDF)
        .arg("analyze")
        .arg(&dump)
        .arg("--scene")
        .arg(dir.join("lammps/scene.toml"))
        .arg("--out")
        .arg(dir.join("analysis")));
    let l: serde_json::Value = serde_json::from_str(&text).unwrap();
    let text = run(Command::new(GRANVDF)
        .args(["dem", "run"])
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("granvdf"))
        .args(["--threads", "1", "--json"]));
    let g: serde_json::Value = serde_json::from_str(&text).unwrap();
    check_outputs_and_keys(&dir, &l, &g);
    // 8 cycles: short enough that a 15 % change of T may be noise (undetermined), but not a
    // drift or the absorbing state
    assert!(
        l["steady_verdict"] != "no" && g["steady_verdict"] != "no",
        "LAMMPS: {}; granvdf: {}",
        l["steady_reason"],
        g["steady_reason"]
    );
    for k in ["temperature", "flatness"] {
        let (a, b) = (num(&l, k), num(&g, k));
        let sigma =
            (num(&l, &format!("{k}_err")).powi(2) + num(&g, &format!("{k}_err")).powi(2)).sqrt();
        eprintln!(
            "{k}: LAMMPS {a:.4}, granvdf {b:.4}, combined error {sigma:.4} ({:.1} sigma)",
            (a - b).abs() / sigma
        );
        // two independent chaotic runs of the same bed: their difference is within 3 combined jackknife errors
        assert!(
            (a - b).abs() < 3.0 * sigma,
            "{k}: LAMMPS {a} vs granvdf {b}, combined error {sigma}"
        );
    }
    // before the spheres collide (t <= 0.15) the launch by the plate is deterministic: the same
    // vertical temperature checks that the drive phase and the wall law match; the first impact is
    // resolved by different schemes (Verlet, AB2), which differ by a few 0.1 %
    let (tl, tg) = (
        series_tz(&dir.join("analysis/series.csv")),
        series_tz(&dir.join("granvdf/series.csv")),
    );
    for k in 1..=3 {
        assert!(
            tg[k] > 1.0 && (tl[k] / tg[k] - 1.0).abs() < 0.01,
            "T_z at sample {k}: LAMMPS {} granvdf {}",
            tl[k],
            tg[k]
        );
    }
}

/// analyze of the LAMMPS dump wrote every measurement file, and both summaries carry every
/// compared key.
fn check_outputs_and_keys(dir: &std::path::Path, l: &serde_json::Value, g: &serde_json::Value) {
    for f in [
        "vdf_h.csv",
        "vdf_z.csv",
        "cycles.csv",
        "msd.csv",
        "series.csv",
        "summary.json",
    ] {
        assert!(
            dir.join("analysis").join(f).exists(),
            "analyze wrote no {f}"
        );
    }
    for k in [
        "temperature",
        "flatness",
        "speed_flatness",
        "diffusion",
        "moving_fraction",
        "steady",
        "steady_reason",
        "flatness_err",
        "diffusion_err",
    ] {
        assert!(
            !l[k].is_null() && !g[k].is_null(),
            "{k}: LAMMPS {} granvdf {}",
            l[k],
            g[k]
        );
    }
}

fn export_error(scene: &str, name: &str) -> String {
    let dir = tmp(name);
    std::fs::write(dir.join("s.toml"), scene).unwrap();
    let o = Command::new(GRANVDF)
        .args(["export", "lammps"])
        .arg(dir.join("s.toml"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        !o.status.success(),
        "the export of {name} should be refused"
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn options_without_a_lammps_equivalent_are_refused_with_their_name() {
    let literal = format!("{BED}[contact.top]\ntangential = \"literal\"\n");
    let e = export_error(&literal, "literal");
    assert!(e.contains("contact.top.tangential = \"literal\""), "{e}");
    let poly = BED.replace(
        "area_fraction = 0.4",
        "area_fraction = 0.4\ndiameter = [0.8, 1.0]",
    );
    let e = export_error(&poly, "poly");
    assert!(
        e.contains("contact.pair.damping_mass") && e.contains("reduced"),
        "{e}"
    );
    // the reduced mass is what LAMMPS's mass_velocity uses: exported
    let dir = tmp("reduced");
    std::fs::write(
        dir.join("s.toml"),
        format!("{poly}[contact.all]\ndamping_mass = \"reduced\"\n"),
    )
    .unwrap();
    run(Command::new(GRANVDF)
        .args(["export", "lammps"])
        .arg(dir.join("s.toml"))
        .arg("--out")
        .arg(dir.join("out")));
    let deck = std::fs::read_to_string(dir.join("out/in.granvdf")).unwrap();
    assert!(
        deck.contains("pair_coeff 1 1 hooke 50000 44.7 damping mass_velocity"),
        "{deck}"
    );
}

#[test]
fn a_one_minus_cos_drive_needs_no_pre_roll_and_a_sin_drive_a_quarter_period() {
    let dir = tmp("forms");
    let deck = |form: &str| {
        let s = BED.replace(
            "frequency = 0.5",
            &format!("frequency = 0.5\nform = \"{form}\""),
        );
        std::fs::write(dir.join("s.toml"), s).unwrap();
        run(Command::new(GRANVDF)
            .args(["export", "lammps"])
            .arg(dir.join("s.toml"))
            .arg("--out")
            .arg(dir.join(form)));
        std::fs::read_to_string(dir.join(form).join("in.granvdf")).unwrap()
    };
    let omc = deck("one-minus-cos");
    assert!(
        omc.contains("zplane 0 NULL wiggle z 1.2 2") && !omc.contains("pre-roll:"),
        "{omc}"
    );
    // T/4 = 0.5 time units = 5000 steps at dt = 1e-4; the walls start at -A
    let sin = deck("sin");
    assert!(
        sin.contains("run 5000\n") && sin.contains("zplane -1.2 NULL wiggle z 1.2 2"),
        "{sin}"
    );
}

#[test]
fn fixed_spheres_in_lammps_follow_granvdfs_sin_drive_of_the_box() {
    let dir = tmp("drive");
    let scene = dir.join("bed.toml");
    std::fs::write(&scene, BED).unwrap();
    let out = dir.join("lammps");
    run(Command::new(GRANVDF)
        .args(["export", "lammps"])
        .arg(&scene)
        .arg("--out")
        .arg(&out));
    // the deck with a dump of the fixed spheres over half a period after granvdf's t = 0 (step 5000)
    let deck = std::fs::read_to_string(out.join("in.granvdf")).unwrap();
    assert!(deck.contains("run 240000\n"), "{deck}");
    let check = deck.replace("run 240000\n", "dump f fixed custom 1250 fixed.dump id z vz\ndump_modify f sort id format float %.15g\nrun 10000\n");
    std::fs::write(out.join("in.check"), check).unwrap();
    run(Command::new(lammps())
        .args(["-in", "in.check", "-log", "none", "-screen", "none"])
        .current_dir(&out));
    // box-frame heights: the data file holds them at LAMMPS time 0, where the box is at z0 = -A
    let (a, w) = (1.2, std::f64::consts::PI);
    let zbox: std::collections::HashMap<u64, f64> =
        std::fs::read_to_string(out.join("data.granvdf"))
            .unwrap()
            .lines()
            .filter_map(|l| {
                let p: Vec<&str> = l.split_whitespace().collect();
                (p.len() == 7 && p[1] == "2")
                    .then(|| (p[0].parse().unwrap(), p[6].parse::<f64>().unwrap() + a))
            })
            .collect();
    assert!(zbox.len() > 100, "scatterers and corners: {}", zbox.len());
    let text = std::fs::read_to_string(out.join("fixed.dump")).unwrap();
    let mut frames = 0;
    for block in text.split("ITEM: TIMESTEP\n").skip(1) {
        let lines: Vec<&str> = block.lines().collect();
        let t = (lines[0].trim().parse::<f64>().unwrap() - 5000.0) * 1e-4;
        let (zc, vc) = (a * (w * t).sin(), a * w * (w * t).cos());
        for l in &lines[8..] {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            // fix move evaluates the same closed form: round-off only
            assert!(
                (v[1] - (zbox[&(v[0] as u64)] + zc)).abs() < 1e-9 && (v[2] - vc).abs() < 1e-9,
                "t = {t}: z = {}, vz = {}, box z_c = {zc}, v_c = {vc}",
                v[1],
                v[2]
            );
        }
        frames += 1;
    }
    assert_eq!(frames, 9);
}

#[test]
fn bench_dem_lammps_times_both_engines_on_the_same_bed() {
    let dir = tmp("bench");
    let mut cmd = Command::new(GRANVDF);
    cmd.args([
        "bench",
        "dem",
        "--lammps",
        "--particles",
        "100",
        "--steps",
        "400",
    ])
    .current_dir(&dir);
    if let Ok(p) = std::env::var("LAMMPS_BIN") {
        cmd.args(["--lammps-bin", &p]);
    }
    let v: serde_json::Value = serde_json::from_str(&run(&mut cmd)).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert!(!runs.is_empty());
    assert_eq!(runs[0]["workers"], 1);
    for r in runs {
        // both engines ran the same number of steps of the same bed, and were timed
        assert_eq!(r["lammps"]["steps"], r["granvdf"]["steps"]);
        let ratio = r["ratio"].as_f64().unwrap();
        assert!(ratio.is_finite() && ratio > 0.0, "{r}");
    }
    assert!(dir.join("out/bench-lammps/in.bench").exists());
}

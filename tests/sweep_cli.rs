//! End-to-end tests of `granvdf sweep`: a product of axes runs once per point, a second call skips
//! finished runs, shards split the points, merge writes one table row per run, and plot draws it.

mod common;
use common::{granvdf, tmp};

const SWEEP: &str = r#"
name = "tiny"
base = "paper/steady-1000-6.5"
set = { "particles.count" = 20, "run.cycles" = 0.1, "run.measure_from_cycles" = 0.02 }
[[axis]]
key = "contact.bottom.mu"
label = "mu"
values = [0.8, 0.0]
[[axis]]
key = "drive.amplitude"
label = "A"
values = [1.2, 0.6]
"#;

#[test]
fn a_sweep_runs_every_point_once_and_merges_a_table() {
    let d = tmp("product");
    let f = d.join("s.toml");
    std::fs::write(&f, SWEEP).unwrap();
    let out = d.join("o");
    let (fs, os) = (f.to_str().unwrap(), out.to_str().unwrap());
    // shard 1/2 runs points 1 and 3 only
    let r = granvdf(&["sweep", "run", fs, "--out", os, "--shard", "1/2"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let done = |name: &str| out.join(name).join("summary.json").exists();
    assert!(
        !done("mu=0.8_A=1.2")
            && done("mu=0.8_A=0.6")
            && !done("mu=0.0_A=1.2")
            && done("mu=0.0_A=0.6")
    );
    let stamp = std::fs::metadata(out.join("mu=0.0_A=0.6/summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    let r = granvdf(&["sweep", "run", fs, "--out", os, "--jobs", "2"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(done("mu=0.8_A=1.2") && done("mu=0.0_A=1.2"));
    let again = std::fs::metadata(out.join("mu=0.0_A=0.6/summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(stamp, again, "a finished run is not run again");
    let table = std::fs::read_to_string(out.join("table.csv")).unwrap();
    let lines: Vec<&str> = table.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines.len(), 5, "{table}");
    assert!(lines[0].contains("contact.bottom.mu") && lines[0].contains("flatness_err"));
    let scene = std::fs::read_to_string(out.join("mu=0.0_A=0.6/scene.toml")).unwrap();
    assert!(
        scene.contains("amplitude = 0.6") && scene.contains("count = 20"),
        "{scene}"
    );
    check_plots(&d, &out);
    // The same run names with other settings are refused, not skipped as finished.
    std::fs::write(
        &f,
        SWEEP.replace("\"particles.count\" = 20", "\"particles.count\" = 21"),
    )
    .unwrap();
    let r = granvdf(&["sweep", "run", fs, "--out", os]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("started with another scene")
            && err.contains("particles.count: 20 then, 21 now"),
        "{err}"
    );
}

/// The merged table plots (one sweep and several on one figure); every run gives its area
/// fraction; a folder without a table and a misspelt key are named in the errors.
fn check_plots(d: &std::path::Path, out: &std::path::Path) {
    // The merged table plots: T against the amplitude, a series per wall friction.
    let os = out.to_str().unwrap();
    let png = d.join("t.png");
    let r = granvdf(&[
        "sweep",
        "plot",
        os,
        "--x",
        "drive.amplitude",
        "--y",
        "temperature",
        "--group",
        "contact.bottom.mu",
        "--hline",
        "ref=0.5",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let b = std::fs::read(&png).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
    // Every run gives its area fraction, Table 1's x axis, whatever set it: the preset's 6.5 %
    // stays with 20 spheres (the box shrinks).
    let t: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("table.json")).unwrap()).unwrap();
    for row in &t {
        let psi = row["area_fraction"].as_f64().unwrap();
        assert!((psi - 0.065).abs() < 1e-12, "{row}");
    }
    // Several sweeps on one figure, and a folder without a table named in the error.
    let png2 = d.join("two.png");
    let r = granvdf(&[
        "sweep",
        "plot",
        os,
        os,
        "--x",
        "area_fraction",
        "--y",
        "temperature",
        "--group",
        "contact.bottom.mu",
        "--out",
        png2.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(png2.exists());
    let none = d.join("nothing");
    let r = granvdf(&[
        "sweep",
        "plot",
        os,
        none.to_str().unwrap(),
        "--x",
        "area_fraction",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("nothing") && err.contains("sweep merge"),
        "{err}"
    );
    let r = granvdf(&["sweep", "plot", os, "--x", "drive.amplitud"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("--x drive.amplitud")
            && err.contains("drive.amplitude"),
        "{err}"
    );
}

#[test]
fn a_sweep_with_a_bad_key_is_refused_before_any_run() {
    let d = tmp("bad");
    let f = d.join("s.toml");
    std::fs::write(&f, SWEEP.replace("contact.bottom.mu", "contact.bottom.muu")).unwrap();
    let out = d.join("o");
    let r = granvdf(&[
        "sweep",
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("muu") && e.contains("mu=0.8"), "{e}");
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn set_applies_to_every_point_and_refuses_an_axis_key() {
    let d = tmp("set");
    let f = d.join("s.toml");
    std::fs::write(&f, SWEEP).unwrap();
    let fs = f.to_str().unwrap();
    let r = granvdf(&["sweep", "list", fs, "--set", "run.cycles=0.05"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let list = String::from_utf8_lossy(&r.stdout);
    assert_eq!(list.lines().count(), 4, "{list}");
    assert!(
        list.lines().all(|l| l.ends_with("run.cycles=0.05")),
        "the command line's key comes last, after the file's: {list}"
    );
    let r = granvdf(&["sweep", "list", fs, "--set", "drive.amplitude=1.0"]);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && e.contains("axis"), "{e}");
    // a typo is refused before any run, naming the key
    let out = d.join("o");
    let r = granvdf(&[
        "sweep",
        "run",
        fs,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "box.heigth=3",
    ]);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && e.contains("heigth"), "{e}");
    assert!(!out.exists(), "nothing is written");
}

/// `--seeds 3` runs each point with seeds 1 to 3; merge groups them: one line per point in
/// groups.csv with the mean over seeds, its error from their spread and the jackknife error,
/// and `sweep plot --seed-means` draws the groups.
#[test]
fn seeds_are_run_and_grouped_into_mean_and_spread() {
    let d = tmp("seeds");
    let f = d.join("s.toml");
    let sweep = SWEEP
        .replace("values = [1.2, 0.6]", "values = [1.2]")
        .replace(
            "\"run.cycles\" = 0.1, \"run.measure_from_cycles\" = 0.02",
            "\"run.cycles\" = 1.5, \"run.measure_from_cycles\" = 0.5",
        );
    std::fs::write(&f, sweep).unwrap();
    let out = d.join("o");
    let (fs, os) = (f.to_str().unwrap(), out.to_str().unwrap());
    let r = granvdf(&["sweep", "run", fs, "--out", os, "--seeds", "3"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let t: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("table.json")).unwrap()).unwrap();
    assert_eq!(t.len(), 6);
    let g: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("groups.json")).unwrap()).unwrap();
    assert_eq!(g.len(), 2);
    for grp in &g {
        assert_eq!(grp["count"], 3);
        let name = grp["run"].as_str().unwrap();
        let temps: Vec<f64> = t
            .iter()
            .filter(|r| {
                r["run"]
                    .as_str()
                    .unwrap()
                    .starts_with(&format!("{name}_seed="))
            })
            .map(|r| r["temperature"].as_f64().unwrap())
            .collect();
        assert_eq!(temps.len(), 3, "{name}");
        let mean = temps.iter().sum::<f64>() / 3.0;
        let sd = (temps.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        let got = |k: &str| grp[k].as_f64().unwrap();
        assert!((got("temperature") - mean).abs() <= 1e-12 * mean.abs().max(1.0));
        assert!((got("temperature_sd") - sd).abs() <= 1e-12 * sd.max(1.0));
        assert!((got("temperature_err") - sd / 3f64.sqrt()).abs() <= 1e-12 * sd.max(1.0));
        // the seeds differ: three runs of one point are not one run three times
        assert!(sd > 0.0, "{temps:?}");
    }
    let csv = std::fs::read_to_string(out.join("groups.csv")).unwrap();
    let header = csv.lines().find(|l| !l.starts_with('#')).unwrap();
    assert!(
        header.starts_with("group,base,contact.bottom.mu,drive.amplitude,")
            && header.contains(",count,steady_count,alive_count,absorbed_count,survival_cycles,survival,survival_err,lifetime_median,error_from,particles,area_fraction,"),
        "{header}"
    );
    assert!(
        header.contains("flatness,flatness_err,flatness_sd,flatness_jk"),
        "{header}"
    );
    let png = d.join("g.png");
    let r = granvdf(&[
        "sweep",
        "plot",
        os,
        "--seed-means",
        "--x",
        "contact.bottom.mu",
        "--y",
        "temperature",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(png.exists());
}

/// `sweep merge` over a folder of runs that no sweep made groups seeds within a scene only:
/// two seeds of one preset make one group, another preset its own, and the merge says the folder
/// mixes scenes.
#[test]
fn merging_unrelated_runs_groups_seeds_by_scene_and_says_it_mixes_scenes() {
    let d = tmp("mixed");
    for (preset, seed, name) in [
        ("paper/steady-1000-40", "1", "a1"),
        ("paper/steady-1000-40", "2", "a2"),
        ("paper/steady-1000-20", "1", "b1"),
    ] {
        let out = d.join(name);
        let o = granvdf(&[
            "dem",
            "run",
            preset,
            "--particles",
            "20",
            "--cycles",
            "0.2",
            "--seed",
            seed,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = granvdf(&["sweep", "merge", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said =
        String::from_utf8_lossy(&o.stderr).into_owned() + &String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("merged 3 runs") && said.contains("2 seed groups"),
        "{said}"
    );
    assert!(said.contains("2 different base scenes"), "{said}");
    let g: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("groups.json")).unwrap()).unwrap();
    let counts: Vec<u64> = g
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["count"].as_u64().unwrap())
        .collect();
    assert_eq!(counts, vec![2, 1], "{g}");
}

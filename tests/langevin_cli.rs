//! End-to-end tests of `granvdf langevin run` and `study` (and the output-folder rule shared with
//! `fp`): the summary holds every key the issue asks for with the exact value beside each
//! measured one, the measured values agree with the exact ones, the CSVs and PNGs are written,
//! one and two threads give the same numbers, and a folder that holds results is never
//! overwritten.

mod common;
use common::{absent, granvdf, refused};

use serde_json::Value;
use std::path::Path;

fn summary(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

fn run(out: &Path, threads: &str) -> std::process::Output {
    let o = out.to_str().unwrap();
    granvdf(&[
        "langevin",
        "run",
        "--dim",
        "2",
        "--dt",
        "0.05",
        "--scheme",
        "strang",
        "--particles",
        "2000",
        "--steps",
        "4000",
        "--seed",
        "3",
        "--threads",
        threads,
        "--out",
        o,
    ])
}

#[test]
fn a_run_writes_every_measured_value_beside_its_exact_one() {
    let out = absent("run");
    let r = run(&out, "2");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    for k in [
        "var_component",
        "flatness",
        "flatness_err",
        "speed_moments",
        "diffusion_x",
        "diffusion_x_err",
        "particle_steps_per_second",
        "steps_per_second",
        "cores",
        "var_component_exact",
        "flatness_exact",
        "diffusion_x_exact",
    ] {
        assert!(!s[k].is_null(), "summary.json lacks {k}: {s}");
    }
    // gamma = D = 1, d = 2: <u_x^2> = 3, flatness 5; Strang at dt = 0.05 is biased by < 0.2 %.
    let within = |k: &str| {
        let (v, e, x) = (
            s[k].as_f64().unwrap(),
            s[&format!("{k}_err")].as_f64().unwrap(),
            s[&format!("{k}_exact")].as_f64().unwrap(),
        );
        assert!(
            (v - x).abs() < 4.5 * e + 0.002 * x,
            "{k} = {v} +- {e}, exact {x}"
        );
    };
    within("var_component");
    within("flatness");
    for m in s["speed_moments"].as_array().unwrap() {
        let (v, e, x) = (
            m["measured"].as_f64().unwrap(),
            m["err"].as_f64().unwrap(),
            m["exact"].as_f64().unwrap(),
        );
        assert!((v - x).abs() < 4.5 * e + 0.004 * x, "speed moment {m}");
    }
    check_histograms(&out, &s);
    // The same folder again: refused, nothing overwritten.
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let err = refused(run(&out, "2"));
    assert!(
        err.contains("already holds results") && err.contains("another --out"),
        "{err}"
    );
    assert_eq!(before, std::fs::read(out.join("summary.json")).unwrap());
}

/// The histogram files: their rows and header, edge bins without a spike (the samples beyond the
/// range are counted in the summary), every sample counted once, and the figure.
fn check_histograms(out: &std::path::Path, s: &serde_json::Value) {
    for f in ["hist_component.csv", "hist_speed.csv", "correlations.csv"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(
            text.lines().filter(|l| !l.starts_with('#')).count() > 50,
            "{f}: {} lines",
            text.lines().count()
        );
    }
    let hist = std::fs::read_to_string(out.join("hist_component.csv")).unwrap();
    assert!(hist
        .lines()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .starts_with("u,count,density,exact_density"));
    // the samples beyond the range are counted in the summary, not in the edge bins: the
    // outermost bins hold about as many as their neighbours (no spike), and everything adds up
    let counts: Vec<u64> = hist
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let outside = &s["hist_component_outside"];
    let (below, above) = (outside[0].as_u64().unwrap(), outside[1].as_u64().unwrap());
    let n = counts.len();
    for (edge, next) in [(counts[0], counts[1]), (counts[n - 1], counts[n - 2])] {
        let tol = 5.0 * ((edge + next) as f64).sqrt() + 5.0;
        assert!(
            (edge as f64 - next as f64).abs() < tol,
            "edge bin {edge} against {next} beside it"
        );
    }
    let speed = std::fs::read_to_string(out.join("hist_speed.csv")).unwrap();
    let n_speed: u64 = speed
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<u64>().unwrap())
        .sum();
    let dim = s["dim"].as_u64().unwrap();
    assert_eq!(
        (counts.iter().sum::<u64>() + below + above),
        dim * (n_speed + s["hist_speed_outside"].as_u64().unwrap())
    );
    assert_eq!(
        &std::fs::read(out.join("hist_component.png")).unwrap()[..4],
        b"\x89PNG"
    );
}

#[test]
fn one_and_two_threads_give_the_same_summary() {
    let (a, b) = (absent("t1"), absent("t2"));
    assert!(run(&a, "1").status.success() && run(&b, "2").status.success());
    let (mut sa, mut sb) = (summary(&a), summary(&b));
    for s in [&mut sa, &mut sb] {
        let o = s.as_object_mut().unwrap();
        for k in [
            "wall_seconds",
            "particle_steps_per_second",
            "steps_per_second",
            "threads",
            "provenance",
        ] {
            o.remove(k);
        }
    }
    assert_eq!(sa, sb);
    assert_eq!(
        std::fs::read(a.join("hist_component.csv")).unwrap(),
        std::fs::read(b.join("hist_component.csv")).unwrap()
    );
}

#[test]
fn the_study_writes_its_table_and_figure_and_fp_keeps_its_folder() {
    let out = absent("study");
    let o = out.to_str().unwrap();
    let r = granvdf(&[
        "langevin",
        "study",
        "--dts",
        "0.4,0.2",
        "--particles",
        "512",
        "--duration",
        "100",
        "--out",
        o,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let table: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(table.len(), 1 + 2 * 3, "{csv}");
    assert!(table[0].starts_with("scheme,dt,var,var_err,var_rel_error"));
    assert_eq!(
        &std::fs::read(out.join("study.png")).unwrap()[..4],
        b"\x89PNG"
    );
    let fp = absent("fp");
    let f = fp.to_str().unwrap();
    let args = [
        "fp", "steady", "--dim", "1", "--grid", "line", "--quiet", "--out", f,
    ];
    assert!(granvdf(&args).status.success());
    let err = refused(granvdf(&args));
    assert!(err.contains("already holds results"), "{err}");
}

/// `--noise-law kicks` runs Coulomb friction driven by Poisson kicks: in d = 1 with exponential
/// sizes the summary carries the exact atom, <u_x^2> and flatness, and the ensemble meets them
/// within 4 standard errors.
#[test]
fn kicks_replace_the_gaussian_noise() {
    let out = absent("kicks");
    let o = out.to_str().unwrap();
    let args = [
        "langevin",
        "run",
        "--dim",
        "1",
        "--noise-law",
        "kicks",
        "--kick-rate",
        "0.8",
        "--kick-size",
        "exp:0.7",
        "--dt",
        "0.05",
        "--particles",
        "8000",
        "--steps",
        "2000",
        "--burn-in",
        "400",
        "--corr-lags",
        "0",
        "--out",
        o,
    ];
    let r = granvdf(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["noise_law"], "kicks");
    let f = |k: &str| s[k].as_f64().unwrap();
    for (m, e, x) in [
        ("var_component", "var_component_err", "var_component_exact"),
        ("flatness", "flatness_err", "flatness_exact"),
    ] {
        assert!(
            (f(m) - f(x)).abs() < 4.0 * f(e),
            "{m}: {} ± {} vs {}",
            f(m),
            f(e),
            f(x)
        );
    }
    let p0 = s["kicks"]["zero_fraction_exact"].as_f64().unwrap();
    // the atom's error: binomial over the independent trajectories (a bound: samples in time
    // are correlated, so use the trajectory count only)
    let se = (p0 * (1.0 - p0) / 8000.0).sqrt();
    assert!(
        (f("zero_fraction") - p0).abs() < 4.0 * se,
        "{} vs {p0}",
        f("zero_fraction")
    );
}

/// A file of kick sizes is read as an empirical law, and `--noise-law kicks` without its rate is
/// refused by name.
#[test]
fn kick_sizes_from_a_file_and_missing_kick_flags() {
    // an empirical law from a file of sizes, with a header line
    let sizes = absent("kicks-sizes").with_extension("sizes.csv");
    std::fs::write(&sizes, "size\n0.5\n1.0\n1.5\n").unwrap();
    let o2 = absent("kicks-file");
    let r = granvdf(&[
        "langevin",
        "run",
        "--dim",
        "2",
        "--noise-law",
        "kicks",
        "--kick-rate",
        "1.0",
        "--kick-size",
        sizes.to_str().unwrap(),
        "--particles",
        "64",
        "--steps",
        "10",
        "--corr-lags",
        "0",
        "--out",
        o2.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(summary(&o2)["kicks"]["size"], "empirical:3");
    let err = refused(granvdf(&[
        "langevin",
        "run",
        "--noise-law",
        "kicks",
        "--out",
        absent("kicks-bad").to_str().unwrap(),
    ]));
    assert!(err.contains("--noise-law kicks needs --kick-rate"), "{err}");
}

/// Gaussian noise on top of the kicks: the mixed law is named, <|u|> = (2 d D + lambda <J^2>) /
/// (2 gamma) is met within 4 standard errors, and --kick-noise alone is refused by name.
#[test]
fn gaussian_noise_on_top_of_the_kicks() {
    let o3 = absent("kicks-noise");
    let r = granvdf(&[
        "langevin",
        "run",
        "--dim",
        "2",
        "--noise-law",
        "kicks",
        "--kick-rate",
        "1.3",
        "--kick-size",
        "exp:0.5",
        "--kick-noise",
        "0.3",
        "--dt",
        "0.02",
        "--particles",
        "8000",
        "--steps",
        "1000",
        "--burn-in",
        "400",
        "--corr-lags",
        "0",
        "--out",
        o3.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&o3);
    assert_eq!(s["noise_law"], "kicks+gaussian");
    let m1 = &s["speed_moments"][0];
    let (got, se) = (
        m1["measured"].as_f64().unwrap(),
        m1["err"].as_f64().unwrap(),
    );
    let want = (2.0 * 2.0 * 0.3 + 1.3 * 2.0 * 0.25) / 2.0;
    assert!(
        (got - want).abs() < 4.0 * se,
        "<|u|> {got} ± {se} vs {want}"
    );
    let err = refused(granvdf(&[
        "langevin",
        "run",
        "--kick-noise",
        "0.3",
        "--out",
        absent("kicks-noise-bad").to_str().unwrap(),
    ]));
    assert!(err.contains("--kick-noise need --noise-law kicks"), "{err}");
}

/// Every run states its step in relaxation times with the scheme's expected bias, and names the
/// extremes: a step far beyond the bias table, a noise too faint for the step to resolve, no
/// friction (no stationary state).
#[test]
fn a_run_states_its_step_and_names_the_extremes() {
    let go = |name: &str, extra: &[&str]| {
        let out = absent(name);
        let mut a = vec!["langevin", "run", "--dim", "2", "--particles", "2000"];
        a.extend_from_slice(&["--burn-in", "100", "--out"]);
        a.push(out.to_str().unwrap());
        a.extend_from_slice(extra);
        let r = granvdf(&a);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (
            String::from_utf8_lossy(&r.stderr).into_owned(),
            summary(&out),
        )
    };
    let (e, s) = go("plain", &["--steps", "200"]);
    assert!(e.contains("dt = 1.000e-2 relaxation times"), "{e}");
    assert!(
        !e.contains("warning") && s["warnings"].as_array().unwrap().is_empty(),
        "{e}"
    );
    assert!(s["expected_var_bias"].as_f64().unwrap().abs() < 1e-4, "{s}");
    let (e, s) = go("huge", &["--dt", "10", "--steps", "200"]);
    assert!(
        e.contains("beyond the measured bias table") && e.contains("cannot resolve"),
        "{e}"
    );
    assert_eq!(s["warnings"].as_array().unwrap().len(), 2, "{s}");
    let (e, _) = go("faint", &["--noise", "1e-12", "--steps", "200"]);
    assert!(e.contains("cannot resolve") && e.contains("at rest"), "{e}");
    let (e, s) = go("free", &["--gamma", "0", "--steps", "20"]);
    assert!(e.contains("no stationary state"), "{e}");
    assert!(s["var_component_exact"].is_null(), "{s}");
}

/// The Fokker-Planck solver names a domain too short for D/gamma with the mass it cuts off, and a
/// square too coarse with its expected error; the default grid says nothing.
#[test]
fn fp_steady_names_a_grid_too_short_or_too_coarse_for_the_width() {
    let go = |name: &str, extra: &[&str]| {
        let out = absent(name);
        let mut a = vec!["fp", "steady", "--quiet", "--out", out.to_str().unwrap()];
        a.extend_from_slice(extra);
        let r = granvdf(&a);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (
            String::from_utf8_lossy(&r.stderr).into_owned(),
            summary(&out),
        )
    };
    let (e, s) = go("fp-default", &[]);
    assert!(!e.contains("warning"), "{e}");
    assert_eq!(s["grid_advice"]["expected_l1_error"], 0.0, "{s}");
    let (e, s) = go("fp-short", &["--extent", "5"]);
    assert!(
        e.contains("reaches 5.000 D/gamma") && e.contains("beyond it"),
        "{e}"
    );
    // the 2D tail beyond 5 D/gamma: e^-5 (1 + 5)
    let tail = s["grid_advice"]["mass_beyond_extent"].as_f64().unwrap();
    assert!((tail - 6.0 * (-5f64).exp()).abs() < 1e-12, "{tail}");
    let (e, _) = go("fp-coarse", &["--grid", "cartesian", "--cells", "40"]);
    assert!(e.contains("cells are 1.500 D/gamma wide"), "{e}");
}

/// Error bars from time blocks shorter than the velocity's correlation time are too small; the
/// blocking analysis merges them until they are independent (langevin/tests/coverage.rs), and a
/// run whose blocks never get there is told so. One with error bars from independent
/// trajectories is not.
#[test]
fn short_time_blocks_are_named_as_too_small_error_bars() {
    let go = |name: &str, extra: &[&str]| {
        let out = absent(name);
        let mut a = vec!["langevin", "run", "--dim", "2", "--particles", "2000"];
        if !extra.contains(&"--steps") {
            a.extend_from_slice(&["--steps", "20000"]);
        }
        a.extend_from_slice(&["--burn-in", "100", "--out"]);
        a.push(out.to_str().unwrap());
        a.extend_from_slice(extra);
        let r = granvdf(&a);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    // 20 blocks of 0.1 relaxation times: merging them leaves 10 that are still correlated
    let e = go("short", &["--time-blocks", "20", "--steps", "200"]);
    assert!(
        e.contains("20 time blocks of 0.100 time units") && e.contains("too small"),
        "{e}"
    );
    // so short a run has no Green-Kubo correlation time: the warning says so, not "NaN"
    assert!(
        e.contains("too short to measure the correlation time") && !e.contains("NaN"),
        "{e}"
    );
    // the remedy is a longer run (more blocks of the same run are only shorter), or, for these
    // free particles, errors over independent trajectories
    assert!(
        e.contains("lengthen the run (--steps")
            && e.contains("leave out --time-blocks")
            && !e.contains("use more --time-blocks"),
        "{e}"
    );
    // 256 blocks of 0.78 relaxation times: the blocking analysis merges them until they are
    // independent, and says nothing
    let e = go("blocks", &["--time-blocks", "256"]);
    assert!(!e.contains("time blocks"), "{e}");
    let e = go("chunks", &[]);
    assert!(!e.contains("time blocks"), "{e}");
}

//! `granvdf infer` on a run folder: the coefficients and figures written, the zero-lag drift
//! printed, an earlier estimate kept unless --force, and a dump too coarse for the lags refused
//! with what to change.

mod common;
use common::{granvdf, ok, refused, tmp};
use std::path::Path;

/// The dense literal bed, 3 cycles measured from the first, with a dump every `dump` (none: the
/// default first and last frames).
fn run(dir: &Path, name: &str, dump: Option<f64>) -> String {
    run_with(
        dir,
        name,
        &dump
            .map(|d| format!("dump_interval = {d}"))
            .unwrap_or_default(),
    )
    .unwrap()
}

/// [`run`] with `output` lines under [output]: the run folder, or the refusal.
fn run_with(dir: &Path, name: &str, output: &str) -> Result<String, String> {
    let base = ok(granvdf(&["scene", "show", "paper/steady-1000-40"]));
    let mut text = String::new();
    for l in base.lines() {
        match l.split(" = ").next() {
            Some("cycles") => text.push_str("cycles = 3.0"),
            Some("measure_from_cycles") => text.push_str("measure_from_cycles = 1.0"),
            _ => text.push_str(l),
        }
        text.push('\n');
        if l == "[output]" && !output.is_empty() {
            text.push_str(output);
            text.push('\n');
        }
    }
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(name);
    let (s, o) = (scene.to_string_lossy(), out.to_string_lossy());
    let got = granvdf(&[
        "dem",
        "run",
        &s,
        "--particles",
        "60",
        "--threads",
        "1",
        "--out",
        &o,
    ]);
    if got.status.success() {
        Ok(o.into_owned())
    } else {
        Err(String::from_utf8_lossy(&got.stderr).into_owned())
    }
}

#[test]
fn a_dump_from_the_window_start_gives_the_whole_dumps_estimate() {
    let d = tmp("dump-from");
    let whole = run(&d, "whole", Some(0.05));
    let window = run_with(&d, "window", "dump_interval = 0.05\ndump_from = 2.0").unwrap();
    let text = std::fs::read_to_string(Path::new(&window).join("dump.lammpstrj")).unwrap();
    let first = text.lines().nth(1).unwrap();
    assert_eq!(first, "20000", "the first frame is at t = 2 (dt 1e-4)");
    let km = |r: &str, name: &str| {
        let out = d.join(name).to_string_lossy().into_owned();
        ok(granvdf(&[
            "infer", r, "--bins", "6", "--groups", "4", "--out", &out,
        ]));
        let mut v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(Path::new(&out).join("km.json")).unwrap(),
        )
        .unwrap();
        v.as_object_mut().unwrap().retain(|k, _| k != "input");
        v
    };
    assert_eq!(km(&whole, "km-whole"), km(&window, "km-window"));
    // a start without an interval, or past the end, is refused by name
    let e = run_with(&d, "no-interval", "dump_from = 2.0").unwrap_err();
    assert!(
        e.contains("output.dump_from") && e.contains("dump_interval"),
        "{e}"
    );
    let e = run_with(&d, "late", "dump_interval = 0.05\ndump_from = 7.0").unwrap_err();
    assert!(
        e.contains("output.dump_from") && e.contains("before the run's end"),
        "{e}"
    );
}

#[test]
fn infer_of_a_finely_dumped_run_writes_the_coefficients_and_keeps_them_unless_forced() {
    let d = tmp("fine");
    let r = run(&d, "bed", Some(0.05));
    let out = d.join("km").to_string_lossy().into_owned();
    let printed = ok(granvdf(&[
        "infer", &r, "--bins", "6", "--groups", "4", "--out", &out,
    ]));
    assert!(printed.contains("60 spheres"), "{printed}");
    assert!(printed.contains("extrapolated to zero lag"), "{printed}");
    for f in ["km.csv", "km.json", "km_drift.png", "km_noise.png"] {
        assert!(Path::new(&out).join(f).exists(), "{f} missing");
    }
    let csv = std::fs::read_to_string(Path::new(&out).join("km.csv")).unwrap();
    // 6 bins at each of the 4 lags and at zero lag
    let rows = csv.lines().filter(|l| !l.starts_with('#')).count() - 1;
    assert_eq!(rows, 30);
    // the window's frames: 2 cycles of period 2 every 0.05, both ends kept
    let est: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(&out).join("km.json")).unwrap())
            .unwrap();
    assert_eq!(est["frames"], 81);
    // a dense bed slows its fast spheres: the drift along the velocity is negative
    let z = est["zero_lag"].as_array().unwrap();
    assert!(z
        .iter()
        .filter(|b| b["count"].as_u64() > Some(1000))
        .all(|b| b["d1_par"].as_f64() < Some(0.0)));
    check_model_and_correction(&r, &out);
    check_phase_bins(&r, &d);
    let before = std::fs::read(Path::new(&out).join("km.json")).unwrap();
    let again = refused(granvdf(&["infer", &r, "--lags", "1,2", "--out", &out]));
    assert!(again.contains("--force"), "{again}");
    assert_eq!(
        std::fs::read(Path::new(&out).join("km.json")).unwrap(),
        before
    );
    ok(granvdf(&[
        "infer", &r, "--lags", "1,2", "--groups", "4", "--out", &out, "--force",
    ]));
    assert_ne!(
        std::fs::read(Path::new(&out).join("km.json")).unwrap(),
        before
    );
}

/// infer --model on the run `r` into `out`: the Coulomb constants tested, T and K of the bed and
/// of both models; the finite-lag correction only with the model, its steps and residuals
/// written.
fn check_model_and_correction(r: &str, out: &str) {
    // the verdict: the Coulomb constants tested, T and K of the bed and of both models
    let verdict = ok(granvdf(&[
        "infer", r, "--bins", "6", "--groups", "4", "--model", "--force", "--out", out,
    ]));
    assert!(
        verdict.contains("Coulomb-like?") && verdict.contains("constant?"),
        "{verdict}"
    );
    assert!(verdict.contains("Markov?"), "{verdict}");
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(out).join("verdict.json")).unwrap(),
    )
    .unwrap();
    assert!(v["markov"]["dof"].as_u64() > Some(0), "{}", v["markov"]);
    for m in ["bed", "inferred", "coulomb"] {
        assert!(v[m]["t"].as_f64().unwrap() > 0.0, "{m}: {}", v[m]);
    }
    for f in ["law.csv", "km_law.png", "km_vacf.png"] {
        assert!(Path::new(out).join(f).exists(), "{f} missing");
    }
    // the autocorrelation of the bed and of the model: C(0) is the temperature of each, and
    // the bed's Green-Kubo D has an error
    let t = &v["vacf"];
    let c0 = |w: &str| t[w]["c"][0].as_f64().unwrap();
    assert!(
        (c0("bed") / v["bed"]["t"].as_f64().unwrap() - 1.0).abs() < 1e-9,
        "{t}"
    );
    assert!(
        (c0("model") / v["inferred"]["t"].as_f64().unwrap() - 1.0).abs() < 0.1,
        "{t}"
    );
    assert!(t["bed"]["green_kubo_err"].as_f64() > Some(0.0), "{t}");
    // compare's third column is the same model: its T and K to the last digit
    // (compare reads it at infer's default bins and sets)
    let (cmp, plain) = (format!("{out}-cmp"), format!("{out}-default"));
    ok(granvdf(&["compare", r, "--out", &cmp]));
    ok(granvdf(&["infer", r, "--model", "--out", &plain]));
    let read = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let c = read(&format!("{cmp}/compare.json"));
    let default = read(&format!("{plain}/verdict.json"));
    for (row, m) in [(0, "t"), (1, "k")] {
        assert_eq!(c["rows"][row]["inferred"], default["inferred"][m], "{c}");
    }
    // the finite-lag correction: only with the model; its steps and residuals written
    let e = refused(granvdf(&["infer", r, "--correct", "--force", "--out", out]));
    assert!(e.contains("--model"), "{e}");
    let corrected = ok(granvdf(&[
        "infer",
        r,
        "--bins",
        "6",
        "--groups",
        "4",
        "--model",
        "--correct",
        "--force",
        "--out",
        out,
    ]));
    assert!(corrected.contains("step 8"), "{corrected}");
    let c = read(&format!("{out}/correction.json"));
    assert_eq!(c["iterations"].as_array().unwrap().len(), 9);
    // --correct-steps sets the steps (the raw model and 2 steps), and is refused out of range
    ok(granvdf(&[
        "infer",
        r,
        "--bins",
        "6",
        "--groups",
        "4",
        "--model",
        "--correct",
        "--correct-steps",
        "2",
        "--force",
        "--out",
        out,
    ]));
    let c = read(&format!("{out}/correction.json"));
    assert_eq!(c["iterations"].as_array().unwrap().len(), 3);
    let e = refused(granvdf(&[
        "infer",
        r,
        "--model",
        "--correct",
        "--correct-steps",
        "0",
        "--out",
        out,
    ]));
    assert!(e.contains("1 to 100"), "{e}");
}

/// infer --phase-bin on the run `r`: the two halves of the cycle split the increments of the
/// whole at the same speed bins (each start frame lies in one half); km.json names the bin;
/// the model (a whole cycle's law) and a bin past N are refused.
fn check_phase_bins(r: &str, d: &Path) {
    let km = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("km.json")).unwrap()).unwrap()
    };
    let lag1 = |v: &serde_json::Value| -> Vec<u64> {
        v["lags"][0]["bins"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["count"].as_u64().unwrap())
            .collect()
    };
    let common = ["--bins", "6", "--groups", "4", "--s-max", "3", "--out"];
    let all = d.join("phase-all");
    ok(granvdf(
        &[&["infer", r][..], &common, &[&all.to_string_lossy()]].concat(),
    ));
    let mut sum = vec![0u64; 6];
    let mut frames = 0;
    for i in 0..2 {
        let out = d.join(format!("phase-{i}"));
        let bin = format!("{i}/2");
        let printed = ok(granvdf(
            &[
                &["infer", r, "--phase-bin", &bin][..],
                &common,
                &[&out.to_string_lossy()],
            ]
            .concat(),
        ));
        assert!(printed.contains(&format!("phase bin {i}/2")), "{printed}");
        let v = km(&out);
        assert_eq!(v["phase_bin"], serde_json::json!([i, 2]));
        frames += v["start_frames"].as_u64().unwrap();
        for (s, c) in sum.iter_mut().zip(lag1(&v)) {
            *s += c;
        }
    }
    let whole = km(&all);
    assert_eq!(frames, whole["frames"].as_u64().unwrap());
    assert_eq!(sum, lag1(&whole));
    assert!(whole.get("phase_bin").is_none());
    let out = d.join("phase-model").to_string_lossy().into_owned();
    let e = refused(granvdf(&[
        "infer",
        r,
        "--phase-bin",
        "0/2",
        "--model",
        "--out",
        &out,
    ]));
    assert!(e.contains("whole cycle"), "{e}");
    let e = refused(granvdf(&["infer", r, "--phase-bin", "2/2", "--out", &out]));
    assert!(e.contains("0 <= I < N"), "{e}");
}

#[test]
fn a_run_without_a_fine_dump_or_a_lag_past_its_frames_is_refused_with_what_to_change() {
    let d = tmp("coarse");
    let coarse = run(&d, "coarse", None);
    let out = d.join("km").to_string_lossy().into_owned();
    let e = refused(granvdf(&["infer", &coarse, "--out", &out]));
    assert!(e.contains("dump_interval = 0.05"), "{e}");
    assert!(!Path::new(&out).join("km.json").exists());
    let sparse = run(&d, "sparse", Some(1.0));
    let e = refused(granvdf(&["infer", &sparse, "--out", &out]));
    assert!(
        e.contains("5 frames in the window") && e.contains("lag 8 needs 9"),
        "{e}"
    );
}

/// A dump whose frames hold other spheres (same count, other ids) is refused: increments are
/// taken along each sphere's own series.
#[test]
fn a_dump_whose_spheres_change_between_frames_is_refused() {
    let d = tmp("ids");
    let r = run(&d, "bed", Some(0.05));
    let dump = Path::new(&r).join("dump.lammpstrj");
    let text = std::fs::read_to_string(&dump).unwrap();
    // the first atom line of the 60th frame (inside the window) gets an id no frame had
    let mut frames = 0;
    let mut out = String::with_capacity(text.len());
    let mut lines = text.lines();
    while let Some(l) = lines.next() {
        out.push_str(l);
        out.push('\n');
        if l.starts_with("ITEM: ATOMS") {
            frames += 1;
            if frames == 60 {
                let atom = lines.next().unwrap();
                let rest = atom.split_once(' ').unwrap().1;
                out.push_str(&format!("99999 {rest}\n"));
            }
        }
    }
    std::fs::write(&dump, out).unwrap();
    let e = refused(granvdf(&[
        "infer",
        &r,
        "--out",
        &d.join("km").to_string_lossy(),
    ]));
    assert!(e.contains("other ids") && e.contains("same spheres"), "{e}");
}

/// `v` (C order, float64) as a .npy file of `shape`.
fn write_npy(path: &Path, shape: &[usize], v: &[f64]) {
    std::fs::write(path, granvdf::interop::npy::encode(v, shape)).unwrap();
}

/// Exact samples of the Ornstein-Uhlenbeck velocity du = -k u dt + sqrt(2 D) dW in `dim`
/// components, every `h`, started from its stationary law: frames x particles x dim.
fn ou(frames: usize, particles: usize, dim: usize, k: f64, d: f64, h: f64) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand::rngs::StdRng::seed_from_u64(29);
    let (a, s) = (
        (-k * h).exp(),
        (d / k * (1.0 - (-2.0 * k * h).exp())).sqrt(),
    );
    let mut u: Vec<f64> = (0..particles * dim)
        .map(|_| (d / k).sqrt() * Distribution::<f64>::sample(&StandardNormal, &mut rng))
        .collect();
    let mut v = Vec::with_capacity(frames * u.len());
    for _ in 0..frames {
        v.extend_from_slice(&u);
        for x in u.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut rng);
            *x = a * *x + s * z;
        }
    }
    v
}

#[test]
fn a_numpy_array_of_velocities_gives_the_exact_coefficients_of_an_ornstein_uhlenbeck_velocity() {
    let d = tmp("npy");
    let (k, diff, h) = (1.0, 0.5, 0.05);
    let (frames, particles) = (1500, 200);
    let p = d.join("ou.npy");
    write_npy(
        &p,
        &[frames, particles, 2],
        &ou(frames, particles, 2, k, diff, h),
    );
    let (pn, out) = (
        p.to_string_lossy(),
        d.join("km").to_string_lossy().into_owned(),
    );
    let printed = ok(granvdf(&[
        "infer", &pn, "--lag", "0.05", "--bins", "6", "--out", &out,
    ]));
    assert!(printed.contains("200 spheres, 1500 frames"), "{printed}");
    let km: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(&out).join("km.json")).unwrap())
            .unwrap();
    assert_eq!(km["dim"], 2);
    check_exact_ou_moments(&km, k, diff, 4.0);
    // the kernel estimate meets the same exact moments at each centre's weighted mean speed;
    // its errors from 20 sets follow Student's t with 19 degrees of freedom, P(|t| > 5) = 8e-5
    // per check, under 1 % over its ~50 checks
    let outk = d.join("kmk").to_string_lossy().into_owned();
    ok(granvdf(&[
        "infer", &pn, "--lag", "0.05", "--bins", "6", "--groups", "20", "--kernel", "0.3", "--out",
        &outk,
    ]));
    assert!(Path::new(&outk).join("km_kernel.csv").exists());
    let kmk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(&outk).join("km.json")).unwrap())
            .unwrap();
    assert_eq!(kmk["kernel"]["bandwidth"], 0.3);
    check_exact_ou_moments(&kmk["kernel"], k, diff, 5.0);
    let csv = std::fs::read_to_string(Path::new(&outk).join("km_kernel.csv")).unwrap();
    assert!(
        csv.contains("Epanechnikov kernel of bandwidth 0.3"),
        "{csv}"
    );
    // one component: shape (frames, particles)
    let p1 = d.join("ou1.npy");
    write_npy(
        &p1,
        &[frames, particles],
        &ou(frames, particles, 1, k, diff, h),
    );
    let out1 = d.join("km1").to_string_lossy().into_owned();
    let printed = ok(granvdf(&[
        "infer",
        &p1.to_string_lossy(),
        "--lag",
        "0.05",
        "--bins",
        "4",
        "--out",
        &out1,
    ]));
    assert!(printed.contains("200 spheres"), "{printed}");
    // in 1D, the coefficients at v itself too
    for f in ["km_velocity.csv", "km_velocity.png"] {
        assert!(Path::new(&out1).join(f).exists(), "{f} missing");
    }
    let km1: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(&out1).join("km.json")).unwrap())
            .unwrap();
    assert_eq!(
        km1["by_velocity"]["lags"][0]["bins"]
            .as_array()
            .unwrap()
            .len(),
        8
    );
    assert!(km["by_velocity"].is_null(), "2D has no estimate at v");
    // without its clock, or with a dump's options, the array is refused with what to give
    let e = refused(granvdf(&[
        "infer",
        &pn,
        "--out",
        &d.join("x").to_string_lossy(),
    ]));
    assert!(e.contains("--lag"), "{e}");
    let e = refused(granvdf(&[
        "infer",
        &pn,
        "--lag",
        "0.05",
        "--window",
        "1:2",
        "--out",
        &d.join("y").to_string_lossy(),
    ]));
    assert!(e.contains("v[start:end]"), "{e}");
    std::fs::write(d.join("bad.npy"), b"not numpy").unwrap();
    let e = refused(granvdf(&[
        "infer",
        &d.join("bad.npy").to_string_lossy(),
        "--lag",
        "0.05",
        "--out",
        &d.join("z").to_string_lossy(),
    ]));
    assert!(e.contains("numpy.save"), "{e}");
}

/// At each lag tau of the estimate `km` of an Ornstein-Uhlenbeck velocity (rate `k`, noise
/// `diff`), the exact conditional moments within `errors` errors in every well-filled bin: E[du . e | s] =
/// -s (1 - e^(-k tau)), and across e the variance D/k (1 - e^(-2 k tau)) of the noise alone.
fn check_exact_ou_moments(km: &serde_json::Value, k: f64, diff: f64, errors: f64) {
    for lag in km["lags"].as_array().unwrap() {
        let tau = lag["tau"].as_f64().unwrap();
        for b in lag["bins"].as_array().unwrap() {
            if b["count"].as_u64().unwrap() < 2000 {
                continue;
            }
            let g = |f: &str| b[f].as_f64().unwrap();
            let drift = -g("s_mean") * (1.0 - (-k * tau).exp()) / tau;
            let across = diff / k * (1.0 - (-2.0 * k * tau).exp()) / (2.0 * tau);
            assert!(
                (g("d1_par") - drift).abs() < errors * g("d1_par_err"),
                "tau {tau}, s {}: drift {} ± {} against {drift}",
                g("s_mean"),
                g("d1_par"),
                g("d1_par_err")
            );
            assert!(
                (g("d2_perp") - across).abs() < errors * g("d2_perp_err"),
                "tau {tau}, s {}: D2_perp {} ± {} against {across}",
                g("s_mean"),
                g("d2_perp"),
                g("d2_perp_err")
            );
        }
    }
}

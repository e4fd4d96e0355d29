//! End-to-end tests of `granvdf fit --table FILE.csv --out DIR`: the outputs and their keys on a
//! table drawn from the letter's law, and the errors a user meets with a bad table.

mod common;
use common::{granvdf, tmp};

/// A table on D = 0.0744 sqrt(T) - 0.0054 with deterministic +-1 sigma scatter, two groups.
fn letter_table() -> String {
    let mut s = String::from("# synthetic D(T)\nT,T_err,D,D_err,group\n");
    for i in 0..14 {
        let t = 0.2 + 0.2 * i as f64;
        let sign = [1.0, -1.0, 0.5, -0.5, 0.0][i % 5];
        let d = 0.0744 * f64::sqrt(t) - 0.0054 + sign * 0.002;
        s += &format!(
            "{t},{},{d},0.002,N={}\n",
            0.02 * t,
            if i % 2 == 0 { 1000 } else { 3000 }
        );
    }
    s
}

#[test]
fn fitting_a_table_writes_fit_json_langevin_csv_and_fig4() {
    let d = tmp("ok");
    let table = d.join("dt.csv");
    std::fs::write(&table, letter_table()).unwrap();
    let out = d.join("fit");
    let o = granvdf(&[
        "fit",
        "--table",
        table.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(stdout.contains("gamma = a sqrt(3m)"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("fit.json")).unwrap()).unwrap();
    let a = v["sqrt_fit"]["params"][0].as_f64().unwrap();
    let sa = v["sqrt_fit"]["stderr"][0].as_f64().unwrap();
    assert!((a - 0.0744).abs() < 3.0 * sa, "a = {a} +- {sa}");
    let g = v["gamma"]["gamma"].as_f64().unwrap();
    assert!(
        (g - 0.129).abs() < 3.0 * v["gamma"]["gamma_err"].as_f64().unwrap(),
        "gamma {g}"
    );
    assert!(
        v["power_fit"]["params"].as_array().unwrap().len() == 3 && v["power_fit_error"].is_null()
    );
    assert_eq!(v["sqrt_fit_by_group"].as_array().unwrap().len(), 2);
    assert_eq!(v["langevin"].as_array().unwrap().len(), 14);
    assert!(v["langevin_summary"]["ratio_max"].as_f64().unwrap() < 0.05);
    let csv = std::fs::read_to_string(out.join("langevin.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| !l.starts_with('#')).count(), 15);
    let png = std::fs::read(out.join("fig4.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let be = |i: usize| u32::from_be_bytes([png[i], png[i + 1], png[i + 2], png[i + 3]]);
    assert_eq!((be(16), be(20)), (1500, 640));
    // the overwrite rule: the same fit again is refused, --force replaces it
    let again = |force: &[&str]| {
        let mut args = vec![
            "fit",
            table.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(force);
        granvdf(&args)
    };
    let o = again(&[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("--force") && e.contains("fit.json"),
        "{e}"
    );
    let o = again(&["--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_tables_are_refused_with_a_message_that_names_the_problem() {
    let d = tmp("bad");
    let cases = [
        (
            "nocol.csv",
            "temp,D,D_err\n1,0.07,0.002\n",
            "no column \"T\"",
        ),
        (
            "nan.csv",
            "T,T_err,D,D_err\n1,0,0.07,0.002\n2,0,NaN,0.002\n3,0,0.12,0.002\n",
            "D = NaN is not a finite number",
        ),
        (
            "zero.csv",
            "T,T_err,D,D_err\n1,0,0.07,0.002\n2,0,0.1,0\n",
            "D_err = 0 must be > 0",
        ),
        (
            "one.csv",
            "T,T_err,D,D_err\n1,0,0.07,0.002\n",
            "1 points for 2 parameters",
        ),
    ];
    for (name, text, msg) in cases {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        let o = granvdf(&[
            "fit",
            "--table",
            p.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{name} should be refused");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(msg), "{name}: {e}");
    }
    let o = granvdf(&["fit", "--table", d.join("missing.csv").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read"));
}

#[test]
fn a_table_without_errors_and_with_other_column_names_is_fitted_unweighted() {
    let d = tmp("unweighted");
    let p = d.join("t.csv");
    let mut text = String::from("# my own table\ntemp,diff\n");
    for t in [0.5, 1.0, 1.5, 2.0, 3.0, 4.0] {
        let dd: f64 = 0.0744 * f64::sqrt(t) - 0.0054;
        text.push_str(&format!("{t},{dd}\n"));
    }
    std::fs::write(&p, text).unwrap();
    let out = d.join("o");
    let o = granvdf(&[
        "fit",
        p.to_str().unwrap(),
        "--t-col",
        "temp",
        "--d-col",
        "diff",
        "--no-letter",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no D error column: unweighted fit"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("unweighted: rms residual"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(v["weighted"], false);
    let a = v["sqrt_fit"]["params"][0].as_f64().unwrap();
    let b = v["sqrt_fit"]["params"][1].as_f64().unwrap();
    // exact data: the law is recovered and the scatter-scaled errors vanish with the residuals
    assert!(
        (a - 0.0744).abs() < 1e-9 && (b + 0.0054).abs() < 1e-9,
        "a {a} b {b}"
    );
    assert!(v["sqrt_fit"]["stderr"][0].as_f64().unwrap() < 1e-9);
    // a column named by the user must be there
    let o = granvdf(&[
        "fit",
        p.to_str().unwrap(),
        "--t-col",
        "T2",
        "--out",
        d.join("fit-t2").to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no column \"t2\""));
}

/// A sweep table's rows whose `steady` is false are left out by name, with their reason, on
/// stderr and in fit.json, never silently.
#[test]
fn rows_a_sweep_marks_not_steady_are_named_where_the_fit_leaves_them_out() {
    let d = tmp("dropped");
    let mut text = String::from("name,T,D,D_err,steady,steady_reason\n");
    for i in 0..10 {
        let t = 0.2 + 0.2 * i as f64;
        text += &format!("p{i},{t},{},0.002,true,\n", 0.0744 * t.sqrt() - 0.0054);
    }
    text += "dead,0.01,0.001,0.002,false,horizontal motion dies out\n";
    text += "drift,0.3,0.05,0.002,false,T drifts 38 %\n";
    let table = d.join("sweep.csv");
    std::fs::write(&table, text).unwrap();
    let out = d.join("fit");
    let o = granvdf(&[
        "fit",
        table.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(stdout.contains("10 points fitted"), "{stdout}");
    assert!(
        stderr.contains("2 rows")
            && stderr.contains("line 12 (dead): not steady: horizontal motion dies out"),
        "{stderr}"
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("fit.json")).unwrap()).unwrap();
    let dropped = v["dropped"].as_array().unwrap();
    assert_eq!(dropped.len(), 2);
    assert_eq!(dropped[1]["row"], "drift");
    assert_eq!(dropped[1]["reason"], "not steady: T drifts 38 %");
}

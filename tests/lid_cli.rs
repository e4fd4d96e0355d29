//! End-to-end tests of the lid: its arrangements as scene keys, `granvdf scene lid`, a lid read
//! from a file, and a run that ends once its bed is absorbed.

mod common;
use common::{granvdf, ok, refused, tmp};

fn json(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

#[test]
fn scene_lid_measures_a_lid_read_from_a_file_and_keeps_it_in_the_scene() {
    // one scatterer of diameter 0.8 at the middle of a 6 x 6 board, 0.15 above it: a unit sphere
    // against the board is kept rho = sqrt(0.9^2 - 0.65^2) from its site; each of the four corner
    // spheres on the plate (d = 1) keeps it 0.6 = sqrt(1 - 0.8^2) away, a quarter disc inside the
    // centres' square [0.5, 5.5]^2; the rest is free
    let d = tmp("lid-file");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("lid.csv"), "x,y,d\n# one scatterer\n3.0,3.0,0.8\n").unwrap();
    std::fs::write(
        d.join("scene.toml"),
        "[particles]\ncount = 4\n[box]\nlx = 6.0\nly = 6.0\n[drive]\namplitude = 0.0\n[run]\ntime = 0.2\n[scatterers]\narrangement = \"given\"\nfile = \"lid.csv\"\n",
    )
    .unwrap();
    let out = d.join("lid");
    let text = ok(granvdf(&[
        "scene",
        "lid",
        d.join("scene.toml").to_str().unwrap(),
        "--resolution",
        "0.02",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(
        text.contains("1 scatterers") && text.contains("free"),
        "{text}"
    );
    let rep = json(&out.join("lid.json"));
    let rho = (0.9f64 * 0.9 - 0.65 * 0.65).sqrt();
    let ideal = 1.0 - std::f64::consts::PI * (rho * rho + 0.36) / 25.0;
    let f = rep["free_fraction"].as_f64().unwrap();
    // the grid's error on the disc's area: its perimeter times a spacing, over the area
    let edge = 2.0 * std::f64::consts::PI * (rho + 0.6) * 0.02 / 25.0;
    assert!((f - ideal).abs() < edge, "{f} against {ideal}");
    assert_eq!(rep["regions"], 1, "{rep}");
    for f in ["lid.png", "pockets.csv"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // a run folder keeps the positions themselves, so it resumes without the file
    let run = d.join("run");
    ok(granvdf(&[
        "dem",
        "run",
        d.join("scene.toml").to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]));
    let kept = std::fs::read_to_string(run.join("scene.toml")).unwrap();
    assert!(
        kept.contains("positions") && !kept.contains("lid.csv"),
        "{kept}"
    );
    let s = json(&run.join("summary.json"));
    assert_eq!(s["scatterers"], 1);
    assert!(
        s["lid"]["free_fraction"].as_f64().unwrap() > 0.9,
        "{}",
        s["lid"]
    );
}

#[test]
fn a_lattice_too_dense_for_its_diameters_is_refused_with_its_largest_fraction() {
    let e = refused(granvdf(&[
        "scene",
        "lid",
        "paper/steady-1000-6.5",
        "--set",
        "scatterers.arrangement=square",
        "--set",
        "scatterers.fraction=0.7",
    ]));
    assert!(
        e.contains("scatterers.fraction") && e.contains("at most about") && e.contains("square"),
        "{e}"
    );
    let e = refused(granvdf(&[
        "scene",
        "lid",
        "paper/steady-1000-6.5",
        "--set",
        "scatterers.plane=2.0",
        "--set",
        "scatterers.center_offset=0.15",
    ]));
    assert!(e.contains("center_offset") && e.contains("plane"), "{e}");
    // one of the two alone replaces the preset's center_offset
    let d = tmp("plane");
    ok(granvdf(&[
        "scene",
        "lid",
        "paper/steady-1000-6.5",
        "--set",
        "scatterers.plane=2.0",
        "--resolution",
        "0.2",
        "--out",
        d.to_str().unwrap(),
    ]));
    let e = refused(granvdf(&[
        "scene",
        "lid",
        "paper/steady-1000-6.5",
        "--set",
        "scatterers.arrangement=hexagonl",
    ]));
    assert!(e.contains("hexagonal"), "{e}");
}

#[test]
fn a_bed_at_rest_ends_its_run_once_absorbed_and_says_so() {
    // a box that does not move: nothing ever moves, so the bed is absorbed from the first block
    // (2 time units) on, and the run ends after three whole blocks instead of ten
    let d = tmp("absorbed-stop");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join("scene.toml"),
        "[particles]\ncount = 20\narea_fraction = 0.1\n[drive]\namplitude = 0.0\n[run]\ntime = 20.0\nmeasure_from_time = 0.0\nstop_when_absorbed = true\n[output]\nsample_interval = 0.05\n",
    )
    .unwrap();
    let run = d.join("run");
    ok(granvdf(&[
        "dem",
        "run",
        d.join("scene.toml").to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]));
    let s = json(&run.join("summary.json"));
    assert_eq!(s["stopped_absorbed"], true, "{s}");
    assert_eq!(s["absorbed_at_cycle"], 0, "{s}");
    assert_eq!(s["life"], "absorbed", "{s}");
    let t = s["simulated_time"].as_f64().unwrap();
    // the stop falls on the first sample of the fourth block
    assert!((6.0..6.2).contains(&t), "stopped at t = {t}");
    // without the option the same bed runs to its end, its lifetime the same
    let full = d.join("full");
    std::fs::write(
        d.join("full.toml"),
        std::fs::read_to_string(d.join("scene.toml"))
            .unwrap()
            .replace("stop_when_absorbed = true\n", ""),
    )
    .unwrap();
    ok(granvdf(&[
        "dem",
        "run",
        d.join("full.toml").to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
        "--quiet",
    ]));
    let s = json(&full.join("summary.json"));
    assert_eq!(s["stopped_absorbed"], false);
    assert_eq!(s["absorbed_at_cycle"], 0);
    assert_eq!(s["cycles_observed"], 10, "{s}");
}

#[test]
fn a_sweep_over_seeds_gives_the_survival_of_its_beds() {
    // four seeds of a bed that never moves: every bed dies at cycle 0, so the Kaplan-Meier
    // share alive is 0 from there on, with no error, and half were dead by cycle 0
    let d = tmp("survival-sweep");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join("rest.toml"),
        "name = \"rest\"\n[particles]\ncount = 20\narea_fraction = 0.1\n[drive]\namplitude = 0.0\n[run]\ntime = 20.0\nmeasure_from_time = 0.0\nstop_when_absorbed = true\n[scatterers]\narrangement = \"square\"\nfraction = 0.3\ndiameter = [0.7, 0.7]\n",
    )
    .unwrap();
    std::fs::write(
        d.join("s.toml"),
        format!(
            "name = \"rest\"\nbase = {:?}\n[[axis]]\nkey = \"seed\"\nvalues = [1, 2, 3, 4]\n",
            d.join("rest.toml").to_str().unwrap()
        ),
    )
    .unwrap();
    let out = d.join("o");
    ok(granvdf(&[
        "sweep",
        "run",
        d.join("s.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let groups = json(&out.join("groups.json"));
    let g = &groups[0];
    assert_eq!(g["count"], 4, "{g}");
    assert_eq!(g["survival"], 0.0, "{g}");
    assert_eq!(g["survival_err"], 0.0, "{g}");
    assert_eq!(g["lifetime_median"], 0.0, "{g}");
    // the lid measure is a column: a lattice of equal scatterers is the same lid for every seed
    let free = g["lid_free_fraction"].as_f64().unwrap();
    assert!(free > 0.0 && free < 0.7, "{g}");
    assert_eq!(g["lid_free_fraction_sd"], 0.0, "{g}");
    assert!(g["lid_pocket_max"].as_f64().unwrap() >= g["lid_pocket_p90"].as_f64().unwrap());
    for f in ["survival.csv", "survival.png", "moving_fraction.png"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // beds at rest from the start have no finite K in any cycle: no K figure, and no failed merge
    assert!(!out.join("k_per_cycle.png").exists());
}

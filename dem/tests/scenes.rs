//! Scenes model only what they require.

use granvdf_dem::presets;
use granvdf_dem::scene::{CornerSpec, Scene};
use granvdf_dem::System;

fn build(s: &Scene) -> System {
    let b = s.build().unwrap();
    System::new(b.config, &b.spheres, &b.fixed).unwrap()
}

#[test]
fn a_scene_without_scatterers_or_corners_builds_no_fixed_grid() {
    let mut s = presets::preset("paper/steady-1000-6.5").unwrap();
    s.particles.as_mut().unwrap().count = 50;
    assert!(build(&s).has_fixed_grid());
    s.scatterers = None;
    s.corners = Some(CornerSpec {
        enabled: Some(false),
        diameter: None,
    });
    let sys = build(&s);
    assert!(!sys.has_fixed_grid() && sys.fixed().is_empty());
}

#[test]
fn the_no_tangential_preset_integrates_no_rotation() {
    let mut s = presets::preset("paper/no-tangential-1000-6.5").unwrap();
    s.particles.as_mut().unwrap().count = 100;
    let mut sys = build(&s);
    assert!(!sys.integrates_rotation());
    sys.run(3000);
    assert_eq!(sys.counters().rotation_updates, 0);
    assert!(build(&presets::preset("paper/steady-1000-6.5").unwrap()).integrates_rotation());
}

#[test]
fn the_presets_have_the_letters_geometry() {
    let b = presets::preset("paper/steady-1000-6.5")
        .unwrap()
        .build()
        .unwrap();
    let vol =
        1000.0 * std::f64::consts::PI / 6.0 / (b.config.container.lx * b.config.container.ly * 1.8);
    assert!((vol - 0.024).abs() < 5e-4);
    assert!(
        (6300..6900).contains(&b.scatterer_count),
        "{}",
        b.scatterer_count
    );
    assert_eq!(b.corner_count, 4);
    assert!((b.config.container.drive.gamma(1.0) - 11.84).abs() < 0.01);
    assert!((b.t_end - 150.0).abs() < 1e-9 && (b.t_measure - 50.0).abs() < 1e-9);
    let u = presets::preset("paper/undulation-1300")
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(u.spheres.len(), 1300);
    assert!(u.config.container.height.is_none() && u.fixed.is_empty());
    let top = u.spheres.iter().map(|s| s.x.z).fold(0.0, f64::max);
    assert!((5.0..8.0).contains(&top), "about 6 layers: top at {top}");
}

#[test]
fn a_box_too_small_or_a_pile_above_the_board_is_refused_by_name() {
    // one sphere at 85 %: a box side of 0.96, under the sphere's diameter
    let text = "[particles]\ncount = 1\narea_fraction = 0.85\n[drive]\namplitude = 0.0\n[run]\ntime = 1.0\nmeasure_from_time = 0.0\n";
    let e = Scene::from_toml(text)
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("box.lx") && e.contains("largest sphere diameter"),
        "{e}"
    );
    // 40 spheres in layers on a 4 x 4 floor: three layers, far above a board at 1.8
    let text = "[particles]\ncount = 40\nplacement = \"layers\"\n[box]\nlx = 4.2\nly = 4.2\n[drive]\namplitude = 0.0\n[run]\ntime = 1.0\nmeasure_from_time = 0.0\n";
    let e = Scene::from_toml(text)
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("box.height = 1.8") && e.contains("3 layers"),
        "{e}"
    );
}

#[test]
fn every_key_of_the_defaults_table_is_a_scene_key_and_its_default_is_what_a_scene_gets() {
    use granvdf_dem::defaults::table;
    // each key with a literal default, set to that default in a scene file, parses and builds
    // to the same scene as leaving it out
    let base = "[particles]\ncount = 30\narea_fraction = 0.2\n[scatterers]\nfraction = 0.2\n";
    let plain = Scene::from_toml(base).unwrap().build().unwrap();
    for k in table() {
        if k.default.starts_with('(') {
            continue;
        }
        let (table_name, leaf) = k
            .key
            .rsplit_once('.')
            .map_or((None, k.key.as_str()), |(t, l)| (Some(t), l));
        let text = match table_name {
            None => format!("{leaf} = {}\n{base}", k.default),
            Some(t) if base.contains(&format!("[{t}]")) => base.replace(
                &format!("[{t}]\n"),
                &format!("[{t}]\n{leaf} = {}\n", k.default),
            ),
            Some(t) => format!("{base}[{t}]\n{leaf} = {}\n", k.default),
        };
        let scene = Scene::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", k.key));
        let b = scene.build().unwrap_or_else(|e| panic!("{}: {e}", k.key));
        if k.key != "name" {
            assert_eq!(
                format!("{:?}", b.config),
                format!("{:?}", plain.config),
                "{}",
                k.key
            );
            assert_eq!(b.spheres, plain.spheres, "{}", k.key);
            assert_eq!(
                (b.t_end, b.t_measure, b.sample_interval),
                (plain.t_end, plain.t_measure, plain.sample_interval),
                "{}",
                k.key
            );
        }
    }
}

#[test]
fn every_key_states_its_range_and_a_zero_where_it_must_be_positive_is_refused_by_name() {
    use granvdf_dem::defaults::table;
    let base = "[particles]\ncount = 30\narea_fraction = 0.2\n[scatterers]\nfraction = 0.2\n";
    for k in table() {
        assert!(!k.range.is_empty(), "{} has no range", k.key);
        // the keys whose range is "> 0" refuse 0, and the error names them
        if k.range == "> 0" && !k.key.starts_with("contact.") && k.key.contains('.') {
            let (table_name, leaf) = k.key.rsplit_once('.').unwrap();
            let text = if base.contains(&format!("[{table_name}]")) {
                base.replace(
                    &format!("[{table_name}]\n"),
                    &format!("[{table_name}]\n{leaf} = 0.0\n"),
                )
            } else {
                format!("{base}[{table_name}]\n{leaf} = 0.0\n")
            };
            let e = Scene::from_toml(&text)
                .and_then(|s| s.build())
                .unwrap_err()
                .to_string();
            assert!(e.contains(&k.key), "{}: {e}", k.key);
        }
    }
}

//! Named scenes for every row of the letter's Table 1, printable as TOML so a user can edit them.
//! Two readings of the letter: `paper/...` (the default: SPEC's literal readings, mu = 0.8 on every
//! wall, scatterer centres 0.15 above the board; it reproduces the dense rows of Table 1 and lets
//! the dilute bed fall into the absorbing pocket state) and `lowfriction/...` (plate and board with
//! mu = 0.05, centres 0.15 *below* the board: the dilute bed stays alive, K near the letter's at
//! 6.5 %, too low when denser). See docs/reproduction.md.

use crate::contact::TangentialLaw;
use crate::scene::*;

/// Every preset name: the `paper/` family in Table 1 order, then the `lowfriction/` family.
pub fn names() -> Vec<String> {
    let v = table_names();
    let alt: Vec<String> = v
        .iter()
        .map(|n| n.replacen("paper/", "lowfriction/", 1))
        .collect();
    v.into_iter().chain(alt).collect()
}

/// Wall friction of the plate and the board in the `lowfriction/` reading.
pub const LOW_WALL_MU: f64 = 0.05;
/// Scatterer centre height above the board plane in the `lowfriction/` reading (d).
pub const LOW_CENTER_OFFSET: f64 = -0.15;

fn table_names() -> Vec<String> {
    let mut v = Vec::new();
    for psi in ["6.5", "10", "20", "30", "40", "50"] {
        v.push(format!("paper/steady-1000-{psi}"));
    }
    for psi in ["6.0", "10", "20", "30", "40", "50"] {
        v.push(format!("paper/steady-3000-{psi}"));
    }
    v.push("paper/steady-10000-7.2".into());
    v.push("paper/cooling-10000-7.2".into());
    v.push("paper/no-tangential-1000-6.5".into());
    v.push("paper/no-tangential-3000-6.0".into());
    v.push("paper/no-slip-1000-6.5".into());
    v.push("paper/no-slip-3000-6.0".into());
    v.push("paper/undulation-1300".into());
    v
}

/// The letter's vibrated bed: N spheres at area fraction psi (%), scatterer fraction by N.
pub fn bed(name: &str, n: usize, psi_percent: f64) -> Scene {
    let phi_s = match n {
        n if n >= 10_000 => 0.25,
        n if n >= 3000 => 0.23,
        _ => 0.21,
    };
    Scene {
        name: Some(name.to_string()),
        seed: Some(1),
        dt: Some(1e-4),
        run: Some(RunSpec {
            cycles: Some(75.0),
            measure_from_cycles: Some(25.0),
            ..Default::default()
        }),
        particles: Some(ParticleSpec {
            count: n,
            diameter: Some([1.0, 1.0]),
            area_fraction: Some(psi_percent / 100.0),
            placement: None,
        }),
        box_: Some(BoxSpec {
            height: Some(1.8),
            top: Some(true),
            ..Default::default()
        }),
        drive: Some(DriveSpec {
            amplitude: Some(1.2),
            frequency: Some(0.5),
            phase: Some(0.0),
            ..Default::default()
        }),
        scatterers: Some(ScatterSpec {
            fraction: phi_s,
            diameter: Some([0.6, 0.8]),
            center_offset: Some(0.15),
        }),
        corners: Some(CornerSpec {
            enabled: Some(true),
            diameter: Some(1.0),
        }),
        contact: Some(ContactSpecs {
            all: Some(ContactSpec::full(&Default::default())),
            ..Default::default()
        }),
        output: Some(OutputSpec {
            sample_interval: Some(0.05),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// The preset of that name, or None.
pub fn preset(name: &str) -> Option<Scene> {
    let Some(rest) = name.strip_prefix("lowfriction/") else {
        return literal(name);
    };
    let mut s = literal(&format!("paper/{rest}"))?;
    s.name = Some(name.to_string());
    if s.scatterers.is_some() {
        // slightly frictional plate and board, lower scatterers (docs/reproduction.md)
        let c = s.contact.as_mut()?;
        let wall = ContactSpec {
            mu: Some(LOW_WALL_MU),
            ..Default::default()
        };
        c.bottom = Some(wall);
        c.top = Some(wall);
        s.scatterers.as_mut()?.center_offset = Some(LOW_CENTER_OFFSET);
    }
    Some(s)
}

/// The preset with SPEC's literal defaults (names of the `paper/` family).
fn literal(name: &str) -> Option<Scene> {
    let rest = name.strip_prefix("paper/")?;
    let parse = |s: &str| -> Option<(usize, f64)> {
        let (n, psi) = s.split_once('-')?;
        Some((n.parse().ok()?, psi.parse().ok()?))
    };
    let known = table_names().iter().any(|n| n == name);
    if !known {
        return None;
    }
    if let Some(s) = rest.strip_prefix("steady-") {
        let (n, psi) = parse(s)?;
        return Some(bed(name, n, psi));
    }
    if let Some(s) = rest.strip_prefix("cooling-") {
        let (n, psi) = parse(s)?;
        let mut sc = bed(name, n, psi);
        // steady state for 25 cycles, then the box rests; K(t) followed for 50 cycles of time
        sc.drive.as_mut()?.stop_after_cycles = Some(25.0);
        return Some(sc);
    }
    if let Some(s) = rest.strip_prefix("no-tangential-") {
        let (n, psi) = parse(s)?;
        let mut sc = bed(name, n, psi);
        sc.contact.as_mut()?.all.as_mut()?.tangential = Some(TangentialLaw::None);
        return Some(sc);
    }
    if let Some(s) = rest.strip_prefix("no-slip-") {
        let (n, psi) = parse(s)?;
        let mut sc = bed(name, n, psi);
        sc.contact.as_mut()?.all.as_mut()?.slip = Some(false);
        return Some(sc);
    }
    if rest == "undulation-1300" {
        let p = crate::ContactParams {
            kn: 2.0e4,
            kt: 1.0e4,
            eta_n: 38.0,
            eta_t: 38.0,
            mu: 0.4,
            ..Default::default()
        };
        return Some(Scene {
            name: Some(name.to_string()),
            seed: Some(1),
            dt: Some(1e-4),
            run: Some(RunSpec {
                cycles: Some(75.0),
                measure_from_cycles: Some(25.0),
                ..Default::default()
            }),
            particles: Some(ParticleSpec {
                count: 1300,
                diameter: Some([0.8, 1.0]),
                area_fraction: None,
                placement: Some(Placement::Layers),
            }),
            box_: Some(BoxSpec {
                lx: Some(60.0),
                ly: Some(4.5),
                height: None,
                top: Some(false),
            }),
            drive: Some(DriveSpec {
                amplitude: Some(1.2),
                frequency: Some(0.5),
                phase: Some(0.0),
                ..Default::default()
            }),
            corners: Some(CornerSpec {
                enabled: Some(false),
                diameter: None,
            }),
            contact: Some(ContactSpecs {
                all: Some(ContactSpec::full(&p)),
                ..Default::default()
            }),
            output: Some(OutputSpec {
                sample_interval: Some(0.05),
                ..Default::default()
            }),
            ..Default::default()
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_prints_as_toml_that_parses_back_to_itself() {
        for n in names() {
            let s = preset(&n).unwrap_or_else(|| panic!("{n}"));
            let back = Scene::from_toml(&s.to_toml()).unwrap();
            assert_eq!(back, s, "{n}");
        }
    }

    #[test]
    fn the_low_friction_reading_differs_from_the_paper_one_only_in_walls_and_scatterer_height() {
        let (p, l) = (
            preset("lowfriction/steady-1000-6.5").unwrap(),
            preset("paper/steady-1000-6.5").unwrap(),
        );
        let (bp, bl) = (p.build().unwrap(), l.build().unwrap());
        assert_eq!(bp.config.families.bottom.mu, LOW_WALL_MU);
        assert_eq!(bp.config.families.top.mu, LOW_WALL_MU);
        assert_eq!(bl.config.families.bottom.mu, 0.8);
        assert_eq!(bp.config.families.pair, bl.config.families.pair);
        assert_eq!(bp.config.families.side, bl.config.families.side);
        assert!((bp.fixed[0].x.z - (1.8 + LOW_CENTER_OFFSET)).abs() < 1e-12);
        assert!((bl.fixed[0].x.z - 1.95).abs() < 1e-12);
        // the undulation scene has no scatterers and stays as the letter gives it
        assert_eq!(
            preset("paper/undulation-1300").unwrap().contact,
            preset("lowfriction/undulation-1300").unwrap().contact
        );
    }

    #[test]
    fn unknown_keys_are_refused_with_their_name() {
        let e = Scene::from_toml("[drive]\namplitud = 1.2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("amplitud") && e.contains("amplitude"), "{e}");
    }
}

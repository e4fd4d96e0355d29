//! Named scenes for every row of the letter's Table 1, printable as TOML so a user can edit them.
//! Two readings of the letter: `paper/...` (the default: the literal readings, mu = 0.8 on every
//! wall, scatterer centres 0.15 above the board; it reproduces the dense rows of Table 1 and lets
//! the dilute bed fall into the absorbing pocket state) and `lowfriction/...` (plate and board with
//! mu = 0.05, centres 0.15 *below* the board: the dilute bed stays alive, K near the letter's at
//! 6.5 %, too low when denser). See docs/reproduction.md.

use crate::contact::TangentialLaw;
use crate::scene::*;

/// What a row of the letter's Table 1 runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The driven bed, 75 cycles, statistics from cycle 25.
    Steady,
    /// The driven bed for 25 cycles, then the box rests (free cooling).
    Cooling,
    /// No tangential force anywhere (rotation not integrated).
    NoTangential,
    /// Tangential springs without the Coulomb cap (the letter's "no friction").
    NoSlip,
    /// The thick undulating bed of the last row.
    Undulation,
}

/// One preset of the `paper/` family: its name, what it runs, N and the area fraction (%).
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    /// The name after `paper/` (or `lowfriction/`).
    pub stem: &'static str,
    pub kind: Kind,
    pub particles: usize,
    pub area_percent: f64,
    /// One line for `granvdf dem presets`.
    pub about: &'static str,
}

const fn row(
    stem: &'static str,
    kind: Kind,
    particles: usize,
    area_percent: f64,
    about: &'static str,
) -> Preset {
    Preset {
        stem,
        kind,
        particles,
        area_percent,
        about,
    }
}

/// Every row of the letter's Table 1, in its order: the one table the names and scenes come from.
pub const TABLE: [Preset; 19] = [
    row(
        "steady-1000-6.5",
        Kind::Steady,
        1000,
        6.5,
        "steady, N = 1000, area 6.5 % (letter K = 8.00)",
    ),
    row(
        "steady-1000-10",
        Kind::Steady,
        1000,
        10.0,
        "steady, N = 1000, area 10 % (K = 7.63)",
    ),
    row(
        "steady-1000-20",
        Kind::Steady,
        1000,
        20.0,
        "steady, N = 1000, area 20 % (K = 6.90)",
    ),
    row(
        "steady-1000-30",
        Kind::Steady,
        1000,
        30.0,
        "steady, N = 1000, area 30 % (K = 6.26)",
    ),
    row(
        "steady-1000-40",
        Kind::Steady,
        1000,
        40.0,
        "steady, N = 1000, area 40 % (K = 5.67)",
    ),
    row(
        "steady-1000-50",
        Kind::Steady,
        1000,
        50.0,
        "steady, N = 1000, area 50 % (K = 5.36)",
    ),
    row(
        "steady-3000-6.0",
        Kind::Steady,
        3000,
        6.0,
        "steady, N = 3000, area 6.0 % (K = 9.57)",
    ),
    row(
        "steady-3000-10",
        Kind::Steady,
        3000,
        10.0,
        "steady, N = 3000, area 10 % (K = 8.13)",
    ),
    row(
        "steady-3000-20",
        Kind::Steady,
        3000,
        20.0,
        "steady, N = 3000, area 20 % (K = 7.03)",
    ),
    row(
        "steady-3000-30",
        Kind::Steady,
        3000,
        30.0,
        "steady, N = 3000, area 30 % (K = 6.34)",
    ),
    row(
        "steady-3000-40",
        Kind::Steady,
        3000,
        40.0,
        "steady, N = 3000, area 40 % (K = 5.64)",
    ),
    row(
        "steady-3000-50",
        Kind::Steady,
        3000,
        50.0,
        "steady, N = 3000, area 50 % (K = 5.27)",
    ),
    row(
        "steady-10000-7.2",
        Kind::Steady,
        10_000,
        7.2,
        "steady, N = 10000, area 7.2 % (K = 6.85)",
    ),
    row(
        "cooling-10000-7.2",
        Kind::Cooling,
        10_000,
        7.2,
        "free cooling after 25 driven cycles, N = 10000, 7.2 % (K = 4.20 saturated)",
    ),
    row(
        "no-tangential-1000-6.5",
        Kind::NoTangential,
        1000,
        6.5,
        "no tangential force, N = 1000, 6.5 % (K = 3.26)",
    ),
    row(
        "no-tangential-3000-6.0",
        Kind::NoTangential,
        3000,
        6.0,
        "no tangential force, N = 3000, 6.0 % (K = 3.43)",
    ),
    row(
        "no-slip-1000-6.5",
        Kind::NoSlip,
        1000,
        6.5,
        "no Coulomb cap (\"no friction\"), N = 1000, 6.5 % (K = 3.27)",
    ),
    row(
        "no-slip-3000-6.0",
        Kind::NoSlip,
        3000,
        6.0,
        "no Coulomb cap (\"no friction\"), N = 3000, 6.0 % (K = 3.43)",
    ),
    row(
        "undulation-1300",
        Kind::Undulation,
        1300,
        0.0,
        "thick undulating bed, 1300 spheres of 0.8-1.0 d, no scatterers (K = 4.10)",
    ),
];

/// The two readings of the letter: the literal one and the low-friction walls.
pub const FAMILIES: [&str; 2] = ["paper/", "lowfriction/"];

/// Every preset name: the `paper/` family in Table 1 order, then the `lowfriction/` family.
pub fn names() -> Vec<String> {
    FAMILIES
        .iter()
        .flat_map(|f| TABLE.iter().map(move |p| format!("{f}{}", p.stem)))
        .collect()
}

/// One line about the preset of that name (None: no such preset).
pub fn about(name: &str) -> Option<String> {
    let (family, stem) = FAMILIES
        .iter()
        .find_map(|f| name.strip_prefix(f).map(|s| (*f, s)))?;
    let row = TABLE.iter().find(|p| p.stem == stem)?;
    let reading = if family == "paper/" {
        "literal reading (mu = 0.8 on every wall, scatterers 0.15 above the board)"
    } else {
        "plate and board mu = 0.05, scatterers 0.15 below the board"
    };
    Some(format!("{}; {reading}", row.about))
}

/// Wall friction of the plate and the board in the `lowfriction/` reading.
pub const LOW_WALL_MU: f64 = 0.05;
/// Scatterer centre height above the board plane in the `lowfriction/` reading (d).
pub const LOW_CENTER_OFFSET: f64 = -0.15;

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
            fraction: Some(phi_s),
            diameter: Some([0.6, 0.8]),
            center_offset: Some(0.15),
            ..Default::default()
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

/// The preset with the literal defaults (names of the `paper/` family), from [`TABLE`].
fn literal(name: &str) -> Option<Scene> {
    let stem = name.strip_prefix("paper/")?;
    let row = TABLE.iter().find(|p| p.stem == stem)?;
    let (n, psi) = (row.particles, row.area_percent);
    match row.kind {
        Kind::Steady => Some(bed(name, n, psi)),
        Kind::Cooling => {
            let mut sc = bed(name, n, psi);
            // steady state for 25 cycles, then the box rests; K(t) followed for 50 cycles of time
            sc.drive.as_mut()?.stop_after_cycles = Some(25.0);
            Some(sc)
        }
        Kind::NoTangential => {
            let mut sc = bed(name, n, psi);
            sc.contact.as_mut()?.all.as_mut()?.tangential = Some(TangentialLaw::None);
            Some(sc)
        }
        Kind::NoSlip => {
            let mut sc = bed(name, n, psi);
            sc.contact.as_mut()?.all.as_mut()?.slip = Some(false);
            Some(sc)
        }
        Kind::Undulation => Some(undulation(name)),
    }
}

/// The undulation scene of the last row (the letter's bed).
fn undulation(name: &str) -> Scene {
    let p = crate::ContactParams {
        kn: 2.0e4,
        kt: 1.0e4,
        eta_n: 38.0,
        eta_t: 38.0,
        mu: 0.4,
        ..Default::default()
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
    }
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

//! Every default of a scene file in one place: the values [`crate::scene::Scene::build`] uses, and
//! the table `granvdf scene keys` prints (key, default, unit, meaning), so the two cannot differ.

use crate::contact::ContactParams;
use crate::math::Real;

pub const SEED: u64 = 1;
pub const DT: Real = 1e-4;
pub const GRAVITY: Real = 1.0;
pub const NEIGHBOR_SKIN: Real = 0.1;
pub const BOX_HEIGHT: Real = 1.8;
pub const DIAMETER: Real = 1.0;
pub const DRIVE_AMPLITUDE: Real = 1.2;
pub const DRIVE_FREQUENCY: Real = 0.5;
pub const SCATTERER_DIAMETER: [Real; 2] = [0.6, 0.8];
pub const SCATTERER_CENTER_OFFSET: Real = 0.15;
pub const CORNER_DIAMETER: Real = 1.0;
pub const RUN_CYCLES: Real = 75.0;
pub const MEASURE_FROM_CYCLES: Real = 25.0;
pub const SAMPLE_INTERVAL: Real = 0.05;
pub const ENERGY_INTERVAL: Real = 0.05;
pub const CHECKPOINT_INTERVAL: Real = 10.0;

/// One scene key: its dotted name, default, unit, allowed range and meaning.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    pub key: String,
    pub default: String,
    pub unit: &'static str,
    pub range: &'static str,
    pub meaning: &'static str,
}

/// The values a key accepts (what `Scene::build` checks; its errors say the same).
pub(crate) fn range_of(key: &str) -> &'static str {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    if key.starts_with("contact.") {
        return match leaf {
            "kn" => "> 0",
            "kt" => ">= 0 (> 0 with history)",
            "eta_n" | "eta_t" | "mu" => ">= 0",
            "tangential" => "history, literal, none",
            "slip" => "true, false",
            "damping_mass" => "mobile, reduced, half",
            _ => "",
        };
    }
    match key {
        "name" => "text",
        "seed" => "0 to 2^64 - 1",
        "dt" => "> 0, <= t_c / 10",
        "scheme" => "ab2, verlet",
        "gravity" => ">= 0",
        "neighbor_skin" => "> 0",
        "spatial_sort" | "box.top" | "corners.enabled" | "run.stop_when_absorbed" => "true, false",
        "run.cycles" | "run.time" => "> 0",
        "run.measure_from_cycles" | "run.measure_from_time" => ">= 0, before the run's end",
        "particles.count" => "1 to 10^7",
        "particles.diameter" | "scatterers.diameter" => "0 < min <= max",
        "particles.area_fraction" => "(0, 0.9)",
        "particles.placement" => "random-on-plate, layers",
        "box.lx" | "box.ly" => "> d_max + 0.01, <= 10^4",
        "box.height" => "> d_max",
        "drive.amplitude" | "drive.frequency" => ">= 0",
        "drive.gamma" => ">= 1",
        "drive.form" => "sin, one-minus-cos",
        "drive.phase" => "finite",
        "drive.stop_after_cycles" | "drive.stop_time" => ">= 0",
        "scatterers.fraction" => "by arrangement: [0, 0.5), poisson [0, 0.99], lattices to contact",
        "scatterers.arrangement" => "sequential, poisson, square, hexagonal, given",
        "scatterers.diameter_law" => "uniform, uniform-area, bidisperse",
        "scatterers.jitter" => ">= 0, (spacing - max) / 2 at most; lattices only",
        "scatterers.center_offset" => "finite",
        "scatterers.plane" => "> largest scatterer radius",
        "scatterers.positions" => "[x, y, d] on the board, d > 0",
        "scatterers.file" => "a CSV of x,y,d lines",
        "corners.diameter" => "> 0",
        "output.sample_interval" => "(0, 0.05], <= window",
        "output.energy_interval"
        | "output.dump_interval"
        | "output.checkpoint_interval"
        | "output.structure_interval" => "> 0",
        "output.phase_bins" => "0 to 10^4",
        "output.dump_from" => ">= 0, before the run's end; above 0 needs output.dump_interval",
        _ => "",
    }
}

fn key(key: &str, default: impl ToString, unit: &'static str, meaning: &'static str) -> Key {
    Key {
        key: key.to_string(),
        default: default.to_string(),
        unit,
        range: range_of(key),
        meaning,
    }
}

/// Every key of a scene file (the contact keys once per family: all, pair, fixed, bottom, top,
/// side), with the defaults above, section by section in the order `granvdf scene keys` prints.
pub fn table() -> Vec<Key> {
    let mut t = engine_keys();
    t.extend(run_keys());
    t.extend(particle_keys());
    t.extend(box_keys());
    t.extend(drive_keys());
    t.extend(scatterer_keys());
    t.extend(corner_keys());
    t.extend(output_keys());
    t.extend(contact_keys());
    t
}

/// The top-level keys: the name, the seed and the engine (time step, scheme, gravity, skin, sort).
#[rustfmt::skip] // one key a line, as the table prints
fn engine_keys() -> Vec<Key> {
    vec![
        key("name", "\"scene\"", "", "label of the outputs"),
        key("seed", SEED, "", "seed of every random choice of the set-up (sizes, scatterers, placement)"),
        key("dt", format!("{DT:e}"), "sqrt(d/g)", "time step; at most a tenth of the shortest collision time"),
        key("scheme", "\"ab2\"", "", "\"ab2\" (the letter's) or \"verlet\""),
        key("gravity", GRAVITY, "g", "gravitational acceleration along -z"),
        key("neighbor_skin", NEIGHBOR_SKIN, "d", "neighbour-list skin"),
        key("spatial_sort", true, "", "keep spheres sorted in memory by place (false only to measure its effect)"),
    ]
}

/// The `[run]` keys: its length and the statistics window (drive cycles or sqrt(d/g)).
#[rustfmt::skip] // one key a line, as the table prints
fn run_keys() -> Vec<Key> {
    vec![
        key("run.cycles", RUN_CYCLES, "drive cycles", "run length (or run.time)"),
        key("run.time", "(none)", "sqrt(d/g)", "run length in time units, instead of cycles"),
        key("run.measure_from_cycles", MEASURE_FROM_CYCLES, "drive cycles", "start of the statistics window (a third of the run if that is past its end); or measure_from_time"),
        key("run.measure_from_time", "(none)", "sqrt(d/g)", "start of the statistics window in time units"),
        key("run.stop_when_absorbed", false, "", "end the run once fewer than 10 % of the spheres move for three whole cycles"),
    ]
}

/// The `[particles]` keys: count, diameters (d), area fraction and placement.
#[rustfmt::skip] // one key a line, as the table prints
fn particle_keys() -> Vec<Key> {
    vec![
        key("particles.count", "(required)", "", "number of mobile spheres N, 1 to 10^7"),
        key("particles.diameter", format!("[{DIAMETER:?}, {DIAMETER:?}]"), "d", "diameters uniform in [min, max]"),
        key("particles.area_fraction", "(none)", "", "Psi = sum(pi d^2/4) / L^2, sets a square box (or give box.lx and box.ly)"),
        key("particles.placement", "\"random-on-plate\"", "", "\"random-on-plate\" (at rest on the plate) or \"layers\" (a loose pile)"),
    ]
}

/// The `[box]` keys: the sides and the top board (d).
#[rustfmt::skip] // one key a line, as the table prints
fn box_keys() -> Vec<Key> {
    vec![
        key("box.lx", "(from the area fraction)", "d", "box side along x, at most 10^4"),
        key("box.ly", "(from the area fraction)", "d", "box side along y, at most 10^4"),
        key("box.height", BOX_HEIGHT, "d", "height of the top board above the plate; above the largest diameter"),
        key("box.top", true, "", "whether there is a top board"),
    ]
}

/// The `[drive]` keys: amplitude (d) or Gamma, frequency (sqrt(g/d)), form, phase and stop.
#[rustfmt::skip] // one key a line, as the table prints
fn drive_keys() -> Vec<Key> {
    vec![
        key("drive.amplitude", DRIVE_AMPLITUDE, "d", "A of z_c = A sin(2 pi f t + phase) (or drive.gamma)"),
        key("drive.gamma", "(none)", "", "Gamma = A (2 pi f)^2 / g instead of the amplitude; at least 1 to lift a sphere"),
        key("drive.frequency", DRIVE_FREQUENCY, "sqrt(g/d)", "f"),
        key("drive.form", "\"sin\"", "", "\"sin\" or \"one-minus-cos\" (as LAMMPS wiggle)"),
        key("drive.phase", 0.0, "rad", "phase added to 2 pi f t"),
        key("drive.stop_after_cycles", "(never)", "drive cycles", "the box stops (free cooling); or stop_time"),
        key("drive.stop_time", "(never)", "sqrt(d/g)", "the box stops at this time"),
    ]
}

/// The `[scatterers]` keys: fraction, arrangement, diameters and their law, jitter, plane (d).
#[rustfmt::skip] // one key a line, as the table prints
fn scatterer_keys() -> Vec<Key> {
    vec![
        key("scatterers.fraction", "(required in [scatterers])", "", "projected area fraction phi_s of the board (poisson: the covered share); none with \"given\""),
        key("scatterers.arrangement", "\"sequential\"", "", "random sequential addition; \"poisson\" (overlapping), \"square\" or \"hexagonal\" lattices, \"given\" positions"),
        key("scatterers.diameter", format!("[{:?}, {:?}]", SCATTERER_DIAMETER[0], SCATTERER_DIAMETER[1]), "d", "diameters in [min, max]"),
        key("scatterers.diameter_law", "\"uniform\"", "", "d uniform; \"uniform-area\" (d^2 uniform) or \"bidisperse\" (min or max)"),
        key("scatterers.jitter", 0.0, "d", "largest random displacement of a lattice site"),
        key("scatterers.center_offset", SCATTERER_CENTER_OFFSET, "d", "centre height above the board plane (negative: below it); moves with box.height"),
        key("scatterers.plane", "(board + center_offset)", "d", "centre height above the plate instead: stays put when box.height changes"),
        key("scatterers.positions", "(none)", "d", "[[x, y, d], ...] of arrangement = \"given\""),
        key("scatterers.file", "(none)", "", "CSV of x,y,d lines for \"given\", read relative to the scene file"),
    ]
}

/// The `[corners]` keys: the four corner spheres and their diameter (d).
#[rustfmt::skip] // one key a line, as the table prints
fn corner_keys() -> Vec<Key> {
    vec![
        key("corners.enabled", "(true for a generated bed with scatterers)", "", "four fixed spheres in the corners of the plate"),
        key("corners.diameter", CORNER_DIAMETER, "d", "their diameter"),
    ]
}

/// The `[output]` keys: the sampling, file and checkpoint intervals (sqrt(d/g)) and phase bins.
#[rustfmt::skip] // one key a line, as the table prints
fn output_keys() -> Vec<Key> {
    vec![
        key("output.sample_interval", SAMPLE_INTERVAL, "sqrt(d/g)", "VDF and flatness sampling, in (0, 0.05], within the window"),
        key("output.energy_interval", ENERGY_INTERVAL, "sqrt(d/g)", "energy.csv interval"),
        key("output.dump_interval", "(first and last frame)", "sqrt(d/g)", "dump.lammpstrj interval"),
        key("output.dump_from", 0, "sqrt(d/g)", "the time dump.lammpstrj starts at (with dump_interval), e.g. the window's start for a large bed"),
        key("output.structure_interval", "(off)", "sqrt(d/g)", "spatial structure (g(r), S(k), density maps) streamed into structure.json"),
        key("output.checkpoint_interval", CHECKPOINT_INTERVAL, "sqrt(d/g)", "checkpoint.bin interval"),
        key("output.phase_bins", 0, "", "bins of the drive phase for phase.csv (0: off), at most 10^4"),
    ]
}

/// The `[contact.FAMILY]` keys of each family (all, pair, fixed, bottom, top, side): springs,
/// damping, friction and the tangential law, with the letter's coefficients as defaults.
fn contact_keys() -> Vec<Key> {
    let c = ContactParams::default();
    let mut t = Vec::new();
    for fam in ["all", "pair", "fixed", "bottom", "top", "side"] {
        let k = |name: &str| format!("contact.{fam}.{name}");
        t.push(key(&k("kn"), c.kn, "m g / d", "normal spring k_n"));
        t.push(key(&k("kt"), c.kt, "m g / d", "tangential spring k_t"));
        t.push(key(
            &k("eta_n"),
            c.eta_n,
            "sqrt(g/d)",
            "normal damping eta_n (force m eta_n v_n)",
        ));
        t.push(key(
            &k("eta_t"),
            c.eta_t,
            "sqrt(g/d)",
            "tangential damping eta_t",
        ));
        t.push(key(&k("mu"), c.mu, "", "Coulomb friction coefficient"));
        t.push(key(
            &k("tangential"),
            "\"history\"",
            "",
            "\"history\" (Cundall-Strack), \"literal\" (the printed formula) or \"none\"",
        ));
        t.push(key(
            &k("slip"),
            c.slip,
            "",
            "Coulomb cap on the tangential force (false: the letter's \"no friction\")",
        ));
        t.push(key(
            &k("damping_mass"),
            "\"mobile\"",
            "",
            "mass in the damping: \"mobile\", \"reduced\" or \"half\"",
        ));
    }
    t
}

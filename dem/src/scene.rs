//! Scene files (TOML): every reading of the letter as a named option. A scene resolves to a
//! [`SystemConfig`], the spheres, the fixed spheres and a run plan; unknown keys are refused.

use crate::bed;
use crate::contact::{ContactParams, DampingMass, TangentialLaw};
use crate::container::{Container, Drive, DriveForm};
use crate::defaults as D;
use crate::error::DemError;
use crate::lid::{self, Arrangement, DiameterLaw, LidPlan};
use crate::math::{Real, V3};
use crate::system::{Families, FixedSphere, Scheme, Sphere, SystemConfig};
use serde::{Deserialize, Serialize};

/// A scene file. Every table is optional; what is missing takes the letter's value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// A label for outputs.
    pub name: Option<String>,
    /// Seed of every random choice of the set-up (sizes, scatterers, placement).
    pub seed: Option<u64>,
    /// Time step (sqrt(d/g)); default 1e-4; at most a tenth of the shortest collision time.
    pub dt: Option<Real>,
    /// "ab2" (default) or "verlet".
    pub scheme: Option<Scheme>,
    /// g (default 1).
    pub gravity: Option<Real>,
    /// Neighbour-list skin (d), default 0.1.
    pub neighbor_skin: Option<Real>,
    /// Keep spheres sorted in memory by place (default true; false only to measure its effect).
    pub spatial_sort: Option<bool>,
    pub run: Option<RunSpec>,
    pub particles: Option<ParticleSpec>,
    #[serde(rename = "box")]
    pub box_: Option<BoxSpec>,
    pub drive: Option<DriveSpec>,
    pub scatterers: Option<ScatterSpec>,
    pub corners: Option<CornerSpec>,
    pub contact: Option<ContactSpecs>,
    pub output: Option<OutputSpec>,
    /// Explicit mobile spheres (instead of `[particles]`).
    pub sphere: Option<Vec<SphereSpec>>,
    /// Explicit fixed spheres, box frame (in addition to scatterers and corners).
    pub fixed: Option<Vec<FixedSpec>>,
}

/// Run length and measurement window.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Length in drive cycles (needs a drive); default 75.
    pub cycles: Option<Real>,
    /// Length in time units (instead of cycles).
    pub time: Option<Real>,
    /// Start of the statistics window in cycles (default 25); `measure_from_time` in time units.
    pub measure_from_cycles: Option<Real>,
    pub measure_from_time: Option<Real>,
    /// End the run once the bed is absorbed: fewer than 10 % of the spheres moving for three
    /// whole cycles in a row (default false).
    pub stop_when_absorbed: Option<bool>,
}

/// Generated mobile spheres.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Number of mobile spheres N.
    pub count: usize,
    /// Diameters uniform in [min, max] (default [1, 1]).
    pub diameter: Option<[Real; 2]>,
    /// Area fraction Psi = sum(pi d^2/4) / L^2; sets a square box when box.lx/ly are not given.
    pub area_fraction: Option<Real>,
    /// "random-on-plate" (default: at rest on the plate) or "layers" (a loose pile).
    pub placement: Option<Placement>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    RandomOnPlate,
    Layers,
}

/// The box; lx and ly default to the square side from the area fraction.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub lx: Option<Real>,
    pub ly: Option<Real>,
    /// Height of the top board above the plate (default 1.8).
    pub height: Option<Real>,
    /// Whether there is a top board (default true).
    pub top: Option<bool>,
}

/// The drive z_c(t): (amplitude, frequency) or (gamma, frequency).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// A (d), default 1.2.
    pub amplitude: Option<Real>,
    /// Gamma = A (2 pi f)^2 / g, instead of the amplitude.
    pub gamma: Option<Real>,
    /// f (sqrt(g/d)), default 0.5.
    pub frequency: Option<Real>,
    /// "sin" (default) or "one-minus-cos".
    pub form: Option<DriveForm>,
    /// Phase in radians (default 0).
    pub phase: Option<Real>,
    /// The box stops after this many cycles (free cooling); `stop_time` in time units.
    pub stop_after_cycles: Option<Real>,
    pub stop_time: Option<Real>,
}

/// Scatterers glued to the top board: how many (the fraction), how placed (the arrangement), how
/// large (diameter and its law) and how high (the plane of their centres).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatterSpec {
    /// Fraction of the board they cover (0: none); its range depends on the arrangement
    /// ([`lid::fraction_range`]); not used with `arrangement = "given"`.
    pub fraction: Option<Real>,
    /// "sequential" (random sequential addition, default), "poisson" (overlapping), "square",
    /// "hexagonal" (lattices, with `jitter`) or "given" (`positions` or `file`).
    pub arrangement: Option<Arrangement>,
    /// Diameters in [min, max] (default [0.6, 0.8]).
    pub diameter: Option<[Real; 2]>,
    /// "uniform" in d (default), "uniform-area" (d^2 uniform) or "bidisperse" (min or max).
    pub diameter_law: Option<DiameterLaw>,
    /// Largest displacement of a lattice site (d), uniform in a disc (default 0).
    pub jitter: Option<Real>,
    /// Centre height above the board plane (default +0.15: they reach 0.15-0.25 below it); moves
    /// with box.height.
    pub center_offset: Option<Real>,
    /// Centre height above the plate (d), instead of center_offset: the scatterers stay put when
    /// box.height moves the board.
    pub plane: Option<Real>,
    /// The scatterers of `arrangement = "given"`: [x, y, d] each, box frame (d).
    pub positions: Option<Vec<[Real; 3]>>,
    /// A CSV file of `x,y,d` lines for `arrangement = "given"`, read when the scene file is
    /// loaded (relative to it) into `positions`.
    pub file: Option<String>,
}

impl ScatterSpec {
    /// The lid this table asks for under a board `height` above the plate (None: no scatterers,
    /// a zero fraction); refuses keys that contradict each other, naming them.
    pub fn plan(&self, height: Real) -> Result<Option<LidPlan>, DemError> {
        let arrangement = self.arrangement.unwrap_or_default();
        let given = arrangement == Arrangement::Given;
        if self.file.is_some() && self.positions.is_none() {
            return Err(DemError::Invalid(format!(
                "scatterers.file = {:?} is read when a scene file is loaded (`granvdf dem run FILE`); a scene built in code gives scatterers.positions",
                self.file.as_deref().unwrap_or_default()
            )));
        }
        if (self.positions.is_some() || self.file.is_some()) && !given {
            return Err(DemError::Invalid(format!(
                "scatterers.positions (or file) needs arrangement = \"given\" (not \"{}\")",
                arrangement.name()
            )));
        }
        let fraction = match (given, self.fraction) {
            (true, Some(f)) => {
                return Err(DemError::range(
                    "scatterers.fraction",
                    f,
                    "is set by the positions with arrangement = \"given\": remove it",
                ))
            }
            (true, None) => 0.0,
            (false, Some(f)) => f,
            (false, None) => {
                return Err(DemError::Invalid(format!(
                    "scatterers.fraction is required, in {} for arrangement = \"{}\"",
                    lid::fraction_range(arrangement),
                    arrangement.name()
                )))
            }
        };
        if !given && fraction == 0.0 {
            return Ok(None);
        }
        let positions = self.positions.clone().unwrap_or_default();
        if given && positions.is_empty() {
            return Err(DemError::Invalid("arrangement = \"given\" needs scatterers.positions = [[x, y, d], ...] or scatterers.file".into()));
        }
        let diameter = range_pair(
            "scatterers.diameter",
            self.diameter.unwrap_or(D::SCATTERER_DIAMETER),
        )?;
        let z = match (self.center_offset, self.plane) {
            (Some(_), Some(_)) => return Err(DemError::Invalid("scatterers.center_offset (above the board) and scatterers.plane (above the plate) place the same centres: give one".into())),
            (_, Some(p)) => {
                let r_max = if given {
                    positions.iter().map(|p| 0.5 * p[2]).fold(0.0, Real::max)
                } else {
                    0.5 * diameter.1
                };
                if !(p - r_max > 0.0 && p.is_finite()) {
                    return Err(DemError::range("scatterers.plane", p, format!("must leave the largest scatterer (radius {r_max}) above the plate: > {r_max}")));
                }
                p
            }
            (offset, None) => {
                let o = offset.unwrap_or(D::SCATTERER_CENTER_OFFSET);
                if !o.is_finite() {
                    return Err(DemError::range("scatterers.center_offset", o, "must be finite"));
                }
                height + o
            }
        };
        Ok(Some(LidPlan {
            arrangement,
            fraction,
            diameter,
            law: self.diameter_law.unwrap_or_default(),
            jitter: self.jitter.unwrap_or(0.0),
            z,
            positions,
        }))
    }
}

/// The four corner spheres on the plate.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornerSpec {
    /// Whether to place them (default true when the scene has a square bed).
    pub enabled: Option<bool>,
    /// Diameter (default 1).
    pub diameter: Option<Real>,
}

/// Contact coefficients: `all` sets every family, each family overrides what it names.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpecs {
    pub all: Option<ContactSpec>,
    pub pair: Option<ContactSpec>,
    pub fixed: Option<ContactSpec>,
    pub bottom: Option<ContactSpec>,
    pub top: Option<ContactSpec>,
    pub side: Option<ContactSpec>,
}

/// A partial [`ContactParams`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    pub kn: Option<Real>,
    pub kt: Option<Real>,
    pub eta_n: Option<Real>,
    pub eta_t: Option<Real>,
    pub mu: Option<Real>,
    pub tangential: Option<TangentialLaw>,
    pub slip: Option<bool>,
    pub damping_mass: Option<DampingMass>,
}

impl ContactSpec {
    fn apply(&self, mut p: ContactParams) -> ContactParams {
        p.kn = self.kn.unwrap_or(p.kn);
        p.kt = self.kt.unwrap_or(p.kt);
        p.eta_n = self.eta_n.unwrap_or(p.eta_n);
        p.eta_t = self.eta_t.unwrap_or(p.eta_t);
        p.mu = self.mu.unwrap_or(p.mu);
        p.tangential = self.tangential.unwrap_or(p.tangential);
        p.slip = self.slip.unwrap_or(p.slip);
        p.damping_mass = self.damping_mass.unwrap_or(p.damping_mass);
        p
    }
    /// The full spec of resolved parameters (for printing a scene).
    pub fn full(p: &ContactParams) -> ContactSpec {
        ContactSpec {
            kn: Some(p.kn),
            kt: Some(p.kt),
            eta_n: Some(p.eta_n),
            eta_t: Some(p.eta_t),
            mu: Some(p.mu),
            tangential: Some(p.tangential),
            slip: Some(p.slip),
            damping_mass: Some(p.damping_mass),
        }
    }
}

/// What is written, and how often (time units).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// VDF and flatness sampling interval (default 0.05, at most 0.05).
    pub sample_interval: Option<Real>,
    /// Energy time series interval (default 0.05).
    pub energy_interval: Option<Real>,
    /// LAMMPS-format snapshot interval (default: a snapshot at the start and the end only).
    pub dump_interval: Option<Real>,
    /// The time the dump starts at (default 0): a dump of the statistics window alone, for a
    /// large bed whose whole run at a fine interval would fill the disk.
    pub dump_from: Option<Real>,
    /// Checkpoint interval (default 10).
    pub checkpoint_interval: Option<Real>,
    /// Bins of the drive phase for phase-resolved T and K (default 0: off).
    pub phase_bins: Option<usize>,
    /// Spatial-structure sampling interval: g(r), S(k), density maps, velocity correlations
    /// streamed into structure.json without a dump (default: off).
    pub structure_interval: Option<Real>,
}

/// One explicit mobile sphere.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    pub x: [Real; 3],
    #[serde(default)]
    pub v: [Real; 3],
    #[serde(default)]
    pub w: [Real; 3],
    pub d: Option<Real>,
}

/// One explicit fixed sphere (box frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedSpec {
    pub x: [Real; 3],
    pub d: Real,
}

/// The fixed spheres of a scene and what they are.
struct FixedSet {
    spheres: Vec<FixedSphere>,
    scatterer_count: usize,
    scatterer_fraction: Real,
    corner_count: usize,
}

/// The output intervals of a scene (time units).
struct OutputPlan {
    sample_interval: Real,
    energy_interval: Real,
    dump_interval: Option<Real>,
    dump_from: Real,
    checkpoint_interval: Real,
    phase_bins: usize,
    structure_interval: Option<Real>,
}

/// A resolved scene: what the engine and the run loop need.
#[derive(Clone, Debug)]
pub struct Built {
    pub name: String,
    pub seed: u64,
    pub config: SystemConfig,
    pub spheres: Vec<Sphere>,
    pub fixed: Vec<FixedSphere>,
    /// Total run length and measurement start (time units).
    pub t_end: Real,
    pub t_measure: Real,
    pub sample_interval: Real,
    pub energy_interval: Real,
    pub dump_interval: Option<Real>,
    /// The time the dump starts at (0: the whole run).
    pub dump_from: Real,
    pub checkpoint_interval: Real,
    pub phase_bins: usize,
    /// Spatial-structure sampling interval (None: no structure is measured).
    pub structure_interval: Option<Real>,
    /// Scatterers placed and the projected fraction they reach.
    pub scatterer_count: usize,
    pub scatterer_fraction: Real,
    pub corner_count: usize,
    /// End the run once the bed is absorbed (`run.stop_when_absorbed`).
    pub stop_when_absorbed: bool,
}

fn v3(a: [Real; 3]) -> V3 {
    V3::new(a[0], a[1], a[2])
}

fn positive(field: &str, v: Real) -> Result<Real, DemError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(DemError::range(field, v, "must be > 0 and finite"))
    }
}

fn range_pair(field: &str, d: [Real; 2]) -> Result<(Real, Real), DemError> {
    if !(d[0] > 0.0 && d[1] >= d[0] && d[1].is_finite()) {
        return Err(DemError::Invalid(format!(
            "{field} = [{}, {}] must satisfy 0 < min <= max",
            d[0], d[1]
        )));
    }
    Ok((d[0], d[1]))
}

/// Most mobile spheres a scene may generate (memory bound).
pub const MAX_PARTICLES: usize = 10_000_000;
/// Largest box side (d): the fixed-sphere grid has a column per unit area.
pub const MAX_BOX_SIDE: Real = 10_000.0;
/// Most phase bins.
pub const MAX_PHASE_BINS: usize = 10_000;

/// Start of the measurement window when a scene gives none (cycles; the letter's bed).
pub const DEFAULT_MEASURE_FROM_CYCLES: Real = D::MEASURE_FROM_CYCLES;

/// A parse error with the values its key takes added, where the key has a range (a negative
/// count then says "1 to 10^7", not only "expected usize").
fn with_range(text: &str, e: &toml::de::Error) -> String {
    let msg = e.to_string();
    let key = e.span().and_then(|s| key_at(text, s.start));
    match key.map(|k| (crate::defaults::range_of(&k), k)) {
        Some((range, key)) if !range.is_empty() => {
            format!("{}\n`{key}` takes {range}", msg.trim_end())
        }
        _ => msg,
    }
}

/// The dotted key of the `key = value` line holding byte `at`, under its `[table]` header.
fn key_at(text: &str, at: usize) -> Option<String> {
    let (mut table, mut pos) = (String::new(), 0);
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
        if (pos..pos + line.len()).contains(&at) {
            let k = t.split_once('=')?.0.trim().trim_matches('"');
            return Some(if table.is_empty() {
                k.to_string()
            } else {
                format!("{table}.{k}")
            });
        }
        pos += line.len();
    }
    None
}

/// Refuses a box side above [`MAX_BOX_SIDE`], a side not exceeding the largest sphere diameter
/// `d_max` by 0.01 d, and a top board (`height` above the plate, d) a sphere does not fit under.
fn check_box_fits(lx: Real, ly: Real, height: Option<Real>, d_max: Real) -> Result<(), DemError> {
    for (key, side) in [("box.lx", lx), ("box.ly", ly)] {
        if side > MAX_BOX_SIDE {
            return Err(DemError::range(key, side, format!("must be at most {MAX_BOX_SIDE} d (raise particles.area_fraction or give a smaller box)")));
        }
    }
    for (key, side) in [("box.lx", lx), ("box.ly", ly)] {
        if side <= d_max + 0.01 {
            return Err(DemError::range(key, side, format!("must exceed the largest sphere diameter {d_max} (with a margin of 0.01 d); raise the box or lower particles.area_fraction")));
        }
    }
    if let Some(height) = height.filter(|&h| h <= d_max) {
        return Err(DemError::range("box.height", height, format!("must exceed the largest sphere diameter {d_max} (spheres must fit between the plate and the board)")));
    }
    Ok(())
}

/// Refuses a moving drive whose Gamma is below 1 for a generated bed: its spheres start at rest
/// on the plate and would never leave it.
fn check_drive_lifts(drive: &Drive, gravity: Real, generated: bool) -> Result<(), DemError> {
    let gamma = drive.gamma(gravity);
    if generated && drive.amplitude > 0.0 && drive.frequency > 0.0 && gravity > 0.0 && gamma < 1.0 {
        return Err(DemError::Invalid(format!(
            "drive: Gamma = A (2 pi f)^2 / g = {gamma:.4} < 1 never lifts a sphere off the plate (the spheres start at rest on it); \
             raise drive.amplitude or drive.frequency, or set drive.amplitude = 0 for a box at rest"
        )));
    }
    Ok(())
}

/// Places the generated spheres of diameters `d` in the container (around the fixed spheres on
/// the plate, or in layers under the board), lifted by the plate's height z_c(0) at the start.
fn place_generated(
    d: &[Real],
    placement: Placement,
    c: &Container,
    fixed: &[FixedSphere],
    seed: u64,
) -> Result<Vec<Sphere>, DemError> {
    let mut spheres = match placement {
        Placement::RandomOnPlate => bed::on_plate(d, c.lx, c.ly, fixed, seed)?,
        Placement::Layers => bed::layers(d, c.lx, c.ly, c.height, seed)?,
    };
    // the plate is at z_c(0) at the start
    let (zc0, _) = c.drive.at(0.0);
    for s in spheres.iter_mut() {
        s.x.z += zc0;
    }
    Ok(spheres)
}

impl Scene {
    /// Sets the run length to `cycles` drive cycles, keeping a measurement window: a window that
    /// would start at or after the new end starts at a third of the run instead (what
    /// `dem run --cycles` and a sweep's `run.cycles` do).
    pub fn set_cycles(&mut self, cycles: Real) {
        let r = self.run.get_or_insert_with(RunSpec::default);
        r.cycles = Some(cycles);
        r.time = None;
        if r.measure_from_time.is_none()
            && r.measure_from_cycles.unwrap_or(DEFAULT_MEASURE_FROM_CYCLES) >= cycles
        {
            r.measure_from_cycles = Some(cycles / 3.0);
        }
    }

    /// Parses a scene from TOML text; errors name the key and the line.
    pub fn from_toml(text: &str) -> Result<Scene, DemError> {
        toml::from_str(text).map_err(|e| DemError::Scene(with_range(text, &e)))
    }

    /// The scene as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scenes always serialise")
    }

    /// Resolves defaults, builds the bed and checks every value.
    pub fn build(&self) -> Result<Built, DemError> {
        let seed = self.seed.unwrap_or(D::SEED);
        let gravity = self.gravity.unwrap_or(D::GRAVITY);
        let bx = self.box_.clone().unwrap_or_default();
        let height = positive("box.height", bx.height.unwrap_or(D::BOX_HEIGHT))?;
        let top = bx.top.unwrap_or(true);
        let drive = self.drive_of(gravity)?;
        let frequency = drive.frequency;
        let period = if frequency > 0.0 {
            1.0 / frequency
        } else {
            Real::INFINITY
        };
        let (mut spheres, lx, ly, generated) = self.mobile_spheres(&bx, seed)?;
        // the spheres must fit between plate and board
        let d_max = match &generated {
            Some((d, _)) => d.iter().copied().fold(0.0, Real::max),
            None => spheres.iter().map(|s| s.d).fold(0.0, Real::max),
        };
        check_box_fits(lx, ly, top.then_some(height), d_max)?;
        check_drive_lifts(&drive, gravity, generated.is_some())?;
        let fx = self.fixed_spheres(lx, ly, height, top, generated.is_some(), seed)?;
        let fixed = fx.spheres;
        let container = Container {
            lx,
            ly,
            height: top.then_some(height),
            drive,
        };
        if let Some((d, placement)) = generated {
            spheres = place_generated(&d, placement, &container, &fixed, seed)?;
        }
        let config = self.system_config(gravity, container);
        let (t_end, t_measure) = self.window(period)?;
        let o = self.outputs(t_end, t_measure)?;
        Ok(Built {
            name: self.name.clone().unwrap_or_else(|| "scene".into()),
            seed,
            config,
            spheres,
            fixed,
            t_end,
            t_measure,
            sample_interval: o.sample_interval,
            energy_interval: o.energy_interval,
            dump_interval: o.dump_interval,
            dump_from: o.dump_from,
            checkpoint_interval: o.checkpoint_interval,
            phase_bins: o.phase_bins,
            structure_interval: o.structure_interval,
            scatterer_count: fx.scatterer_count,
            scatterer_fraction: fx.scatterer_fraction,
            corner_count: fx.corner_count,
            stop_when_absorbed: self
                .run
                .as_ref()
                .and_then(|r| r.stop_when_absorbed)
                .unwrap_or(false),
        })
    }

    /// The engine's configuration: time step, scheme, gravity (g), the container and the
    /// contact families, neighbour skin (d) and the spatial sort, with their defaults.
    fn system_config(&self, gravity: Real, container: Container) -> SystemConfig {
        let families = self.families();
        SystemConfig {
            dt: self.dt.unwrap_or(D::DT),
            scheme: self.scheme.unwrap_or(Scheme::Ab2),
            gravity,
            container,
            families,
            skin: self.neighbor_skin.unwrap_or(D::NEIGHBOR_SKIN),
            spatial_sort: self.spatial_sort.unwrap_or(true),
        }
    }

    /// The drive frequency the scene runs at (per unit time; the default when unset), the one
    /// reading of it for building the drive and for counting a finished run's cycles.
    pub fn drive_frequency(&self) -> Real {
        self.drive
            .as_ref()
            .and_then(|d| d.frequency)
            .unwrap_or(D::DRIVE_FREQUENCY)
    }

    /// The drive z_c(t): amplitude or Gamma, frequency, phase, form, stop.
    fn drive_of(&self, gravity: Real) -> Result<Drive, DemError> {
        let ds = self.drive.clone().unwrap_or_default();
        let frequency = self.drive_frequency();
        if !(frequency >= 0.0 && frequency.is_finite()) {
            return Err(DemError::range(
                "drive.frequency",
                frequency,
                "must be >= 0 and finite",
            ));
        }
        let w = 2.0 * std::f64::consts::PI * frequency;
        let amplitude = match (ds.amplitude, ds.gamma) {
            (Some(_), Some(_)) => {
                return Err(DemError::Invalid(
                    "drive: give amplitude or gamma, not both".into(),
                ))
            }
            (Some(a), None) => a,
            (None, Some(g)) if frequency > 0.0 => g * gravity / (w * w),
            (None, Some(_)) => {
                return Err(DemError::Invalid(
                    "drive.gamma needs drive.frequency > 0".into(),
                ))
            }
            (None, None) => D::DRIVE_AMPLITUDE,
        };
        let period = if frequency > 0.0 {
            1.0 / frequency
        } else {
            Real::INFINITY
        };
        let stop_time = match (ds.stop_after_cycles, ds.stop_time) {
            (Some(_), Some(_)) => {
                return Err(DemError::Invalid(
                    "drive: give stop_after_cycles or stop_time, not both".into(),
                ))
            }
            (Some(c), None) => c * period,
            (None, Some(t)) => t,
            (None, None) => Real::INFINITY,
        };
        let drive = Drive {
            amplitude,
            frequency,
            phase: ds.phase.unwrap_or(0.0),
            form: ds.form.unwrap_or(DriveForm::Sin),
            stop_time,
        };
        drive.validate()?;
        Ok(drive)
    }

    /// The mobile spheres: explicit ones, or N diameters to place (the placement comes after the
    /// fixed spheres); and the box side lengths.
    #[allow(clippy::type_complexity)] // (explicit spheres, lx, ly, diameters to place)
    fn mobile_spheres(
        &self,
        bx: &BoxSpec,
        seed: u64,
    ) -> Result<(Vec<Sphere>, Real, Real, Option<(Vec<Real>, Placement)>), DemError> {
        match (&self.particles, &self.sphere) {
            (Some(_), Some(_)) => Err(DemError::Invalid("give [particles] or [[sphere]] entries, not both".into())),
            (None, None) => Err(DemError::Invalid("the scene has no mobile spheres: add a [particles] table (count = ...) or [[sphere]] entries".into())),
            (None, Some(list)) => {
                let lx = positive("box.lx", bx.lx.ok_or_else(|| DemError::Invalid("box.lx is required with explicit spheres".into()))?)?;
                let ly = positive("box.ly", bx.ly.ok_or_else(|| DemError::Invalid("box.ly is required with explicit spheres".into()))?)?;
                let s = list.iter().map(|s| Sphere { x: v3(s.x), v: v3(s.v), w: v3(s.w), d: s.d.unwrap_or(D::DIAMETER) }).collect::<Vec<_>>();
                Ok((s, lx, ly, None))
            }
            (Some(p), None) => {
                if !(1..=MAX_PARTICLES).contains(&p.count) {
                    return Err(DemError::range("particles.count", p.count as Real, format!("must be in [1, {MAX_PARTICLES}]")));
                }
                let (lo, hi) = range_pair("particles.diameter", p.diameter.unwrap_or([D::DIAMETER; 2]))?;
                let d = bed::diameters(p.count, lo, hi, seed);
                let (lx, ly) = match (bx.lx, bx.ly, p.area_fraction) {
                    (Some(lx), Some(ly), None) => (positive("box.lx", lx)?, positive("box.ly", ly)?),
                    (None, None, Some(psi)) => {
                        if !(psi > 0.0 && psi < 0.9) {
                            return Err(DemError::range("particles.area_fraction", psi, "must be in (0, 0.9)"));
                        }
                        let l = bed::box_side(&d, psi);
                        (l, l)
                    }
                    (_, _, Some(_)) => return Err(DemError::Invalid("give particles.area_fraction or box.lx and box.ly, not both".into())),
                    _ => return Err(DemError::Invalid("the box needs particles.area_fraction, or both box.lx and box.ly".into())),
                };
                Ok((Vec::new(), lx, ly, Some((d, p.placement.unwrap_or(Placement::RandomOnPlate)))))
            }
        }
    }

    /// Scatterers, corner spheres and explicit fixed spheres (box frame).
    fn fixed_spheres(
        &self,
        lx: Real,
        ly: Real,
        height: Real,
        top: bool,
        generated: bool,
        seed: u64,
    ) -> Result<FixedSet, DemError> {
        let mut fixed = Vec::new();
        let (mut scatterer_count, mut scatterer_fraction) = (0, 0.0);
        if let Some(s) = &self.scatterers {
            if !top {
                return Err(DemError::Invalid("scatterers are glued to the top board: set box.top = true or remove [scatterers]".into()));
            }
            if let Some(plan) = s.plan(height)? {
                let (sc, phi) = lid::place(lx, ly, &plan, seed)?;
                scatterer_count = sc.len();
                scatterer_fraction = phi;
                fixed.extend(sc);
            }
        }
        let c = self.corners.clone().unwrap_or_default();
        let mut corner_count = 0;
        if c.enabled.unwrap_or(generated && self.scatterers.is_some()) {
            let dc = positive("corners.diameter", c.diameter.unwrap_or(D::CORNER_DIAMETER))?;
            fixed.extend(bed::corners(lx, ly, dc));
            corner_count = 4;
        }
        for (k, f) in self.fixed.iter().flatten().enumerate() {
            fixed.push(FixedSphere {
                x: v3(f.x),
                d: positive(&format!("fixed[{k}].d"), f.d)?,
            });
        }
        Ok(FixedSet {
            spheres: fixed,
            scatterer_count,
            scatterer_fraction,
            corner_count,
        })
    }

    /// The contact coefficients of each family: `[contact.all]` over the letter's, each family over that.
    fn families(&self) -> Families {
        let cs = self.contact.clone().unwrap_or_default();
        let base = cs.all.unwrap_or_default().apply(ContactParams::default());
        let fam = |s: &Option<ContactSpec>| s.unwrap_or_default().apply(base);
        Families {
            pair: fam(&cs.pair),
            fixed: fam(&cs.fixed),
            bottom: fam(&cs.bottom),
            top: fam(&cs.top),
            side: fam(&cs.side),
        }
    }

    /// The run length and the start of the measurement window (time units).
    fn window(&self, period: Real) -> Result<(Real, Real), DemError> {
        let r = self.run.clone().unwrap_or_default();
        let in_time = |cycles: Option<Real>,
                       time: Option<Real>,
                       default_cycles: Real,
                       what: &str|
         -> Result<Real, DemError> {
            match (cycles, time) {
                (Some(_), Some(_)) => Err(DemError::Invalid(format!(
                    "run: give {what}cycles or {what}time, not both"
                ))),
                (None, Some(t)) => Ok(t),
                (Some(c), None) if period.is_finite() => Ok(c * period),
                (None, None) if period.is_finite() => Ok(default_cycles * period),
                _ => Err(DemError::Invalid(format!(
                    "run.{what}cycles: without a drive (drive.frequency = 0) a cycle has no length; give run.{what}time instead, in sqrt(d/g)"
                ))),
            }
        };
        let t_end = in_time(r.cycles, r.time, D::RUN_CYCLES, "")?;
        let length_key = if r.time.is_some() {
            "run.time"
        } else {
            "run.cycles"
        };
        if !(t_end > 0.0 && t_end.is_finite()) {
            return Err(DemError::range(
                length_key,
                r.time.or(r.cycles).unwrap_or(t_end),
                "the run length must be > 0 and finite",
            ));
        }
        let explicit_window = r.measure_from_cycles.is_some() || r.measure_from_time.is_some();
        let mut t_measure = in_time(
            r.measure_from_cycles,
            r.measure_from_time,
            DEFAULT_MEASURE_FROM_CYCLES,
            "measure_from_",
        )?;
        if !(t_measure >= 0.0 && t_measure.is_finite()) {
            let key = if r.measure_from_time.is_some() {
                "run.measure_from_time"
            } else {
                "run.measure_from_cycles"
            };
            return Err(DemError::range(
                key,
                r.measure_from_time
                    .or(r.measure_from_cycles)
                    .unwrap_or(t_measure),
                "must be >= 0 and finite",
            ));
        }
        if t_measure >= t_end {
            if explicit_window {
                let (key, value) = match (r.measure_from_cycles, r.measure_from_time) {
                    (Some(c), _) => ("run.measure_from_cycles", c),
                    (_, Some(t)) => ("run.measure_from_time", t),
                    _ => unreachable!("explicit"),
                };
                return Err(DemError::range(
                    key,
                    value,
                    format!("the measurement window must start before the end of the run ({length_key} = {}); lower it or lengthen the run", r.time.or(r.cycles).unwrap_or(t_end)),
                ));
            }
            // the default start (25 cycles) is past a short run's end: measure its last two thirds
            t_measure = t_end / 3.0;
        }
        Ok((t_end, t_measure))
    }

    /// Sampling, energy, dump and checkpoint intervals and phase bins, checked against the window.
    fn outputs(&self, t_end: Real, t_measure: Real) -> Result<OutputPlan, DemError> {
        let o = self.output.clone().unwrap_or_default();
        let sample_interval = o.sample_interval.unwrap_or(D::SAMPLE_INTERVAL);
        if !(sample_interval > 0.0 && sample_interval <= 0.05) {
            return Err(DemError::range(
                "output.sample_interval",
                sample_interval,
                "must be in (0, 0.05] (the letter samples at least every 0.05)",
            ));
        }
        if sample_interval > t_end - t_measure {
            return Err(DemError::range(
                "output.sample_interval",
                sample_interval,
                format!("must not exceed the measurement window ({:.4} time units, from {t_measure:.4} to {t_end:.4}); lower it or widen the window", t_end - t_measure),
            ));
        }
        let phase_bins = o.phase_bins.unwrap_or(0);
        if phase_bins > MAX_PHASE_BINS {
            return Err(DemError::range(
                "output.phase_bins",
                phase_bins as Real,
                format!("must be in [0, {MAX_PHASE_BINS}]"),
            ));
        }
        let energy_interval = positive(
            "output.energy_interval",
            o.energy_interval.unwrap_or(D::ENERGY_INTERVAL),
        )?;
        let checkpoint_interval = positive(
            "output.checkpoint_interval",
            o.checkpoint_interval.unwrap_or(D::CHECKPOINT_INTERVAL),
        )?;
        let dump_interval = o
            .dump_interval
            .map(|d| positive("output.dump_interval", d))
            .transpose()?;
        let dump_from = o.dump_from.unwrap_or(0.0);
        if !(0.0..t_end).contains(&dump_from) {
            return Err(DemError::range(
                "output.dump_from",
                dump_from,
                format!("must be >= 0 and before the run's end ({t_end:.4} time units)"),
            ));
        }
        if dump_from > 0.0 && dump_interval.is_none() {
            return Err(DemError::range(
                "output.dump_from",
                dump_from,
                "needs output.dump_interval: without it the dump holds the first and last frames only".to_string(),
            ));
        }
        let structure_interval = o
            .structure_interval
            .map(|d| positive("output.structure_interval", d))
            .transpose()?;
        if let Some(d) = structure_interval.filter(|&d| d > t_end - t_measure) {
            return Err(DemError::range(
                "output.structure_interval",
                d,
                format!("must not exceed the measurement window ({:.4} time units, from {t_measure:.4} to {t_end:.4}); lower it or widen the window", t_end - t_measure),
            ));
        }
        Ok(OutputPlan {
            sample_interval,
            energy_interval,
            dump_interval,
            dump_from,
            checkpoint_interval,
            phase_bins,
            structure_interval,
        })
    }
}

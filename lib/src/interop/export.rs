//! Writes a built scene as a LAMMPS data file and input deck that build the same system:
//! `atom_style sphere`, `pair_style granular` (hooke + mass_velocity damping + linear_history),
//! the plates and side walls as `fix wall/gran granular`, fixed spheres frozen and moved with the
//! box by `fix move variable`, gravity, time step, run lengths and a dump of the mobile spheres.
//!
//! Mapping of the contact law (the letter's contact model), per family:
//! - granvdf F_n = k_n delta - m eta_n (v.n); LAMMPS `damping mass_velocity` gives
//!   F_n = k_n delta - c m_eff (v.n) with m_eff = m_i m_j/(m_i + m_j) for two mobile spheres and
//!   m_eff = m_i against a wall or a frozen sphere (`fix freeze` makes pair granular use the mobile
//!   mass). So c = eta_n m_damp / m_eff: 2 eta_n for two equal mobile spheres with the `mobile`
//!   damping mass, eta_n for walls and fixed spheres.
//! - tangential damping: LAMMPS uses x_gamma_t c m_eff, so x_gamma_t = eta_t / eta_n.
//! - `slip = false` is a Coulomb coefficient of 1e20; `tangential = "none"` is `linear_nohistory 0 0`.
//! - The drive: `wiggle` moves a wall as A (1 - cos(w tau)) from the step the fix is defined. The
//!   deck starts the walls at the right phase by a pre-roll of `preroll_steps` steps in which the
//!   mobile spheres are not integrated (they stay where granvdf starts them); granvdf's t = 0 is
//!   the end of the pre-roll. A `sin` drive is A sin(w t + phi) = -A + A (1 - cos(w t + phi + pi/2)),
//!   so its walls sit at -A at tau = 0; the fixed spheres follow the same formula through
//!   `fix move variable`.
//!
//! Refused, with the option named: the `literal` tangential law, `damping_mass` readings that no
//! mass_velocity coefficient reproduces (`mobile` or `half` for mobile spheres of different mass),
//! eta_t > 0 with eta_n = 0, and the `verlet`/`ab2` choice is not exported (LAMMPS integrates with
//! velocity Verlet, `fix nve/sphere`).

use granvdf_dem::container::DriveForm;
use granvdf_dem::scene::Built;
use granvdf_dem::{ContactParams, DampingMass, Real, TangentialLaw};
use std::f64::consts::{PI, TAU};
use std::fmt::Write;

/// A scene option that has no LAMMPS equivalent.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("`{option}` cannot be exported to LAMMPS: {why}")]
    Unsupported { option: String, why: String },
}

fn unsupported(option: impl Into<String>, why: impl Into<String>) -> ExportError {
    ExportError::Unsupported {
        option: option.into(),
        why: why.into(),
    }
}

/// Coulomb coefficient standing for "no slip" (no cap).
pub const NO_SLIP_MU: Real = 1e20;

/// Atom types of the data file.
pub const MOBILE_TYPE: u32 = 1;
pub const FIXED_TYPE: u32 = 2;

/// Mass density of every sphere so that LAMMPS's mass rho pi d^3/6 is granvdf's d^3.
pub const DENSITY: Real = 6.0 / PI;

/// The LAMMPS granular model arguments of one family (`hooke ... tangential ...`), for a partner
/// that is a second mobile sphere (`pair`) or immobile (wall, fixed sphere).
pub fn model_args(
    family: &str,
    p: &ContactParams,
    pair: bool,
    equal_masses: bool,
) -> Result<String, ExportError> {
    // c such that c m_eff = m_damp, per unit eta_n
    let factor = match (p.damping_mass, pair) {
        (DampingMass::Mobile, true) if equal_masses => 2.0, // m / (m/2)
        (DampingMass::Half, true) if equal_masses => 1.0,  // (m/2) / (m/2)
        (DampingMass::Reduced, true) => 1.0,
        (DampingMass::Mobile | DampingMass::Half, true) => {
            return Err(unsupported(
                format!("{family}.damping_mass"),
                "LAMMPS's mass_velocity damping uses the reduced mass m_i m_j/(m_i+m_j); with mobile spheres of different mass no single coefficient gives the mean (or half) mass. Use damping_mass = \"reduced\" or equal diameters",
            ))
        }
        (DampingMass::Mobile | DampingMass::Reduced, false) => 1.0,
        (DampingMass::Half, false) => 0.5,
    };
    let c = p.eta_n * factor;
    let tang = match p.tangential {
        TangentialLaw::Literal => {
            return Err(unsupported(
                format!("{family}.tangential = \"literal\""),
                "the letter's printed history-free force -(k_t delta + m eta_t |v_t|) has no LAMMPS tangential model; use \"history\" (linear_history) or \"none\"",
            ))
        }
        TangentialLaw::None => "tangential linear_nohistory 0 0".to_string(),
        TangentialLaw::History => {
            let xt = if p.eta_n > 0.0 {
                p.eta_t / p.eta_n
            } else if p.eta_t == 0.0 {
                0.0
            } else {
                return Err(unsupported(format!("{family}.eta_t"), "LAMMPS scales the tangential damping by the normal one (x_gamma_t); eta_t > 0 needs eta_n > 0"));
            };
            let mu = if p.slip { p.mu } else { NO_SLIP_MU };
            format!("tangential linear_history {} {} {}", p.kt, xt, mu)
        }
    };
    Ok(format!(
        "hooke {} {} damping mass_velocity {}",
        p.kn, c, tang
    ))
}

/// Timing of the deck: the pre-roll that sets the wall phase, and granvdf's time zero in LAMMPS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Steps run before granvdf's t = 0 with the mobile spheres held (0 without drive).
    pub preroll_steps: u64,
    /// Box position at LAMMPS time 0 (d): the `lo` of the bottom wall.
    pub z0: Real,
}

/// The pre-roll and wall offset that make `wiggle`'s A (1 - cos) reproduce the scene's drive.
pub fn timing(b: &Built) -> Timing {
    let d = b.config.container.drive;
    if d.amplitude == 0.0 || d.frequency == 0.0 {
        return Timing {
            preroll_steps: 0,
            z0: 0.0,
        };
    }
    let (shift, z0) = match d.form {
        DriveForm::OneMinusCos => (d.phase, 0.0),
        DriveForm::Sin => (d.phase + PI / 2.0, -d.amplitude),
    };
    let w = TAU * d.frequency;
    let tau0 = shift.rem_euclid(TAU) / w;
    Timing {
        preroll_steps: (tau0 / b.config.dt).round() as u64,
        z0,
    }
}

/// Whether every mobile sphere has the same diameter.
fn equal_masses(b: &Built) -> bool {
    let d0 = b.spheres.first().map_or(1.0, |s| s.d);
    b.spheres.iter().all(|s| s.d == d0)
}

/// The data file (`read_data`): mobile spheres (type 1, lab frame at granvdf's t = 0, with
/// velocities and spins) and fixed spheres (type 2, lab frame at LAMMPS time 0).
pub fn data_file(b: &Built) -> String {
    let c = &b.config.container;
    let t = timing(b);
    let n = b.spheres.len() + b.fixed.len();
    let a = c.drive.amplitude;
    let (zlo, zhi) = (t.z0 - 2.0, t.z0 + 2.0 * a + c.height.unwrap_or(4.0) + 2.0);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "granvdf scene `{}` (seed {}): mobile type {MOBILE_TYPE}, fixed type {FIXED_TYPE}\n",
        b.name, b.seed
    );
    let _ = writeln!(s, "{n} atoms\n2 atom types\n");
    let _ = writeln!(
        s,
        "-1 {} xlo xhi\n-1 {} ylo yhi\n{zlo} {zhi} zlo zhi\n",
        c.lx + 1.0,
        c.ly + 1.0
    );
    s.push_str("Atoms # sphere\n\n");
    for (k, p) in b.spheres.iter().enumerate() {
        let _ = writeln!(
            s,
            "{} {MOBILE_TYPE} {} {DENSITY:.17} {:.17} {:.17} {:.17}",
            k + 1,
            p.d,
            p.x.x,
            p.x.y,
            p.x.z
        );
    }
    for (k, f) in b.fixed.iter().enumerate() {
        let _ = writeln!(
            s,
            "{} {FIXED_TYPE} {} {DENSITY:.17} {:.17} {:.17} {:.17}",
            b.spheres.len() + k + 1,
            f.d,
            f.x.x,
            f.x.y,
            f.x.z + t.z0
        );
    }
    s.push_str("\nVelocities\n\n");
    for (k, p) in b.spheres.iter().enumerate() {
        let _ = writeln!(
            s,
            "{} {:.17} {:.17} {:.17} {:.17} {:.17} {:.17}",
            k + 1,
            p.v.x,
            p.v.y,
            p.v.z,
            p.w.x,
            p.w.y,
            p.w.z
        );
    }
    for k in 0..b.fixed.len() {
        let _ = writeln!(s, "{} 0 0 0 0 0 0", b.spheres.len() + k + 1);
    }
    s
}

/// Names of the files the deck reads and writes.
pub const DATA_NAME: &str = "data.granvdf";
pub const DECK_NAME: &str = "in.granvdf";
pub const DUMP_NAME: &str = super::dump::DUMP_FILE;

/// The input deck. Refuses what LAMMPS cannot reproduce.
pub fn deck(b: &Built) -> Result<String, ExportError> {
    let cfg = &b.config;
    let c = &cfg.container;
    let d = c.drive;
    let t = timing(b);
    let eq = equal_masses(b);
    let fam = &cfg.families;
    let pair = model_args("contact.pair", &fam.pair, true, eq)?;
    let fixed = model_args("contact.fixed", &fam.fixed, false, eq)?;
    let walls = WallArgs {
        bottom: model_args("contact.bottom", &fam.bottom, false, eq)?,
        top: model_args("contact.top", &fam.top, false, eq)?,
        side: model_args("contact.side", &fam.side, false, eq)?,
    };
    let moving = d.amplitude > 0.0 && d.frequency > 0.0;
    let dt = cfg.dt;
    let mut s = deck_head(b, &t);
    s.push_str("\n# contact law: F_n = k_n delta - c m_eff (v.n), see granvdf lib/src/interop/export.rs\npair_style granular\n");
    let _ = writeln!(
        s,
        "pair_coeff 1 1 {pair}\npair_coeff 1 2 {fixed}\npair_coeff 2 2 {fixed}"
    );
    let _ = writeln!(s, "timestep {dt}\n");
    // drive of the walls and of the fixed spheres, LAMMPS time tau from step 0
    let wiggle = if moving {
        format!(" wiggle z {} {}", d.amplitude, d.period())
    } else {
        String::new()
    };
    s.push_str("fix freeze fixed freeze\n");
    if moving {
        drive_section(&mut s, b, &t);
    }
    walls.plates(&mut s, c.height, t.z0, &wiggle);
    let _ = writeln!(
        s,
        "fix sidex mobile wall/gran granular {} xplane 0 {}",
        walls.side, c.lx
    );
    let _ = writeln!(
        s,
        "fix sidey mobile wall/gran granular {} yplane 0 {}",
        walls.side, c.ly
    );
    s.push_str("thermo 10000\n");
    if t.preroll_steps > 0 {
        let _ = writeln!(s, "\n# pre-roll: walls and fixed spheres reach granvdf's t = 0, mobile spheres held\nrun {}", t.preroll_steps);
    }
    run_section(&mut s, b, &walls, moving);
    Ok(s)
}

/// The granular arguments of the plate, the board and the side walls.
struct WallArgs {
    bottom: String,
    top: String,
    side: String,
}

impl WallArgs {
    /// The plate at `z` (and the board `height` above it, if any), moving by `wig`.
    fn plates(&self, s: &mut String, height: Option<Real>, z: Real, wig: &str) {
        let _ = writeln!(
            s,
            "fix bottom mobile wall/gran granular {} zplane {z} NULL{wig}",
            self.bottom
        );
        if let Some(h) = height {
            let _ = writeln!(
                s,
                "fix top mobile wall/gran granular {} zplane NULL {}{wig}",
                self.top,
                z + h
            );
        }
    }
}

/// The deck's head: what it is and how to run it, units, the data file and the neighbour list.
fn deck_head(b: &Built, t: &Timing) -> String {
    let cfg = &b.config;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# granvdf scene `{}` exported for LAMMPS (granvdf export lammps).\n\
         # Run: lmp -in {DECK_NAME}   or   mpirun -np N lmp -in {DECK_NAME}\n\
         # Read back: granvdf analyze {DUMP_NAME} --scene SCENE --out DIR\n\
         # Units: d = m = g = 1 (units lj). Mobile spheres: type {MOBILE_TYPE}; fixed spheres: type {FIXED_TYPE}.\n\
         # Integration: velocity Verlet (fix nve/sphere); granvdf's scene asked for {}.\n\
         # granvdf t = 0 is LAMMPS step {} (pre-roll that sets the drive phase).\n",
        b.name, cfg.scheme.name(), t.preroll_steps
    );
    s.push_str("units lj\natom_style sphere\nboundary f f m\ncomm_modify vel yes\n");
    let _ = writeln!(s, "read_data {DATA_NAME}");
    s.push_str("group mobile type 1\ngroup fixed type 2\n");
    let _ = writeln!(
        s,
        "neighbor {} bin\nneigh_modify delay 0 every 1 check yes exclude type 2 2",
        cfg.skin
    );
    s
}

/// The fixed spheres' motion: the box's displacement and velocity as LAMMPS variables of time,
/// held once the drive stops.
fn drive_section(s: &mut String, b: &Built, t: &Timing) {
    let d = b.config.container.drive;
    let w = TAU * d.frequency;
    let stop_tau = d.stop_time + t.preroll_steps as Real * b.config.dt;
    let tau = if stop_tau.is_finite() {
        format!("min(time,{stop_tau})")
    } else {
        "time".into()
    };
    let on = if stop_tau.is_finite() {
        format!("*(time<{stop_tau})")
    } else {
        String::new()
    };
    let _ = writeln!(s, "variable dz equal {}*(1-cos({w}*{tau}))", d.amplitude);
    let _ = writeln!(s, "variable vz equal {}*{w}*sin({w}*time){on}", d.amplitude);
    s.push_str("fix box fixed move variable NULL NULL v_dz NULL NULL v_vz\n");
}

/// The run: integration, gravity and the dump, then the steps (split where the drive stops,
/// the walls then resting where the drive left them).
fn run_section(s: &mut String, b: &Built, walls: &WallArgs, moving: bool) {
    let cfg = &b.config;
    let c = &cfg.container;
    let d = c.drive;
    let steps = |x: Real| (x / cfg.dt).round() as u64;
    let run_steps = steps(b.t_end);
    let stop_steps = if moving && d.stop_time < b.t_end {
        Some(steps(d.stop_time))
    } else {
        None
    };
    let sample = steps(b.sample_interval).max(1);
    let _ = writeln!(
        s,
        "\nfix integrate mobile nve/sphere\nfix gravity mobile gravity {} vector 0 0 -1",
        cfg.gravity
    );
    let _ = writeln!(s, "dump spheres mobile custom {sample} {DUMP_NAME} id x y z vx vy vz\ndump_modify spheres sort id format float %.12g");
    match stop_steps {
        None => {
            let _ = writeln!(s, "run {run_steps}");
        }
        Some(k) => {
            let (zs, _) = d.at(d.stop_time);
            let _ = writeln!(s, "run {k}\n\n# the drive stops (free cooling): walls rest at z_c = {zs}; their contact springs restart once");
            s.push_str("unfix bottom\n");
            if c.height.is_some() {
                s.push_str("unfix top\n");
            }
            walls.plates(s, c.height, zs, "");
            let _ = writeln!(s, "run {}", run_steps - k);
        }
    }
}

//! File outputs as observers: the energy time series (CSV) and snapshots in the LAMMPS dump text
//! format (id type x y z vx vy vz wx wy wz radius), which OVITO opens.

use crate::checkpoint::{Reader, Writer};
use crate::error::DemError;
use crate::run::Observer;
use crate::system::System;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An append-only text file that knows its length, so a checkpoint can record it and a resume
/// can cut off what was written after.
pub struct Sink {
    path: PathBuf,
    out: BufWriter<File>,
    len: u64,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> DemError + '_ {
    move |source| DemError::Io { path: path.display().to_string(), source }
}

impl Sink {
    /// Creates (truncates) the file.
    pub fn create(path: &Path) -> Result<Sink, DemError> {
        let f = File::create(path).map_err(io(path))?;
        Ok(Sink { path: path.to_path_buf(), out: BufWriter::new(f), len: 0 })
    }
    pub fn write(&mut self, s: &str) -> Result<(), DemError> {
        self.out.write_all(s.as_bytes()).map_err(io(&self.path))?;
        self.len += s.len() as u64;
        Ok(())
    }
    /// Flushes and records the length.
    pub fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        self.out.flush().map_err(io(&self.path))?;
        w.u64(self.len);
        Ok(())
    }
    /// Cuts the file to the recorded length and appends from there.
    pub fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        let len = r.u64()?;
        let f = OpenOptions::new().write(true).open(&self.path).map_err(io(&self.path))?;
        let have = f.metadata().map_err(io(&self.path))?.len();
        if have < len {
            return Err(DemError::Checkpoint(format!("{} is shorter ({have} bytes) than at the checkpoint ({len})", self.path.display())));
        }
        f.set_len(len).map_err(io(&self.path))?;
        let f = OpenOptions::new().append(true).open(&self.path).map_err(io(&self.path))?;
        self.out = BufWriter::new(f);
        self.len = len;
        Ok(())
    }
    pub fn flush(&mut self) -> Result<(), DemError> {
        self.out.flush().map_err(io(&self.path))
    }
}

/// Energy budget every `interval` steps: step, time, box position, energies, horizontal temperature.
pub struct EnergyCsv {
    sink: Sink,
    interval: u64,
}

impl EnergyCsv {
    pub fn new(path: &Path, interval: u64) -> Result<Self, DemError> {
        let mut sink = Sink::create(path)?;
        sink.write("step,time,box_z,translational,rotational,gravitational,elastic,temperature_h\n")?;
        Ok(EnergyCsv { sink, interval: interval.max(1) })
    }
}

impl Observer for EnergyCsv {
    fn name(&self) -> &'static str {
        "energy"
    }
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, sys: &System) -> Result<(), DemError> {
        let e = sys.energies();
        let (zc, _) = sys.container_at_now();
        self.sink.write(&format!(
            "{},{:.6},{:.6},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}\n",
            sys.steps(),
            sys.time(),
            zc,
            e.translational,
            e.rotational,
            e.gravitational,
            e.elastic,
            e.temperature_h
        ))
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        self.sink.save(w)
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.sink.restore(r)
    }
    fn finish(&mut self, _sys: &System) -> Result<(), DemError> {
        self.sink.flush()
    }
}

/// Snapshots of the mobile spheres in the LAMMPS text dump format, every `interval` steps (and
/// at the end). Coordinates in the lab frame; the box bounds follow the container.
pub struct LammpsDump {
    sink: Sink,
    interval: u64,
    last: Option<u64>,
}

impl LammpsDump {
    pub fn new(path: &Path, interval: u64) -> Result<Self, DemError> {
        Ok(LammpsDump { sink: Sink::create(path)?, interval: interval.max(1), last: None })
    }

    fn frame(&mut self, sys: &System) -> Result<(), DemError> {
        if self.last == Some(sys.steps()) {
            return Ok(());
        }
        self.last = Some(sys.steps());
        let c = sys.config().container;
        let (zc, _) = sys.container_at_now();
        let zhi = zc + c.height.unwrap_or_else(|| (0..sys.len()).map(|i| sys.position(i).z - zc + sys.radius(i)).fold(1.0, f64::max));
        let mut s = format!(
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n0 {}\n0 {}\n{} {}\nITEM: ATOMS id type x y z vx vy vz wx wy wz radius\n",
            sys.steps(),
            sys.len(),
            c.lx,
            c.ly,
            zc,
            zhi
        );
        sys.for_each_sphere(|id, x, v, w, r| {
            use std::fmt::Write;
            let _ = writeln!(s, "{} 1 {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {}", id + 1, x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z, r);
        });
        self.sink.write(&s)
    }
}

impl Observer for LammpsDump {
    fn name(&self) -> &'static str {
        "dump"
    }
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, sys: &System) -> Result<(), DemError> {
        self.frame(sys)
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        w.u64(self.last.map_or(u64::MAX, |s| s));
        self.sink.save(w)
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        let last = r.u64()?;
        self.last = (last != u64::MAX).then_some(last);
        self.sink.restore(r)
    }
    fn finish(&mut self, sys: &System) -> Result<(), DemError> {
        self.frame(sys)?;
        self.sink.flush()
    }
}

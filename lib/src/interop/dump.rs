//! The LAMMPS text dump format, written and read here only. The writer ([`LammpsDump`], an
//! observer of a run) writes `id type x y z vx vy vz wx wy wz radius` frames, which OVITO opens.
//! The reader takes `dump custom` files as LAMMPS writes them: frames of
//! `ITEM: TIMESTEP`, optional `ITEM: TIME`/`ITEM: UNITS`, `ITEM: NUMBER OF ATOMS`,
//! `ITEM: BOX BOUNDS` and `ITEM: ATOMS <columns>`, the columns in any order. Needs `id`, a position
//! (`x y z` or `xu yu zu`) and `vx vy vz`; takes the mass from `mass`, else from `diameter` or
//! `radius` (granvdf's m = d^3), else leaves it to the caller. Frames are streamed, atoms sorted by id.

use crate::analysis::stream::Sink;
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::run::Observer;
use granvdf_dem::{DemError, Real, System, V3};
use std::io::BufRead;
use std::path::Path;

/// The dump file of a run folder (and of the deck `export lammps` writes).
pub const DUMP_FILE: &str = "dump.lammpstrj";

/// Snapshots of the mobile spheres in the LAMMPS text dump format, every `interval` steps (and
/// at the end). Coordinates in the lab frame; the box bounds follow the container.
pub struct LammpsDump {
    sink: Sink,
    interval: u64,
    /// No frame before this step (`output.dump_from`).
    from: u64,
    last: Option<u64>,
}

impl LammpsDump {
    /// A dump every `interval` steps from step `from` (and the run's last frame).
    pub fn new(path: &Path, interval: u64, from: u64) -> Result<Self, DemError> {
        Ok(LammpsDump {
            sink: Sink::create(path)?,
            interval: interval.max(1),
            from,
            last: None,
        })
    }

    fn frame(&mut self, sys: &System) -> Result<(), DemError> {
        if self.last == Some(sys.steps()) || sys.steps() < self.from {
            return Ok(());
        }
        self.last = Some(sys.steps());
        let c = sys.config().container;
        let (zc, _) = sys.container_at_now();
        let zhi = zc
            + c.height.unwrap_or_else(|| {
                (0..sys.len())
                    .map(|i| sys.position(i).z - zc + sys.radius(i))
                    .fold(1.0, f64::max)
            });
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
            let _ = writeln!(
                s,
                "{} 1 {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {}",
                id + 1,
                x.x,
                x.y,
                x.z,
                v.x,
                v.y,
                v.z,
                w.x,
                w.y,
                w.z,
                r
            );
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

/// What can go wrong reading a dump; each names the line (and the file, from [`read_file`]).
#[derive(Debug, thiserror::Error)]
pub enum DumpError {
    #[error("reading the dump: {0}")]
    Io(#[from] std::io::Error),
    #[error("dump line {line}: {what}")]
    Format { line: usize, what: String },
    #[error("{}: {source}", path.display())]
    File {
        path: std::path::PathBuf,
        source: Box<DumpError>,
    },
}

/// [`read_frames`] of the dump file at `path`; every error names the file.
pub fn read_file(
    path: &Path,
    f: impl FnMut(Frame) -> Result<(), DumpError>,
) -> Result<usize, DumpError> {
    let in_file = |e: DumpError| DumpError::File {
        path: path.to_path_buf(),
        source: Box::new(e),
    };
    let file = std::fs::File::open(path).map_err(|e| in_file(e.into()))?;
    read_frames(std::io::BufReader::new(file), f).map_err(in_file)
}

/// One frame, atoms sorted by id.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub step: u64,
    /// `ITEM: TIME` when the dump has it (dump_modify time yes).
    pub time: Option<Real>,
    pub ids: Vec<u64>,
    pub x: Vec<V3>,
    pub v: Vec<V3>,
    /// Masses when the dump has `mass`, `diameter` or `radius`.
    pub m: Option<Vec<Real>>,
}

struct Lines<R> {
    r: R,
    line: usize,
    buf: String,
}

impl<R: BufRead> Lines<R> {
    fn next(&mut self) -> Result<Option<&str>, DumpError> {
        self.buf.clear();
        if self.r.read_line(&mut self.buf)? == 0 {
            return Ok(None);
        }
        self.line += 1;
        Ok(Some(self.buf.trim_end()))
    }
    fn err(&self, what: impl Into<String>) -> DumpError {
        DumpError::Format {
            line: self.line,
            what: what.into(),
        }
    }
    fn need_num<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, DumpError> {
        let s = self.need(what)?;
        s.trim()
            .parse()
            .map_err(|_| self.err(format!("`{}` is not a number ({what})", s.trim())))
    }
    fn need(&mut self, what: &str) -> Result<String, DumpError> {
        match self.next()? {
            Some(l) => Ok(l.to_string()),
            None => Err(DumpError::Format {
                line: self.line,
                what: format!("the file ends where {what} was expected"),
            }),
        }
    }
}

/// Column indices of the quantities the measurement needs.
struct Columns {
    id: usize,
    x: [usize; 3],
    v: [usize; 3],
    mass: Option<(usize, Real, Real)>, // column, factor, exponent: m = factor * value^exponent
    count: usize,
}

fn columns(header: &str) -> Result<Columns, String> {
    let names: Vec<&str> = header.split_whitespace().collect();
    let find = |n: &str| names.iter().position(|c| *c == n);
    let pick = |a: &str, b: &str| {
        find(a)
            .or_else(|| find(b))
            .ok_or_else(|| format!("no `{a}` column (the columns are: {})", names.join(" ")))
    };
    let id = find("id").ok_or_else(|| {
        format!(
            "no `id` column (the columns are: {}); dump with `dump custom ... id x y z vx vy vz`",
            names.join(" ")
        )
    })?;
    let x = [pick("x", "xu")?, pick("y", "yu")?, pick("z", "zu")?];
    let v = [pick("vx", "vx")?, pick("vy", "vy")?, pick("vz", "vz")?];
    let mass = find("mass")
        .map(|c| (c, 1.0, 1.0))
        .or_else(|| find("diameter").map(|c| (c, 1.0, 3.0)))
        .or_else(|| find("radius").map(|c| (c, 8.0, 3.0)));
    Ok(Columns {
        id,
        x,
        v,
        mass,
        count: names.len(),
    })
}

/// Streams the frames of a dump to `f`, in file order.
pub fn read_frames<R: BufRead>(
    r: R,
    mut f: impl FnMut(Frame) -> Result<(), DumpError>,
) -> Result<usize, DumpError> {
    let mut l = Lines {
        r,
        line: 0,
        buf: String::new(),
    };
    let mut frames = 0;
    let mut pending: Option<String> = l.next()?.map(str::to_string);
    while let Some(head) = pending.take() {
        if head.trim().is_empty() {
            pending = l.next()?.map(str::to_string);
            continue;
        }
        if head.trim() != "ITEM: TIMESTEP" {
            return Err(l.err(format!(
                "expected `ITEM: TIMESTEP`, found `{head}` (is this a LAMMPS text dump?)"
            )));
        }
        let mut fr = Frame {
            step: l.need_num("the timestep")?,
            ..Default::default()
        };
        let mut natoms = None;
        loop {
            let item = l.need("an ITEM line")?;
            let item = item.trim();
            if item == "ITEM: TIME" {
                fr.time = Some(l.need_num("the time")?);
            } else if item == "ITEM: UNITS" {
                l.need("the units")?;
            } else if item == "ITEM: NUMBER OF ATOMS" {
                natoms = Some(l.need_num::<usize>("the atom count")?);
            } else if item.starts_with("ITEM: BOX BOUNDS") {
                for _ in 0..3 {
                    l.need("a box bound")?;
                }
            } else if let Some(cols) = item.strip_prefix("ITEM: ATOMS") {
                let c = columns(cols).map_err(|e| l.err(e))?;
                let n =
                    natoms.ok_or_else(|| l.err("`ITEM: ATOMS` before `ITEM: NUMBER OF ATOMS`"))?;
                read_atoms(&mut l, &c, n, &mut fr)?;
                break;
            } else {
                return Err(l.err(format!("unexpected `{item}`")));
            }
        }
        sort_by_id(&mut fr);
        f(fr)?;
        frames += 1;
        pending = l.next()?.map(str::to_string);
    }
    Ok(frames)
}

fn read_atoms<R: BufRead>(
    l: &mut Lines<R>,
    c: &Columns,
    n: usize,
    fr: &mut Frame,
) -> Result<(), DumpError> {
    // the count comes from the file: reserve no more than a modest frame before the lines are seen
    let mut m = c.mass.map(|_| Vec::with_capacity(n.min(1 << 16)));
    let mut vals = vec![0.0; c.count];
    for _ in 0..n {
        let line = l.need("an atom line")?;
        let mut k = 0;
        for (slot, tok) in vals.iter_mut().zip(line.split_whitespace()) {
            *slot = tok
                .parse::<Real>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| l.err(format!("`{tok}` is not a finite number")))?;
            k += 1;
        }
        if k != c.count {
            return Err(l.err(format!("{k} values where the header names {}", c.count)));
        }
        let id = vals[c.id];
        if !(id >= 0.0 && id.fract() == 0.0 && id < 9.0e15) {
            return Err(l.err(format!("atom id `{id}` is not a whole number >= 0")));
        }
        fr.ids.push(id as u64);
        fr.x.push(V3::new(vals[c.x[0]], vals[c.x[1]], vals[c.x[2]]));
        fr.v.push(V3::new(vals[c.v[0]], vals[c.v[1]], vals[c.v[2]]));
        if let (Some(m), Some((col, f, e))) = (m.as_mut(), c.mass) {
            m.push(f * vals[col].powf(e));
        }
    }
    fr.m = m;
    Ok(())
}

fn sort_by_id(fr: &mut Frame) {
    if fr.ids.windows(2).all(|w| w[0] < w[1]) {
        return;
    }
    let mut order: Vec<usize> = (0..fr.ids.len()).collect();
    order.sort_by_key(|&k| fr.ids[k]);
    fr.ids = order.iter().map(|&k| fr.ids[k]).collect();
    fr.x = order.iter().map(|&k| fr.x[k]).collect();
    fr.v = order.iter().map(|&k| fr.v[k]).collect();
    if let Some(m) = &fr.m {
        fr.m = Some(order.iter().map(|&k| m[k]).collect());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_FRAMES: &str = "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff mm\n0 1\n0 1\n0 1\n\
ITEM: ATOMS vz vy vx z y x id diameter\n6 5 4 3 2 1 2 1.0\n-6 -5 -4 -3 -2 -1 1 2.0\n\
ITEM: TIMESTEP\n200\nITEM: TIME\n0.02\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff mm\n0 1\n0 1\n0 1\nITEM: ATOMS id xu yu zu vx vy vz\n1 1 2 3 4 5 6\n";

    #[test]
    fn columns_in_any_order_are_read_and_atoms_sorted_by_id() {
        let mut frames = Vec::new();
        let n = read_frames(TWO_FRAMES.as_bytes(), |f| {
            frames.push(f);
            Ok(())
        })
        .unwrap();
        assert_eq!(n, 2);
        let f = &frames[0];
        assert_eq!((f.step, f.ids.clone()), (100, vec![1, 2]));
        assert_eq!(
            (f.x[0], f.v[1]),
            (V3::new(-1.0, -2.0, -3.0), V3::new(4.0, 5.0, 6.0))
        );
        assert_eq!(f.m.as_deref(), Some(&[8.0, 1.0][..]));
        assert_eq!((frames[1].time, frames[1].m.is_none()), (Some(0.02), true));
    }

    #[test]
    fn a_dump_without_velocities_is_refused_with_the_columns_it_has() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z\n1 0 0 0\n";
        let e = read_frames(text.as_bytes(), |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 9") && e.contains("vx") && e.contains("id x y z"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_values_and_fractional_ids_are_refused_with_their_line() {
        for (bad, want) in [("1 0 0 nan 0 0 0", "`nan`"), ("1.5 0 0 0 0 0 0", "atom id")] {
            let text = format!("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z vx vy vz\n{bad}\n");
            let e = read_frames(text.as_bytes(), |_| Ok(()))
                .unwrap_err()
                .to_string();
            assert!(e.contains("line 10") && e.contains(want), "{e}");
        }
    }

    #[test]
    fn a_huge_atom_count_is_an_error_at_the_end_of_the_file_not_an_allocation() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1000000000000000\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z vx vy vz mass\n1 0 0 0 0 0 0 1\n";
        let e = read_frames(text.as_bytes(), |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 10") && e.contains("atom line"), "{e}");
    }

    #[test]
    fn a_file_error_names_the_file() {
        let p = std::env::temp_dir().join(format!("granvdf-dump-{}.lammpstrj", std::process::id()));
        std::fs::write(&p, "ITEM: TIMESTEP\nx\n").unwrap();
        let e = read_file(&p, |_| Ok(())).unwrap_err().to_string();
        assert!(
            e.contains(&p.display().to_string()) && e.contains("line 2"),
            "{e}"
        );
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn a_truncated_frame_is_an_error_naming_the_line() {
        let text = &TWO_FRAMES[..TWO_FRAMES.len() - 14];
        let e = read_frames(text.as_bytes(), |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("dump line"), "{e}");
    }
}

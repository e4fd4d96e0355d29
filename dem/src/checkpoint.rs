//! Checkpoints: the complete solver state (and opaque observer blobs) in a little-endian binary
//! file, written atomically (temporary file, fsync, rename), so a resumed run continues bit for bit.

use crate::error::DemError;
use crate::math::{Real, V3};
use crate::state::{Body, PropTable, Slab, FIXED_HELD, FIXED_SLOTS, NO_FIXED, WALL_BITS};
use crate::system::System;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file starts with this tag and a two-digit format version.
const MAGIC_TAG: &[u8; 6] = b"GVDFCK";
/// The format this build writes and reads: 02 added the trailing length and checksum.
const VERSION: &[u8; 2] = b"03";

/// Little-endian byte writer.
#[derive(Default)]
pub struct Writer(pub Vec<u8>);

impl Writer {
    pub fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn v3(&mut self, v: V3) {
        self.f64(v.x);
        self.f64(v.y);
        self.f64(v.z);
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }
}

/// Little-endian byte reader; every read checks the length.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Reader { buf, pos: 0 }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], DemError> {
        if n > self.remaining() {
            return Err(DemError::Checkpoint(format!(
                "file is truncated or damaged: {n} bytes wanted at byte {} where {} remain",
                self.pos,
                self.remaining()
            )));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    /// The bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
    /// A count of items of at least `item_bytes` bytes each, checked against the bytes that
    /// remain, so that a damaged length never makes the caller allocate or loop beyond the file.
    pub fn count(&mut self, item_bytes: usize) -> Result<usize, DemError> {
        let n = self.u64()?;
        let fits = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(item_bytes.max(1)))
            .is_some_and(|b| b <= self.remaining());
        if !fits {
            return Err(DemError::Checkpoint(format!(
                "file is damaged: a count of {n} items of {item_bytes} bytes at byte {} where {} bytes remain",
                self.pos - 8,
                self.remaining()
            )));
        }
        Ok(n as usize)
    }
    pub fn u64(&mut self) -> Result<u64, DemError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    pub fn u32(&mut self) -> Result<u32, DemError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    pub fn f64(&mut self) -> Result<f64, DemError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    pub fn v3(&mut self) -> Result<V3, DemError> {
        Ok(V3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    pub fn bytes(&mut self) -> Result<&'a [u8], DemError> {
        let n = self.count(1)?;
        self.take(n)
    }
    /// A vector of f64 written as its length and its values.
    pub fn f64_vec(&mut self) -> Result<Vec<f64>, DemError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

/// FNV-1a hash of the configuration and the particle properties: a checkpoint only resumes the
/// scene it was written for.
fn fingerprint(sys: &System) -> u64 {
    let by_id: Vec<_> = (0..sys.props.len())
        .map(|id| sys.props[sys.slot_of[id] as usize])
        .collect();
    fnv1a(format!("{:?}|{:?}|{:?}", sys.cfg, by_id, sys.fixed).as_bytes())
}

impl System {
    /// The full solver state as bytes (also used to compare runs bit for bit).
    pub fn state_bytes(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.0.extend_from_slice(MAGIC_TAG);
        w.0.extend_from_slice(VERSION);
        w.u64(fingerprint(self));
        w.u64(self.bodies.len() as u64);
        w.u64(self.steps);
        w.u64(self.started as u64);
        let c = self.counters;
        for x in [
            c.neighbor_rebuilds,
            c.rotation_updates,
            c.fixed_slot_overflows,
        ] {
            w.u64(x);
        }
        self.ids.iter().for_each(|&id| w.u32(id));
        for b in &self.bodies {
            for v in [b.x, b.v, b.w, b.a_prev, b.alpha_prev, b.v_prev] {
                w.v3(v);
            }
        }
        for (s, &touch) in self.slabs.iter().zip(&self.wall_touch) {
            w.u32((touch & WALL_BITS) as u32);
            s.wall_xi.iter().for_each(|&v| w.v3(v));
            s.fix_id.iter().for_each(|&k| w.u32(k));
            s.fix_xi.iter().for_each(|&v| w.v3(v));
        }
        let p = &self.pairs;
        w.u64(p.i.len() as u64);
        for k in 0..p.i.len() {
            w.u32(p.i[k]);
            w.u32(p.j[k]);
            w.v3(p.xi[k]);
        }
        p.x_ref.iter().for_each(|&v| w.v3(v));
        w.0
    }

    /// Restores a state written by [`System::state_bytes`] for the same scene; returns the bytes after it.
    pub fn restore_state<'a>(&mut self, bytes: &'a [u8]) -> Result<&'a [u8], DemError> {
        let mut r = Reader::new(bytes);
        let n = self.read_header(&mut r)?;
        self.steps = r.u64()?;
        self.started = r.u64()? != 0;
        self.counters.neighbor_rebuilds = r.u64()?;
        self.counters.rotation_updates = r.u64()?;
        self.counters.fixed_slot_overflows = r.u64()?;
        self.read_order(&mut r, n)?;
        self.read_bodies(&mut r)?;
        self.read_slabs(&mut r)?;
        let np = self.read_pairs(&mut r, n)?;
        self.rebuild_fixed_list();
        self.max_disp2 = None;
        self.pairs.rebuild_members(n);
        self.pair_out.resize(np, [V3::ZERO; 3]);
        self.time = self.steps as f64 * self.cfg.dt;
        self.check_restored_positions()?;
        Ok(&bytes[r.pos..])
    }

    /// Reads and checks the tag, the format version, the scene's fingerprint and the sphere
    /// count, which it returns: a checkpoint of another format or scene is refused here.
    fn read_header(&self, r: &mut Reader) -> Result<usize, DemError> {
        if r.take(6)? != MAGIC_TAG {
            return Err(DemError::Checkpoint(
                "not a granvdf checkpoint (it does not start with GVDFCK)".into(),
            ));
        }
        let version = r.take(2)?;
        if version != VERSION {
            return Err(DemError::Checkpoint(format!(
                "format version {} is not the version {} this granvdf reads; finish the run with the granvdf that started it",
                String::from_utf8_lossy(version),
                String::from_utf8_lossy(VERSION)
            )));
        }
        if r.u64()? != fingerprint(self) {
            return Err(DemError::Checkpoint(
                "written for a different scene (configuration or particles differ)".into(),
            ));
        }
        let n = r.u64()? as usize;
        if n != self.bodies.len() {
            return Err(DemError::Checkpoint(format!(
                "has {n} spheres, the scene {}",
                self.bodies.len()
            )));
        }
        Ok(n)
    }

    /// Reads the storage order of the `n` spheres (a permutation of their ids, checked) and
    /// moves the particle properties into it.
    fn read_order(&mut self, r: &mut Reader, n: usize) -> Result<(), DemError> {
        let by_id: Vec<_> = (0..n)
            .map(|id| self.props[self.slot_of[id] as usize])
            .collect();
        let mut ids = Vec::with_capacity(n);
        let mut seen = vec![false; n];
        for _ in 0..n {
            let id = r.u32()?;
            // a permutation of 0..n: every sphere in one slot
            if id as usize >= n || std::mem::replace(&mut seen[id as usize], true) {
                return Err(DemError::Checkpoint("corrupt sphere order".into()));
            }
            ids.push(id);
        }
        for (s, &id) in ids.iter().enumerate() {
            self.slot_of[id as usize] = s as u32;
        }
        self.props = PropTable::new(ids.iter().map(|&id| by_id[id as usize]).collect());
        self.ids = ids;
        Ok(())
    }

    /// Reads each sphere's position, velocity, spin and last accelerations (all finite).
    fn read_bodies(&mut self, r: &mut Reader) -> Result<(), DemError> {
        for b in self.bodies.iter_mut() {
            let mut v = [V3::ZERO; 6];
            for x in v.iter_mut() {
                *x = finite(r.v3()?, "a sphere's state")?;
            }
            *b = Body {
                x: v[0],
                v: v[1],
                w: v[2],
                a_prev: v[3],
                alpha_prev: v[4],
                v_prev: v[5],
            };
        }
        Ok(())
    }

    /// Reads each sphere's contact slab: the walls touched, the wall springs and the fixed-sphere
    /// contacts (ids checked against the fixed spheres) with their springs.
    fn read_slabs(&mut self, r: &mut Reader) -> Result<(), DemError> {
        let nfixed = self.fixed.len();
        for (s, touch) in self.slabs.iter_mut().zip(self.wall_touch.iter_mut()) {
            let walls = r.u32()?;
            if walls > WALL_BITS as u32 {
                return Err(DemError::Checkpoint(format!(
                    "corrupt contact slab: wall mask {walls}"
                )));
            }
            *touch = walls as u8;
            let mut slab = Slab::default();
            for v in slab.wall_xi.iter_mut() {
                *v = finite(r.v3()?, "a wall spring")?;
            }
            for k in 0..FIXED_SLOTS {
                let id = r.u32()?;
                if id != NO_FIXED && id as usize >= nfixed {
                    return Err(DemError::Checkpoint(format!(
                        "corrupt contact slab: fixed sphere {id} of {nfixed}"
                    )));
                }
                slab.fix_id[k] = id;
            }
            for v in slab.fix_xi.iter_mut() {
                *v = finite(r.v3()?, "a fixed-sphere spring")?;
            }
            if slab.fix_id[0] != NO_FIXED {
                *touch |= FIXED_HELD;
            }
            *s = slab;
        }
        Ok(())
    }

    /// Reads the pair list (sorted pairs i < j < `n` with their springs, checked) and the list's
    /// reference positions into `self.pairs`; returns the number of pairs.
    fn read_pairs(&mut self, r: &mut Reader, n: usize) -> Result<usize, DemError> {
        let np = r.count(4 + 4 + 24)?;
        let (mut pi, mut pj, mut xi) = (
            Vec::with_capacity(np),
            Vec::with_capacity(np),
            Vec::with_capacity(np),
        );
        for _ in 0..np {
            let (i, j) = (r.u32()?, r.u32()?);
            // the list is sorted with i < j < n (the pair stage and the membership lists index by them)
            let after_last = pi
                .last()
                .zip(pj.last())
                .is_none_or(|(&a, &b)| (a, b) < (i, j));
            if !(i < j && (j as usize) < n && after_last) {
                return Err(DemError::Checkpoint(format!(
                    "corrupt pair list: pair ({i}, {j}) of {n} spheres"
                )));
            }
            pi.push(i);
            pj.push(j);
            xi.push(finite(r.v3()?, "a pair spring")?);
        }
        let mut x_ref = Vec::with_capacity(n);
        for _ in 0..n {
            x_ref.push(finite(r.v3()?, "a reference position")?);
        }
        self.pairs.i = pi;
        self.pairs.j = pj;
        self.pairs.xi = xi;
        self.pairs.x_ref = x_ref;
        Ok(np)
    }

    /// Refuses a restored state with a sphere outside its box (by more than the blow-up check
    /// allows), in an open box more than [`MAX_RESTORED_HEIGHT`] above the plate, or moving
    /// (velocity, spin, last accelerations) by more than its diameter in a step: a state the run
    /// could not have checkpointed, which would throw spheres far out of the box at the next step.
    fn check_restored_positions(&self) -> Result<(), DemError> {
        let c = self.cfg.container;
        let (zc, _) = self.container_at_now();
        let dt = self.cfg.dt;
        let mut bad = None;
        for (s, b) in self.bodies.iter().enumerate() {
            let r = self.props[s].r;
            let out = c
                .wall_overlaps(b.x.x, b.x.y, b.x.z - zc, r)
                .iter()
                .any(|&o| o > crate::health::MAX_WALL_OVERLAP * 2.0 * r);
            // no step of a running bed moves a sphere (or its surface) by its own diameter
            let far = |v: V3, per: Real| v.norm2().sqrt() * per > 2.0 * r;
            let fast = far(b.v, dt)
                || far(b.v_prev, dt)
                || far(b.w, r * dt)
                || far(b.a_prev, dt * dt)
                || far(b.alpha_prev, r * dt * dt);
            if out || (b.x.z - zc).abs() > MAX_RESTORED_HEIGHT {
                bad = Some(format!(
                    "sphere {} is outside the box at ({:.3e}, {:.3e}, {:.3e})",
                    self.ids[s], b.x.x, b.x.y, b.x.z
                ));
            } else if fast {
                bad = Some(format!(
                    "sphere {} moves more than its diameter in one step",
                    self.ids[s]
                ));
            }
            if bad.is_some() {
                break;
            }
        }
        match bad {
            None => Ok(()),
            Some(what) => Err(DemError::Checkpoint(format!("{what}: the file is damaged"))),
        }
    }

    /// The checkpoint file's bytes: the state, `extra` (observer state), then the length and an
    /// FNV-1a checksum of all that precedes them, so a truncated or damaged file is recognised.
    pub fn checkpoint_bytes(&self, extra: &[u8]) -> Vec<u8> {
        let mut w = Writer(self.state_bytes());
        w.bytes(extra);
        let (len, sum) = (w.0.len() as u64, fnv1a(&w.0));
        w.u64(len);
        w.u64(sum);
        w.0
    }

    /// Writes [`System::checkpoint_bytes`] to `path` atomically.
    pub fn write_checkpoint(&self, path: &Path, extra: &[u8]) -> Result<(), DemError> {
        write_atomic(path, &self.checkpoint_bytes(extra))
    }

    /// Reads a checkpoint written by [`System::write_checkpoint`]; returns the observer state.
    /// The file is checked whole (tag, version, length, checksum) before the state is touched.
    pub fn read_checkpoint(&mut self, path: &Path) -> Result<Vec<u8>, DemError> {
        let bytes = std::fs::read(path).map_err(|source| DemError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let body = verified_body(&bytes)?;
        let rest = self.restore_state(body)?;
        let mut r = Reader::new(rest);
        let extra = r.bytes()?.to_vec();
        if r.remaining() != 0 {
            return Err(DemError::Checkpoint(format!(
                "file is damaged: {} bytes after its end",
                r.remaining()
            )));
        }
        Ok(extra)
    }
}

/// The farthest a restored sphere may be from the plate (d), for a box without a board.
pub const MAX_RESTORED_HEIGHT: f64 = 1e9;

/// `v` if all its components are finite, else a checkpoint error naming `what`.
fn finite(v: V3, what: &str) -> Result<V3, DemError> {
    if v.x.is_finite() && v.y.is_finite() && v.z.is_finite() {
        Ok(v)
    } else {
        Err(DemError::Checkpoint(format!(
            "file is damaged: {what} is not finite"
        )))
    }
}

/// FNV-1a, 64 bits (the checkpoint checksum and the fingerprints of scenes and output plans).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

/// The checkpoint without its trailer, after checking the tag, the version, the length and the
/// checksum.
fn verified_body(bytes: &[u8]) -> Result<&[u8], DemError> {
    if bytes.len() < 8 || &bytes[..6] != MAGIC_TAG {
        return Err(DemError::Checkpoint(
            "not a granvdf checkpoint (it does not start with GVDFCK)".into(),
        ));
    }
    if &bytes[6..8] != VERSION {
        // restore_state words the version error
        return Ok(bytes);
    }
    let n = bytes.len();
    let trailer =
        |k: usize| u64::from_le_bytes(bytes[n - k..n - k + 8].try_into().expect("8 bytes"));
    if n < 24 || trailer(16) != (n - 16) as u64 || trailer(8) != fnv1a(&bytes[..n - 16]) {
        return Err(DemError::Checkpoint(format!(
            "the file is truncated or damaged ({n} bytes, length or checksum wrong)"
        )));
    }
    Ok(&bytes[..n - 16])
}

/// Writes `bytes` to `file` as a full disk would let it when the test hook asks
/// (`GRANVDF_FAIL_WRITE=N`: the N-th write of this process, counting streamed flushes and atomic
/// writes, puts down half its bytes and fails with ENOSPC); otherwise all of them.
pub fn write_all_or_fault(file: &mut std::fs::File, bytes: &[u8]) -> std::io::Result<()> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static FAIL_AT: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let fail_at = *FAIL_AT.get_or_init(|| {
        std::env::var("GRANVDF_FAIL_WRITE")
            .ok()
            .and_then(|v| v.parse().ok())
    });
    if let Some(n) = fail_at {
        if WRITES.fetch_add(1, Ordering::Relaxed) + 1 == n {
            file.write_all(&bytes[..bytes.len() / 2])?;
            return Err(std::io::Error::from_raw_os_error(28)); // ENOSPC
        }
    }
    file.write_all(bytes)
}

/// Writes `bytes` to `path` via a temporary file in the same folder, fsync, then rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DemError> {
    let tmp = write_temporary(path, bytes)?;
    commit_temporary(&tmp, path)
}

/// The first half of [`write_atomic`]: `bytes` in a synced temporary file beside `path`.
pub fn write_temporary(path: &Path, bytes: &[u8]) -> Result<PathBuf, DemError> {
    let tmp = path.with_file_name(format!(
        ".{}.tmp",
        path.file_name().and_then(|s| s.to_str()).unwrap_or("out")
    ));
    let io = |source| DemError::Io {
        path: tmp.display().to_string(),
        source,
    };
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    if let Err(e) = write_all_or_fault(&mut f, bytes).and_then(|_| f.sync_all()) {
        // a full disk: give back what the half-written file took
        drop(f);
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(tmp)
}

/// The second half of [`write_atomic`]: the temporary file renamed over `path`, and the folder
/// synced so that the rename itself is on disk.
pub fn commit_temporary(tmp: &Path, path: &Path) -> Result<(), DemError> {
    std::fs::rename(tmp, path).map_err(|source| DemError::Io {
        path: path.display().to_string(),
        source,
    })?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

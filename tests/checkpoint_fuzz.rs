//! Damaged checkpoints never crash a resume: truncated, bit-flipped and hand-crafted files (with
//! a valid length and checksum, so that the reader itself must catch them) are resumed through
//! the library, and each either continues or stops with a clean error: never a panic, never an
//! allocation far beyond the file's size (a counting allocator records the largest one).

mod common;
use common::tmp;

use granvdf::jobs::dem::{run_scene, RunOptions};
use granvdf_dem::checkpoint::fnv1a;
use granvdf_dem::scene::Scene;
use rand::{RngExt, SeedableRng};
use std::alloc::{GlobalAlloc, Layout, System};
use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, recording the largest single request since the last reset.
struct Largest;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LARGEST.fetch_max(new, Ordering::Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static ALLOC: Largest = Largest;

/// 40 spheres under scatterers with every observer on (phase bins, the structure stream, a dump
/// every 0.05): 12,000 steps, the checkpoint at step 11,000.
fn scene() -> Scene {
    Scene::from_toml(
        "name = \"fuzz\"\nseed = 3\n[run]\ncycles = 0.6\nmeasure_from_cycles = 0.2\n\
         [particles]\ncount = 40\narea_fraction = 0.3\n[scatterers]\nfraction = 0.23\n\
         [output]\ncheckpoint_interval = 0.5\ndump_interval = 0.05\nphase_bins = 4\n\
         structure_interval = 0.05\n",
    )
    .unwrap()
}

const CHECKPOINT_STEP: u64 = 11_000;

/// A copy of folder `from` in `to`.
fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// The bytes with their trailer (length and checksum) recomputed, as a careful forger would.
fn resealed(mut b: Vec<u8>) -> Vec<u8> {
    let n = b.len() - 16;
    let sum = fnv1a(&b[..n]);
    b[n..n + 8].copy_from_slice(&(n as u64).to_le_bytes());
    b[n + 8..].copy_from_slice(&sum.to_le_bytes());
    b
}

/// Resumes the run in `dir` to its end; Err(message) for a panic, Ok(the run's own result).
fn resume(dir: &Path, scene: &Scene) -> Result<Result<(), String>, String> {
    let opts = RunOptions {
        threads: Some(1),
        ..Default::default()
    };
    std::panic::catch_unwind(AssertUnwindSafe(|| {
        run_scene(dir, scene, false, opts, &mut |_| {}, &mut |_, _| {})
            .map(|_| ())
            .map_err(|e| e.to_string())
    }))
    .map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()
    })
}

#[test]
fn damaged_checkpoints_give_clean_errors_never_panics_or_huge_allocations() {
    let base = tmp("base");
    let sc = scene();
    let opts = RunOptions {
        threads: Some(1),
        steps: Some(CHECKPOINT_STEP),
        ..Default::default()
    };
    run_scene(&base, &sc, true, opts, &mut |_| {}, &mut |_, _| {}).unwrap();
    let good = std::fs::read(base.join("checkpoint.bin")).unwrap();
    let len = good.len();
    // the untouched checkpoint resumes (the trials below start from working material)
    let trial = base.with_file_name(format!("{}-trial", base.file_name().unwrap().display()));
    copy_dir(&base, &trial);
    assert_eq!(resume(&trial, &sc), Ok(Ok(())));

    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(20261219);
    let huge = [
        u64::MAX,
        u64::MAX - 7,
        1 << 63,
        1 << 40,
        1 << 32,
        u32::MAX as u64,
        len as u64,
        len as u64 / 8 + 1,
    ];
    let (mut refused, mut ran, mut panics) = (0, 0, Vec::new());
    for k in 0..600 {
        let (b, what) = damaged(&good, k, &mut rng, &huge);
        copy_dir(&base, &trial);
        std::fs::write(trial.join("checkpoint.bin"), &b).unwrap();
        LARGEST.store(0, Ordering::Relaxed);
        match resume(&trial, &sc) {
            Err(p) => panics.push(format!("trial {k} ({what}): panic: {p}")),
            Ok(Ok(())) => ran += 1,
            Ok(Err(e)) => {
                refused += 1;
                if k % 4 <= 1 {
                    assert!(
                        e.contains("checkpoint") || e.contains("damaged"),
                        "trial {k} ({what}): {e}"
                    );
                }
            }
        }
        // the run's own largest buffer is well under a megabyte; a length taken from the file
        // unchecked would ask for gigabytes
        let largest = LARGEST.load(Ordering::Relaxed);
        assert!(
            largest < 64 << 20,
            "trial {k} ({what}): an allocation of {largest} bytes from a {len}-byte file"
        );
    }
    assert!(panics.is_empty(), "{}", panics.join("\n"));
    // both outcomes happen: the mutations are not all caught by the checksum alone
    assert!(refused >= 300 && ran > 0, "refused {refused}, ran {ran}");
    let _ = std::fs::remove_dir_all(&base);
    let _ = std::fs::remove_dir_all(&trial);
}

/// Trial `k` of the fuzz: the good checkpoint truncated, with a bit flipped (with and without its
/// checksum resealed), or with a length-sized field set to one of the `huge` values; and what
/// was done to it.
fn damaged(
    good: &[u8],
    k: usize,
    rng: &mut rand::rngs::Xoshiro256PlusPlus,
    huge: &[u64],
) -> (Vec<u8>, &'static str) {
    let mut b = good.to_vec();
    let len = b.len();
    let what = match k % 4 {
        0 => {
            b.truncate(rng.random_range(0..len));
            "truncated"
        }
        1 => {
            let i = rng.random_range(0..len);
            b[i] ^= 1 << rng.random_range(0..8);
            "bit flip"
        }
        2 => {
            let i = rng.random_range(8..len - 16);
            b[i] ^= 1 << rng.random_range(0..8);
            b = resealed(b);
            "bit flip, resealed"
        }
        _ => {
            // a length-sized field anywhere in the body set to a huge value
            let i = rng.random_range(8..len - 24);
            let v = huge[rng.random_range(0..huge.len())];
            b[i..i + 8].copy_from_slice(&v.to_le_bytes());
            b = resealed(b);
            "huge value, resealed"
        }
    };
    (b, what)
}

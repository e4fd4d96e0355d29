//! The hot loop compiled for the widest vector unit the CPU has (AVX-512 or AVX2 on x86-64),
//! picked at run time, beside the baseline build. Only the instruction set changes: no fused
//! multiply-add is enabled and Rust never contracts, so every sum has the same bits on any path.

/// The vector unit a block of steps runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Unit {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Unit {
    /// The unit's name, as `GRANVDF_SIMD` takes it.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Unit::Baseline => "baseline",
            #[cfg(target_arch = "x86_64")]
            Unit::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Unit::Avx512 => "avx512",
        }
    }
}

/// The widest unit this CPU runs (detected once; `GRANVDF_SIMD=baseline|avx2` caps it, to
/// measure what each unit buys).
pub(crate) fn unit() -> Unit {
    static UNIT: std::sync::OnceLock<Unit> = std::sync::OnceLock::new();
    *UNIT.get_or_init(|| {
        let cap = std::env::var("GRANVDF_SIMD").unwrap_or_default();
        #[cfg(target_arch = "x86_64")]
        {
            let v3 = is_x86_feature_detected!("avx2")
                && is_x86_feature_detected!("bmi1")
                && is_x86_feature_detected!("bmi2")
                && is_x86_feature_detected!("lzcnt")
                && is_x86_feature_detected!("popcnt");
            let v4 = v3
                && is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512vl")
                && is_x86_feature_detected!("avx512dq")
                && is_x86_feature_detected!("avx512bw");
            match cap.as_str() {
                "baseline" => {}
                "avx2" if v3 => return Unit::Avx2,
                _ if v4 => return Unit::Avx512,
                _ if v3 => return Unit::Avx2,
                _ => {}
            }
        }
        let _ = cap;
        Unit::Baseline
    })
}

/// `fn $name(unit, args) -> R` calling `$inner(args)` (an `#[inline(always)]` function) from a
/// copy of it compiled for `unit`.
macro_rules! dispatch {
    ($name:ident, $inner:ident, ($($a:ident: $t:ty),*) -> $r:ty) => {
        fn $name(unit: crate::wide::Unit, $($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx,avx2,bmi1,bmi2,lzcnt,popcnt")]
            unsafe fn avx2($($a: $t),*) -> $r {
                $inner($($a),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(
                enable = "avx,avx2,bmi1,bmi2,lzcnt,popcnt,avx512f,avx512vl,avx512dq,avx512bw"
            )]
            unsafe fn avx512($($a: $t),*) -> $r {
                $inner($($a),*)
            }
            match unit {
                crate::wide::Unit::Baseline => $inner($($a),*),
                // SAFETY: `unit()` gives this unit only after detecting its features here.
                #[cfg(target_arch = "x86_64")]
                crate::wide::Unit::Avx2 => unsafe { avx2($($a),*) },
                // SAFETY: as above.
                #[cfg(target_arch = "x86_64")]
                crate::wide::Unit::Avx512 => unsafe { avx512($($a),*) },
            }
        }
    };
}
pub(crate) use dispatch;

/// Asks the cache for the bytes of `*t` ahead of their use: a hint, which changes no result.
/// The slabs of 10^5 spheres (31 MB) are in no cache when a sphere's contact code reads them.
#[inline(always)]
pub(crate) fn prefetch<T>(t: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (t as *const T).cast::<i8>();
        let n = std::mem::size_of::<T>();
        let mut o = 0;
        while o < n {
            // SAFETY: a prefetch reads nothing and faults on no address; p + o lies in *t.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(o)) };
            o += 64;
        }
        if n > 0 {
            // SAFETY: as above; the last byte of *t, whose line the loop may have missed.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(n - 1)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = t;
}

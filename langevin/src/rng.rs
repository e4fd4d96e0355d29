//! Random streams: xoshiro256++ seeded by SplitMix64 from `(seed, index)`, one stream per trajectory.
//!
//! Each trajectory owns its own generator, derived only from the run seed and the trajectory index,
//! so an ensemble gives bit-identical results whatever the number of threads or the order in which
//! trajectories are run.

/// One step of the SplitMix64 sequence (Steele, Lea, Flood 2014; the seeder recommended by Vigna).
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One xoshiro256++ step on the four state words: the output, and the state moved on. Shared by
/// the scalar generator and the lanes of [`LaneRng`], so both give the same numbers.
#[inline(always)]
fn advance(s0: &mut u64, s1: &mut u64, s2: &mut u64, s3: &mut u64) -> u64 {
    let result = s0.wrapping_add(*s3).rotate_left(23).wrapping_add(*s0);
    let t = *s1 << 17;
    *s2 ^= *s0;
    *s3 ^= *s1;
    *s1 ^= *s2;
    *s0 ^= *s3;
    *s2 ^= t;
    *s3 = s3.rotate_left(45);
    result
}

/// The xoshiro256++ generator (Blackman and Vigna 2018): 256 bits of state, period 2^256 - 1.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Xoshiro256pp {
    s: [u64; 4],
}

impl Xoshiro256pp {
    /// The generator of trajectory `index` of a run with seed `seed`.
    ///
    /// The 256-bit state is four SplitMix64 outputs from a start that mixes seed and index, so
    /// neighbouring indices give unrelated streams.
    ///
    /// ```
    /// use granvdf_langevin::rng::Xoshiro256pp;
    /// let mut a = Xoshiro256pp::stream(7, 3);
    /// let mut b = Xoshiro256pp::stream(7, 3);
    /// assert_eq!(a.next_u64(), b.next_u64());
    /// assert_ne!(Xoshiro256pp::stream(7, 3), Xoshiro256pp::stream(7, 4));
    /// ```
    pub fn stream(seed: u64, index: u64) -> Self {
        let mut h = seed;
        let a = splitmix64(&mut h);
        let mut start = a ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03).rotate_left(17) ^ index;
        // One extra round so that index enters through the full avalanche.
        let mut st = splitmix64(&mut start);
        let mut s = [0u64; 4];
        for w in &mut s {
            *w = splitmix64(&mut st);
        }
        if s == [0; 4] {
            s[0] = 1;
        }
        Self { s }
    }

    /// The next 64 random bits.
    #[inline(always)]
    pub fn next_u64(&mut self) -> u64 {
        let [s0, s1, s2, s3] = &mut self.s;
        advance(s0, s1, s2, s3)
    }

    /// A uniform number in [0, 1) with 53 random bits.
    ///
    /// ```
    /// let mut r = granvdf_langevin::rng::Xoshiro256pp::stream(1, 0);
    /// let u = r.uniform();
    /// assert!((0.0..1.0).contains(&u));
    /// ```
    #[inline(always)]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform number in (0, 1]: safe to take the logarithm of.
    #[inline(always)]
    pub fn uniform_open0(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// `LANES` xoshiro256++ streams in structure-of-arrays form, advanced together so the update
/// vectorises. Lane k gives exactly the sequence of its own [`Xoshiro256pp`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LaneRng {
    s: [[u64; crate::state::LANES]; 4],
}

impl LaneRng {
    /// The streams `(seed, first)`, `(seed, first + 1)`, ... one per lane.
    ///
    /// ```
    /// use granvdf_langevin::rng::{LaneRng, Xoshiro256pp};
    /// let mut l = LaneRng::streams(5, 16);
    /// let mut s = Xoshiro256pp::stream(5, 19);
    /// let (a, b) = (l.next_u64(), l.next_u64());
    /// assert_eq!((a[3], b[3]), (s.next_u64(), s.next_u64()));
    /// ```
    pub fn streams(seed: u64, first: u64) -> Self {
        let mut l = Self {
            s: [[0; crate::state::LANES]; 4],
        };
        for k in 0..crate::state::LANES {
            l.set_lane(k, &Xoshiro256pp::stream(seed, first + k as u64));
        }
        l
    }

    /// The generator of lane `k`, at its current state.
    #[inline]
    pub fn lane(&self, k: usize) -> Xoshiro256pp {
        Xoshiro256pp {
            s: [self.s[0][k], self.s[1][k], self.s[2][k], self.s[3][k]],
        }
    }

    /// Sets lane `k` to the state of `r`.
    #[inline]
    pub fn set_lane(&mut self, k: usize, r: &Xoshiro256pp) {
        for w in 0..4 {
            self.s[w][k] = r.s[w];
        }
    }

    /// The next 64 random bits of every lane.
    #[inline(always)]
    pub fn next_u64(&mut self) -> [u64; crate::state::LANES] {
        let [s0, s1, s2, s3] = &mut self.s;
        let mut out = [0u64; crate::state::LANES];
        for k in 0..crate::state::LANES {
            out[k] = advance(&mut s0[k], &mut s1[k], &mut s2[k], &mut s3[k]);
        }
        out
    }
}

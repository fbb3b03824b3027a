//! Sampling designs: points in the open unit hypercube `(0, 1)^dims`.
//!
//! Every point is a pure function of `(design, dims, n, seed, i)`, so sample
//! `i` of a study is the same whatever the thread count, sharding or call
//! order. Coordinates are never exactly `0.0` or `1.0`, because inverse CDFs
//! are applied to them afterwards.
//!
//! * [`Design::MonteCarlo`]: independent uniforms drawn from sample `i`'s own
//!   ChaCha8 stream (see [`sample_rng`]).
//! * [`Design::LatinHypercube`]: McKay, Beckman & Conover (1979). Per
//!   dimension `d` a random permutation `π_d` of `0..n` (Fisher–Yates on a
//!   ChaCha8 generator seeded from `seed` with stream `u64::MAX - d`); the
//!   coordinate is `(π_d(i) + u) / n` with `u` uniform in `(0, 1)`, so each of
//!   the `n` strata `[k/n, (k+1)/n)` holds exactly one point per dimension.
//! * [`Design::Sobol`]: the Sobol' sequence with the Joe–Kuo
//!   `new-joe-kuo-6.21201` direction numbers (S. Joe and F. Y. Kuo,
//!   *Constructing Sobol sequences with better two-dimensional projections*,
//!   SIAM J. Sci. Comput. 30, 2635–2654, 2008), first [`SOBOL_MAX_DIMS`]
//!   dimensions embedded. Point `i` is computed directly from the bits of `i`
//!   (natural order, no Gray code, no sequential state; every prefix of
//!   length `2^m` is the same point set as in Gray-code order). It is then
//!   Owen-scrambled in base 2 with a seeded hash-based nested uniform scramble
//!   (a random digital shift followed by the Laine–Karras-style permutation of
//!   B. Burley, *Practical Hash-based Owen Scrambling*, JCGT 9(4), 2020, with
//!   N. Vegdahl's improved hash), one seed per dimension. The digits past the
//!   32 computed ones are filled with an independent uniform, which is what a
//!   full Owen scramble does with them; so the point is `(x + u) / 2^32`.
//!   Sobol supports `n <= 2^32`; for the balance properties use `n = 2^m`.
//!
//! Replicates: a design of `n` points with `R` replicates is `R` independent randomisations of
//! the design, interleaved: point `i` is point `j = i / R` of replicate `r = i mod R`, which has
//! `n_r = ⌈(n − r) / R⌉` points. Each replicate has its own scramble keys (Sobol') or its own
//! permutations of `0..n_r` (Latin hypercube); Monte Carlo points do not depend on `R` (they are
//! independent anyway). So every prefix of `R · 2^k` points holds `2^k` points of each replicate
//! (a balanced Sobol' net for each), and estimates from the replicates are independent and
//! identically distributed: their spread gives honest intervals on a QMC design (the randomised
//! QMC method: P. L'Ecuyer, *Randomized quasi-Monte Carlo: an introduction for practitioners*,
//! MCQMC 2016; A. B. Owen, *Practical Quasi-Monte Carlo Integration*, 2023, ch. 17). With
//! `R = 1` the design is the one randomisation of all `n` points.
//!
//! Every design's first k coordinates do not depend on how many more it has: a point of a
//! 2d-dimensional design, cut to its first d coordinates, is the point of the d-dimensional
//! design with the same seed and replicates (so the A rows of the Saltelli design are the plain
//! design's samples, and a study with Sobol' indices can be compared with one without).
//!
//! Randomness that the design itself consumes for sample `i` is read from
//! sample `i`'s stream at word position `2^64` onwards, so a caller starting
//! [`sample_rng`]`(seed, i)` from its beginning gets numbers independent of the
//! design's own.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::spec::robust::SOBOL_MAX_DIMS;
pub use crate::spec::{Design, DesignError};

// The rule `spec` checks is the table embedded here.
const _: () = assert!(SOBOL_MAX_DIMS == 1 + JOE_KUO.len());

/// Word position in a sample's stream from which the design draws its own
/// randomness, far beyond anything a caller of [`sample_rng`] consumes.
const DESIGN_WORD_POS: u128 = 1 << 64;

/// Largest `f64` below 1.
const ONE_MINUS: f64 = 1.0 - f64::EPSILON / 2.0;

/// `new-joe-kuo-6.21201`, dimensions 2..=64: `(s, a, m_1..m_s)`, where `s` is
/// the degree of the primitive polynomial, the bits of `a` its inner
/// coefficients and `m_k` the initial direction integers.
const JOE_KUO: [(u32, u32, &[u32]); 63] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
    (6, 19, &[1, 1, 1, 15, 7, 5]),
    (6, 22, &[1, 3, 1, 15, 13, 25]),
    (6, 25, &[1, 1, 5, 5, 19, 61]),
    (7, 1, &[1, 3, 7, 11, 23, 15, 103]),
    (7, 4, &[1, 3, 7, 13, 13, 15, 69]),
    (7, 7, &[1, 1, 3, 13, 7, 35, 63]),
    (7, 8, &[1, 3, 5, 9, 1, 25, 53]),
    (7, 14, &[1, 3, 1, 13, 9, 35, 107]),
    (7, 19, &[1, 3, 1, 5, 27, 61, 31]),
    (7, 21, &[1, 1, 5, 11, 19, 41, 61]),
    (7, 28, &[1, 3, 5, 3, 3, 13, 69]),
    (7, 31, &[1, 1, 7, 13, 1, 19, 1]),
    (7, 32, &[1, 3, 7, 5, 13, 19, 59]),
    (7, 37, &[1, 1, 3, 9, 25, 29, 41]),
    (7, 41, &[1, 3, 5, 13, 23, 1, 55]),
    (7, 42, &[1, 3, 7, 3, 13, 59, 17]),
    (7, 50, &[1, 3, 1, 3, 5, 53, 69]),
    (7, 55, &[1, 1, 5, 5, 23, 33, 13]),
    (7, 56, &[1, 1, 7, 7, 1, 61, 123]),
    (7, 59, &[1, 1, 7, 9, 13, 61, 49]),
    (7, 62, &[1, 3, 3, 5, 3, 55, 33]),
    (8, 14, &[1, 3, 1, 15, 31, 13, 49, 245]),
    (8, 21, &[1, 3, 5, 15, 31, 59, 63, 97]),
    (8, 22, &[1, 3, 1, 11, 11, 11, 77, 249]),
    (8, 38, &[1, 3, 1, 11, 27, 43, 71, 9]),
    (8, 47, &[1, 1, 7, 15, 21, 11, 81, 45]),
    (8, 49, &[1, 3, 7, 3, 25, 31, 65, 79]),
    (8, 50, &[1, 3, 1, 1, 19, 11, 3, 205]),
    (8, 52, &[1, 1, 5, 9, 19, 21, 29, 157]),
    (8, 56, &[1, 3, 7, 11, 1, 33, 89, 185]),
    (8, 67, &[1, 3, 3, 3, 15, 9, 79, 71]),
    (8, 70, &[1, 3, 7, 11, 15, 39, 119, 27]),
    (8, 84, &[1, 1, 3, 1, 11, 31, 97, 225]),
    (8, 97, &[1, 1, 1, 3, 23, 43, 57, 177]),
    (8, 103, &[1, 3, 7, 7, 17, 17, 37, 71]),
    (8, 115, &[1, 3, 1, 5, 27, 63, 123, 213]),
    (8, 122, &[1, 1, 3, 5, 11, 43, 53, 133]),
    (9, 8, &[1, 3, 5, 5, 29, 17, 47, 173, 479]),
    (9, 13, &[1, 3, 3, 11, 3, 1, 109, 9, 69]),
    (9, 16, &[1, 1, 1, 5, 17, 39, 23, 5, 343]),
    (9, 22, &[1, 3, 1, 5, 25, 15, 31, 103, 499]),
    (9, 25, &[1, 1, 1, 11, 11, 17, 63, 105, 183]),
    (9, 44, &[1, 1, 5, 11, 9, 29, 97, 231, 363]),
    (9, 47, &[1, 1, 5, 15, 19, 45, 41, 7, 383]),
    (9, 52, &[1, 3, 7, 7, 31, 19, 83, 137, 221]),
    (9, 55, &[1, 1, 1, 3, 23, 15, 111, 223, 83]),
    (9, 59, &[1, 1, 5, 13, 31, 15, 55, 25, 161]),
    (9, 62, &[1, 1, 3, 13, 25, 47, 39, 87, 257]),
];

/// The per-sample RNG stream for sample `i`: `ChaCha8Rng::seed_from_u64(seed)`
/// with `set_stream(i)`. A caller may use it from its start for any extra
/// randomness of sample `i`; the design's own draws sit at word `2^64` onwards.
pub fn sample_rng(seed: u64, i: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i);
    rng
}

/// The design's private draws for sample `i` (same stream, far offset).
fn design_rng(seed: u64, i: u64) -> ChaCha8Rng {
    let mut rng = sample_rng(seed, i);
    rng.set_word_pos(DESIGN_WORD_POS);
    rng
}

/// Uniform in the open interval `(0, 1)`: `(k + 1/2) / 2^52`, `k` 52 random bits.
fn open01(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 12) as f64 + 0.5) * (1.0 / (1u64 << 52) as f64)
}

/// SplitMix64 finalizer, for deriving per-dimension scramble seeds.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Sobol direction numbers `v_j = m_j / 2^j` as 32-bit fractions, `j = 1..=32`.
fn direction_numbers(d: usize) -> [u32; 32] {
    let mut v = [0u32; 32];
    if d == 0 {
        for (j, vj) in v.iter_mut().enumerate() {
            *vj = 1 << (31 - j);
        }
        return v;
    }
    let (s, a, m) = JOE_KUO[d - 1];
    let s = s as usize;
    for j in 0..32 {
        v[j] = if j < s {
            m[j] << (31 - j)
        } else {
            // Bratley–Fox recurrence, as in Joe & Kuo's reference code.
            let mut x = v[j - s] ^ (v[j - s] >> s);
            for k in 1..s {
                if (a >> (s - 1 - k)) & 1 == 1 {
                    x ^= v[j - k];
                }
            }
            x
        };
    }
    v
}

/// Unscrambled Sobol coordinate of point `i`: XOR of the direction numbers
/// selected by the bits of `i` (natural order).
fn sobol_raw(v: &[u32; 32], i: u32) -> u32 {
    let mut x = 0;
    let mut bits = i;
    let mut j = 0;
    while bits != 0 {
        if bits & 1 == 1 {
            x ^= v[j];
        }
        bits >>= 1;
        j += 1;
    }
    x
}

/// Nested uniform (Owen) scramble in base 2: a digital shift, then a
/// Laine–Karras-style hash on the bit-reversed value. In reversed order every
/// step changes bit `k` only as a function of the bits below it, i.e. each
/// binary digit is permuted depending only on the preceding digits.
fn owen_scramble(x: u32, shift: u32, seed: u32) -> u32 {
    let mut r = (x ^ shift).reverse_bits();
    r ^= r.wrapping_mul(0x3d20_adea);
    r = r.wrapping_add(seed);
    r = r.wrapping_mul((seed >> 16) | 1);
    r ^= r.wrapping_mul(0x0552_6c56);
    r ^= r.wrapping_mul(0x53a2_2864);
    r.reverse_bits()
}

/// Per-design tables.
#[derive(Debug, Clone)]
enum Tables {
    MonteCarlo,
    /// `perms[d * n + i]` = stratum of sample `i` in dimension `d` within its replicate.
    Lhs {
        perms: Vec<u32>,
    },
    /// Direction numbers per dimension and `(shift, seed)` scramble keys per replicate and
    /// dimension (`keys[r * dims + d]`).
    Sobol {
        v: Vec<[u32; 32]>,
        keys: Vec<(u32, u32)>,
    },
}

/// The points of replicate `r` of `n` points in `replicates` replicates: ⌈(n − r) / R⌉.
pub fn replicate_len(n: u64, replicates: u64, r: u64) -> u64 {
    (n - r.min(n)).div_ceil(replicates)
}

/// A seeded sampling design of `n` points in `dims` dimensions, evaluated per
/// index with [`Sampler::point`]. Cheap to share between threads (`Sync`).
#[derive(Debug, Clone)]
pub struct Sampler {
    dims: usize,
    n: u64,
    seed: u64,
    replicates: u64,
    tables: Tables,
}

impl Sampler {
    /// Builds the design of `n` points in `replicates` interleaved replicates (at least 1, at
    /// most `n`). LHS precomputes `dims × n` permutation entries (4 bytes each); Sobol
    /// precomputes direction numbers and scramble keys.
    ///
    /// Errors: `n == 0`, `dims == 0`, Sobol with `dims > SOBOL_MAX_DIMS` or a replicate of
    /// more than `2^32` points, LHS with `dims × n > 2^28`.
    pub fn new(
        design: Design,
        dims: usize,
        n: u64,
        seed: u64,
        replicates: u64,
    ) -> Result<Sampler, DesignError> {
        design.check_replicated(dims, n, replicates)?;
        let tables = match design {
            Design::MonteCarlo => Tables::MonteCarlo,
            Design::LatinHypercube => {
                let len = n as usize;
                let mut perms = vec![0u32; dims * len];
                for r in 0..replicates {
                    let m = replicate_len(n, replicates, r);
                    for d in 0..dims {
                        let mut rng = ChaCha8Rng::seed_from_u64(seed);
                        // Dimension d of replicate r has its own stream, whatever the other
                        // dimensions: the first d dimensions of a wider design are those of a
                        // narrower one (the Saltelli design's A rows are the plain design).
                        rng.set_stream(u64::MAX - ((r << 32) | d as u64));
                        let mut p: Vec<u32> = (0..m as u32).collect();
                        for j in (1..m as usize).rev() {
                            let k = rng.random_range(0..=j as u64) as usize;
                            p.swap(j, k);
                        }
                        for (j, k) in p.into_iter().enumerate() {
                            perms[d * len + (r + replicates * j as u64) as usize] = k;
                        }
                    }
                }
                Tables::Lhs { perms }
            }
            Design::Sobol => {
                let v = (0..dims).map(direction_numbers).collect();
                let keys = (0..replicates)
                    .flat_map(|r| {
                        (0..dims as u64).map(move |d| {
                            let rep = if r == 0 { 0 } else { mix64(r.wrapping_add(0x7e91_ca7e)) };
                            let h = mix64(seed ^ mix64(d.wrapping_add(0x50b0_1000)) ^ rep);
                            (h as u32, (h >> 32) as u32)
                        })
                    })
                    .collect();
                Tables::Sobol { v, keys }
            }
        };
        Ok(Sampler { dims, n, seed, replicates, tables })
    }

    /// The replicate of point `i`.
    pub fn replicate(&self, i: u64) -> u64 {
        i % self.replicates
    }

    /// Number of dimensions.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Total number of samples.
    #[cfg(test)]
    pub fn n(&self) -> u64 {
        self.n
    }

    /// Writes point `i` (0-based) into `out`; every coordinate lies in the open
    /// interval `(0, 1)`. Pure function of `i`: any order, any thread.
    ///
    /// Panics if `i >= n` or `out.len() != dims`.
    pub fn point(&self, i: u64, out: &mut [f64]) {
        assert!(i < self.n, "sample index {i} out of range (n = {})", self.n);
        assert_eq!(out.len(), self.dims, "point buffer length must equal dims");
        let mut rng = design_rng(self.seed, i);
        match &self.tables {
            Tables::MonteCarlo => out.iter_mut().for_each(|x| *x = open01(&mut rng)),
            Tables::Lhs { perms } => {
                let n = self.n as usize;
                let nf = replicate_len(self.n, self.replicates, i % self.replicates) as f64;
                for (d, x) in out.iter_mut().enumerate() {
                    let k = perms[d * n + i as usize] as f64;
                    *x = ((k + open01(&mut rng)) / nf).min(ONE_MINUS);
                }
            }
            Tables::Sobol { v, keys } => {
                let scale = 1.0 / (1u64 << 32) as f64;
                let (r, j) = (i % self.replicates, i / self.replicates);
                let keys = &keys[r as usize * self.dims..(r as usize + 1) * self.dims];
                for ((x, v), &(shift, seed)) in out.iter_mut().zip(v).zip(keys) {
                    let s = owen_scramble(sobol_raw(v, j as u32), shift, seed);
                    *x = ((s as f64 + open01(&mut rng)) * scale).min(ONE_MINUS);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [Design; 3] = [Design::MonteCarlo, Design::LatinHypercube, Design::Sobol];

    fn points(s: &Sampler) -> Vec<Vec<f64>> {
        (0..s.n())
            .map(|i| {
                let mut p = vec![0.0; s.dims()];
                s.point(i, &mut p);
                p
            })
            .collect()
    }

    #[test]
    fn errors() {
        assert_eq!(Sampler::new(Design::MonteCarlo, 3, 0, 1, 1).unwrap_err(), DesignError::NoSamples);
        assert_eq!(Sampler::new(Design::Sobol, 0, 8, 1, 1).unwrap_err(), DesignError::NoDimensions);
        assert!(matches!(
            Sampler::new(Design::Sobol, SOBOL_MAX_DIMS + 1, 8, 1, 1),
            Err(DesignError::TooManyDims { .. })
        ));
        assert!(Sampler::new(Design::Sobol, SOBOL_MAX_DIMS, 8, 1, 1).is_ok());
        assert!(matches!(
            Sampler::new(Design::Sobol, 2, (1 << 32) + 1, 1, 1),
            Err(DesignError::TooManySamples { .. })
        ));
        assert_eq!(
            Sampler::new(Design::LatinHypercube, 64, 1 << 23, 1, 1).unwrap_err(),
            DesignError::TooManySamples { n: 1 << 23, max: 1 << 22 }
        );
        assert!(!DesignError::NoSamples.to_string().is_empty());
    }

    #[test]
    fn coordinates_in_open_unit_interval() {
        for design in ALL {
            for n in [1, 2, 7, 1000] {
                let s = Sampler::new(design, 8, n, 42, 1).unwrap();
                for p in points(&s) {
                    assert!(p.iter().all(|&x| x > 0.0 && x < 1.0), "{design:?} {p:?}");
                }
            }
        }
        // The upper edge needs the clamp: in f64, (n - 1 + u) / n rounds to 1 for
        // u close enough to 1 (here the largest u that open01 can return).
        let (n, u) = (1e6f64, 1.0 - 0.5 / (1u64 << 52) as f64);
        assert_eq!((n - 1.0 + u) / n, 1.0);
        assert!(((n - 1.0 + u) / n).min(ONE_MINUS) < 1.0);
    }

    #[test]
    fn lhs_stratification() {
        let n = 997;
        let s = Sampler::new(Design::LatinHypercube, 6, n, 7, 1).unwrap();
        let pts = points(&s);
        for d in 0..6 {
            let mut hit = vec![0u32; n as usize];
            for p in &pts {
                hit[(p[d] * n as f64).floor() as usize] += 1;
            }
            assert!(hit.iter().all(|&h| h == 1), "dimension {d}");
        }
        // Dimensions use different permutations.
        assert_ne!(
            pts.iter().map(|p| (p[0] * n as f64) as u32).collect::<Vec<_>>(),
            pts.iter().map(|p| (p[1] * n as f64) as u32).collect::<Vec<_>>()
        );
    }

    #[test]
    fn sobol_unscrambled_known_points() {
        let f = |d: usize, i: u32| sobol_raw(&direction_numbers(d), i) as f64 / 2f64.powi(32);
        let dim1: Vec<f64> = (0..8).map(|i| f(0, i)).collect();
        assert_eq!(dim1, [0.0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875]);
        let dim2: Vec<f64> = (0..8).map(|i| f(1, i)).collect();
        assert_eq!(dim2, [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]);
        // Dimension 3 (s=2, a=1, m=1,3): v1 = 1/2, v2 = 3/4.
        let dim3: Vec<f64> = (0..4).map(|i| f(2, i)).collect();
        assert_eq!(dim3, [0.0, 0.5, 0.75, 0.25]);
    }

    /// The embedded table is a valid Sobol' table: distinct primitive
    /// polynomials, odd `m_k < 2^k`; and every 1-D projection of the first
    /// `2^m` unscrambled points is a (0, m, 1)-net.
    #[test]
    fn sobol_table_is_valid() {
        let primitive = |s: u32, a: u32| {
            // Polynomial x^s + a-bits + 1 over GF(2); primitive iff x has order 2^s - 1.
            let poly = (1u64 << s) | ((a as u64) << 1) | 1;
            let order = (1u64 << s) - 1;
            let mut p = 1u64;
            for k in 1..=order {
                p <<= 1; // multiply by x, reduce modulo poly
                if (p >> s) & 1 == 1 {
                    p ^= poly;
                }
                if p == 1 {
                    return k == order;
                }
            }
            false
        };
        let mut seen = std::collections::HashSet::new();
        for &(s, a, m) in &JOE_KUO {
            assert_eq!(m.len(), s as usize);
            assert!(primitive(s, a), "s={s} a={a}");
            assert!(seen.insert((s, a)));
            for (k, &mk) in m.iter().enumerate() {
                assert!(mk % 2 == 1 && mk < (1 << (k + 1)));
            }
        }
        for d in 0..SOBOL_MAX_DIMS {
            let v = direction_numbers(d);
            let mut xs: Vec<u32> = (0..1024).map(|i| sobol_raw(&v, i) >> 22).collect();
            xs.sort_unstable();
            assert!(xs.iter().enumerate().all(|(k, &x)| x == k as u32), "dimension {d}");
        }
    }

    #[test]
    fn scrambled_sobol_is_balanced() {
        // Owen scrambling keeps the net property: 2^m points, m digits stratified.
        let s = Sampler::new(Design::Sobol, SOBOL_MAX_DIMS, 256, 11, 1).unwrap();
        let pts = points(&s);
        for d in 0..SOBOL_MAX_DIMS {
            let mut hit = vec![0u32; 256];
            pts.iter().for_each(|p| hit[(p[d] * 256.0) as usize] += 1);
            assert!(hit.iter().all(|&h| h == 1), "dimension {d}");
        }
        // 2-D: first two dims of a (0, m, 2)-net: each 16 x 16 elementary box once.
        let mut hit = vec![0u32; 256];
        pts.iter().for_each(|p| hit[(p[0] * 16.0) as usize * 16 + (p[1] * 16.0) as usize] += 1);
        assert!(hit.iter().all(|&h| h == 1));
    }

    #[test]
    fn the_first_coordinates_do_not_depend_on_the_others() {
        for design in ALL {
            let narrow = points(&Sampler::new(design, 3, 40, 5, 4).unwrap());
            let wide = points(&Sampler::new(design, 6, 40, 5, 4).unwrap());
            for (a, b) in narrow.iter().zip(&wide) {
                assert_eq!(a[..], b[..3], "{design:?}");
            }
        }
    }

    #[test]
    fn every_replicate_is_a_balanced_design_of_its_own() {
        // 8 replicates of 256 points: replicate r is points r, r + 8, …; each is a scrambled
        // Sobol' net (every 1/256 stratum of each dimension once) and a Latin hypercube of 256.
        let (reps, m) = (8u64, 256usize);
        for design in [Design::Sobol, Design::LatinHypercube] {
            let s = Sampler::new(design, 5, reps * m as u64, 3, reps).unwrap();
            let pts = points(&s);
            for r in 0..reps as usize {
                for d in 0..5 {
                    let mut hit = vec![0u32; m];
                    pts.iter()
                        .skip(r)
                        .step_by(reps as usize)
                        .for_each(|p| hit[(p[d] * m as f64) as usize] += 1);
                    assert!(hit.iter().all(|&h| h == 1), "{design:?} replicate {r} dimension {d}");
                }
            }
            // The replicates are different randomisations.
            assert_ne!(pts[0], pts[1]);
            assert_eq!(s.replicate(13), 5);
        }
        // A prefix of R · 2^k points holds 2^k points of each replicate, a net for each.
        let s = Sampler::new(Design::Sobol, 2, 1 << 12, 9, 8).unwrap();
        let pts = points(&s);
        for r in 0..8 {
            let mut hit = vec![0u32; 16];
            pts[..128].iter().skip(r).step_by(8).for_each(|p| hit[(p[0] * 16.0) as usize] += 1);
            assert!(hit.iter().all(|&h| h == 1), "replicate {r}");
        }
        // Monte Carlo points do not depend on the replicates.
        let a = points(&Sampler::new(Design::MonteCarlo, 3, 64, 4, 1).unwrap());
        let b = points(&Sampler::new(Design::MonteCarlo, 3, 64, 4, 8).unwrap());
        assert_eq!(a, b);
        // Unequal replicates: 10 points in 4 replicates of 3, 3, 2, 2.
        assert_eq!((0..4).map(|r| replicate_len(10, 4, r)).collect::<Vec<_>>(), [3, 3, 2, 2]);
        let s = Sampler::new(Design::LatinHypercube, 1, 10, 4, 4).unwrap();
        let pts = points(&s);
        let mut strata: Vec<u32> = pts.iter().skip(3).step_by(4).map(|p| (p[0] * 2.0) as u32).collect();
        strata.sort();
        assert_eq!(strata, [0, 1]);
    }

    #[test]
    fn sobol_integrates_product_better_than_mc() {
        let (dims, n) = (5, 4096u64);
        let exact = 0.5f64.powi(dims as i32);
        let mean = |design, seed| {
            let s = Sampler::new(design, dims, n, seed, 1).unwrap();
            points(&s).iter().map(|p| p.iter().product::<f64>()).sum::<f64>() / n as f64
        };
        // MC standard error: sqrt((1/3)^5 - (1/4)^5) / sqrt(n) = 8.75e-4.
        let mc_se = ((1.0f64 / 3.0).powi(5) - 0.25f64.powi(5)).sqrt() / (n as f64).sqrt();
        let mut worst_qmc = 0.0f64;
        let mut mc_sq = 0.0;
        let seeds = 1..=10u64;
        for seed in seeds.clone() {
            worst_qmc = worst_qmc.max((mean(Design::Sobol, seed) - exact).abs());
            mc_sq += (mean(Design::MonteCarlo, seed) - exact).powi(2);
        }
        let mc_rms = (mc_sq / seeds.count() as f64).sqrt();
        println!("Sobol worst |err| {worst_qmc:.2e}, MC rms err {mc_rms:.2e}, MC se {mc_se:.2e}");
        assert!(worst_qmc < 1e-4, "Sobol worst error {worst_qmc:e}");
        assert!(worst_qmc < mc_se / 10.0);
        // MC behaves like MC (sanity of the comparison).
        assert!(mc_rms > 0.3 * mc_se && mc_rms < 3.0 * mc_se, "{mc_rms:e} vs {mc_se:e}");
    }

    #[test]
    fn point_is_pure_function_of_index() {
        for design in ALL {
            let s = Sampler::new(design, 5, 64, 99, 1).unwrap();
            let forward = points(&s);
            let mut p = vec![0.0; 5];
            for i in (0..64).rev().chain([17, 17, 3]) {
                s.point(i, &mut p);
                assert_eq!(p, forward[i as usize]);
            }
            // A separately built sampler (e.g. on another thread/shard) agrees.
            let t = Sampler::new(design, 5, 64, 99, 1).unwrap();
            t.point(40, &mut p);
            assert_eq!(p, forward[40]);
            let handle = std::thread::spawn(move || points(&t));
            assert_eq!(handle.join().unwrap(), forward);
        }
    }

    #[test]
    fn seeds_differ() {
        for design in ALL {
            let a = points(&Sampler::new(design, 4, 32, 1, 1).unwrap());
            let b = points(&Sampler::new(design, 4, 32, 2, 1).unwrap());
            let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
            assert_eq!(same, 0, "{design:?}");
        }
    }

    #[test]
    fn sample_rng_is_independent_of_design_draws() {
        let s = Sampler::new(Design::MonteCarlo, 2, 4, 5, 1).unwrap();
        let mut p = [0.0; 2];
        s.point(1, &mut p);
        let mut rng = sample_rng(5, 1);
        let first = ((rng.next_u64() >> 12) as f64 + 0.5) / (1u64 << 52) as f64;
        assert_ne!(first, p[0]);
        assert_eq!(sample_rng(5, 1).next_u64(), sample_rng(5, 1).next_u64());
        assert_ne!(sample_rng(5, 1).next_u64(), sample_rng(5, 2).next_u64());
    }
}

//! Helpers shared by the integration tests (each test binary includes this module).

#![allow(dead_code)]

use sleepy_sph::math::Vector;
use std::sync::Arc;

/// A small deterministic random number generator (SplitMix64), so that the tests need no
/// extra dependency and every run sees the same numbers.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Each component uniform in `[-a, a)`.
    pub fn vector(&mut self, a: f32) -> Vector {
        Vector::new(self.range(-a, a), self.range(-a, a), self.range(-a, a))
    }
}

/// A rayon pool with `n` threads.
pub fn pool(n: usize) -> Arc<rayon::ThreadPool> {
    Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool"),
    )
}

//! Fixtures shared by the unit tests of every layer.

use std::f64::consts::PI;

/// SplitMix64, a tiny deterministic generator for reproducible test data.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }

    /// Uniform point in the box [lo, hi].
    pub fn point_in(&mut self, lo: [f64; 2], hi: [f64; 2]) -> [f64; 2] {
        [lo[0] + (hi[0] - lo[0]) * self.uniform(), lo[1] + (hi[1] - lo[1]) * self.uniform()]
    }

    /// Point at a radius uniform in [r_min, r_max] about `centre`, at a uniform angle.
    pub fn point_in_ring(&mut self, centre: [f64; 2], r_min: f64, r_max: f64) -> [f64; 2] {
        let r = r_min + (r_max - r_min) * self.uniform();
        let t = 2.0 * PI * self.uniform();
        [centre[0] + r * t.cos(), centre[1] + r * t.sin()]
    }
}

//! Seeded random numbers for the simulator: a SplitMix64 generator with Box–Muller normals, and a
//! first-order Gauss–Markov (Ornstein–Uhlenbeck) process for turbulence. No external crate: the
//! simulator needs reproducible streams, not cryptographic or statistical-suite quality.

use nalgebra::Vector3;

/// A seeded pseudo-random generator (SplitMix64) with standard normal samples (Box–Muller).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// A generator whose stream is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed ^ 0x9E37_79B9_7F4A_7C15, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (core::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// Three independent normals with standard deviations `sigma` (per axis).
    pub fn normal3(&mut self, sigma: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.normal() * sigma.x, self.normal() * sigma.y, self.normal() * sigma.z)
    }
}

/// A three-axis first-order Gauss–Markov process x' = −x/τ + w with stationary standard deviation
/// `sigma` per axis, sampled exactly at any step.
#[derive(Clone, Debug)]
pub struct GaussMarkov {
    /// Correlation time τ, s.
    pub tau: f64,
    /// Stationary standard deviation per axis (the unit of the process).
    pub sigma: Vector3<f64>,
    value: Vector3<f64>,
}

impl GaussMarkov {
    /// A process started from a sample of its stationary distribution.
    pub fn new(tau: f64, sigma: Vector3<f64>, rng: &mut Rng) -> Self {
        let value = rng.normal3(&sigma);
        Self { tau, sigma, value }
    }

    /// The current value.
    pub fn value(&self) -> Vector3<f64> {
        self.value
    }

    /// Advances by `dt` s and returns the new value.
    pub fn step(&mut self, dt: f64, rng: &mut Rng) -> Vector3<f64> {
        let a = (-dt / self.tau).exp();
        let b = (1.0 - a * a).sqrt();
        self.value = self.value * a + rng.normal3(&self.sigma) * b;
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_have_unit_variance_and_streams_repeat() {
        let mut r = Rng::new(7);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "mean {mean} var {var}");
        assert_eq!(Rng::new(3).next_u64(), Rng::new(3).next_u64());
        assert_ne!(Rng::new(3).next_u64(), Rng::new(4).next_u64());
    }

    #[test]
    fn gauss_markov_keeps_its_stationary_spread() {
        let mut r = Rng::new(1);
        let mut g = GaussMarkov::new(0.2, Vector3::new(1.0, 2.0, 0.5), &mut r);
        let mut sq = Vector3::zeros();
        let n = 50_000;
        for _ in 0..n {
            let v = g.step(0.01, &mut r);
            sq += v.component_mul(&v);
        }
        let sd = (sq / n as f64).map(f64::sqrt);
        assert!((sd.y / 2.0 - 1.0).abs() < 0.15, "sd {sd}");
    }
}

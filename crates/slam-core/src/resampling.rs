//! Resampling: low-variance (systematic) and multinomial, adaptive on the effective sample size.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// Which resampling scheme to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResamplingScheme {
    /// Low-variance (systematic) resampling, Probabilistic Robotics Table 4.4: one random offset,
    /// N evenly spaced pointers.
    LowVariance,
    /// Multinomial resampling (the seed's): N independent draws.
    Multinomial,
}

/// When and how to resample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResamplingConfig {
    /// The scheme (default low-variance).
    pub scheme: ResamplingScheme,
    /// Resample when N_eff falls below this fraction of the particle count (default 0.5; 1.0
    /// resamples every step).
    pub neff_threshold_fraction: f64,
}

impl Default for ResamplingConfig {
    fn default() -> Self {
        Self { scheme: ResamplingScheme::LowVariance, neff_threshold_fraction: 0.5 }
    }
}

/// The effective sample size `1 / sum w_i^2` of normalized weights.
pub fn effective_sample_size(weights: &[f64]) -> f64 {
    let s: f64 = weights.iter().map(|w| w * w).sum();
    if s > 0.0 { 1.0 / s } else { 0.0 }
}

/// Fills `indices` (one entry per output particle) with the parents drawn from normalized
/// `weights`. `cumulative` is scratch space of the same length as `weights`. No allocation when the
/// buffers have their capacity.
pub fn resample<R: Rng + ?Sized>(
    scheme: ResamplingScheme,
    weights: &[f64],
    cumulative: &mut Vec<f64>,
    indices: &mut Vec<usize>,
    rng: &mut R,
) {
    let n = weights.len();
    cumulative.clear();
    let mut acc = 0.0;
    cumulative.extend(weights.iter().map(|w| {
        acc += w;
        acc
    }));
    let total = acc;
    indices.clear();
    if n == 0 {
        return;
    }
    let pick = |u: f64| cumulative.partition_point(|&c| c < u).min(n - 1);
    match scheme {
        ResamplingScheme::LowVariance => {
            let step = total / n as f64;
            let start: f64 = rng.random::<f64>() * step;
            // Pointers are sorted, so one forward walk suffices.
            let mut i = 0;
            for k in 0..n {
                let u = start + k as f64 * step;
                while i + 1 < n && cumulative[i] < u {
                    i += 1;
                }
                indices.push(i);
            }
        }
        ResamplingScheme::Multinomial => {
            for _ in 0..n {
                let u: f64 = rng.random::<f64>() * total;
                indices.push(pick(u));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;

    fn counts(indices: &[usize], n: usize) -> Vec<usize> {
        let mut c = vec![0; n];
        for &i in indices {
            c[i] += 1;
        }
        c
    }

    #[test]
    fn neff_by_hand() {
        assert_eq!(effective_sample_size(&[0.25; 4]), 4.0);
        assert_eq!(effective_sample_size(&[1.0, 0.0, 0.0]), 1.0);
        assert!((effective_sample_size(&[0.5, 0.25, 0.25]) - 1.0 / 0.375).abs() < 1e-12);
    }

    /// Low variance gives every particle floor(N w) or ceil(N w) copies.
    #[test]
    fn low_variance_counts_are_within_one_of_expected() {
        let weights = [0.5, 0.25, 0.125, 0.0625, 0.0625, 0.0];
        let (mut cum, mut idx) = (Vec::new(), Vec::new());
        for seed in 0..50 {
            resample(ResamplingScheme::LowVariance, &weights, &mut cum, &mut idx, &mut stream_rng(seed, 0, 0));
            let c = counts(&idx, 6);
            assert_eq!(c.iter().sum::<usize>(), 6);
            for (w, k) in weights.iter().zip(&c) {
                let e = w * 6.0;
                assert!((*k as f64) >= e.floor() && (*k as f64) <= e.ceil(), "{c:?}");
            }
            assert_eq!(c[5], 0, "zero weight is never drawn");
        }
    }

    #[test]
    fn multinomial_counts_match_weights_on_average() {
        let weights = [0.7, 0.2, 0.1, 0.0];
        let (mut cum, mut idx) = (Vec::new(), Vec::new());
        let mut totals = [0usize; 4];
        for seed in 0..500 {
            resample(ResamplingScheme::Multinomial, &weights, &mut cum, &mut idx, &mut stream_rng(seed, 1, 0));
            for (t, c) in totals.iter_mut().zip(counts(&idx, 4)) {
                *t += c;
            }
        }
        let n = 2000.0;
        assert!((totals[0] as f64 / n - 0.7).abs() < 0.03, "{totals:?}");
        assert!((totals[2] as f64 / n - 0.1).abs() < 0.02, "{totals:?}");
        assert_eq!(totals[3], 0);
    }
}

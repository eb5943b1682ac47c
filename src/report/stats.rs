//! The statistics behind the figures and tables, as pure functions.
//!
//! - [`moving_average`]: the paper's 100-episode smoothing of training curves.
//! - [`iqm`]: the interquartile mean (rliable, Agarwal et al. 2021): the mean of
//!   the middle 50 % of the scores, robust to one lucky or unlucky seed.
//! - [`bootstrap_iqm_ci`]: a seeded percentile-bootstrap 95 % interval for it.
//! - [`band`]: per-episode mean / min / max over seeds for the shaded curves.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Trailing moving average over `window` values, skipping `None`s.
///
/// Point i averages the values at indices `max(0, i+1-window) ..= i` that are
/// `Some`; the first `window-1` points average what exists so far (an
/// expanding window), so the curve starts at episode 0 instead of at 99.
/// A point whose window holds no value is `None` (e.g. loss before learning).
pub fn moving_average(values: &[Option<f64>], window: usize) -> Vec<Option<f64>> {
    let window = window.max(1);
    let (mut sum, mut count) = (0.0f64, 0usize);
    let mut out = Vec::with_capacity(values.len());
    for i in 0..values.len() {
        if let Some(v) = values[i] {
            sum += v;
            count += 1;
        }
        if i >= window {
            if let Some(v) = values[i - window] {
                sum -= v;
                count -= 1;
            }
        }
        // Recompute from scratch now and then so that rounding in the running
        // sum cannot drift over tens of thousands of episodes.
        if i % 4096 == 4095 {
            let lo = (i + 1).saturating_sub(window);
            sum = values[lo..=i].iter().flatten().sum();
        }
        out.push(if count > 0 { Some(sum / count as f64) } else { None });
    }
    out
}

/// Interquartile mean: sort, drop `floor(n/4)` values from each end, average
/// the rest (scipy `trim_mean(x, 0.25)`, as rliable computes IQM).
/// `None` for an empty slice.
pub fn iqm(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    Some(trimmed_mean_sorted(&v))
}

fn trimmed_mean_sorted(sorted: &[f64]) -> f64 {
    let cut = sorted.len() / 4;
    let mid = &sorted[cut..sorted.len() - cut];
    mid.iter().sum::<f64>() / mid.len() as f64
}

/// Linear-interpolation percentile (numpy's default) of sorted data, `q` in [0, 1].
pub fn percentile_sorted(sorted: &[f64], q: f64) -> f64 {
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// A 95 % percentile-bootstrap interval of the IQM: `resamples` draws of n
/// values with replacement from a `Pcg64` seeded with `seed`, IQM of each,
/// then the 2.5th and 97.5th percentiles. Same inputs, same bits.
/// `None` for fewer than 2 values (no spread to resample).
pub fn bootstrap_iqm_ci(values: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64)> {
    let n = values.len();
    if n < 2 || resamples == 0 {
        return None;
    }
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut draw = vec![0.0; n];
    let mut stats = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for d in draw.iter_mut() {
            *d = values[rng.random_range(0..n)];
        }
        draw.sort_by(f64::total_cmp);
        stats.push(trimmed_mean_sorted(&draw));
    }
    stats.sort_by(f64::total_cmp);
    Some((percentile_sorted(&stats, 0.025), percentile_sorted(&stats, 0.975)))
}

/// Mean, min and max over seeds at one episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandPoint {
    /// Mean over the seeds that have a value here.
    pub mean: f64,
    /// Smallest seed value.
    pub min: f64,
    /// Largest seed value.
    pub max: f64,
}

/// Per-index mean/min/max over several curves, up to the shortest curve's
/// length (so that the mean never jumps where a seed's run ends). Indices
/// where no curve has a value are `None`.
pub fn band(curves: &[Vec<Option<f64>>]) -> Vec<Option<BandPoint>> {
    let len = curves.iter().map(Vec::len).min().unwrap_or(0);
    (0..len)
        .map(|i| {
            let vals: Vec<f64> = curves.iter().filter_map(|c| c[i]).collect();
            if vals.is_empty() {
                return None;
            }
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            let min = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let max = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Some(BandPoint { mean, min, max })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_by_hand() {
        let v = [Some(1.0), Some(2.0), Some(3.0), Some(4.0), Some(5.0)];
        // window 3: [1], [1,2], [1,2,3], [2,3,4], [3,4,5]
        assert_eq!(moving_average(&v, 3), vec![Some(1.0), Some(1.5), Some(2.0), Some(3.0), Some(4.0)]);
        // Gaps (loss before learning) are skipped, and a window of gaps is None.
        let g = [None, None, Some(4.0), None, Some(2.0), None, None];
        assert_eq!(moving_average(&g, 2), vec![None, None, Some(4.0), Some(4.0), Some(2.0), Some(2.0), None]);
        assert_eq!(moving_average(&[], 100), Vec::<Option<f64>>::new());
    }

    #[test]
    fn moving_average_does_not_drift_over_long_runs() {
        let v: Vec<Option<f64>> = (0..20_000).map(|i| Some(((i * 7919) % 1000) as f64 * 0.1 + 1e6)).collect();
        let ma = moving_average(&v, 100);
        let i = 19_999;
        let exact: f64 = v[i - 99..=i].iter().flatten().sum::<f64>() / 100.0;
        assert!((ma[i].unwrap() - exact).abs() < 1e-6, "{} vs {exact}", ma[i].unwrap());
    }

    #[test]
    fn iqm_by_hand() {
        assert_eq!(iqm(&[]), None);
        assert_eq!(iqm(&[7.0]), Some(7.0));
        // n = 4: drop one from each end -> mean(2, 3).
        assert_eq!(iqm(&[10.0, 1.0, 3.0, 2.0]), Some(2.5));
        // n = 5: floor(5/4) = 1 from each end -> mean(2, 3, 4); the outlier is gone.
        assert_eq!(iqm(&[100.0, 2.0, 1.0, 4.0, 3.0]), Some(3.0));
        // n = 8: drop two from each end -> mean(3, 4, 5, 6).
        assert_eq!(iqm(&[8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]), Some(4.5));
        // n = 3: nothing dropped (as scipy's trim_mean(x, 0.25)).
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), Some(3.0));
    }

    #[test]
    fn percentile_interpolates_like_numpy() {
        let s = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile_sorted(&s, 0.0), 1.0);
        assert_eq!(percentile_sorted(&s, 1.0), 4.0);
        assert_eq!(percentile_sorted(&s, 0.5), 2.5); // numpy.percentile([1,2,3,4], 50) == 2.5
        assert!((percentile_sorted(&s, 0.025) - 1.075).abs() < 1e-12); // 0.025 * 3 = 0.075
    }

    #[test]
    fn bootstrap_by_hand_and_deterministic() {
        assert_eq!(bootstrap_iqm_ci(&[3.0], 1000, 0), None);
        assert_eq!(bootstrap_iqm_ci(&[5.0, 5.0, 5.0], 500, 1), Some((5.0, 5.0)));
        // Two values a < b: a resample is (a,a), (a,b)/(b,a) or (b,b) with
        // probabilities 1/4, 1/2, 1/4, and its IQM (nothing trimmed at n = 2)
        // is a, (a+b)/2 or b. With 2000 resamples ~500 are a and ~500 are b,
        // so the 2.5th and 97.5th percentiles (ranks ~50 and ~1949) are a and b.
        assert_eq!(bootstrap_iqm_ci(&[2.0, 6.0], 2000, 7), Some((2.0, 6.0)));
        let v = [41.0, 44.5, 39.0, 47.0, 43.0];
        let a = bootstrap_iqm_ci(&v, 2000, 3).unwrap();
        let b = bootstrap_iqm_ci(&v, 2000, 3).unwrap();
        assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()));
        let m = iqm(&v).unwrap();
        assert!(a.0 <= m && m <= a.1 && a.0 >= 39.0 && a.1 <= 47.0, "{a:?} around {m}");
    }

    #[test]
    fn band_stops_at_shortest_curve() {
        let c = vec![vec![Some(1.0), Some(2.0), Some(9.0)], vec![Some(3.0), None]];
        let b = band(&c);
        assert_eq!(b.len(), 2);
        assert_eq!(b[0], Some(BandPoint { mean: 2.0, min: 1.0, max: 3.0 }));
        assert_eq!(b[1], Some(BandPoint { mean: 2.0, min: 2.0, max: 2.0 }));
    }
}

//! Statistics over seeds (docs/DESIGN.md, "Statistics"): seeded percentile-bootstrap confidence
//! intervals, the interquartile mean, the difference of two methods with the probability of
//! improvement, the verdict on a claim, the oracle-based re-convergence measures, and the
//! hypervolume of a front. Pure functions of their inputs; every random draw comes from a ChaCha
//! stream seeded by the caller.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Confidence level of every interval.
pub(crate) const CONFIDENCE: f64 = 0.95;

/// The random stream of one statistic: seeded from the experiment seed and a label naming the
/// statistic, so each interval is reproducible and independent of the order tables are built in.
///
/// ```
/// use rand::Rng;
/// use snakegait::report::stats::stream;
/// let (mut a, mut b) = (stream(0, "table4/FI-MORL"), stream(0, "table4/FI-MORL"));
/// assert_eq!(a.random::<u64>(), b.random::<u64>());
/// assert_ne!(stream(0, "x").random::<u64>(), stream(1, "x").random::<u64>());
/// ```
#[must_use]
pub fn stream(experiment_seed: u64, label: &str) -> ChaCha8Rng {
    let hash = label.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    ChaCha8Rng::seed_from_u64(experiment_seed.rotate_left(32) ^ hash)
}

/// Sample mean and standard deviation (`None` for fewer than two values).
pub(crate) fn mean_sd(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.len() > 1)
        .then(|| (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    (mean, sd)
}

/// Median of `values` (the mean of the middle two for an even count; NaN for none).
///
/// ```
/// use snakegait::report::stats::median;
/// assert_eq!(median(&[50.0, 2350.0, 50.0, 150.0]), 100.0);
/// ```
pub fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    match sorted.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => sorted[n / 2],
        n => (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0,
    }
}

/// Episodes from the start of a phase until the moving average of `return_u` (window `window`,
/// restricted to the phase) stays within `tolerance` (relative) of its final value.
///
/// ```
/// use snakegait::report::stats::episodes_to_steady;
/// let returns = [0.0, 0.2, 0.4, 0.5, 0.5, 0.5, 0.5, 0.5];
/// assert_eq!(episodes_to_steady(&returns, 1, 0.02), 3);
/// ```
#[must_use]
pub fn episodes_to_steady(returns: &[f64], window: usize, tolerance: f64) -> usize {
    let moving: Vec<f64> = (0..returns.len())
        .map(|i| {
            let from = (i + 1).saturating_sub(window);
            returns[from..=i].iter().sum::<f64>() / (i + 1 - from) as f64
        })
        .collect();
    let Some(&last) = moving.last() else { return 0 };
    let band = tolerance * last.abs();
    moving
        .iter()
        .rposition(|m| (m - last).abs() > band)
        .map_or(0, |outside| outside + 1)
}

/// Training episodes of a phase before its greedy evaluations settle: the greedy returns stay
/// within `tolerance` (relative) of the phase's last one from that evaluation on.
///
/// ```
/// use snakegait::report::stats::Evaluation;
/// use snakegait::report::stats::greedy_episodes_to_steady;
/// let evals: Vec<Evaluation> = [0.3, 0.6, 0.5, 0.5]
///     .iter()
///     .zip([50, 100, 150, 200])
///     .map(|(&return_u, episodes)| Evaluation { episodes, return_u })
///     .collect();
/// assert_eq!(greedy_episodes_to_steady(&evals, 0.02), 150);
/// ```
#[must_use]
pub fn greedy_episodes_to_steady(evaluations: &[Evaluation], tolerance: f64) -> u32 {
    let returns: Vec<f64> = evaluations.iter().map(|e| e.return_u).collect();
    let settled = episodes_to_steady(&returns, 1, tolerance);
    evaluations.get(settled).map_or(0, |e| e.episodes)
}

/// Arithmetic mean (NaN for no values).
pub(crate) fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Interquartile mean: the mean of the values left after cutting `floor(n / 4)` from each end of
/// the sorted sample (rliable's IQM, `scipy.stats.trim_mean(x, 0.25)`).
///
/// ```
/// use snakegait::report::stats::iqm;
/// assert_eq!(iqm(&[100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, -50.0, 8.0]), 4.5);
/// assert_eq!(iqm(&[3.0]), 3.0);
/// ```
pub fn iqm(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    mean(&sorted[cut..sorted.len() - cut])
}

/// The `q`-quantile of `values`, linearly interpolated between order statistics (numpy's
/// default). The two order statistics are selected, not sorted for (O(n) instead of
/// O(n log n); the same values as a full sort): the report's bootstraps spent most of their time
/// sorting.
///
/// ```
/// # use snakegait::report::stats::quantile;
/// let mut v = [4.0, 1.0, 3.0, 2.0, 5.0];
/// assert_eq!(quantile(&mut v, 0.5), 3.0);
/// assert_eq!(quantile(&mut v, 0.25), 2.0);
/// assert_eq!(quantile(&mut v, 0.1), 1.4);
/// ```
pub fn quantile(values: &mut [f64], q: f64) -> f64 {
    let position = q * (values.len() - 1) as f64;
    let (low, high) = (position.floor() as usize, position.ceil() as usize);
    let (_, &mut at_low, above) = values.select_nth_unstable_by(low, f64::total_cmp);
    let at_high = if high == low {
        at_low
    } else {
        above
            .iter()
            .copied()
            .min_by(f64::total_cmp)
            .unwrap_or(at_low)
    };
    at_low + (at_high - at_low) * (position - low as f64)
}

fn resampled_mean(values: &[f64], rng: &mut ChaCha8Rng) -> f64 {
    let n = values.len();
    (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64
}

fn percentile_interval(mut estimates: Vec<f64>) -> (f64, f64) {
    let tail = (1.0 - CONFIDENCE) / 2.0;
    (
        quantile(&mut estimates, tail),
        quantile(&mut estimates, 1.0 - tail),
    )
}

/// 95 % percentile-bootstrap interval of the mean of `values` (resampled with replacement
/// `resamples` times); `None` for no values, a point for one value.
///
/// ```
/// use snakegait::report::stats::{bootstrap_ci, stream};
/// let (lo, hi) = bootstrap_ci(&[1.0, 2.0, 3.0, 4.0], 2000, &mut stream(0, "doc")).unwrap();
/// assert!(1.0 <= lo && lo < 2.5 && 2.5 < hi && hi <= 4.0);
/// assert_eq!(bootstrap_ci(&[7.0], 10, &mut stream(0, "doc")), Some((7.0, 7.0)));
/// ```
pub fn bootstrap_ci(values: &[f64], resamples: u32, rng: &mut ChaCha8Rng) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let estimates = (0..resamples.max(1))
        .map(|_| resampled_mean(values, rng))
        .collect();
    Some(percentile_interval(estimates))
}

/// Mean, 95 % bootstrap interval and IQM of a sample: the columns `_mean`, `_ci_low`,
/// `_ci_high`, `_iqm` of the tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Summary {
    /// Mean.
    pub mean: f64,
    /// Lower end of the 95 % bootstrap interval of the mean.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Interquartile mean.
    pub iqm: f64,
}

/// [`Summary`] of `values`; `None` for no values.
pub(crate) fn summarize(values: &[f64], resamples: u32, rng: &mut ChaCha8Rng) -> Option<Summary> {
    let (ci_low, ci_high) = bootstrap_ci(values, resamples, rng)?;
    Some(Summary {
        mean: mean(values),
        ci_low,
        ci_high,
        iqm: iqm(values),
    })
}

/// Which way a metric improves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Larger is better (returns, velocity).
    Higher,
    /// Smaller is better (episodes to re-converge, regret, power).
    Lower,
}

/// "A better than B": the difference of means oriented so that positive favours A (`mean(A) -
/// mean(B)` when higher is better, `mean(B) - mean(A)` when lower is), its 95 % bootstrap interval
/// (A and B resampled independently), and the probability of improvement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Oriented difference of means.
    pub diff_mean: f64,
    /// Lower end of its 95 % interval.
    pub diff_ci_low: f64,
    /// Upper end.
    pub diff_ci_high: f64,
    /// P(A better than B) over all pairs of one A and one B seed, ties counting one half
    /// (rliable's probability of improvement).
    pub prob_improvement: f64,
}

/// Compares the per-seed values of A and B; `None` if either is empty.
///
/// ```
/// use snakegait::report::stats::{compare, stream, Better};
/// let c = compare(&[3.0, 4.0], &[1.0, 2.0], Better::Higher, 1000, &mut stream(0, "doc")).unwrap();
/// assert_eq!((c.diff_mean, c.prob_improvement), (2.0, 1.0));
/// let c = compare(&[3.0, 4.0], &[1.0, 2.0], Better::Lower, 1000, &mut stream(0, "doc")).unwrap();
/// assert_eq!((c.diff_mean, c.prob_improvement), (-2.0, 0.0));
/// ```
pub fn compare(
    a: &[f64],
    b: &[f64],
    better: Better,
    resamples: u32,
    rng: &mut ChaCha8Rng,
) -> Option<Comparison> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let sign = match better {
        Better::Higher => 1.0,
        Better::Lower => -1.0,
    };
    let estimates = (0..resamples.max(1))
        // `+ 0.0` turns a negative zero (a tie) into a plain zero in the tables.
        .map(|_| sign * (resampled_mean(a, rng) - resampled_mean(b, rng)) + 0.0)
        .collect();
    let (diff_ci_low, diff_ci_high) = percentile_interval(estimates);
    let wins: f64 = a
        .iter()
        .flat_map(|x| b.iter().map(move |y| sign * (x - y)))
        .map(|d| match d.partial_cmp(&0.0) {
            Some(std::cmp::Ordering::Greater) => 1.0,
            Some(std::cmp::Ordering::Equal) => 0.5,
            _ => 0.0,
        })
        .sum();
    Some(Comparison {
        diff_mean: sign * (mean(a) - mean(b)) + 0.0,
        diff_ci_low,
        diff_ci_high,
        prob_improvement: wins / (a.len() * b.len()) as f64,
    })
}

/// The relative change `abs(mean(A) / mean(B) - 1)` and its 95 % bootstrap interval (A and B
/// resampled independently); `None` if either is empty.
///
/// ```
/// use snakegait::report::stats::{relative_change, stream};
/// let (change, lo, hi) = relative_change(&[1.1, 1.1], &[1.0, 1.0], 100, &mut stream(0, "doc")).unwrap();
/// assert!((change - 0.1).abs() < 1e-12 && (lo - 0.1).abs() < 1e-12 && (hi - 0.1).abs() < 1e-12);
/// ```
pub fn relative_change(
    a: &[f64],
    b: &[f64],
    resamples: u32,
    rng: &mut ChaCha8Rng,
) -> Option<(f64, f64, f64)> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let change = |a: f64, b: f64| (a / b - 1.0).abs();
    let estimates = (0..resamples.max(1))
        .map(|_| change(resampled_mean(a, rng), resampled_mean(b, rng)))
        .collect();
    let (low, high) = percentile_interval(estimates);
    Some((change(mean(a), mean(b)), low, high))
}

/// The verdict on a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The interval excludes 0 in A's favour (or, for a bound, lies inside it).
    Holds,
    /// The interval excludes 0 against A (or lies outside the bound).
    Fails,
    /// The interval straddles the boundary: ten seeds cannot decide.
    Inconclusive,
}

impl Verdict {
    /// `holds`, `fails` or `inconclusive`, as in `claims.csv`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::Inconclusive => "inconclusive",
        }
    }

    /// The verdict on "A better than B" from the interval of the oriented difference.
    ///
    /// ```
    /// use snakegait::report::stats::Verdict;
    /// assert_eq!(Verdict::of_difference(0.1, 0.3), Verdict::Holds);
    /// assert_eq!(Verdict::of_difference(-0.3, -0.1), Verdict::Fails);
    /// assert_eq!(Verdict::of_difference(-0.1, 0.1), Verdict::Inconclusive);
    /// ```
    #[must_use]
    pub fn of_difference(ci_low: f64, ci_high: f64) -> Verdict {
        if ci_low > 0.0 {
            Verdict::Holds
        } else if ci_high < 0.0 {
            Verdict::Fails
        } else {
            Verdict::Inconclusive
        }
    }

    /// The verdict on "the quantity stays below `bound`" from its interval.
    ///
    /// ```
    /// use snakegait::report::stats::Verdict;
    /// assert_eq!(Verdict::of_bound(0.01, 0.02, 0.03), Verdict::Holds);
    /// assert_eq!(Verdict::of_bound(0.04, 0.05, 0.03), Verdict::Fails);
    /// assert_eq!(Verdict::of_bound(0.02, 0.04, 0.03), Verdict::Inconclusive);
    /// ```
    #[must_use]
    pub fn of_bound(ci_low: f64, ci_high: f64, bound: f64) -> Verdict {
        if ci_high < bound {
            Verdict::Holds
        } else if ci_low > bound {
            Verdict::Fails
        } else {
            Verdict::Inconclusive
        }
    }
}

/// One greedy evaluation of a phase: training episodes of the phase before it, and its return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Training episodes of the phase completed when the policy was evaluated (from 1).
    pub episodes: u32,
    /// The greedy episode's `return_u`.
    pub return_u: f64,
}

/// Re-convergence of one seed in one phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToOracle {
    /// Training episodes of the phase before the first evaluation from which the mean of `hold`
    /// consecutive evaluations reaches `oracle_u - tolerance`; the phase length when censored.
    pub episodes: u32,
    /// The evaluations never got there.
    pub censored: bool,
}

/// Episodes to the oracle: the first evaluation `j` such that the mean of evaluations
/// `j .. j + hold` is at least `oracle_u - tolerance`; censored at `phase_length` when no full
/// window of `hold` evaluations gets there.
///
/// ```
/// use snakegait::report::stats::{episodes_to_oracle, Evaluation};
/// let evals: Vec<Evaluation> = [0.3, 0.6, 0.7, 0.7, 0.7]
///     .iter()
///     .enumerate()
///     .map(|(i, &r)| Evaluation { episodes: 50 * (i as u32 + 1), return_u: r })
///     .collect();
/// let to = episodes_to_oracle(&evals, 0.7, 0.02, 2, 250);
/// // (0.6 + 0.7) / 2 < 0.68: the first window that reaches it starts at the third evaluation
/// assert_eq!((to.episodes, to.censored), (150, false));
/// ```
#[must_use]
pub fn episodes_to_oracle(
    evaluations: &[Evaluation],
    oracle_u: f64,
    tolerance: f64,
    hold: usize,
    phase_length: u32,
) -> ToOracle {
    let hold = hold.max(1);
    let threshold = oracle_u - tolerance;
    evaluations
        .windows(hold)
        .find(|window| mean(&window.iter().map(|e| e.return_u).collect::<Vec<_>>()) >= threshold)
        .map_or(
            ToOracle {
                episodes: phase_length,
                censored: true,
            },
            |window| ToOracle {
                episodes: window[0].episodes,
                censored: false,
            },
        )
}

/// Regret: the mean over the evaluations with at most `within` training episodes (all when
/// `None`) of `oracle_u` minus the greedy return; `None` when there are none.
///
/// ```
/// use snakegait::report::stats::{regret, Evaluation};
/// let evals = [Evaluation { episodes: 50, return_u: 0.4 }, Evaluation { episodes: 600, return_u: 0.7 }];
/// assert!((regret(&evals, 0.7, None).unwrap() - 0.15).abs() < 1e-12);
/// assert!((regret(&evals, 0.7, Some(500)).unwrap() - 0.3).abs() < 1e-12);
/// assert_eq!(regret(&evals[1..], 0.7, Some(500)), None);
/// ```
#[must_use]
pub fn regret(evaluations: &[Evaluation], oracle_u: f64, within: Option<u32>) -> Option<f64> {
    let gaps: Vec<f64> = evaluations
        .iter()
        .filter(|e| within.is_none_or(|limit| e.episodes <= limit))
        .map(|e| oracle_u - e.return_u)
        .collect();
    (!gaps.is_empty()).then(|| mean(&gaps))
}

/// The front's hypervolume, shared with the Python package ([`crate::math::hypervolume`]).
pub use crate::math::hypervolume;

#[cfg(test)]
mod tests {
    use super::*;

    /// A standard normal draw (Box-Muller).
    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    #[test]
    fn the_bootstrap_interval_covers_the_true_mean_about_95_percent_of_the_time() {
        let mut rng = stream(7, "coverage");
        let (repetitions, n, true_mean) = (1000, 40, 3.0);
        let covered = (0..repetitions)
            .filter(|_| {
                let sample: Vec<f64> = (0..n).map(|_| true_mean + 2.0 * normal(&mut rng)).collect();
                let (lo, hi) = bootstrap_ci(&sample, 2000, &mut rng).unwrap();
                lo <= true_mean && true_mean <= hi
            })
            .count();
        let coverage = covered as f64 / repetitions as f64;
        assert!((0.92..=0.98).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn the_interval_of_a_difference_follows_its_sign() {
        let mut rng = stream(0, "diff");
        let a = [0.70, 0.71, 0.72, 0.69, 0.70];
        let b = [0.60, 0.61, 0.62, 0.59, 0.60];
        let c = compare(&a, &b, Better::Higher, 5000, &mut rng).unwrap();
        assert!((c.diff_mean - 0.1).abs() < 1e-12);
        assert_eq!(
            Verdict::of_difference(c.diff_ci_low, c.diff_ci_high),
            Verdict::Holds
        );
        let c = compare(&b, &a, Better::Higher, 5000, &mut rng).unwrap();
        assert_eq!(
            Verdict::of_difference(c.diff_ci_low, c.diff_ci_high),
            Verdict::Fails
        );
        let same = compare(&a, &a, Better::Higher, 5000, &mut rng).unwrap();
        assert_eq!(same.prob_improvement, 0.5);
        assert_eq!(
            Verdict::of_difference(same.diff_ci_low, same.diff_ci_high),
            Verdict::Inconclusive
        );
    }

    #[test]
    fn re_convergence_is_censored_and_needs_a_full_hold_window() {
        let evals = |returns: &[f64]| -> Vec<Evaluation> {
            returns
                .iter()
                .enumerate()
                .map(|(i, &return_u)| Evaluation {
                    episodes: 50 * (i as u32 + 1),
                    return_u,
                })
                .collect()
        };
        // one evaluation reaches the oracle, but no window of 3 averages to it
        let spike = evals(&[0.5, 0.9, 0.5, 0.5, 0.9]);
        let to = episodes_to_oracle(&spike, 0.9, 0.02, 3, 250);
        assert_eq!((to.episodes, to.censored), (250, true));
        assert_eq!(episodes_to_oracle(&spike, 0.9, 0.02, 1, 250).episodes, 100);
        // the last two reach it, but a window of 3 does not fit after the first of them
        let late = evals(&[0.5, 0.5, 0.5, 0.9, 0.9]);
        assert!(episodes_to_oracle(&late, 0.9, 0.02, 3, 250).censored);
        let settled = evals(&[0.5, 0.89, 0.9, 0.88, 0.9]);
        let to = episodes_to_oracle(&settled, 0.9, 0.02, 3, 250);
        assert_eq!((to.episodes, to.censored), (100, false));
        assert!((regret(&settled, 0.9, None).unwrap() - 0.086).abs() < 1e-12);
        assert!((regret(&settled, 0.9, Some(100)).unwrap() - 0.205).abs() < 1e-12);
    }

    #[test]
    fn the_same_stream_gives_the_same_interval() {
        let values = [0.1, 0.5, 0.3, 0.9];
        assert_eq!(
            bootstrap_ci(&values, 1000, &mut stream(3, "a")),
            bootstrap_ci(&values, 1000, &mut stream(3, "a"))
        );
    }
}

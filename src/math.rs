//! Small numerical helpers that several rooms need and none owns.

/// Index of the largest value; ties go to the lowest index (and an empty input gives 0). Used for
/// greedy actions (eqs. 16, 21) and the strongest fuzzy rule (eq. 18).
///
/// ```
/// use snakegait::math::argmax;
/// assert_eq!(argmax([0.2, 0.7, 0.7, 0.1]), 1);
/// assert_eq!(argmax([f64::NAN, 0.5]), 1);
/// ```
pub fn argmax(values: impl IntoIterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (index, value) in values.into_iter().enumerate() {
        if value > best.1 {
            best = (index, value);
        }
    }
    best.0
}

/// 64-bit FNV-1a hash of `bytes`: a cheap, stable fingerprint (not a cryptographic one).
///
/// ```
/// use snakegait::math::fnv1a;
/// assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
/// assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
/// ```
#[must_use]
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Two-sided 95 % quantiles of Student's t for 1..=30 degrees of freedom (beyond 30 the normal
/// 1.96 is within 2 %).
const T_975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// An ensemble of outcomes of one experiment under tiny perturbations: their mean, the 95 %
/// Student-t interval of that mean, and the relative spread `(max - min) / |mean|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ensemble {
    /// Mean over the members.
    pub mean: f64,
    /// Lower end of the 95 % interval of the mean (the mean itself for one member).
    pub ci_low: f64,
    /// Upper end of the 95 % interval of the mean.
    pub ci_high: f64,
    /// `(max - min) / |mean|`: 0 when every member agrees.
    pub spread: f64,
}

impl Ensemble {
    /// Statistics of `values` (at least one).
    ///
    /// ```
    /// use snakegait::math::Ensemble;
    /// let e = Ensemble::of(&[1.0, 2.0, 3.0]);
    /// assert_eq!((e.mean, e.spread), (2.0, 1.0));
    /// // sd 1, n 3: half-width t(0.975, 2) / sqrt(3) = 4.303 / 1.732
    /// assert!((e.ci_high - 2.0 - 4.303 / 3f64.sqrt()).abs() < 1e-12);
    /// assert_eq!(Ensemble::of(&[5.0]).ci_low, 5.0);
    /// ```
    #[must_use]
    pub fn of(values: &[f64]) -> Ensemble {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let half = if n < 2 {
            0.0
        } else {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            T_975.get(n - 2).copied().unwrap_or(1.96) * (var / n as f64).sqrt()
        };
        Ensemble {
            mean,
            ci_low: mean - half,
            ci_high: mean + half,
            spread: if mean == 0.0 {
                0.0
            } else {
                (hi - lo) / mean.abs()
            },
        }
    }
}

/// Hypervolume of a set of `(f_p, f_v)` points (both maximised) against the reference point
/// `(0, 0)`: the area of the union of the rectangles `[0, f_p] x [0, f_v]`.
///
/// ```
/// use snakegait::math::hypervolume;
/// assert_eq!(hypervolume(&[(1.0, 0.0), (0.0, 1.0)]), 0.0);
/// assert_eq!(hypervolume(&[(0.5, 0.5), (0.5, 0.5)]), 0.25);
/// assert_eq!(hypervolume(&[(1.0, 0.5), (0.5, 1.0), (0.25, 0.25)]), 0.75);
/// ```
#[must_use]
pub fn hypervolume(points: &[(f64, f64)]) -> f64 {
    let mut sorted: Vec<(f64, f64)> = points
        .iter()
        .map(|&(p, v)| (p.max(0.0), v.max(0.0)))
        .collect();
    sorted.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.total_cmp(&a.1)));
    let mut area = 0.0;
    let mut covered_v = 0.0;
    for (p, v) in sorted {
        if v > covered_v {
            area += p * (v - covered_v);
            covered_v = v;
        }
    }
    area
}

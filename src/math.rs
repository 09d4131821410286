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

//! Order statistics, one definition for the force sensors' filters (in
//! simulation and on the robot) and the reports: the median and the
//! quantiles, `None` on empty input. Infinite values (a seed that never
//! became stable) sort last and are kept, so a median can be "never".

/// The median: the middle value, or the mean of the two middle ones when
/// the count is even; `None` when there are none.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        // Two equal middles are the median, infinite ones included.
        _ if sorted[n / 2 - 1] == sorted[n / 2] => Some(sorted[n / 2]),
        _ => Some((sorted[n / 2 - 1] + sorted[n / 2]) / 2.0),
    }
}

/// The `q`-quantile (`q` in [0, 1]), interpolating linearly between the
/// order statistics about it; `None` when there are no values.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let last = sorted.len().checked_sub(1)?;
    let at = q.clamp(0.0, 1.0) * last as f64;
    let (lo, hi) = (sorted[at.floor() as usize], sorted[at.ceil() as usize]);
    Some(if lo == hi {
        lo
    } else {
        lo + (hi - lo) * at.fract()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_and_quantiles_of_a_few_values() {
        assert_eq!(
            median(&[5.0, 1.0, 100.0, 2.0, 3.0, 4.0, 6.0, 7.0]),
            Some(4.5)
        );
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[]), None);
        assert_eq!(
            median(&[1.0, f64::INFINITY, f64::INFINITY]),
            Some(f64::INFINITY)
        );
        assert_eq!(median(&[f64::INFINITY, f64::INFINITY]), Some(f64::INFINITY));
        assert_eq!(quantile(&[4.0, 1.0, 3.0, 2.0, 5.0], 0.25), Some(2.0));
        assert_eq!(quantile(&[1.0, 2.0], 0.75), Some(1.75));
        assert_eq!(
            quantile(&[1.0, 2.0, f64::INFINITY], 0.75),
            Some(f64::INFINITY)
        );
        assert_eq!(quantile(&[], 0.5), None);
    }
}

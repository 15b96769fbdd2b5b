//! What the results of a learning run are measured by: the divergence limit
//! of a run, the gap thresholds of the results tables (used by `compare`,
//! `plot` and `optimum`) and quantiles of sorted values.

/// A run whose normalised gap exceeds this has diverged (it is stopped and
/// counted like [`LearnError::Diverged`](motorskill_estimators::learn::LearnError::Diverged)).
pub const DIVERGED_GAP: f64 = 1e6;
/// Gap thresholds of the results table.
pub const THRESHOLDS: [f64; 2] = [1e-2, 1e-3];

/// Quantile `q` of sorted values by linear interpolation; +∞ entries are
/// allowed (a quantile touching one is +∞). NaN for an empty slice.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let (a, b) = (sorted[lo], sorted[hi]);
    let frac = pos - lo as f64;
    if frac == 0.0 || a == b {
        a
    } else if !a.is_finite() || !b.is_finite() {
        b
    } else {
        a + (b - a) * frac
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_interpolates_and_handles_infinity() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        let w = [1.0, 2.0, f64::INFINITY, f64::INFINITY];
        assert_eq!(quantile(&w, 0.5), f64::INFINITY);
        let x = [1.0, 2.0, 3.0, f64::INFINITY];
        assert_eq!(quantile(&x, 0.5), 2.5);
        assert!(quantile(&[], 0.5).is_nan());
    }
}

//! How many decimals a message needs to show a value beside the limit it is compared with.
//!
//! A breach printed to a fixed number of decimals can read as a contradiction: a base path
//! 0.0647 m from a wall where 0.065 m is needed reads "0.065 m (needs 0.065 m)". Every message
//! that compares a value with its limit takes its decimals from [`apart`], so the two differ
//! as printed; where they already do at the message's usual count, nothing changes.

/// The most decimals [`apart`] gives: enough to tell apart any two distinct `f64` from a
/// micrometre up (17 significant digits), far past what a limit is known to.
const MOST: usize = 24;

/// Decimals to print `value` and each of `limits` with: `least`, or more where `least` would
/// print `value` the same as a limit it differs from. Rounding is monotone, so the printed
/// value then also falls on the same side of each printed limit as the true one does.
pub fn apart(value: f64, limits: &[f64], least: usize) -> usize {
    let same = |d: usize, l: f64| format!("{value:.d$}") == format!("{l:.d$}");
    (least..MOST)
        .find(|&d| limits.iter().all(|&l| l == value || !same(d, l)))
        .unwrap_or(MOST)
        .max(least)
}

/// `value` and `limit` printed with the decimals of [`apart`] (at least `least`).
pub fn versus(value: f64, limit: f64, least: usize) -> [String; 2] {
    let d = apart(value, &[limit], least);
    [format!("{value:.d$}"), format!("{limit:.d$}")]
}

/// `value` to nine significant digits: a value a file's numbers make (a difference of two
/// heights, a feed rate per minute over 60,000) prints as the file wrote it, not with the
/// float noise of that arithmetic (`0.27999999999999997`).
pub fn significant(value: f64) -> f64 {
    format!("{value:.8e}").parse().unwrap_or(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_from_a_file_prints_without_float_noise() {
        assert_eq!(format!("{}", significant(20.28 - 20.0)), "0.28");
        assert_eq!(
            format!("{}", significant(1000.0 / 60_000.0)),
            "0.0166666667"
        );
        assert_eq!(format!("{}", significant(1e-12)), "0.000000000001");
        assert!(significant(f64::NAN).is_nan());
    }

    #[test]
    fn values_that_print_alike_get_the_decimals_that_tell_them_apart() {
        // The corridor's message: 0.0647 m from a wall where 0.065 m is needed.
        assert_eq!(versus(0.0647, 0.065, 3), ["0.0647", "0.0650"]);
        assert_eq!(versus(0.064_999_7, 0.065, 3), ["0.0649997", "0.0650000"]);
        // Already apart at the usual count: unchanged.
        assert_eq!(versus(0.061, 0.065, 3), ["0.061", "0.065"]);
        assert_eq!(apart(-1.7463, &[-1.7453, 2.3562], 4), 4);
        // Against the nearer bound of an interval.
        assert_eq!(apart(2.356_24, &[-1.7453, 2.356_194], 4), 5);
        // Equal values stay at the usual count: nothing to tell apart.
        assert_eq!(versus(0.065, 0.065, 3), ["0.065", "0.065"]);
    }

    #[test]
    fn the_printed_value_stays_on_its_side_of_the_limit() {
        for (i, v) in (0..2000).map(|i| (i, 0.064 + i as f64 * 1.3e-6)) {
            let [a, b] = versus(v, 0.065, 3);
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert_eq!(a.partial_cmp(&b), v.partial_cmp(&0.065), "{i}: {v}");
        }
        // Two neighbouring floats near a millimetre still differ.
        let v = 1e-3_f64;
        let w = f64::from_bits(v.to_bits() + 1);
        let [a, b] = versus(w, v, 1);
        assert_ne!(a, b);
    }
}

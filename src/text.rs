//! How figures are printed where a person reads them: a number in a
//! message as it was typed, and a figure that has no value.

/// What text tables print for a figure that has no value (a mean over no
/// steps or no successful trials). JSON writes null and CSV files leave the
/// cell empty.
pub const NO_VALUE: &str = "n/a";

/// `x` with `decimals` decimals, or [`NO_VALUE`].
pub fn value(x: Option<f64>, decimals: usize) -> String {
    x.map(|v| format!("{v:.decimals$}")).unwrap_or_else(|| NO_VALUE.to_string())
}

/// A number for an error message, in the shortest text that reads back to
/// it: what the user typed for `0.93`, `-2` or `1e308` (plain decimals
/// would spell the last one out in 309 digits), whatever the notation.
pub fn number(x: f64) -> String {
    let plain = x.to_string();
    // Plain decimals up to the length of a full-precision f64; beyond that
    // the exponent form, which Rust also prints as the shortest round trip.
    if plain.len() <= 20 {
        plain
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_and_stay_short() {
        for (x, text) in [(1e308, "1e308"), (0.93, "0.93"), (-2.0, "-2"), (1e-300, "1e-300"), (2.5e-7, "0.00000025")] {
            assert_eq!(number(x), text);
            assert_eq!(number(x).parse::<f64>().unwrap(), x);
        }
        assert_eq!(number(f64::MAX).parse::<f64>().unwrap(), f64::MAX);
        assert!(number(f64::MAX).len() < 30, "{}", number(f64::MAX));
        assert_eq!(number(f64::INFINITY), "inf");
        assert_eq!(value(None, 3), "n/a");
        assert_eq!(value(Some(1.23456), 2), "1.23");
    }
}

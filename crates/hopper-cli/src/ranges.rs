//! Value lists on the command line: `start:stop:step` (inclusive) or `a,b,c`.

use crate::error::{CliError, CliResult};

/// Most values one range or list may hold.
const MAX_VALUES: usize = 1_000_000;

/// Parses a range or list given to `flag`; every value must be finite.
pub fn parse_values(flag: &str, text: &str) -> CliResult<Vec<f64>> {
    let bad = |why: &str| CliError::input(format!("{flag} {text:?}: {why}"));
    let num = |s: &str| -> CliResult<f64> {
        let v: f64 = s.trim().parse().map_err(|_| bad(&format!("{:?} is not a number", s.trim())))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(&format!("{v} is not finite")))
        }
    };
    if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("a range is start:stop:step"));
        }
        let (start, stop, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if step <= 0.0 {
            return Err(bad("the step must be > 0"));
        }
        if stop < start {
            return Err(bad("stop is below start"));
        }
        // Counted in floating point first: a tiny step gives a count no integer holds.
        let count = ((stop - start) / step + 1e-9).floor() + 1.0;
        if count > MAX_VALUES as f64 {
            return Err(bad(&format!("{count:.2e} values, more than {MAX_VALUES}")));
        }
        // Computed from the index, not accumulated, so 1.5:3.5:0.05 ends exactly at 3.5.
        let values: Vec<f64> = (0..count as usize).map(|i| round12(start + step * i as f64)).collect();
        if values.windows(2).any(|w| w[1] <= w[0]) {
            return Err(bad("the step is too small to tell the values apart (12 decimals)"));
        }
        Ok(values)
    } else {
        let v: Vec<f64> = text.split(',').map(num).collect::<CliResult<_>>()?;
        if v.len() > MAX_VALUES {
            return Err(bad(&format!("{} values, more than {MAX_VALUES}", v.len())));
        }
        Ok(v)
    }
}

/// Rounds to 12 decimals so that grid values print as typed (0.1 + 0.2 → 0.3).
fn round12(v: f64) -> f64 {
    (v * 1e12).round() / 1e12
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_inclusive_and_lists_parse() {
        assert_eq!(parse_values("--omega", "1.5:3.5:0.05").unwrap().len(), 41);
        assert_eq!(*parse_values("--omega", "1.5:3.5:0.05").unwrap().last().unwrap(), 3.5);
        assert_eq!(parse_values("--xdot", "0,0.2,0.4").unwrap(), vec![0.0, 0.2, 0.4]);
        assert_eq!(parse_values("--y0", "0.01:0.10:0.0025").unwrap().len(), 37);
    }

    #[test]
    fn malformed_ranges_name_the_flag() {
        for bad in ["1:2", "1:2:0", "2:1:0.1", "a,b", "1:2:x", "nan", "", "1.5:3.5:1e-300", "1:1.00000001:1e-13"] {
            let e = parse_values("--omega", bad).unwrap_err();
            assert!(e.message.contains("--omega"), "{bad}: {}", e.message);
            assert_eq!(e.code, 2);
        }
    }
}

//! Limits on what one request may ask for, checked before the work starts, so that a typo in a
//! range or a rate is refused with its size instead of filling the memory hours later.

use crate::error::CoreError;

/// Largest result one request may hold in memory while its document is built, bytes (4 GiB).
pub const MAX_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;

/// Most motor cycles one fixed-frequency sweep may simulate (about a day on one core).
pub const MAX_SWEEP_CYCLES: f64 = 1e8;

/// Largest input file (a robot, terrain, learner, policy or campaign file) a command reads,
/// bytes (256 MiB).
pub const MAX_INPUT_BYTES: u64 = 256 << 20;

/// Most simulated time one episode may ask for, s (about 28 hours of hopping: 100000 cycles
/// at 1 Hz). Every path checks it: a policy's frequencies, a learner's slowest action over
/// `max_cycles`, a linear policy's lowest frequency, and each cycle as an episode begins it.
pub const MAX_EPISODE_S: f64 = 1e5;

/// Bytes of one Q value of a feedback table: 8 in memory and about 24 in a checkpoint's text.
pub const Q_VALUE_BYTES: f64 = 32.0;

/// Refuses an episode of `seconds` of simulated time above [`MAX_EPISODE_S`]; `what` names
/// the request and `how` says where the time comes from (`50 cycles at 1e-300 Hz`).
pub fn check_episode_time(what: &str, seconds: f64, how: &str) -> Result<(), CoreError> {
    // A NaN time is refused too.
    if seconds.is_nan() || seconds > MAX_EPISODE_S {
        return Err(CoreError::TooLarge {
            what: what.into(),
            size: format!("{} s of simulated time ({how})", approx(seconds)),
            limit: format!("{} s per episode", approx(MAX_EPISODE_S)),
        });
    }
    Ok(())
}

/// Most worker threads a command or a call may start.
pub const MAX_JOBS: usize = 256;

/// Bytes of one trajectory sample: 12 values in the arrays, in the JSON tree and in its text.
pub const SAMPLE_BYTES: f64 = 700.0;

/// Bytes of one motor cycle's record, with its JSON tree and text.
pub const CYCLE_BYTES: f64 = 1000.0;

/// Bytes of one motor cycle's events (about eight, each with its state), with JSON and text.
pub const CYCLE_EVENTS_BYTES: f64 = 4000.0;

/// Bytes of one return-map or fixed-point row: the row, its JSON tree and its text.
pub const ROW_BYTES: f64 = 1000.0;

/// Bytes of one campaign episode with `max_cycles` leg steps: distance, steps, outcome and actions
/// in the run, and in the document's text.
pub fn episode_bytes(max_cycles: usize) -> f64 {
    150.0 + 4.0 * max_cycles as f64
}

/// An estimate as messages print it: whole below a million, else three significant digits.
fn approx(v: f64) -> String {
    if v < 1e6 {
        format!("{v:.0}")
    } else {
        format!("{v:.2e}")
    }
}

/// Refuses `count` items (`unit`) of `bytes_each` bytes each when together they exceed
/// [`MAX_BYTES`]; `what` names the request.
pub fn check_memory(what: &str, count: f64, unit: &str, bytes_each: f64) -> Result<(), CoreError> {
    let bytes = count * bytes_each;
    if bytes > MAX_BYTES {
        return Err(CoreError::TooLarge {
            what: what.into(),
            size: format!("{} {unit} (about {} bytes)", approx(count), approx(bytes)),
            limit: "4 GiB".into(),
        });
    }
    Ok(())
}

/// Refuses a sweep of `omegas` frequencies × `cycles` motor cycles above [`MAX_SWEEP_CYCLES`].
pub fn check_sweep(omegas: usize, cycles: usize) -> Result<(), CoreError> {
    let total = omegas as f64 * cycles as f64;
    if total > MAX_SWEEP_CYCLES {
        return Err(CoreError::TooLarge {
            what: "sweep".into(),
            size: format!("{} motor cycles ({omegas} frequencies × {cycles} cycles)", approx(total)),
            limit: format!("{} motor cycles", approx(MAX_SWEEP_CYCLES)),
        });
    }
    Ok(())
}

/// Refuses a thread count above [`MAX_JOBS`] (or 0); `name` is the flag or argument.
pub fn check_jobs(name: &str, jobs: usize) -> Result<(), CoreError> {
    if jobs == 0 || jobs > MAX_JOBS {
        return Err(CoreError::invalid(name, jobs, &format!("must be in 1..={MAX_JOBS} threads")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_above_the_limit_are_refused_naming_size_and_limit() {
        assert!(check_memory("grid", 1e6, "points", ROW_BYTES).is_ok());
        let e = check_memory("return map", 1e9, "points", ROW_BYTES).unwrap_err();
        assert!(matches!(e, CoreError::TooLarge { .. }));
        let msg = e.to_string();
        assert!(msg.contains("1.00e9 points") && msg.contains("4 GiB"), "{msg}");
        assert!(check_jobs("--jobs", 10_000).unwrap_err().to_string().contains("10000"));
        assert!(check_jobs("--jobs", 0).is_err() && check_jobs("--jobs", 2).is_ok());
        assert!(check_episode_time("episode", 37_037.0, "100000 cycles at 2.7 Hz").is_ok());
        let msg = check_episode_time("episode", 5e301, "50 cycles at 1e-300 Hz").unwrap_err().to_string();
        assert!(msg.contains("5.00e301 s") && msg.contains("1e-300 Hz") && msg.contains("100000 s"), "{msg}");
    }
}

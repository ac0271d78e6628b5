//! The progress lines' time estimate: elapsed and the time left at the rate so far.

use std::time::Duration;

/// `, 12 s, about 40 s left` after `done` of `total` units in `elapsed`; `, 12 s` before the
/// first unit or once all are done (no rate to go on, or nothing left).
pub fn eta(elapsed: Duration, done: usize, total: usize) -> String {
    let spent = elapsed.as_secs_f64();
    let mut s = format!(", {}", human(spent));
    if done > 0 && done < total {
        let left = spent * (total - done) as f64 / done as f64;
        s.push_str(&format!(", about {} left", human(left)));
    }
    s
}

/// `7 s`, `2 min 05 s`, `1 h 03 min`.
fn human(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_is_the_rate_so_far_and_absent_without_one() {
        let d = Duration::from_secs;
        assert_eq!(eta(d(10), 1, 5), ", 10 s, about 40 s left");
        assert_eq!(eta(d(10), 0, 5), ", 10 s");
        assert_eq!(eta(d(10), 5, 5), ", 10 s");
        assert_eq!(eta(d(125), 1, 2), ", 2 min 05 s, about 2 min 05 s left");
        assert_eq!(eta(d(3600), 1, 2), ", 1 h 00 min, about 1 h 00 min left");
    }
}

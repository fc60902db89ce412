//! Timing of repeated runs: process CPU time, the min/median/max of repeats, and the machine and load they ran on.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

use serde::Serialize;

/// User + system CPU time of this process so far (s; every thread, rayon's included,
/// also threads that have ended). NaN where `getrusage` is not available.
pub fn process_cpu_s() -> f64 {
    #[cfg(unix)]
    {
        let mut u = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: getrusage fills the struct it is given; RUSAGE_SELF is always valid.
        let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, u.as_mut_ptr()) };
        if rc != 0 {
            return f64::NAN;
        }
        // SAFETY: getrusage returned 0, so the struct is initialised.
        let u = unsafe { u.assume_init() };
        let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        tv(u.ru_utime) + tv(u.ru_stime)
    }
    #[cfg(not(unix))]
    {
        f64::NAN
    }
}

/// Process CPU time and wall time of one call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed {
    /// Process CPU time (user + system, s).
    pub cpu_s: f64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Runs `f` and measures the process CPU time and the wall time it took.
pub fn measure<T>(f: impl FnOnce() -> T) -> (T, Timed) {
    let cpu0 = process_cpu_s();
    let t0 = Instant::now();
    let v = f();
    let wall_s = t0.elapsed().as_secs_f64();
    (v, Timed { cpu_s: process_cpu_s() - cpu0, wall_s })
}

/// Minimum, median and maximum of repeated measurements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Least value (the timing to compare: the least disturbed repeat).
    pub min: f64,
    /// Median (mean of the two middle values for an even count).
    pub median: f64,
    /// Largest value.
    pub max: f64,
}

impl Spread {
    /// The spread of the samples; `None` when there are none or one is not finite.
    pub fn of(samples: &[f64]) -> Option<Spread> {
        if samples.is_empty() || samples.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
        Some(Spread { min: s[0], median, max: s[n - 1] })
    }

    /// All NaN: no measurement.
    pub fn none() -> Spread {
        Spread { min: f64::NAN, median: f64::NAN, max: f64::NAN }
    }

    /// (max − min) / min: the relative spread of the repeats.
    pub fn relative(&self) -> f64 {
        (self.max - self.min) / self.min
    }
}

/// Whether every repeat gave bit-for-bit the same values (a deterministic run does);
/// each entry is the values of one repeat (errors, steps as f64).
pub fn identical(repeats: &[Vec<f64>]) -> bool {
    repeats
        .windows(2)
        .all(|w| w[0].len() == w[1].len() && w[0].iter().zip(&w[1]).all(|(a, b)| a.to_bits() == b.to_bits()))
}

/// The 1-, 5- and 15-minute load averages (/proc/loadavg; NaN where unreadable).
pub fn load_average() -> [f64; 3] {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let mut it = text.split_whitespace().map(|v| v.parse::<f64>().unwrap_or(f64::NAN));
    [(); 3].map(|_| it.next().unwrap_or(f64::NAN))
}

/// The machine and the load a sweep ran on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    /// CPU model (first "model name" of /proc/cpuinfo).
    pub cpu_model: String,
    /// Logical CPUs listed in /proc/cpuinfo (0 where unreadable).
    pub logical_cpus: usize,
    /// CPUs this process may use (`std::thread::available_parallelism`).
    pub available_parallelism: usize,
    /// Load averages (1, 5, 15 min) at the start.
    pub load_start: [f64; 3],
    /// Load averages at the end (NaN until [`Machine::finish`]).
    pub load_end: [f64; 3],
    /// Start (UTC, "YYYY-MM-DD HH:MM:SS UTC").
    pub started_utc: String,
}

impl Machine {
    /// Reads the machine and the load now.
    pub fn now() -> Machine {
        let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu_model = info
            .lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map_or_else(|| "unknown".to_string(), |(_, v)| v.trim().to_string());
        let logical_cpus = info.lines().filter(|l| l.starts_with("processor")).count();
        Machine {
            cpu_model,
            logical_cpus,
            available_parallelism: std::thread::available_parallelism().map_or(0, |n| n.get()),
            load_start: load_average(),
            load_end: [f64::NAN; 3],
            started_utc: utc_string(SystemTime::now()),
        }
    }

    /// Records the load at the end.
    pub fn finish(&mut self) {
        self.load_end = load_average();
    }

    /// One line: model, CPUs, date and load at the start (and at the end once finished).
    pub fn describe(&self) -> String {
        let l = |a: &[f64; 3]| format!("{:.2} {:.2} {:.2}", a[0], a[1], a[2]);
        let end = if self.load_end[0].is_nan() { String::new() } else { format!(", {} at the end", l(&self.load_end)) };
        format!(
            "{} ({} logical CPUs, {} available to the process); started {}; load average (1/5/15 min) {} at the start{end}",
            self.cpu_model,
            self.logical_cpus,
            self.available_parallelism,
            self.started_utc,
            l(&self.load_start),
        )
    }
}

/// A time as "YYYY-MM-DD HH:MM:SS UTC" (proleptic Gregorian calendar).
pub fn utc_string(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // days since 1970-01-01 to a civil date (H. Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn spread_of_odd_and_even_counts() {
        assert_eq!(Spread::of(&[3.0, 1.0, 2.0]), Some(Spread { min: 1.0, median: 2.0, max: 3.0 }));
        assert_eq!(Spread::of(&[4.0, 1.0, 2.0, 10.0]), Some(Spread { min: 1.0, median: 3.0, max: 10.0 }));
        assert_eq!(Spread::of(&[5.0]), Some(Spread { min: 5.0, median: 5.0, max: 5.0 }));
        assert_eq!(Spread::of(&[]), None);
        assert_eq!(Spread::of(&[1.0, f64::NAN]), None);
        assert_eq!(Spread::of(&[2.0, 3.0]).unwrap().relative(), 0.5);
    }

    #[test]
    fn identical_repeats_are_bitwise_equal() {
        assert!(identical(&[vec![0.1, 2.0], vec![0.1, 2.0], vec![0.1, 2.0]]));
        assert!(identical(&[vec![0.1]]));
        assert!(identical(&[]));
        assert!(!identical(&[vec![0.1, 2.0], vec![0.100_000_000_000_001, 2.0]]));
        assert!(!identical(&[vec![0.1, 2.0], vec![0.1]]));
        assert!(identical(&[vec![f64::NAN], vec![f64::NAN]]));
    }

    #[test]
    fn cpu_time_counts_busy_threads() {
        let (_, t) = measure(|| {
            std::thread::scope(|s| {
                for _ in 0..2 {
                    s.spawn(|| {
                        let t0 = Instant::now();
                        let mut x = 1.0f64;
                        while t0.elapsed() < Duration::from_millis(100) {
                            x = std::hint::black_box(x * 1.000_000_1);
                        }
                    });
                }
            });
        });
        assert!(t.cpu_s > 0.05, "CPU {} s of two busy threads for 0.1 s", t.cpu_s);
        assert!(t.wall_s >= 0.1);
        // other tests of this process may run meanwhile, so only the lower bounds hold
        let (_, idle) = measure(|| std::thread::sleep(Duration::from_millis(50)));
        assert!(idle.cpu_s >= 0.0 && idle.wall_s >= 0.05, "sleeping: {idle:?}");
    }

    #[test]
    fn dates_and_machine() {
        assert_eq!(utc_string(UNIX_EPOCH), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc_string(UNIX_EPOCH + Duration::from_secs(951_782_400 + 3661)), "2000-02-29 01:01:01 UTC");
        assert_eq!(utc_string(UNIX_EPOCH + Duration::from_secs(1_798_761_599)), "2026-12-31 23:59:59 UTC");
        let mut m = Machine::now();
        assert!(!m.describe().contains("at the end"));
        m.finish();
        assert!(m.available_parallelism >= 1);
        assert!(m.describe().contains("at the start") && m.describe().contains("at the end"));
    }
}

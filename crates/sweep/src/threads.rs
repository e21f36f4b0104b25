//! Worker thread pools with the thread count checked in one place for every entry point (the
//! CLI's `--threads`, `RAYON_NUM_THREADS`, Python's `threads=`): a count out of range is an
//! input error naming its source, never a thread that fails to start or a hung process.

use crate::SweepError;

/// The most worker threads a pool may have: far more than any machine's cores, few enough
/// that their stacks always fit in memory.
pub const MAX_THREADS: usize = 4096;

/// The environment variable rayon reads for its default thread count.
pub const ENV: &str = "RAYON_NUM_THREADS";

/// A pool of `threads` workers, `field` naming where the count came from (e.g. `--threads`);
/// without a count, `RAYON_NUM_THREADS` (checked the same way) or one per core.
pub fn pool(threads: Option<usize>, field: &str) -> Result<rayon::ThreadPool, SweepError> {
    let env = std::env::var_os(ENV).map(|v| v.to_string_lossy().into_owned());
    let (count, source) = match threads {
        Some(n) => (checked(&n.to_string(), field, false)?, field),
        None => match env.as_deref() {
            Some(v) => (checked(v, ENV, true)?, ENV),
            None => (0, ENV),
        },
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(count)
        .build()
        .map_err(|e| SweepError::spec(source, format!("= {count}: cannot start the threads: {e}")))
}

/// "1 thread" or "n threads", as a banner says it.
pub fn counted(n: usize) -> String {
    if n == 1 {
        "1 thread".into()
    } else {
        format!("{n} threads")
    }
}

/// The thread count `text` from `field`, checked against 1..=[`MAX_THREADS`]; 0 means one per
/// core where `zero_is_all` (rayon's reading of `RAYON_NUM_THREADS`; an empty value too).
fn checked(text: &str, field: &str, zero_is_all: bool) -> Result<usize, SweepError> {
    let t = text.trim();
    if zero_is_all && (t.is_empty() || t == "0") {
        return Ok(0);
    }
    match t.parse::<usize>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        _ => {
            let shown: String = t.chars().take(24).collect();
            let more = if t.chars().count() > 24 { "…" } else { "" };
            // A variable's text is quoted (it may be anything); a flag's count is a number.
            let (value, all) = if zero_is_all {
                (format!("'{shown}{more}'"), " (0 or unset: one per core)")
            } else {
                (shown, "")
            };
            Err(SweepError::spec(
                field,
                format!(
                    "= {value} is out of range: must be a whole number in 1..={MAX_THREADS}{all}"
                ),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_count_outside_one_to_the_maximum_names_its_source_and_range() {
        for text in ["0", "4097"] {
            let e = checked(text, "--threads", false)
                .err()
                .map(|e| e.to_string());
            let e = e.unwrap_or_default();
            assert_eq!(
                e,
                format!("--threads = {text} is out of range: must be a whole number in 1..=4096")
            );
        }
        for text in ["100000", "-3", "abc", "1e3"] {
            let e = checked(text, ENV, true).err().map(|e| e.to_string());
            let e = e.unwrap_or_default();
            assert!(
                e.starts_with(&format!("RAYON_NUM_THREADS = '{text}' is out of range")),
                "{e}"
            );
            assert!(e.ends_with("1..=4096 (0 or unset: one per core)"), "{e}");
        }
        let long = "9".repeat(200);
        let e = checked(&long, ENV, true)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.len() < 160, "{e}");
    }

    #[test]
    fn counts_in_range_pass_and_zero_means_every_core_only_for_the_environment() {
        assert_eq!(checked("1", "--threads", false).ok(), Some(1));
        assert_eq!(checked(" 4096 ", ENV, true).ok(), Some(4096));
        assert_eq!(checked("0", ENV, true).ok(), Some(0));
        assert_eq!(checked("", ENV, true).ok(), Some(0));
        assert!(checked("0", "--threads", false).is_err());
    }

    #[test]
    fn a_pool_has_the_count_asked_for() {
        let p = pool(Some(3), "--threads").map(|p| p.current_num_threads());
        assert_eq!(p.ok(), Some(3));
        assert!(pool(Some(MAX_THREADS + 1), "--threads").is_err());
    }
}

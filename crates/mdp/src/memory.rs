//! This machine's memory as Linux reports it in `/proc`: what a solve may use (the default
//! memory limit) and what this process has used (the peak the solve and shard reports give).
//! Elsewhere, or when `/proc` cannot be read, the answers are `None`.

/// The memory available for new work (`MemAvailable` of `/proc/meminfo`), in bytes.
pub fn available_bytes() -> Option<u64> {
    proc_kb("/proc/meminfo", "MemAvailable:")
}

/// This process's peak resident memory (`VmHWM` of `/proc/self/status`), in bytes.
pub fn peak_resident_bytes() -> Option<u64> {
    proc_kb("/proc/self/status", "VmHWM:")
}

/// The peak resident memory as the reports print it: `1.23 GiB`, or `unknown`.
pub fn peak_resident_text() -> String {
    peak_resident_bytes().map_or("unknown".to_string(), |b| format!("{:.2} GiB", gib(b)))
}

/// Bytes as GiB.
pub fn gib(bytes: u64) -> f64 {
    bytes as f64 / (1u64 << 30) as f64
}

/// A `/proc` field in kB, as bytes.
fn proc_kb(file: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(file).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line[key.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linux_process_knows_its_peak_and_the_available_memory() {
        let peak = peak_resident_bytes().expect("VmHWM on Linux");
        assert!(peak > 0);
        assert!(peak_resident_text().ends_with(" GiB"));
        assert!(available_bytes().expect("MemAvailable on Linux") > 0);
        assert_eq!(gib(3 << 29), 1.5);
    }
}

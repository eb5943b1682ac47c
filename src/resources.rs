//! What the machine can hold: memory (from `/proc/meminfo`), disk space (`statvfs`) and a cap
//! on threads.
//!
//! Inputs are checked against these before anything is allocated, so that a config
//! the machine cannot hold is refused with an error naming the field, instead of an
//! allocation failure that aborts the process.

/// The machine's memory, bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Memory {
    /// `MemAvailable`: what can be allocated now without swapping.
    pub available: u64,
    /// `MemTotal`: all of the machine's RAM.
    pub total: u64,
}

/// The machine's memory, or `None` where `/proc/meminfo` cannot be read (then no check is made).
pub fn memory() -> Option<Memory> {
    parse_meminfo(&std::fs::read_to_string("/proc/meminfo").ok()?)
}

fn parse_meminfo(text: &str) -> Option<Memory> {
    let field = |name: &str| {
        let line = text.lines().find(|l| l.starts_with(name))?;
        let kb: u64 = line[name.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
        Some(kb.saturating_mul(1024))
    };
    Some(Memory { available: field("MemAvailable:")?, total: field("MemTotal:")? })
}

/// Why `need` bytes (for `what`, e.g. "the replay buffer (…)") cannot be held, or `None` when
/// they can (or the memory is unknown).
///
/// Refused only above the machine's total RAM: buffers are zeroed lazily by the OS, so a run
/// that needs more than is free right now may still fit as other processes end.
pub fn exceeds_memory(need: u64, what: &str) -> Option<String> {
    let mem = memory()?;
    (need > mem.total).then(|| {
        format!(
            "{what} would need about {}; this machine has {} of RAM ({} available now)",
            bytes(need),
            bytes(mem.total),
            bytes(mem.available)
        )
    })
}

/// Bytes an unprivileged process may still write on the filesystem holding `path` (the nearest
/// existing ancestor), or `None` where that cannot be asked.
pub fn disk_available(path: &std::path::Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let dir = path.ancestors().find(|p| p.exists())?;
    let dir = if dir.as_os_str().is_empty() { std::path::Path::new(".") } else { dir };
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `c` is a valid NUL-terminated path and `st` a buffer statvfs fills on success.
    let rc = unsafe { libc::statvfs(c.as_ptr(), st.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it wrote the struct.
    let st = unsafe { st.assume_init() };
    // The fields are u64 on 64-bit Linux, narrower elsewhere.
    #[allow(clippy::unnecessary_cast)]
    Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

/// `n` bytes for a person: `512.0 MB`, `257.8 GB`, `1.6e8 TB`.
pub fn bytes(n: u64) -> String {
    let n = n as f64;
    match n {
        n if n < 1e6 => format!("{:.1} kB", n / 1e3),
        n if n < 1e9 => format!("{:.1} MB", n / 1e6),
        n if n < 1e12 => format!("{:.1} GB", n / 1e9),
        n if n < 1e15 => format!("{:.1} TB", n / 1e12),
        n => format!("{:.1e} TB", n / 1e12),
    }
}

/// Most threads a config may ask for: 8 per core (beyond that, threads only contend).
pub fn max_threads() -> usize {
    8 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_is_read_in_bytes() {
        let text = "MemTotal:       24000000 kB\nMemFree:         1000 kB\nMemAvailable:   22000000 kB\n";
        assert_eq!(parse_meminfo(text), Some(Memory { available: 22_000_000 * 1024, total: 24_000_000 * 1024 }));
        assert_eq!(parse_meminfo("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn disk_space_is_asked_of_the_nearest_existing_directory() {
        let here = disk_available(std::path::Path::new(".")).expect("statvfs of the working directory");
        assert!(here > 0);
        // A run directory not created yet is on the filesystem of its parent.
        let unborn = disk_available(std::path::Path::new("./no/such/run/yet")).unwrap();
        assert!(unborn > 0 && unborn.abs_diff(here) < here / 10 + (1 << 30), "{unborn} against {here}");
    }

    #[test]
    fn sizes_read_as_a_person_writes_them() {
        assert_eq!(bytes(512_000_000), "512.0 MB");
        assert_eq!(bytes(257_800_000_000), "257.8 GB");
        assert_eq!(bytes(160_000_000_000_000_000), "1.6e5 TB");
    }

    #[test]
    fn more_than_the_machine_is_refused_and_a_little_is_not() {
        if memory().is_some() {
            assert!(exceeds_memory(1 << 20, "a megabyte").is_none());
            let msg = exceeds_memory(u64::MAX, "everything").unwrap();
            assert!(msg.starts_with("everything would need about") && msg.contains("of RAM"), "{msg}");
        }
        assert!(max_threads() >= 8);
    }
}

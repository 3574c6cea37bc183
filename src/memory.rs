//! Memory estimates against what the machine can give, checked before a large
//! allocation (films, images, textures, photon maps, caches) so that an
//! impossible size is a clear error naming the need, the limit and how to
//! lower it, and never an allocation abort.
//!
//! The limit is the smaller of the memory the kernel reports as available
//! (`MemAvailable` in `/proc/meminfo`) and the room left under the process's
//! address-space limit (`ulimit -v`, `Max address space` in
//! `/proc/self/limits`, less the current `VmSize`). Where neither can be read
//! (not Linux) no limit is applied beyond the callers' own size caps.
//! `CAUSTICA_MEMORY_LIMIT` (bytes, or with a K/M/G suffix) lowers the limit,
//! which the tests use to exercise the error on any machine.

use std::fmt::Write as _;

/// One GiB.
const GIB: f64 = (1u64 << 30) as f64;

/// Bytes as "6.0 GiB" / "512.0 MiB".
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= GIB {
        format!("{:.1} GiB", b / GIB)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, mul) = match s.as_bytes().last()? {
        b'k' | b'K' => (&s[..s.len() - 1], 1u64 << 10),
        b'm' | b'M' => (&s[..s.len() - 1], 1 << 20),
        b'g' | b'G' => (&s[..s.len() - 1], 1 << 30),
        _ => (s, 1),
    };
    num.trim().parse::<u64>().ok()?.checked_mul(mul)
}

/// A `key:   value kB` field of a `/proc` status file, in bytes.
fn proc_kb(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let v = line[key.len()..].trim().trim_end_matches("kB").trim();
    v.parse::<u64>().ok()?.checked_mul(1024)
}

/// The room left under `ulimit -v`, if one is set.
fn address_space_room() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    let soft = line["Max address space".len()..]
        .split_whitespace()
        .next()?;
    let limit: u64 = soft.parse().ok()?; // "unlimited" does not parse
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let used = proc_kb(&status, "VmSize:").unwrap_or(0);
    Some(limit.saturating_sub(used))
}

/// Bytes that a new allocation can have, with where the figure comes from.
pub fn available() -> Option<(u64, &'static str)> {
    let mut best: Option<(u64, &'static str)> = None;
    let mut take = |v: Option<u64>, what: &'static str| {
        if let Some(v) = v {
            if best.is_none_or(|(b, _)| v < b) {
                best = Some((v, what));
            }
        }
    };
    take(
        std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|t| proc_kb(&t, "MemAvailable:")),
        "available memory (MemAvailable)",
    );
    take(
        address_space_room(),
        "room under the address-space limit (ulimit -v)",
    );
    take(
        std::env::var("CAUSTICA_MEMORY_LIMIT")
            .ok()
            .and_then(|v| parse_size(&v)),
        "CAUSTICA_MEMORY_LIMIT",
    );
    best
}

/// A memory need, built up from named parts for the message.
#[derive(Clone, Debug, Default)]
pub struct Need {
    parts: Vec<(String, u64)>,
}

impl Need {
    /// An empty need.
    pub fn new() -> Need {
        Need::default()
    }

    /// Add `count` items of `bytes_each` for `what` (saturating).
    pub fn add(mut self, what: impl Into<String>, count: u64, bytes_each: u64) -> Need {
        self.parts
            .push((what.into(), count.saturating_mul(bytes_each)));
        self
    }

    /// The sum of the parts' bytes (saturating).
    pub fn total(&self) -> u64 {
        self.parts
            .iter()
            .fold(0u64, |a, (_, b)| a.saturating_add(*b))
    }

    /// Refuse the need if it exceeds the available memory. `what` names the
    /// allocation ("the film"), `lower` says how to reduce it.
    pub fn check(&self, what: &str, lower: &str) -> Result<(), String> {
        let Some((limit, source)) = available() else {
            return Ok(());
        };
        check_against(self, what, lower, limit, source)
    }
}

fn check_against(
    need: &Need,
    what: &str,
    lower: &str,
    limit: u64,
    source: &str,
) -> Result<(), String> {
    let total = need.total();
    if total <= limit {
        return Ok(());
    }
    let mut detail = String::new();
    for (i, (name, b)) in need.parts.iter().enumerate() {
        let _ = write!(
            detail,
            "{}{name} {}",
            if i == 0 { "" } else { ", " },
            human(*b)
        );
    }
    Err(format!(
        "{what} needs about {} ({detail}) but only {} is free ({source}); {lower}",
        human(total),
        human(limit)
    ))
}

/// Read a file that a scene names (a mesh, a curve file, an image) whole:
/// refused, as an [`std::io::Error`] whose message says why, when it is not
/// a regular file (a device such as `/dev/zero`, a FIFO or a directory,
/// whose reading would never end or would block) or when its length, as
/// the file system reports it, exceeds the memory available; otherwise at
/// most that many bytes are read, so a file that grows while it is read
/// cannot outgrow the check.
pub fn read_regular_file(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    // The type before the open: opening a FIFO blocks until a writer comes.
    if !std::fs::metadata(path)?.is_file() {
        return Err(std::io::Error::other(
            "not a regular file (a device, a pipe or a directory), so it is not read",
        ));
    }
    let f = std::fs::File::open(path)?;
    let len = f.metadata()?.len();
    Need::new()
        .add("the file's bytes", len, 1)
        .check("reading the file", "use a smaller file")
        .map_err(std::io::Error::other)?;
    let mut bytes = Vec::with_capacity(usize::try_from(len).map_err(std::io::Error::other)?);
    f.take(len).read_to_end(&mut bytes)?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("4096"), Some(4096));
        assert_eq!(parse_size("3K"), Some(3072));
        assert_eq!(parse_size("2G"), Some(2 << 30));
        assert_eq!(parse_size("x"), None);
        assert_eq!(parse_size("99999999999999999999G"), None);
    }

    #[test]
    fn the_error_names_the_need_the_limit_and_the_remedy() {
        let n = Need::new()
            .add("sums", 1 << 28, 24)
            .add("image", 1 << 28, 12);
        assert_eq!(n.total(), 9 << 30);
        let e = check_against(&n, "the film", "lower the resolution", 4 << 30, "test").unwrap_err();
        assert!(e.contains("9.0 GiB") && e.contains("4.0 GiB"), "{e}");
        assert!(
            e.contains("sums 6.0 GiB") && e.contains("lower the resolution"),
            "{e}"
        );
        assert!(check_against(&n, "the film", "", 10 << 30, "test").is_ok());
        // Saturating: an absurd count is refused, not wrapped to a small need.
        let huge = Need::new().add("x", u64::MAX, 8);
        assert_eq!(huge.total(), u64::MAX);
    }

    #[test]
    fn this_machine_reports_a_limit() {
        if cfg!(target_os = "linux") {
            let (b, _) = available().expect("linux has /proc/meminfo");
            assert!(b > 0);
        }
    }

    #[test]
    fn a_device_or_a_directory_is_refused_and_a_file_is_read() {
        for p in ["/dev/zero", "/dev/null", "/"] {
            let p = std::path::Path::new(p);
            if p.exists() {
                let e = read_regular_file(p).unwrap_err().to_string();
                assert!(e.contains("not a regular file"), "{}: {e}", p.display());
            }
        }
        let me = std::path::Path::new(file!());
        let me = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(me);
        assert_eq!(read_regular_file(&me).unwrap(), std::fs::read(&me).unwrap());
        // A symbolic link to a regular file is read (as scenes link their
        // meshes); one to a device is refused like the device.
        #[cfg(unix)]
        {
            let dir = std::env::temp_dir().join(format!("caustica-rrf-{}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let (to_file, to_dev) = (dir.join("mesh.ply"), dir.join("zero.ply"));
            let _ = std::fs::remove_file(&to_file);
            let _ = std::fs::remove_file(&to_dev);
            std::os::unix::fs::symlink(&me, &to_file).unwrap();
            std::os::unix::fs::symlink("/dev/zero", &to_dev).unwrap();
            let got = read_regular_file(&to_file);
            let dev = read_regular_file(&to_dev);
            std::fs::remove_dir_all(&dir).unwrap();
            assert_eq!(got.unwrap(), std::fs::read(&me).unwrap());
            assert!(dev.unwrap_err().to_string().contains("not a regular file"));
        }
    }
}

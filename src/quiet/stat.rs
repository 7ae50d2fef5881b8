//! What the machine says about itself: the busy ticks of all CPUs together (`/proc/stat`'s
//! first line), the processor's model name and identity (`/proc/cpuinfo`) and cpu0's cache
//! sizes (sysfs).

use crate::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// The machine's busy time over all CPUs since boot, in clock ticks, from the text of
/// `/proc/stat`: user, nice, system, irq, softirq and steal of the `cpu` line. Idle and
/// iowait are not busy; guest time is already inside user.
pub fn busy_ticks(proc_stat: &str) -> Result<u64> {
    let line = proc_stat
        .lines()
        .find(|l| l.split_whitespace().next() == Some("cpu"))
        .ok_or_else(|| Error::format("/proc/stat", "no `cpu` line"))?;
    let fields: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| Error::format("/proc/stat", format!("`{line}`: {e}")))?;
    if fields.len() < 8 {
        return Err(Error::format(
            "/proc/stat",
            format!("`{line}` has {} fields, not at least 8", fields.len()),
        ));
    }
    // user nice system idle iowait irq softirq steal [guest guest_nice]
    Ok([0, 1, 2, 5, 6, 7].iter().map(|&i| fields[i]).sum())
}

/// The machine's busy ticks now.
pub fn read_busy_ticks() -> Result<u64> {
    let text = std::fs::read_to_string("/proc/stat")
        .map_err(|e| Error::format("/proc/stat", e.to_string()))?;
    busy_ticks(&text)
}

/// The processor's model name from the text of `/proc/cpuinfo`; "unknown" when it has none.
pub fn cpu_model(cpuinfo: &str) -> String {
    cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown".into(), |(_, v)| v.trim().to_string())
}

/// The processor as every quiet measurement keys it: its model name, then cpuinfo's family,
/// model and stepping and the data cache sizes of `caches` (bytes by level), e.g. "AMD EPYC
/// (family 25 model 1 stepping 1; L1 32 KiB, L2 512 KiB, L3 32 MiB)". Machines of one kind
/// can report one model name ("AMD EPYC") for processors of different generations, whose rates
/// differ by half, so the name alone would set one processor's ratios beside another's.
pub fn cpu_identity(cpuinfo: &str, caches: &BTreeMap<String, u64>) -> String {
    let field = |name: &str| {
        cpuinfo
            .lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let mut parts = Vec::new();
    let numbers: Vec<String> = ["cpu family", "model", "stepping"]
        .iter()
        .filter_map(|k| field(k).map(|v| format!("{} {v}", k.trim_start_matches("cpu "))))
        .collect();
    if !numbers.is_empty() {
        parts.push(numbers.join(" "));
    }
    if !caches.is_empty() {
        let sizes: Vec<String> = caches
            .iter()
            .map(|(level, b)| format!("{level} {}", kib_or_mib(*b)))
            .collect();
        parts.push(sizes.join(", "));
    }
    let name = cpu_model(cpuinfo);
    if parts.is_empty() {
        name
    } else {
        format!("{name} ({})", parts.join("; "))
    }
}

/// Bytes as whole MiB where they divide evenly, else as KiB.
fn kib_or_mib(b: u64) -> String {
    if b >= 1 << 20 && b.is_multiple_of(1 << 20) {
        format!("{} MiB", b >> 20)
    } else {
        format!("{} KiB", b / 1024)
    }
}

/// This machine's processor identity ([`cpu_identity`] of `/proc/cpuinfo` and cpu0's caches).
pub fn this_cpu() -> String {
    cpu_identity(
        &std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default(),
        &this_cache_bytes(),
    )
}

/// Data and unified cache sizes of cpu0 by level ("L1", "L2", "L3"), bytes, from sysfs; empty
/// where sysfs does not say.
pub fn this_cache_bytes() -> BTreeMap<String, u64> {
    cache_bytes_in(Path::new("/sys/devices/system/cpu/cpu0/cache"))
}

/// Data and unified cache sizes by level from a sysfs `cache/` directory of one CPU (its
/// `index<i>/{level,type,size}` files); instruction caches are left out.
pub fn cache_bytes_in(cache: &Path) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    for i in 0..8 {
        let dir = cache.join(format!("index{i}"));
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).ok();
        let (Some(level), Some(kind), Some(size)) = (read("level"), read("type"), read("size"))
        else {
            continue;
        };
        if kind.trim() == "Instruction" {
            continue;
        }
        let size = size.trim();
        let bytes = match size.strip_suffix('K') {
            Some(k) => k.parse::<u64>().ok().map(|k| k * 1024),
            None => size
                .strip_suffix('M')
                .and_then(|m| m.parse::<u64>().ok())
                .map(|m| m << 20),
        };
        if let Some(b) = bytes {
            out.insert(format!("L{}", level.trim()), b);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A snapshot taken from a real machine's `/proc/stat`: busy is every field but idle
    /// (917190) and iowait (24716), guest fields (already in user) left out.
    #[test]
    fn busy_is_user_nice_system_irq_softirq_steal() {
        let text = "cpu  7017386 8528 473051 917190 24716 0 5295 38467 11 12\n\
                    cpu0 3508693 4264 236525 458595 12358 0 2647 19233 0 0\nintr 1 2\n";
        assert_eq!(
            busy_ticks(text).unwrap(),
            7_017_386 + 8_528 + 473_051 + 5_295 + 38_467
        );
        // The per-CPU lines are not the total.
        assert!(busy_ticks("cpu0 1 2 3 4 5 6 7 8\n").is_err());
        assert!(busy_ticks("cpu  1 2 3\n").is_err());
        assert!(busy_ticks("cpu  1 2 x 4 5 6 7 8\n").is_err());
    }

    #[test]
    fn the_model_name_is_read_from_cpuinfo() {
        let info = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC\n";
        assert_eq!(cpu_model(info), "AMD EPYC");
        assert_eq!(cpu_model(""), "unknown");
    }

    /// Two processors that report one model name get different identities from their family
    /// numbers and caches; without either the identity is the name.
    #[test]
    fn the_identity_tells_apart_processors_of_one_name() {
        let zen3 = "model name\t: AMD EPYC\ncpu family\t: 25\nmodel\t\t: 1\nstepping\t: 1\n";
        let zen5 = "model name\t: AMD EPYC\ncpu family\t: 26\nmodel\t\t: 2\nstepping\t: 1\n";
        let caches = |l1: u64| {
            BTreeMap::from([
                ("L1".to_string(), l1 << 10),
                ("L2".to_string(), 512 << 10),
                ("L3".to_string(), 32 << 20),
            ])
        };
        assert_eq!(
            cpu_identity(zen3, &caches(32)),
            "AMD EPYC (family 25 model 1 stepping 1; L1 32 KiB, L2 512 KiB, L3 32 MiB)"
        );
        assert_ne!(
            cpu_identity(zen3, &caches(32)),
            cpu_identity(zen5, &caches(48))
        );
        assert_ne!(
            cpu_identity(zen3, &caches(32)),
            cpu_identity(zen3, &caches(48))
        );
        assert_eq!(cpu_identity("model name : X\n", &BTreeMap::new()), "X");
    }

    /// Sizes are read from sysfs's files, instruction caches left out.
    #[test]
    fn cache_sizes_come_from_sysfs_files() {
        let tmp = tempfile::tempdir().unwrap();
        for (i, (level, kind, size)) in [
            ("1", "Data", "32K"),
            ("1", "Instruction", "32K"),
            ("2", "Unified", "1M"),
        ]
        .iter()
        .enumerate()
        {
            let d = tmp.path().join(format!("index{i}"));
            std::fs::create_dir_all(&d).unwrap();
            for (f, v) in [("level", level), ("type", kind), ("size", size)] {
                std::fs::write(d.join(f), format!("{v}\n")).unwrap();
            }
        }
        let got = cache_bytes_in(tmp.path());
        assert_eq!(
            got,
            BTreeMap::from([("L1".into(), 32 << 10), ("L2".into(), 1 << 20)])
        );
    }

    /// This machine's counters can be read and only grow.
    #[cfg(target_os = "linux")]
    #[test]
    fn this_machines_busy_ticks_grow() {
        let a = read_busy_ticks().unwrap();
        let b = read_busy_ticks().unwrap();
        assert!(b >= a);
    }
}

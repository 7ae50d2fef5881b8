//! What the machine says about itself: the busy ticks of all CPUs together (`/proc/stat`'s
//! first line) and the processor's model name (`/proc/cpuinfo`).

use crate::{Error, Result};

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

/// This machine's processor model name.
pub fn this_cpu_model() -> String {
    cpu_model(&std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default())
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

    /// This machine's counters can be read and only grow.
    #[cfg(target_os = "linux")]
    #[test]
    fn this_machines_busy_ticks_grow() {
        let a = read_busy_ticks().unwrap();
        let b = read_busy_ticks().unwrap();
        assert!(b >= a);
    }
}

//! How busy the machine was while a benchmark ran: the share of all CPU time that went to this process, to
//! other processes and to the hypervisor (steal), from `/proc/stat` and `/proc/self/stat` read before and
//! after. On a shared 2-core VM the same binary ran 2-4x slower in one minute than in the next; this line tells
//! a reader whether a run's timings were taken on a quiet machine.

use std::time::Instant;

/// Whole-machine CPU counters (clock ticks, summed over CPUs) and this process's CPU ticks.
#[derive(Clone, Copy, Debug)]
struct Counters {
    /// All ticks counted by /proc/stat's `cpu` line, idle and steal included.
    total: u64,
    /// Ticks the CPUs spent idle (idle + iowait).
    idle: u64,
    /// Ticks the hypervisor ran something else on our virtual CPUs.
    steal: u64,
    /// This process's user + system ticks, with those of its finished children (a peer script it ran).
    own: u64,
}

fn read_counters() -> Option<Counters> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().find(|l| l.starts_with("cpu "))?;
    let f: Vec<u64> = line.split_whitespace().skip(1).filter_map(|v| v.parse().ok()).collect();
    // user nice system idle iowait irq softirq steal [guest guest_nice: already inside user/nice]
    if f.len() < 8 {
        return None;
    }
    let own_stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces) start after the last ')': utime, stime, cutime,
    // cstime are fields 14-17 of the whole line, the 12th-15th after it.
    let rest = own_stat.rsplit_once(')')?.1;
    let g: Vec<&str> = rest.split_whitespace().collect();
    let own = (11..15).map(|i| g.get(i).and_then(|v| v.parse::<u64>().ok())).sum::<Option<u64>>()?;
    Some(Counters { total: f[..8].iter().sum(), idle: f[3] + f[4], steal: f[7], own })
}

/// A probe started before a benchmark; [`MachineProbe::finish`] summarises the machine's load since.
pub struct MachineProbe {
    start: Option<Counters>,
    t0: Instant,
}

impl MachineProbe {
    /// Reads the counters now (nothing on systems without `/proc`).
    pub fn start() -> Self {
        Self { start: read_counters(), t0: Instant::now() }
    }

    /// One line on the machine's load since [`MachineProbe::start`], or `None` without `/proc`.
    pub fn finish(&self) -> Option<String> {
        let (a, b) = (self.start?, read_counters()?);
        let total = b.total.saturating_sub(a.total).max(1) as f64;
        let pct = |ticks: u64| 100.0 * ticks as f64 / total;
        let own = b.own.saturating_sub(a.own);
        let steal = b.steal.saturating_sub(a.steal);
        let idle = b.idle.saturating_sub(a.idle);
        let busy = (b.total.saturating_sub(a.total)).saturating_sub(idle + steal);
        let others = busy.saturating_sub(own);
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let load = std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|s| s.split_whitespace().next().map(str::to_string))
            .unwrap_or_else(|| "?".into());
        Some(format!(
            "machine during the run ({:.1} s, {cpus} CPUs, load {load}): this process {:.0} %, other processes \
             {:.0} %, hypervisor steal {:.0} %, idle {:.0} % of all CPU time{}",
            self.t0.elapsed().as_secs_f64(),
            pct(own),
            pct(others),
            pct(steal),
            pct(idle),
            if pct(others) + pct(steal) > 10.0 { " (disturbed: compare only runs made side by side)" } else { "" }
        ))
    }
}

//! `--shard I/N`: a deterministic slice of an experiment's trials, so big studies run as job arrays
//! (Slurm `--array=0-(N-1)`, Kubernetes Indexed Jobs) and `dsr merge` recombines them.
//!
//! Trial `k` (0-based, in the experiment's fixed trial order) belongs to shard `k mod N`. Indices are 0-based
//! like `SLURM_ARRAY_TASK_ID` and `JOB_COMPLETION_INDEX`.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One slice of an experiment: shard `index` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The whole experiment in one shard.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether trial `k` (0-based, in the experiment's trial order) runs in this shard.
    pub fn selects(&self, k: usize) -> bool {
        k % self.count == self.index
    }

    /// The trial indices `0..n` this shard runs, in order.
    pub fn trials(&self, n: usize) -> impl Iterator<Item = usize> + '_ {
        (0..n).filter(move |&k| self.selects(k))
    }
}

impl Default for Shard {
    fn default() -> Self {
        Shard::ALL
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Parses `I/N` with `0 <= I < N`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (i, n) = s.split_once('/').ok_or_else(|| format!("shard `{s}`: expected I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("shard `{s}`: index `{i}` is not a non-negative integer"))?;
        let count: usize =
            n.trim().parse().map_err(|_| format!("shard `{s}`: count `{n}` is not a positive integer"))?;
        if count == 0 {
            return Err(format!("shard `{s}`: the count must be at least 1"));
        }
        if index >= count {
            return Err(format!("shard `{s}`: the index must be below the count (0-based, 0..{count})"));
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_trials() {
        let n = 23;
        let mut seen = vec![0; n];
        for index in 0..4 {
            for k in (Shard { index, count: 4 }).trials(n) {
                seen[k] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
    }

    #[test]
    fn parse_accepts_i_of_n_and_rejects_the_rest() {
        assert_eq!("2/5".parse::<Shard>(), Ok(Shard { index: 2, count: 5 }));
        assert_eq!(" 0 / 1 ".parse::<Shard>(), Ok(Shard::ALL));
        for bad in ["5/5", "1/0", "a/3", "3", "-1/3", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}

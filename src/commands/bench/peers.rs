//! Finding the peers (`../shared/peers`: scripts that time Open3D, Drake, MuJoCo on this machine) and running
//! one of their scripts, for the benchmarks that measure a peer beside our code.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;

/// The peers' folder holding `script` and the python of their venv, when both exist. `dir` and `python`
/// override the search (folder: `../shared/peers`, `shared/peers`, beside the workspace; python:
/// `$PEERS_HOME/.venv`, `<peers>/.venv`, `~/.cache/segicp-peers/.venv`, as `../shared/peers/setup.sh` makes).
pub fn find(script: &str, dir: Option<&Path>, python: Option<&Path>) -> Option<(PathBuf, PathBuf)> {
    let dirs: Vec<PathBuf> = match dir {
        Some(d) => vec![d.to_path_buf()],
        None => vec![
            PathBuf::from("../shared/peers"),
            PathBuf::from("shared/peers"),
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/peers"),
        ],
    };
    let dir = dirs.into_iter().find(|d| d.join(script).exists())?;
    let python = match python {
        Some(p) => Some(p.to_path_buf()),
        None => {
            let mut c = vec![];
            if let Some(h) = std::env::var_os("PEERS_HOME") {
                c.push(PathBuf::from(h).join(".venv/bin/python"));
            }
            c.push(dir.join(".venv/bin/python"));
            if let Some(h) = std::env::var_os("HOME") {
                c.push(PathBuf::from(h).join(".cache/segicp-peers/.venv/bin/python"));
            }
            c.into_iter().find(|p| p.exists())
        }
    }?;
    Some((python, dir))
}

/// Runs the peer script `script` of folder `dir` with `args` and parses the JSON line it prints (its last
/// stdout line that starts with `{`). The scripts find their own files from their path, so the working
/// directory stays the caller's (relative paths in `args` keep their meaning).
pub fn run_script<S: AsRef<OsStr>>(
    python: &Path,
    dir: &Path,
    script: &str,
    args: &[S],
) -> anyhow::Result<serde_json::Value> {
    let path = dir.join(script);
    let out = Command::new(python)
        .arg(&path)
        .args(args)
        .output()
        .with_context(|| format!("running {} {}", python.display(), path.display()))?;
    anyhow::ensure!(
        out.status.success(),
        "{script} failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr).trim_end()
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .with_context(|| format!("{script} printed no JSON line on stdout"))?;
    serde_json::from_str(line).with_context(|| format!("parsing {script}'s JSON line"))
}

//! Finding the peers (`../shared/peers`: scripts that time Open3D, Drake, MuJoCo on this machine) and running
//! one of their scripts, for the benchmarks that measure a peer beside our code.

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

/// Runs a peer bench script (which prints one JSON line on stdout) in the peers' folder and parses its last
/// stdout line.
pub fn run_script(python: &Path, dir: &Path, script: &str) -> anyhow::Result<serde_json::Value> {
    let out = Command::new(python)
        .arg(script)
        .current_dir(dir)
        .output()
        .with_context(|| format!("running {} {script} in {}", python.display(), dir.display()))?;
    if !out.status.success() {
        anyhow::bail!(
            "{script} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .context(format!("{script} printed no JSON line on stdout"))?;
    serde_json::from_str(line).with_context(|| format!("{script}'s JSON line"))
}

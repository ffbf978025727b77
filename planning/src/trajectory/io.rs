//! Reading and writing joint trajectories as JSON and CSV, with errors that name the line and field.
//!
//! JSON: `{"joint_names": ["iiwa_joint_1", ...], "points": [{"time_s": 0.0, "positions": [...],
//! "velocities": [...]}, ...]}`; `velocities` is optional per point; unknown fields are errors (a typo such as
//! `"position"` must not silently drop data). Units: seconds, radians (metres for prismatic joints).
//!
//! CSV: a header `time_s,<joint>,...[,vel:<joint>,...]`, then one row per point; `#` starts a comment line.
//! Velocity columns are optional but, when present, must cover every joint in the same order. A time column
//! named otherwise (`time_ms`, `t`) or joint columns with unit suffixes (`_deg`) are rejected.

use std::path::Path;

use super::types::{JointTrajectory, TrajectoryPoint};
use crate::error::PlanningError;

fn format_err(source: &str, location: impl Into<String>, message: impl Into<String>) -> PlanningError {
    PlanningError::Format { source_name: source.into(), location: location.into(), message: message.into() }
}

/// Structural checks shared by both formats: names present and unique, lengths, finite values.
fn check(traj: &JointTrajectory, source: &str) -> Result<(), PlanningError> {
    if traj.joint_names.is_empty() {
        return Err(format_err(source, "joint_names", "no joints"));
    }
    for (i, name) in traj.joint_names.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(format_err(source, format!("joint_names[{i}]"), "empty joint name"));
        }
        if traj.joint_names[..i].contains(name) {
            return Err(format_err(source, format!("joint_names[{i}]"), format!("duplicate joint '{name}'")));
        }
    }
    if traj.points.is_empty() {
        return Err(format_err(source, "points", "no points"));
    }
    let n = traj.dof();
    for (i, p) in traj.points.iter().enumerate() {
        if !p.time_s.is_finite() {
            return Err(format_err(
                source,
                format!("points[{i}].time_s"),
                format!("not finite: {}", p.time_s),
            ));
        }
        let mut fields = vec![("positions", &p.positions)];
        if let Some(v) = &p.velocities {
            fields.push(("velocities", v));
        }
        for (field, values) in fields {
            if values.len() != n {
                return Err(format_err(
                    source,
                    format!("points[{i}].{field}"),
                    format!("{} values for {n} joints", values.len()),
                ));
            }
            if let Some(j) = values.iter().position(|x| !x.is_finite()) {
                return Err(format_err(
                    source,
                    format!("points[{i}].{field}[{j}] (joint '{}')", traj.joint_names[j]),
                    format!("not finite: {}", values[j]),
                ));
            }
        }
    }
    Ok(())
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonPoint {
    time_s: f64,
    positions: Vec<f64>,
    #[serde(default)]
    velocities: Option<Vec<f64>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonTrajectory {
    joint_names: Vec<String>,
    points: Vec<JsonPoint>,
}

/// Parses the JSON format. `source` names the input in errors.
///
/// # Errors
/// [`PlanningError::Format`] naming the line/column (syntax, missing or unknown fields, wrong types) or the
/// field path (`points[3].positions[2] (joint 'iiwa_joint_3')`) of the first problem.
pub fn from_json_str(text: &str, source: &str) -> Result<JointTrajectory, PlanningError> {
    let raw: JsonTrajectory = serde_json::from_str(text).map_err(|e| {
        format_err(source, format!("line {}, column {}", e.line(), e.column()), e.to_string())
    })?;
    let traj = JointTrajectory {
        joint_names: raw.joint_names,
        points: raw
            .points
            .into_iter()
            .map(|p| TrajectoryPoint { time_s: p.time_s, positions: p.positions, velocities: p.velocities })
            .collect(),
    };
    check(&traj, source)?;
    Ok(traj)
}

/// Writes the JSON format (pretty-printed).
pub fn to_json_string(traj: &JointTrajectory) -> String {
    // Serialising plain numbers and strings cannot fail.
    serde_json::to_string_pretty(traj).expect("trajectory serialises")
}

/// Parses the CSV format. `source` names the input in errors.
///
/// # Errors
/// [`PlanningError::Format`] with `line N, column 'name'` for bad headers, wrong field counts, unparsable or
/// non-finite numbers.
pub fn from_csv_str(text: &str, source: &str) -> Result<JointTrajectory, PlanningError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) =
        lines.next().ok_or_else(|| format_err(source, "line 1", "empty file (no header)"))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    if cols[0] != "time_s" {
        return Err(format_err(
            source,
            format!("line {hline}, column 1"),
            format!("first column must be 'time_s' (seconds), found '{}'", cols[0]),
        ));
    }
    let rest = &cols[1..];
    let n_vel = rest.iter().filter(|c| c.starts_with("vel:")).count();
    let n = rest.len() - n_vel;
    if n == 0 {
        return Err(format_err(source, format!("line {hline}"), "no joint columns"));
    }
    let names: Vec<String> = rest[..n].iter().map(|s| s.to_string()).collect();
    for (k, name) in names.iter().enumerate() {
        if name.starts_with("vel:") {
            return Err(format_err(
                source,
                format!("line {hline}, column {}", k + 2),
                "velocity columns must follow all position columns",
            ));
        }
        let lower = name.to_ascii_lowercase();
        if ["_deg", "_degrees", "(deg)", "[deg]"].iter().any(|s| lower.ends_with(s)) {
            return Err(format_err(
                source,
                format!("line {hline}, column '{name}'"),
                "positions must be in radians (no degree columns)",
            ));
        }
    }
    if n_vel != 0 {
        if n_vel != n {
            return Err(format_err(
                source,
                format!("line {hline}"),
                format!("{n_vel} velocity columns for {n} joints"),
            ));
        }
        for (k, c) in rest[n..].iter().enumerate() {
            if c.strip_prefix("vel:") != Some(names[k].as_str()) {
                return Err(format_err(
                    source,
                    format!("line {hline}, column {}", n + k + 2),
                    format!("expected 'vel:{}', found '{c}'", names[k]),
                ));
            }
        }
    }
    let mut traj = JointTrajectory::new(names);
    for (lno, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != cols.len() {
            return Err(format_err(
                source,
                format!("line {lno}"),
                format!("{} fields, header has {}", fields.len(), cols.len()),
            ));
        }
        let mut values = Vec::with_capacity(fields.len());
        for (k, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                format_err(
                    source,
                    format!("line {lno}, column '{}'", cols[k]),
                    format!("'{f}' is not a number"),
                )
            })?;
            if !v.is_finite() {
                return Err(format_err(
                    source,
                    format!("line {lno}, column '{}'", cols[k]),
                    format!("not finite: {f}"),
                ));
            }
            values.push(v);
        }
        traj.points.push(TrajectoryPoint {
            time_s: values[0],
            positions: values[1..1 + n].to_vec(),
            velocities: (n_vel > 0).then(|| values[1 + n..].to_vec()),
        });
    }
    check(&traj, source)?;
    Ok(traj)
}

/// Writes the CSV format (velocity columns when every point has velocities).
pub fn to_csv_string(traj: &JointTrajectory) -> String {
    let with_vel = traj.points.iter().all(|p| p.velocities.is_some());
    let mut s = String::from("time_s");
    for n in &traj.joint_names {
        s.push(',');
        s.push_str(n);
    }
    if with_vel {
        for n in &traj.joint_names {
            s.push_str(",vel:");
            s.push_str(n);
        }
    }
    s.push('\n');
    for p in &traj.points {
        s.push_str(&format!("{}", p.time_s));
        for x in &p.positions {
            s.push_str(&format!(",{x}"));
        }
        if let (true, Some(v)) = (with_vel, &p.velocities) {
            for x in v {
                s.push_str(&format!(",{x}"));
            }
        }
        s.push('\n');
    }
    s
}

fn is_csv(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("csv"))
}

/// Reads a trajectory file: `.csv` as CSV, anything else as JSON.
///
/// # Errors
/// [`PlanningError::Io`] if unreadable, [`PlanningError::Format`] if malformed.
pub fn load(path: &Path) -> Result<JointTrajectory, PlanningError> {
    let name = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|error| PlanningError::Io { path: name.clone(), error })?;
    if is_csv(path) {
        from_csv_str(&text, &name)
    } else {
        from_json_str(&text, &name)
    }
}

/// Writes a trajectory file: `.csv` as CSV, anything else as JSON.
///
/// # Errors
/// [`PlanningError::Io`] if the file cannot be written.
pub fn save(traj: &JointTrajectory, path: &Path) -> Result<(), PlanningError> {
    let text = if is_csv(path) { to_csv_string(traj) } else { to_json_string(traj) };
    std::fs::write(path, text).map_err(|error| PlanningError::Io { path: path.display().to_string(), error })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> JointTrajectory {
        JointTrajectory {
            joint_names: vec!["a".into(), "b".into()],
            points: vec![
                TrajectoryPoint { time_s: 0.0, positions: vec![0.0, 0.1], velocities: Some(vec![0.0, 0.0]) },
                TrajectoryPoint {
                    time_s: 0.5,
                    positions: vec![0.25, -0.125],
                    velocities: Some(vec![0.5, -0.5]),
                },
            ],
        }
    }

    #[test]
    fn json_and_csv_round_trip() {
        let t = sample();
        assert_eq!(from_json_str(&to_json_string(&t), "x").unwrap(), t);
        assert_eq!(from_csv_str(&to_csv_string(&t), "x").unwrap(), t);
        let mut no_vel = t.clone();
        no_vel.points.iter_mut().for_each(|p| p.velocities = None);
        assert_eq!(from_csv_str(&to_csv_string(&no_vel), "x").unwrap(), no_vel);
        assert_eq!(from_json_str(&to_json_string(&no_vel), "x").unwrap(), no_vel);
    }

    fn err(r: Result<JointTrajectory, PlanningError>) -> String {
        r.expect_err("should be rejected").to_string()
    }

    #[test]
    fn malformed_json_names_the_place() {
        let e = err(from_json_str(
            r#"{"joint_names": ["a"], "points": [{"time_s": 0, "positions": [0.0}]}"#,
            "f.json",
        ));
        assert!(e.contains("f.json") && e.contains("line 1"), "{e}");
        let e = err(from_json_str(r#"{"joint_names": ["a"], "points": [{"time_s": 0}]}"#, "f.json"));
        assert!(e.contains("positions"), "{e}");
        let e =
            err(from_json_str(r#"{"joint_names": ["a"], "points": [{"time_s": 0, "position": [1]}]}"#, "f"));
        assert!(e.contains("position"), "{e}");
        let e = err(from_json_str(
            r#"{"joint_names": ["a", "b"], "points": [{"time_s": 0, "positions": [1]}]}"#,
            "f",
        ));
        assert!(e.contains("points[0].positions") && e.contains("1 values for 2 joints"), "{e}");
        let e = err(from_json_str(
            r#"{"joint_names": ["a"], "points": [{"time_s": 0, "positions": [NaN]}]}"#,
            "f",
        ));
        assert!(e.contains("line 1"), "{e}");
        let e = err(from_json_str(
            r#"{"joint_names": ["a", "a"], "points": [{"time_s": 0, "positions": [1, 2]}]}"#,
            "f",
        ));
        assert!(e.contains("duplicate joint 'a'"), "{e}");
        let e = err(from_json_str(r#"{"joint_names": ["a"], "points": []}"#, "f"));
        assert!(e.contains("no points"), "{e}");
    }

    #[test]
    fn malformed_csv_names_line_and_column() {
        let e = err(from_csv_str("time_ms,a\n0,1\n", "f.csv"));
        assert!(e.contains("line 1") && e.contains("time_s"), "{e}");
        let e = err(from_csv_str("time_s,a,b\n0,1,2\n0.1,1\n", "f.csv"));
        assert!(e.contains("line 3") && e.contains("2 fields, header has 3"), "{e}");
        let e = err(from_csv_str("time_s,a,b\n0,1,x\n", "f.csv"));
        assert!(e.contains("line 2, column 'b'") && e.contains("'x' is not a number"), "{e}");
        let e = err(from_csv_str("time_s,a\n0,nan\n", "f.csv"));
        assert!(e.contains("line 2, column 'a'") && e.contains("not finite"), "{e}");
        let e = err(from_csv_str("time_s,a_deg\n0,10\n", "f.csv"));
        assert!(e.contains("radians"), "{e}");
        let e = err(from_csv_str("time_s,a,b,vel:b,vel:a\n0,1,2,0,0\n", "f.csv"));
        assert!(e.contains("expected 'vel:a'"), "{e}");
        let e = err(from_csv_str("", "f.csv"));
        assert!(e.contains("empty"), "{e}");
        let e = err(from_csv_str("# only a comment\ntime_s,a\n", "f.csv"));
        assert!(e.contains("no points"), "{e}");
    }
}

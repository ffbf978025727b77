//! What the validator reports: violations (grouped into contiguous runs) and a summary.

use std::fmt;

use serde::Serialize;

/// The kind of a violation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum ViolationKind {
    /// A trajectory joint is not a joint of the robot's arm.
    UnknownJoint,
    /// An arm joint is missing from the trajectory.
    MissingJoint,
    /// Time does not strictly increase between two points.
    NonMonotonicTime,
    /// A position is outside the joint's range.
    PositionLimit,
    /// A velocity (given, or from finite differences of the positions) exceeds the limit.
    VelocityLimit,
    /// Given velocities disagree with the positions' finite differences.
    VelocityMismatch,
    /// Finite-difference acceleration exceeds the limit.
    AccelerationLimit,
    /// Finite-difference jerk exceeds the limit.
    JerkLimit,
    /// Two robot bodies closer than the margin.
    SelfCollision,
    /// A robot body closer than the margin to a scene object.
    EnvironmentCollision,
    /// Manipulability below the threshold (near a singularity).
    Singularity,
    /// Torque needed to hold the arm against gravity exceeds the joint's effort limit.
    GravityTorque,
}

impl ViolationKind {
    /// Short name for reports (`position-limit`, `self-collision`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            ViolationKind::UnknownJoint => "unknown-joint",
            ViolationKind::MissingJoint => "missing-joint",
            ViolationKind::NonMonotonicTime => "non-monotonic-time",
            ViolationKind::PositionLimit => "position-limit",
            ViolationKind::VelocityLimit => "velocity-limit",
            ViolationKind::VelocityMismatch => "velocity-mismatch",
            ViolationKind::AccelerationLimit => "acceleration-limit",
            ViolationKind::JerkLimit => "jerk-limit",
            ViolationKind::SelfCollision => "self-collision",
            ViolationKind::EnvironmentCollision => "environment-collision",
            ViolationKind::Singularity => "singularity",
            ViolationKind::GravityTorque => "gravity-torque",
        }
    }

    /// Unit of `value`/`limit` in reports.
    pub fn unit(&self) -> &'static str {
        match self {
            ViolationKind::PositionLimit => "rad",
            ViolationKind::VelocityLimit | ViolationKind::VelocityMismatch => "rad/s",
            ViolationKind::AccelerationLimit => "rad/s^2",
            ViolationKind::JerkLimit => "rad/s^3",
            ViolationKind::SelfCollision | ViolationKind::EnvironmentCollision => "m",
            ViolationKind::GravityTorque => "N*m",
            ViolationKind::NonMonotonicTime => "s",
            ViolationKind::Singularity | ViolationKind::UnknownJoint | ViolationKind::MissingJoint => "",
        }
    }
}

/// One violation: a contiguous run of samples where one check fails for one subject.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    /// What failed.
    pub kind: ViolationKind,
    /// The joint name, or `"body_a / body_b"` for collisions, or `"arm"`.
    pub subject: String,
    /// Time of the worst sample (s).
    pub time_s: f64,
    /// First and last time of the run (s).
    pub span_s: (f64, f64),
    /// Worst value (unit: [`ViolationKind::unit`]; distance for collisions).
    pub value: f64,
    /// The limit it was checked against (same unit).
    pub limit: f64,
    /// By how much the limit is exceeded at the worst sample (≥ 0, same unit).
    pub amount: f64,
    /// Number of failing samples in the run.
    pub samples: usize,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let u = self.kind.unit();
        write!(
            f,
            "{:<22} t={:8.3} s  {:<34} value {:+.6} {u}, limit {:.6} {u}, exceeded by {:.6} {u}",
            self.kind.name(),
            self.time_s,
            self.subject,
            self.value,
            self.limit,
            self.amount
        )?;
        if self.samples > 1 {
            write!(f, "  ({} samples, {:.3}..{:.3} s)", self.samples, self.span_s.0, self.span_s.1)?;
        }
        Ok(())
    }
}

/// Figures over the whole trajectory.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ValidationSummary {
    /// Points checked.
    pub points: usize,
    /// Duration (s).
    pub duration_s: f64,
    /// Largest |velocity| / limit over joints and time.
    pub max_velocity_ratio: f64,
    /// Largest |acceleration| / limit.
    pub max_acceleration_ratio: f64,
    /// Largest |jerk| / limit.
    pub max_jerk_ratio: f64,
    /// Smallest distance between checked pairs within the reporting range (m); `None` if nothing came near.
    pub min_distance_m: Option<f64>,
    /// The pair of that smallest distance.
    pub min_distance_pair: Option<String>,
    /// Smallest manipulability.
    pub min_manipulability: f64,
    /// Largest |gravity torque| / effort limit.
    pub max_torque_ratio: f64,
}

/// The validator's answer.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ValidationReport {
    /// Every violation, in check order then time.
    pub violations: Vec<Violation>,
    /// Summary figures.
    pub summary: ValidationSummary,
}

impl ValidationReport {
    /// True when there is no violation.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }

    /// Violations of one kind.
    pub fn of_kind(&self, kind: ViolationKind) -> impl Iterator<Item = &Violation> {
        self.violations.iter().filter(move |v| v.kind == kind)
    }
}

impl fmt::Display for ValidationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for v in &self.violations {
            writeln!(f, "{v}")?;
        }
        let s = &self.summary;
        writeln!(
            f,
            "{} points, {:.3} s; peak velocity {:.0}% / acceleration {:.0}% / jerk {:.0}% of limits; \
             min manipulability {:.4}; peak gravity torque {:.0}% of effort",
            s.points,
            s.duration_s,
            100.0 * s.max_velocity_ratio,
            100.0 * s.max_acceleration_ratio,
            100.0 * s.max_jerk_ratio,
            s.min_manipulability,
            100.0 * s.max_torque_ratio
        )?;
        if let (Some(d), Some(p)) = (s.min_distance_m, &s.min_distance_pair) {
            writeln!(f, "closest approach {:.4} m ({p})", d)?;
        }
        if self.passed() {
            write!(f, "PASS: no violations")
        } else {
            write!(f, "FAIL: {} violation(s)", self.violations.len())
        }
    }
}

/// Groups failing samples into runs per (kind, subject): consecutive sample indices join a run.
#[derive(Default)]
pub(crate) struct RunCollector {
    open: Vec<(ViolationKind, String, usize, Violation)>,
    done: Vec<Violation>,
}

impl RunCollector {
    /// Records a failing sample `index` at `time`.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        kind: ViolationKind,
        subject: &str,
        index: usize,
        time: f64,
        value: f64,
        limit: f64,
        amount: f64,
    ) {
        if let Some(pos) = self.open.iter().position(|(k, s, _, _)| *k == kind && s == subject) {
            let (_, _, last, v) = &mut self.open[pos];
            if index <= *last + 1 {
                *last = index;
                v.samples += 1;
                v.span_s.1 = time;
                if amount > v.amount {
                    v.amount = amount;
                    v.value = value;
                    v.time_s = time;
                }
                return;
            }
            let (_, _, _, v) = self.open.remove(pos);
            self.done.push(v);
        }
        self.open.push((
            kind,
            subject.to_string(),
            index,
            Violation {
                kind,
                subject: subject.into(),
                time_s: time,
                span_s: (time, time),
                value,
                limit,
                amount,
                samples: 1,
            },
        ));
    }

    /// Checks `value` against the symmetric bound ±`limit`: raises `max_ratio` to |value| / limit and records a
    /// violation of `kind` when the bound is exceeded.
    #[allow(clippy::too_many_arguments)]
    pub fn check_bound(
        &mut self,
        kind: ViolationKind,
        subject: &str,
        index: usize,
        time: f64,
        value: f64,
        limit: f64,
        max_ratio: &mut f64,
    ) {
        let r = value.abs() / limit;
        *max_ratio = max_ratio.max(r);
        if r > 1.0 {
            self.add(kind, subject, index, time, value, limit, value.abs() - limit);
        }
    }

    /// All runs, ordered by kind then start time.
    pub fn finish(mut self) -> Vec<Violation> {
        self.done.extend(self.open.into_iter().map(|(_, _, _, v)| v));
        self.done.sort_by(|a, b| (a.kind as u8).cmp(&(b.kind as u8)).then(a.span_s.0.total_cmp(&b.span_s.0)));
        self.done
    }
}

//! Errors of robot models: URDF loading, tree edits and joint-limit checks.

use thiserror::Error;

/// Everything that can go wrong when loading a robot model or checking a configuration.
///
/// `source` is the file path or the name given to [`crate::KinematicTree::from_urdf_str`]; elements are named
/// by their URDF `name` attribute.
#[derive(Debug, Error)]
pub enum RobotError {
    /// The file could not be read.
    #[error("{path}: cannot read URDF: {error}")]
    Io {
        /// File path.
        path: String,
        /// The OS error.
        #[source]
        error: std::io::Error,
    },
    /// urdf-rs could not parse the XML (syntax error, missing required attribute, bad number...).
    #[error("{source_name}: URDF parse error: {message}")]
    Parse {
        /// File path or source name.
        source_name: String,
        /// urdf-rs's message.
        message: String,
    },
    /// The robot has no links at all.
    #[error("{source_name}: URDF has no <link>")]
    NoLinks {
        /// File path or source name.
        source_name: String,
    },
    /// Two links share a name.
    #[error("{source_name}: duplicate link name '{link}'")]
    DuplicateLink {
        /// File path or source name.
        source_name: String,
        /// The repeated name.
        link: String,
    },
    /// Two joints share a name.
    #[error("{source_name}: duplicate joint name '{joint}'")]
    DuplicateJoint {
        /// File path or source name.
        source_name: String,
        /// The repeated name.
        joint: String,
    },
    /// A joint names a parent or child link that does not exist.
    #[error("{source_name}: joint '{joint}' names {role} link '{link}', which does not exist")]
    MissingLink {
        /// File path or source name.
        source_name: String,
        /// The joint.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// A link is the child of two joints.
    #[error("{source_name}: link '{link}' is the child of two joints, '{first}' and '{second}'")]
    MultipleParents {
        /// File path or source name.
        source_name: String,
        /// The link.
        link: String,
        /// The first joint.
        first: String,
        /// The second joint.
        second: String,
    },
    /// More than one link has no parent: the model is a forest, not a tree.
    #[error("{source_name}: several root links (links without a parent joint): {roots:?}")]
    MultipleRoots {
        /// File path or source name.
        source_name: String,
        /// All root links.
        roots: Vec<String>,
    },
    /// The joints form a cycle (every link has a parent, or some links cannot be reached from the root).
    #[error("{source_name}: kinematic cycle through link '{link}'")]
    Cycle {
        /// File path or source name.
        source_name: String,
        /// A link on the cycle.
        link: String,
    },
    /// A joint's limits are inconsistent (lower > upper, NaN, or negative velocity/effort).
    #[error("{source_name}: joint '{joint}' has bad limits: {reason}")]
    BadLimits {
        /// File path or source name.
        source_name: String,
        /// The joint.
        joint: String,
        /// What is wrong, with the values.
        reason: String,
    },
    /// A joint type this kinematics does not model (floating, planar, spherical).
    #[error("{source_name}: joint '{joint}' has unsupported type '{kind}' (only fixed, revolute, continuous, prismatic)")]
    UnsupportedJointType {
        /// File path or source name.
        source_name: String,
        /// The joint.
        joint: String,
        /// The URDF type.
        kind: String,
    },
    /// A joint's `<axis>` is zero or not finite.
    #[error("{source_name}: joint '{joint}' has a zero or non-finite axis {axis:?}")]
    BadAxis {
        /// File path or source name.
        source_name: String,
        /// The joint.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// A `<mimic>` names a joint that does not exist, is fixed, or forms a mimic loop.
    #[error("{source_name}: joint '{joint}' mimics '{leader}': {reason}")]
    BadMimic {
        /// File path or source name.
        source_name: String,
        /// The mimicking joint.
        joint: String,
        /// The named leader.
        leader: String,
        /// What is wrong.
        reason: String,
    },
    /// An inertial block with negative or non-finite mass or inertia.
    #[error("{source_name}: link '{link}' has a bad <inertial>: {reason}")]
    BadInertial {
        /// File path or source name.
        source_name: String,
        /// The link.
        link: String,
        /// What is wrong.
        reason: String,
    },
    /// A geometry with a negative or non-finite dimension.
    #[error("{source_name}: link '{link}' has a bad {element} geometry: {reason}")]
    BadGeometry {
        /// File path or source name.
        source_name: String,
        /// The link.
        link: String,
        /// "visual" or "collision".
        element: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A link name that the model does not contain.
    #[error("model '{model}' has no link named '{link}'")]
    UnknownLink {
        /// The model (robot) name.
        model: String,
        /// The name asked for.
        link: String,
    },
    /// [`crate::KinematicTree::attach`] would create two links or joints of the same name.
    #[error("cannot attach '{child_model}' to '{model}': name '{name}' exists in both")]
    NameClash {
        /// The model attached to.
        model: String,
        /// The attached model.
        child_model: String,
        /// The clashing link or joint name.
        name: String,
    },
    /// A joint position outside its limits.
    #[error("joint '{joint}' at {value} is outside its range [{lower}, {upper}]")]
    LimitViolation {
        /// The joint.
        joint: String,
        /// Its position (rad or m).
        value: f64,
        /// Lower limit (rad or m).
        lower: f64,
        /// Upper limit (rad or m).
        upper: f64,
    },
}

//! The one error type of `perimo-sim`.

use std::path::PathBuf;

/// Everything that can go wrong when building or stepping a [`crate::World`].
///
/// Every variant carries the values that caused it, so a caller can report
/// the problem without re-deriving it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    UrdfIo {
        /// The file that was asked for.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The URDF text is not valid URDF/XML.
    #[error("cannot parse URDF {path}: {message}")]
    UrdfParse {
        /// The file (or `<string>`).
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// An element of a URDF that perimo cannot use: a broken or looped
    /// chain, a joint type an arm cannot have, a mesh that is not there,
    /// a number that is not finite.
    #[error("URDF {path}: {element}: {reason}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// The element, as `joint `name`` or `link `name``.
        element: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The arm has no posture from which it can wipe the surface: it is out
    /// of reach, or the tool cannot point down over all of the pattern.
    #[error("{robot} cannot wipe there: {reason}")]
    Unreachable {
        /// The robot's name.
        robot: String,
        /// Why, with the numbers.
        reason: String,
    },
    /// The surface cuts through a moving link of the arm (the sponge aside)
    /// at its posture: the physics would push the arm out of it, or
    /// diverge. Heights are in the robot's base frame.
    #[error("{surface} cuts through the arm's link `{link}`: {reason}")]
    SurfaceThroughArm {
        /// The surface, as given.
        surface: String,
        /// The first link found inside it.
        link: String,
        /// Where the surface is against the arm, with the numbers.
        reason: String,
    },
    /// A link or joint the simulator relies on is missing from the URDF.
    #[error("URDF {path} has no {kind} named `{name}`")]
    MissingFrame {
        /// The file.
        path: PathBuf,
        /// `"link"` or `"joint"`.
        kind: &'static str,
        /// The missing name.
        name: String,
    },
    /// A joint has a type other than the one the frame contract requires.
    #[error("URDF joint `{joint}` must be {expected}")]
    WrongJointType {
        /// The joint.
        joint: String,
        /// What it must be (`"revolute"`, `"fixed"`).
        expected: &'static str,
    },
    /// The chain from `base_link` to `tool_tip` is broken or has the wrong shape.
    #[error("URDF chain is malformed: {reason}")]
    MalformedChain {
        /// What is wrong.
        reason: String,
    },
    /// A body of the arm has zero (or negative, or non-finite) mass or inertia.
    #[error(
        "URDF link `{link}` has invalid mass {mass} kg or inertia {inertia:?} (must be > 0 and finite)"
    )]
    InvalidMass {
        /// The link.
        link: String,
        /// Its mass in kg.
        mass: f64,
        /// Its principal inertia diagonal (ixx, iyy, izz) in kg m^2.
        inertia: [f64; 3],
    },
    /// A number in the URDF, the configuration or a command is not finite.
    #[error("{what} is not finite (index {index}, value {value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the offending element.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A link's collision or visual shape, or an origin, is unusable.
    #[error("URDF link `{link}`: {reason}")]
    InvalidGeometry {
        /// The link.
        link: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A configuration or command value is out of its allowed range.
    #[error("{what} = {value} is out of range [{min}, {max}]")]
    OutOfRange {
        /// Which parameter.
        what: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A joint angle is outside the URDF limits.
    #[error("{what}: {joint} = {value} rad is outside its limits [{min}, {max}]")]
    JointLimit {
        /// Which input (command, configuration).
        what: &'static str,
        /// The joint's URDF name.
        joint: String,
        /// The value given (rad).
        value: f64,
        /// Lower limit (rad).
        min: f64,
        /// Upper limit (rad).
        max: f64,
    },
    /// The command does not fit the active control mode.
    #[error("command does not fit the control mode: {reason}")]
    CommandMismatch {
        /// What is missing or extra.
        reason: &'static str,
    },
    /// The simulation state became non-finite (the physics blew up).
    #[error("simulation diverged at t = {time} s: {quantity} is not finite")]
    Diverged {
        /// Simulation time when it was detected.
        time: f64,
        /// Which state quantity.
        quantity: &'static str,
    },
}

//! The JSON shapes of the messages the logger writes, serialised straight
//! into the logger's reused buffer: every type borrows the record's data, so
//! formatting a message allocates nothing (a `serde_json::Value` tree cost a
//! map insert and a `String` key per field, and as much again to drop it).
//!
//! Fields are declared in alphabetical order, the order of the
//! `serde_json::Map` (a `BTreeMap`) the logger used to build, so the bytes of
//! every message are the same as before (`format_tests` compares them with
//! the old `json!` builders). Numbers are serde_json's (a non-finite `f64` is
//! `null`, as `Value::from(f64)` made it).

use serde::{Serialize, Serializer};

use crate::robot::LinkTree;

/// A Foxglove time, `{"nsec", "sec"}`.
#[derive(Serialize, Clone, Copy)]
pub(crate) struct Stamp {
    nsec: u64,
    sec: u64,
}

impl Stamp {
    pub(crate) const ZERO: Stamp = Stamp { nsec: 0, sec: 0 };

    pub(crate) fn new(ns: u64) -> Stamp {
        Stamp {
            nsec: ns % 1_000_000_000,
            sec: ns / 1_000_000_000,
        }
    }
}

/// `foxglove.Vector3`.
#[derive(Serialize, Clone, Copy)]
pub(crate) struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

impl From<&[f64; 3]> for Vec3 {
    fn from(p: &[f64; 3]) -> Vec3 {
        Vec3 {
            x: p[0],
            y: p[1],
            z: p[2],
        }
    }
}

/// `foxglove.Quaternion` from `[x, y, z, w]`.
#[derive(Serialize, Clone, Copy)]
pub(crate) struct Quat {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

impl From<&[f64; 4]> for Quat {
    fn from(q: &[f64; 4]) -> Quat {
        Quat {
            w: q[3],
            x: q[0],
            y: q[1],
            z: q[2],
        }
    }
}

pub(crate) const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// `foxglove.Pose`.
#[derive(Serialize, Clone, Copy)]
pub(crate) struct Pose {
    orientation: Quat,
    position: Vec3,
}

impl Pose {
    pub(crate) fn new(p: &[f64; 3], q: &[f64; 4]) -> Pose {
        Pose {
            orientation: q.into(),
            position: p.into(),
        }
    }
}

/// `foxglove.Color`.
#[derive(Serialize, Clone, Copy)]
pub(crate) struct Rgba {
    a: f64,
    b: f64,
    g: f64,
    r: f64,
}

impl Rgba {
    pub(crate) const fn new(r: f64, g: f64, b: f64, a: f64) -> Rgba {
        Rgba { a, b, g, r }
    }
}

/// An empty JSON array.
type Empty = [u8; 0];
const EMPTY: Empty = [];

/// `std_msgs/String`.
#[derive(Serialize)]
pub(crate) struct Text<'a> {
    pub(crate) data: &'a str,
}

/// `foxglove.PoseInFrame`.
#[derive(Serialize)]
pub(crate) struct PoseInFrame<'a> {
    pub(crate) frame_id: &'a str,
    pub(crate) pose: Pose,
    pub(crate) timestamp: Stamp,
}

/// `foxglove.FrameTransform`.
#[derive(Serialize)]
pub(crate) struct Transform<'a> {
    pub(crate) child_frame_id: &'a str,
    pub(crate) parent_frame_id: &'a str,
    pub(crate) rotation: Quat,
    pub(crate) timestamp: Stamp,
    pub(crate) translation: Vec3,
}

/// `foxglove.FrameTransforms`; `T` serialises as the list.
#[derive(Serialize)]
pub(crate) struct FrameTransforms<T> {
    pub(crate) transforms: T,
}

/// The transforms of a robot at joint positions `q`: `frame_id` → the root
/// link, then one per URDF joint whose transform is known (parent link →
/// child link), as [`LinkTree::local`] gives them.
pub(crate) struct LinkTransforms<'a> {
    pub(crate) tree: &'a LinkTree,
    pub(crate) frame_id: &'a str,
    pub(crate) q: &'a [f64],
    pub(crate) timestamp: Stamp,
}

impl Serialize for LinkTransforms<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let root = Transform {
            child_frame_id: &self.tree.root,
            parent_frame_id: self.frame_id,
            rotation: (&IDENTITY).into(),
            timestamp: self.timestamp,
            translation: (&[0.0; 3]).into(),
        };
        let joints = self.tree.joints.iter().filter_map(|j| {
            let (p, r) = self.tree.local(j, self.q)?;
            Some(Transform {
                child_frame_id: &j.child,
                parent_frame_id: &j.parent,
                rotation: (&r).into(),
                timestamp: self.timestamp,
                translation: (&p).into(),
            })
        });
        s.collect_seq(std::iter::once(root).chain(joints))
    }
}

/// `foxglove.JointStates`.
#[derive(Serialize)]
pub(crate) struct JointStates<'a> {
    pub(crate) joints: Joints<'a>,
    pub(crate) timestamp: Stamp,
}

/// The `joints` of [`JointStates`]: one `{name, position, velocity}` per
/// joint, as many as the shortest of the three lists.
pub(crate) struct Joints<'a> {
    pub(crate) names: &'a [String],
    pub(crate) position: &'a [f64],
    pub(crate) velocity: &'a [f64],
}

#[derive(Serialize)]
struct Joint<'a> {
    name: &'a str,
    position: f64,
    velocity: f64,
}

impl Serialize for Joints<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let joints = self
            .names
            .iter()
            .zip(self.position.iter().zip(self.velocity))
            .map(|(name, (&position, &velocity))| Joint {
                name,
                position,
                velocity,
            });
        s.collect_seq(joints)
    }
}

/// `perimo.Force`.
#[derive(Serialize)]
pub(crate) struct Force<'a> {
    pub(crate) desired: &'a [f64; 3],
    pub(crate) measured: &'a [f64; 3],
    pub(crate) timestamp: Stamp,
}

/// `perimo.Phase`.
#[derive(Serialize)]
pub(crate) struct PhaseMessage {
    pub(crate) controller_phase: &'static str,
    pub(crate) omega: f64,
    pub(crate) period_index: u64,
    pub(crate) phi: f64,
    pub(crate) timestamp: Stamp,
}

/// `perimo.DmpWeights`.
#[derive(Serialize)]
pub(crate) struct DmpWeights<'a> {
    pub(crate) dof: u8,
    pub(crate) period_index: u64,
    pub(crate) timestamp: Stamp,
    pub(crate) weights: &'a [f64],
}

/// `perimo.Adaptation`.
#[derive(Serialize)]
pub(crate) struct Adaptation<'a> {
    pub(crate) feedback_share: f64,
    pub(crate) force_error: f64,
    pub(crate) offset: &'a [f64; 3],
    pub(crate) timestamp: Stamp,
}

/// `perimo.CoachInput`.
#[derive(Serialize)]
pub(crate) struct CoachInput<'a> {
    pub(crate) force: &'a [f64; 3],
    pub(crate) gesture: &'static str,
    pub(crate) hand: Option<&'static str>,
    pub(crate) source: &'static str,
    pub(crate) target: &'a [f64; 3],
    pub(crate) timestamp: Stamp,
}

/// `foxglove.Log`.
#[derive(Serialize)]
pub(crate) struct Log<'a> {
    file: &'static str,
    level: u8,
    line: u32,
    message: &'a str,
    name: &'static str,
    timestamp: Stamp,
}

impl Log<'_> {
    pub(crate) fn new(timestamp: Stamp, level: u8, message: &str) -> Log<'_> {
        Log {
            file: "",
            level,
            line: 0,
            message,
            name: "perimo",
            timestamp,
        }
    }
}

/// `foxglove.SceneUpdate` with no deletions.
#[derive(Serialize)]
pub(crate) struct SceneUpdate<'a> {
    deletions: Empty,
    entities: Entities<'a>,
}

impl<'a> SceneUpdate<'a> {
    pub(crate) fn new(first: &'a Entity<'a>, second: Option<&'a Entity<'a>>) -> SceneUpdate<'a> {
        SceneUpdate {
            deletions: EMPTY,
            entities: Entities(first, second),
        }
    }
}

/// One or two entities.
pub(crate) struct Entities<'a>(&'a Entity<'a>, Option<&'a Entity<'a>>);

impl Serialize for Entities<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(std::iter::once(self.0).chain(self.1))
    }
}

/// `foxglove.SceneEntity` with lines, spheres and cubes (the other
/// primitives empty), never frame-locked, without a lifetime.
#[derive(Serialize)]
pub(crate) struct Entity<'a> {
    arrows: Empty,
    cubes: &'a [Cube],
    cylinders: Empty,
    frame_id: &'a str,
    frame_locked: bool,
    id: &'a str,
    lifetime: Stamp,
    lines: &'a [LineStrip<'a>],
    metadata: Empty,
    models: Empty,
    spheres: Spheres<'a>,
    texts: Empty,
    timestamp: Stamp,
    triangles: Empty,
}

impl<'a> Entity<'a> {
    pub(crate) fn new(
        timestamp: Stamp,
        frame_id: &'a str,
        id: &'a str,
        lines: &'a [LineStrip<'a>],
        spheres: Spheres<'a>,
        cubes: &'a [Cube],
    ) -> Entity<'a> {
        Entity {
            arrows: EMPTY,
            cubes,
            cylinders: EMPTY,
            frame_id,
            frame_locked: false,
            id,
            lifetime: Stamp::ZERO,
            lines,
            metadata: EMPTY,
            models: EMPTY,
            spheres,
            texts: EMPTY,
            timestamp,
            triangles: EMPTY,
        }
    }
}

/// `foxglove.LinePrimitive`: a line strip through `points`, at the identity
/// pose, of one color.
#[derive(Serialize)]
pub(crate) struct LineStrip<'a> {
    color: Rgba,
    colors: Empty,
    indices: Empty,
    points: Points<'a>,
    pose: Pose,
    scale_invariant: bool,
    thickness: f64,
    #[serde(rename = "type")]
    kind: u8,
}

impl<'a> LineStrip<'a> {
    pub(crate) fn new(points: &'a [[f64; 3]], thickness: f64, color: Rgba) -> LineStrip<'a> {
        LineStrip {
            color,
            colors: EMPTY,
            indices: EMPTY,
            points: Points(points),
            pose: Pose::new(&[0.0; 3], &IDENTITY),
            scale_invariant: false,
            thickness,
            kind: 0,
        }
    }
}

/// Points as a list of `foxglove.Point3`.
pub(crate) struct Points<'a>(&'a [[f64; 3]]);

impl Serialize for Points<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().map(Vec3::from))
    }
}

/// `foxglove.CubePrimitive` (also the shape of a sphere primitive).
#[derive(Serialize)]
pub(crate) struct Cube {
    color: Rgba,
    pose: Pose,
    size: Vec3,
}

impl Cube {
    pub(crate) fn new(pose: Pose, size: &[f64; 3], color: Rgba) -> Cube {
        Cube {
            color,
            pose,
            size: size.into(),
        }
    }
}

/// `foxglove.SpherePrimitive`s of one size and color, one at each of
/// `centers` (unrotated).
pub(crate) struct Spheres<'a> {
    centers: &'a [[f64; 3]],
    size: [f64; 3],
    color: Rgba,
}

impl<'a> Spheres<'a> {
    pub(crate) fn new(centers: &'a [[f64; 3]], size: [f64; 3], color: Rgba) -> Spheres<'a> {
        Spheres {
            centers,
            size,
            color,
        }
    }

    pub(crate) fn none() -> Spheres<'static> {
        Spheres {
            centers: &[],
            size: [0.0; 3],
            color: Rgba::new(0.0, 0.0, 0.0, 0.0),
        }
    }
}

impl Serialize for Spheres<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(
            self.centers
                .iter()
                .map(|p| Cube::new(Pose::new(p, &IDENTITY), &self.size, self.color)),
        )
    }
}

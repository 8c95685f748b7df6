//! What a scenario is made of, as the command line and the configuration
//! name it: the surface ([`SurfaceSpec`]) and the coach ([`CoachSpec`]).

use perimo_sim::Surface;
use serde::Serialize;

/// Largest tilt of `tilted:DEG`, degrees. The demonstration passes 3 cm
/// above the surface's centre with strokes of ±8 cm along the tilt, so the
/// uphill end of the learned stroke comes within 3 cm − 8 cm · tan(tilt) of
/// the table while the robot reproduces it in free space, and lies inside
/// it beyond atan(3/8) ≈ 20.6°. Position-controlled ARMAR-III pressed past
/// its force limit (18 N, 3 × 6 N) and held: at ±30° while reproducing
/// (500 Hz), at 20° during the adaptation (250 Hz). At ±15° every arm
/// runs to the end at 250, 500 and 1000 Hz (`benches/surface_grid.sh`).
pub const MAX_TILT_DEG: f64 = 15.0;
/// Radii of `curved:RADIUS_M`, m.
pub const CURVED_RADIUS_M: std::ops::RangeInclusive<f64> = 0.2..=10.0;
/// Heights of `step:HEIGHT_M`, m. A step down (away from the robot) may be
/// 5 cm deep. A step up must stay below the demonstration, 3 cm above the
/// centre: the sponge straddles the edge, and at +5 cm its far half ran
/// into the higher side while ARMAR-III reproduced the stroke in free
/// space, past the force limit; +3 cm touches it. +2 cm leaves 1 cm.
pub const STEP_HEIGHT_M: std::ops::RangeInclusive<f64> = -0.05..=0.02;

/// The surface of a scenario, as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum SurfaceSpec {
    /// A horizontal table.
    Flat,
    /// A table tilted about the x axis (its height changes along the left–right wipe), degrees.
    Tilted {
        /// Tilt, degrees, within ±[`MAX_TILT_DEG`].
        degrees: f64,
    },
    /// A curved surface under the wiping motion (a sphere whose top is at the
    /// wiping centre), radius in m.
    Curved {
        /// Radius, m, in [`CURVED_RADIUS_M`].
        radius_m: f64,
    },
    /// A step under the wiping centre, height in m: the edge runs along the
    /// left–right wipe (x = the centre's), the sponge straddling it, and the
    /// table beyond the edge (away from the robot) is `height_m` higher.
    Step {
        /// Step height, m, in [`STEP_HEIGHT_M`].
        height_m: f64,
    },
}

impl std::str::FromStr for SurfaceSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let num = |v: &str, what: &str| -> Result<f64, String> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{v}` is not a number ({what})"))
        };
        match s.split_once(':') {
            None if s == "flat" => Ok(SurfaceSpec::Flat),
            Some(("tilted", v)) => {
                let d = num(v, "degrees")?;
                if d.abs() > MAX_TILT_DEG {
                    return Err(format!(
                        "tilt {d}° is outside ±{MAX_TILT_DEG}° (steeper, the uphill end \
                         of the stroke, demonstrated 3 cm above the centre over ±8 cm, \
                         runs into the table)"
                    ));
                }
                Ok(SurfaceSpec::Tilted { degrees: d })
            }
            Some(("curved", v)) => {
                let r = num(v, "radius in m")?;
                if !CURVED_RADIUS_M.contains(&r) {
                    return Err(format!(
                        "radius {r} m is outside {}–{} m",
                        CURVED_RADIUS_M.start(),
                        CURVED_RADIUS_M.end()
                    ));
                }
                Ok(SurfaceSpec::Curved { radius_m: r })
            }
            Some(("step", v)) => {
                let h = num(v, "height in m")?;
                if !STEP_HEIGHT_M.contains(&h) {
                    return Err(format!(
                        "step {h} m is outside {}..={} m (a step up must stay below \
                         the stroke demonstrated 3 cm above the centre)",
                        STEP_HEIGHT_M.start(),
                        STEP_HEIGHT_M.end()
                    ));
                }
                Ok(SurfaceSpec::Step { height_m: h })
            }
            _ => Err(format!(
                "`{s}` is not one of flat, tilted:DEG, curved:RADIUS_M, step:HEIGHT_M"
            )),
        }
    }
}

impl SurfaceSpec {
    /// The simulator's surface, placed under `robot`'s wiping centre.
    #[must_use]
    pub fn sim_surface(self, c: [f64; 3]) -> Surface {
        match self {
            SurfaceSpec::Flat => Surface::Flat { height: c[2] },
            // The wipe runs along y: tilt about x, and lay the cylinder's axis
            // along x, so that the height changes along the motion.
            SurfaceSpec::Tilted { degrees } => Surface::Tilted {
                height: c[2],
                angle_x_rad: degrees.to_radians(),
                angle_y_rad: 0.0,
                center: [c[0], c[1]],
            },
            // A sphere: along the wipe (x constant) it curves the path exactly
            // as a cylinder across it would, and its contact with the sponge
            // is a single smooth point (parry's cylinder–box contact switches
            // between polygonal features and makes the force jump).
            SurfaceSpec::Curved { radius_m } => Surface::Sphere {
                radius: radius_m,
                center: [c[0], c[1]],
                top_height: c[2],
            },
            SurfaceSpec::Step { height_m } => Surface::Step {
                height: c[2],
                step_height: height_m,
                edge_x: c[0],
            },
        }
    }
}

impl std::fmt::Display for SurfaceSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SurfaceSpec::Flat => write!(f, "flat"),
            SurfaceSpec::Tilted { degrees } => write!(f, "tilted:{degrees}"),
            SurfaceSpec::Curved { radius_m } => write!(f, "curved:{radius_m}"),
            SurfaceSpec::Step { height_m } => write!(f, "step:{height_m}"),
        }
    }
}

/// Who coaches during a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoachSpec {
    /// Nobody.
    None,
    /// Pushes on the wrist at a part of the period, learned from the
    /// measured force (eq. (26), Figs. 8–9).
    Force,
    /// The same pushes on an arm made compliant across the wipe, learned
    /// from its displacement (eq. (32), Fig. 8 right).
    PositionError,
    /// Gestures: a pull, pointing to a new centre, an open hand (Figs. 10, 12).
    Gesture,
    /// Motion-capture markers near the tool (eq. (27)).
    Markers,
}

impl CoachSpec {
    /// The name used on the command line and in metrics.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            CoachSpec::None => "none",
            CoachSpec::Force => "force",
            CoachSpec::PositionError => "position-error",
            CoachSpec::Gesture => "gesture",
            CoachSpec::Markers => "markers",
        }
    }
}

impl std::fmt::Display for CoachSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for CoachSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(CoachSpec::None),
            "force" => Ok(CoachSpec::Force),
            "position-error" => Ok(CoachSpec::PositionError),
            "gesture" => Ok(CoachSpec::Gesture),
            "markers" => Ok(CoachSpec::Markers),
            _ => Err(format!(
                "`{s}` is not one of none, force, position-error, gesture, markers"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The edges of each documented range parse; just beyond them the
    /// surface is refused, naming the range (`perimo wipe` exits with 2).
    #[test]
    fn surface_ranges_are_refused_beyond_their_edges() {
        for (ok, want) in [
            ("tilted:15", SurfaceSpec::Tilted { degrees: 15.0 }),
            ("tilted:-15", SurfaceSpec::Tilted { degrees: -15.0 }),
            ("curved:0.2", SurfaceSpec::Curved { radius_m: 0.2 }),
            ("curved:10", SurfaceSpec::Curved { radius_m: 10.0 }),
            ("step:0.02", SurfaceSpec::Step { height_m: 0.02 }),
            ("step:-0.05", SurfaceSpec::Step { height_m: -0.05 }),
        ] {
            assert_eq!(ok.parse::<SurfaceSpec>(), Ok(want), "{ok}");
        }
        for (bad, says) in [
            ("tilted:15.5", "±15°"),
            ("tilted:-30", "±15°"),
            ("curved:0.19", "0.2–10 m"),
            ("curved:10.5", "0.2–10 m"),
            ("step:0.021", "-0.05..=0.02 m"),
            ("step:0.05", "-0.05..=0.02 m"),
            ("step:-0.051", "-0.05..=0.02 m"),
        ] {
            let e = bad.parse::<SurfaceSpec>().unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    /// `control` reaches the arm's spec in either spelling; it is refused
    /// with a preset (whose mode is the paper's) and when it names no mode.
    #[test]
    fn an_arm_s_control_mode_is_parsed_once() {
        let args = |control| RobotArgs {
            robot: "arm.urdf",
            base_link: Some("base"),
            flange_link: Some("tool0"),
            tool_mount: None,
            package_dirs: &[],
            control,
        };
        for (given, want) in [
            (None, perimo_sim::ArmControl::TorqueImpedance),
            (
                Some("joint-position"),
                perimo_sim::ArmControl::JointPosition,
            ),
            (
                Some("joint_position"),
                perimo_sim::ArmControl::JointPosition,
            ),
            (
                Some("torque-impedance"),
                perimo_sim::ArmControl::TorqueImpedance,
            ),
        ] {
            let Ok(perimo_sim::Robot::Urdf(spec)) = robot_of(&args(given)) else {
                panic!("{given:?}");
            };
            assert_eq!(spec.control, want);
        }
        let e = robot_of(&args(Some("velocity"))).unwrap_err();
        assert!(e.contains("torque-impedance, joint-position"), "{e}");
        let preset = RobotArgs {
            robot: "armar3",
            base_link: None,
            flange_link: None,
            ..args(Some("joint-position"))
        };
        assert!(
            robot_of(&preset)
                .unwrap_err()
                .contains("control is for an arm")
        );
    }
}

/// How a user names an arm (`perimo wipe --robot`, `run_wipe(robot=...)`):
/// a preset's id, or a URDF file with its base and flange links.
#[derive(Debug, Clone, Copy)]
pub struct RobotArgs<'a> {
    /// A preset's id (`kuka-lwr4`, `armar3`, `cbi`), or the URDF's path.
    pub robot: &'a str,
    /// The link the arm stands on (URDF only).
    pub base_link: Option<&'a str>,
    /// The link the sensor and the sponge are mounted on (URDF only).
    pub flange_link: Option<&'a str>,
    /// `"x y z roll pitch yaw"` of the sensor's face in the flange frame.
    pub tool_mount: Option<&'a str>,
    /// Where `package://` meshes are looked up.
    pub package_dirs: &'a [std::path::PathBuf],
    /// How the arm is driven: `torque-impedance` or `joint-position`.
    pub control: Option<&'a str>,
}

/// The arm `a` names.
///
/// # Errors
/// A message naming the option: URDF options with a preset, a URDF path
/// without the two links, a name that is neither, a bad `tool_mount`.
pub fn robot_of(a: &RobotArgs) -> Result<perimo_sim::Robot, String> {
    let urdf_only = [
        ("base-link", a.base_link.is_some()),
        ("flange-link", a.flange_link.is_some()),
        ("tool-mount", a.tool_mount.is_some()),
        ("package-dir", !a.package_dirs.is_empty()),
        ("control", a.control.is_some()),
    ];
    if let Ok(m) = a.robot.parse::<perimo_sim::RobotModel>() {
        if let Some((opt, _)) = urdf_only.iter().find(|(_, given)| *given) {
            return Err(format!(
                "{opt} is for an arm from its URDF; `{}` is a preset",
                a.robot
            ));
        }
        return Ok(m.into());
    }
    let path = std::path::Path::new(a.robot);
    let is_path = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
        || a.robot.contains(std::path::MAIN_SEPARATOR);
    if !is_path {
        return Err(format!(
            "robot `{}` is not one of kuka-lwr4, armar3, cbi, nor the path of a .urdf file",
            a.robot
        ));
    }
    let (Some(base), Some(flange)) = (a.base_link, a.flange_link) else {
        return Err(format!(
            "robot {}: an arm from its URDF needs base-link and flange-link",
            a.robot
        ));
    };
    let mut spec = perimo_sim::ArmSpec::new(path, base, flange);
    if let Some(t) = a.tool_mount {
        let v: Vec<f64> = t
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|e| format!("tool-mount `{t}`: {e}"))?;
        let Ok(m) = <[f64; 6]>::try_from(v) else {
            return Err(format!(
                "tool-mount `{t}`: give six numbers, x y z roll pitch yaw"
            ));
        };
        if m.iter().any(|x| !x.is_finite()) {
            return Err(format!("tool-mount `{t}`: the numbers must be finite"));
        }
        spec.tool_mount = m;
    }
    spec.package_dirs = a.package_dirs.to_vec();
    if let Some(c) = a.control {
        spec.control = c.parse()?;
    }
    Ok(spec.into())
}

//! What a scenario is made of, as the command line and the configuration
//! name it: the surface ([`SurfaceSpec`]) and the coach ([`CoachSpec`]).

use perimo_sim::{RobotModel, Surface};
use serde::Serialize;

/// The surface of a scenario, as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum SurfaceSpec {
    /// A horizontal table.
    Flat,
    /// A table tilted about the x axis (its height changes along the left–right wipe), degrees.
    Tilted {
        /// Tilt, degrees.
        degrees: f64,
    },
    /// A curved surface under the wiping motion (a sphere whose top is at the
    /// wiping centre), radius in m.
    Curved {
        /// Radius, m.
        radius_m: f64,
    },
    /// A step across the motion at the centre, height in m.
    Step {
        /// Step height, m.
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
                if d.abs() > 30.0 {
                    return Err(format!("tilt {d}° is outside ±30°"));
                }
                Ok(SurfaceSpec::Tilted { degrees: d })
            }
            Some(("curved", v)) => {
                let r = num(v, "radius in m")?;
                if !(0.2..=10.0).contains(&r) {
                    return Err(format!("radius {r} m is outside 0.2–10 m"));
                }
                Ok(SurfaceSpec::Curved { radius_m: r })
            }
            Some(("step", v)) => {
                let h = num(v, "height in m")?;
                if h.abs() > 0.05 {
                    return Err(format!("step {h} m is outside ±0.05 m"));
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
    pub fn sim_surface(self, robot: RobotModel) -> Surface {
        let c = robot.nominal_wiping_center();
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
    /// Pushes on the wrist at a part of the period (Figs. 8–9).
    Force,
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
            "gesture" => Ok(CoachSpec::Gesture),
            "markers" => Ok(CoachSpec::Markers),
            _ => Err(format!("`{s}` is not one of none, force, gesture, markers")),
        }
    }
}

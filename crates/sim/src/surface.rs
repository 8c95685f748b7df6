//! Surfaces the sponge wipes: analytic ground truth plus the rapier colliders.

use nalgebra::{UnitQuaternion, Vector3};

use crate::config::{finite, range};
use crate::error::SimError;

/// Half thickness of the slab colliders that realise planar surfaces (m).
pub(crate) const SLAB_HALF_THICKNESS: f64 = 0.05;
/// Half extent of the table colliders in x and y (m): a 0.7 m × 0.7 m table
/// around the robot's wiping centre (or the surface's own centre), so that
/// it does not cut through the robot's base.
pub(crate) const SLAB_HALF_EXTENT: f64 = 0.35;

/// A rigid surface in the robot's base frame (z up). The sponge supplies all
/// the compliance; surfaces are rigid rapier colliders.
///
/// [`Surface::height_at`] describes the unbounded analytic surface; the
/// collider is a 0.7 m × 0.7 m piece of it centred on the surface's own
/// centre or, for surfaces without one (flat, step, moving), on the robot's
/// [`crate::RobotModel::nominal_wiping_center`]. Cylinders are 0.7 m long.
/// A step's two sides are slabs cut at the edge inside that square (one
/// slab if the edge is outside it). A sphere or a cylinder is a whole rapier
/// ball or cylinder, whose contacts with the arm's links outside the square
/// are dropped, so that a large one does not reach under the robot's base
/// (the sponge's are kept: it wipes at the centre).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Surface {
    /// No surface (free space).
    None,
    /// A horizontal table whose top is at `height` (m).
    Flat {
        /// Height of the top face (m).
        height: f64,
    },
    /// A plane through (`center`, `height`) with normal `Ry(angle_y) Rx(angle_x) ẑ`.
    Tilted {
        /// Height of the plane above `center` (m).
        height: f64,
        /// Rotation about the base x axis (rad); positive raises +y.
        angle_x_rad: f64,
        /// Rotation about the base y axis (rad); positive lowers +x.
        angle_y_rad: f64,
        /// (x, y) of the pivot point (m).
        center: [f64; 2],
    },
    /// A horizontal cylinder (a curved table) whose highest line is at `top_height`.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Direction of the axis in the x–y plane, angle from +x (rad).
        axis_yaw_rad: f64,
        /// (x, y) of a point on the axis (m).
        center: [f64; 2],
        /// Height of the top line (m).
        top_height: f64,
    },
    /// A sphere whose top is at (`center`, `top_height`).
    Sphere {
        /// Radius (m).
        radius: f64,
        /// (x, y) of the centre (m).
        center: [f64; 2],
        /// Height of the top point (m).
        top_height: f64,
    },
    /// A table at `height` for x < `edge_x` and `height + step_height` beyond.
    Step {
        /// Height of the lower part (m).
        height: f64,
        /// Height change at the edge (m, may be negative).
        step_height: f64,
        /// x of the edge (m).
        edge_x: f64,
    },
    /// A flat table whose height moves slowly: `height + amplitude sin(2π t / period_s)`.
    Moving {
        /// Mean height (m).
        height: f64,
        /// Amplitude (m).
        amplitude: f64,
        /// Period (s).
        period_s: f64,
    },
}

impl Surface {
    /// A short description with the numbers, for messages: `the flat table
    /// at z = 0.700 m`.
    #[must_use]
    pub fn describe(&self) -> String {
        match *self {
            Self::None => "no surface".into(),
            Self::Flat { height } => format!("the flat table at z = {height:.3} m"),
            Self::Tilted { height, .. } => format!("the tilted table at z = {height:.3} m"),
            Self::Cylinder {
                radius, top_height, ..
            } => {
                format!("the cylinder of radius {radius} m with its top at z = {top_height:.3} m")
            }
            Self::Sphere {
                radius, top_height, ..
            } => {
                format!("the sphere of radius {radius} m with its top at z = {top_height:.3} m")
            }
            Self::Step {
                height,
                step_height,
                ..
            } => {
                format!("the step at z = {height:.3} m ({step_height:+.3} m)")
            }
            Self::Moving { height, .. } => format!("the moving table at z = {height:.3} m"),
        }
    }

    /// Height of the surface top at (x, y) at time `t` (s), `None` where there
    /// is no surface below (free space, beside a cylinder or sphere).
    #[must_use]
    pub fn height_at(&self, x: f64, y: f64, t: f64) -> Option<f64> {
        match *self {
            Surface::None => None,
            Surface::Flat { height } => Some(height),
            Surface::Tilted { height, center, .. } => {
                let n = self.tilted_normal();
                Some(height - (n.x * (x - center[0]) + n.y * (y - center[1])) / n.z)
            }
            Surface::Cylinder {
                radius,
                axis_yaw_rad,
                center,
                top_height,
            } => {
                // Distance from the axis, measured horizontally across it.
                let (s, c) = axis_yaw_rad.sin_cos();
                let d = -(x - center[0]) * s + (y - center[1]) * c;
                (d.abs() <= radius).then(|| top_height - radius + (radius * radius - d * d).sqrt())
            }
            Surface::Sphere {
                radius,
                center,
                top_height,
            } => {
                let d2 = (x - center[0]).powi(2) + (y - center[1]).powi(2);
                (d2 <= radius * radius).then(|| top_height - radius + (radius * radius - d2).sqrt())
            }
            Surface::Step {
                height,
                step_height,
                edge_x,
            } => Some(if x < edge_x {
                height
            } else {
                height + step_height
            }),
            Surface::Moving { .. } => Some(self.moving_height(t)),
        }
    }

    /// Outward unit normal of the surface at (x, y, t), `None` where
    /// [`Self::height_at`] is `None`. At a step edge the normal of the side
    /// `x` falls on is returned (+z).
    #[must_use]
    pub fn normal_at(&self, x: f64, y: f64, t: f64) -> Option<[f64; 3]> {
        let z = self.height_at(x, y, t)?;
        let n = match *self {
            Surface::Tilted { .. } => self.tilted_normal(),
            Surface::Cylinder {
                radius,
                axis_yaw_rad,
                center,
                top_height,
            } => {
                let (s, c) = axis_yaw_rad.sin_cos();
                let d = -(x - center[0]) * s + (y - center[1]) * c;
                let across = Vector3::new(-s, c, 0.0);
                (across * d + Vector3::z() * (z - (top_height - radius))) / radius
            }
            Surface::Sphere {
                radius,
                center,
                top_height,
            } => Vector3::new(x - center[0], y - center[1], z - (top_height - radius)) / radius,
            _ => Vector3::z(),
        };
        let n = n.normalize();
        Some([n.x, n.y, n.z])
    }

    pub(crate) fn tilted_rotation(&self) -> UnitQuaternion<f64> {
        match *self {
            Surface::Tilted {
                angle_x_rad,
                angle_y_rad,
                ..
            } => {
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle_y_rad)
                    * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle_x_rad)
            }
            _ => UnitQuaternion::identity(),
        }
    }

    fn tilted_normal(&self) -> Vector3<f64> {
        self.tilted_rotation() * Vector3::z()
    }

    pub(crate) fn moving_height(&self, t: f64) -> f64 {
        match *self {
            Surface::Moving {
                height,
                amplitude,
                period_s,
            } => height + amplitude * (std::f64::consts::TAU * t / period_s).sin(),
            _ => 0.0,
        }
    }

    /// Checks the numbers.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] / [`SimError::OutOfRange`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        const H: f64 = 10.0;
        match *self {
            Surface::None => Ok(()),
            Surface::Flat { height } => range("surface.height", height, -H, H),
            Surface::Tilted {
                height,
                angle_x_rad,
                angle_y_rad,
                center,
            } => {
                range("surface.height", height, -H, H)?;
                range("surface.angle_x_rad", angle_x_rad, -1.2, 1.2)?;
                range("surface.angle_y_rad", angle_y_rad, -1.2, 1.2)?;
                finite("surface.center", &center)
            }
            Surface::Cylinder {
                radius,
                axis_yaw_rad,
                center,
                top_height,
            } => {
                range("surface.radius", radius, 0.01, 100.0)?;
                range("surface.axis_yaw_rad", axis_yaw_rad, -10.0, 10.0)?;
                range("surface.top_height", top_height, -H, H)?;
                finite("surface.center", &center)
            }
            Surface::Sphere {
                radius,
                center,
                top_height,
            } => {
                range("surface.radius", radius, 0.01, 100.0)?;
                range("surface.top_height", top_height, -H, H)?;
                finite("surface.center", &center)
            }
            Surface::Step {
                height,
                step_height,
                edge_x,
            } => {
                range("surface.height", height, -H, H)?;
                range("surface.step_height", step_height, -1.0, 1.0)?;
                range("surface.edge_x", edge_x, -H, H)
            }
            Surface::Moving {
                height,
                amplitude,
                period_s,
            } => {
                range("surface.height", height, -H, H)?;
                range("surface.amplitude", amplitude, 0.0, 1.0)?;
                range("surface.period_s", period_s, 0.01, 1.0e6)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_step_moving_heights() {
        assert_eq!(Surface::None.height_at(0.0, 0.0, 0.0), None);
        assert_eq!(
            Surface::Flat { height: 0.1 }.height_at(3.0, -2.0, 9.0),
            Some(0.1)
        );
        let s = Surface::Step {
            height: 0.1,
            step_height: 0.02,
            edge_x: 0.5,
        };
        assert_eq!(s.height_at(0.49, 0.0, 0.0), Some(0.1));
        assert!((s.height_at(0.5, 0.0, 0.0).unwrap() - 0.12).abs() < 1e-15);
        let m = Surface::Moving {
            height: 0.1,
            amplitude: 0.01,
            period_s: 8.0,
        };
        assert!((m.height_at(0.0, 0.0, 2.0).unwrap() - 0.11).abs() < 1e-15);
        assert!((m.height_at(0.0, 0.0, 6.0).unwrap() - 0.09).abs() < 1e-15);
    }

    #[test]
    fn tilted_plane_height_and_normal() {
        let s = Surface::Tilted {
            height: 0.15,
            angle_x_rad: 0.0,
            angle_y_rad: 0.1,
            center: [0.5, 0.0],
        };
        // Positive angle about y lowers +x by tan(0.1) per metre.
        let h = s.height_at(0.6, 0.3, 0.0).unwrap();
        assert!((h - (0.15 - 0.1 * 0.1f64.tan())).abs() < 1e-12);
        let n = s.normal_at(0.6, 0.3, 0.0).unwrap();
        assert!((n[0] - 0.1f64.sin()).abs() < 1e-12 && n[1].abs() < 1e-12);
        let s = Surface::Tilted {
            height: 0.0,
            angle_x_rad: 0.2,
            angle_y_rad: 0.0,
            center: [0.0, 0.0],
        };
        // Positive angle about x raises +y.
        assert!((s.height_at(0.0, 1.0, 0.0).unwrap() - 0.2f64.tan()).abs() < 1e-12);
    }

    #[test]
    fn curved_surfaces() {
        let c = Surface::Cylinder {
            radius: 0.5,
            axis_yaw_rad: 0.0,
            center: [0.5, 0.0],
            top_height: 0.2,
        };
        // Axis along x: the height varies with y only.
        assert!((c.height_at(0.9, 0.0, 0.0).unwrap() - 0.2).abs() < 1e-12);
        let y = 0.3;
        let want = 0.2 - 0.5 + (0.25f64 - y * y).sqrt();
        assert!((c.height_at(0.1, y, 0.0).unwrap() - want).abs() < 1e-12);
        assert_eq!(c.height_at(0.5, 0.6, 0.0), None);
        let n = c.normal_at(0.5, y, 0.0).unwrap();
        assert!((n[1] - y / 0.5).abs() < 1e-12 && n[0].abs() < 1e-12);
        let s = Surface::Sphere {
            radius: 1.0,
            center: [0.5, 0.0],
            top_height: 0.2,
        };
        assert!((s.height_at(0.5, 0.0, 0.0).unwrap() - 0.2).abs() < 1e-12);
        let n = s.normal_at(1.1, 0.0, 0.0).unwrap();
        assert!((n[0] - 0.6).abs() < 1e-12 && (n[2] - 0.8).abs() < 1e-12);
    }
}

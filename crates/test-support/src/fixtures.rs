//! A point robot on an elastic table: the tool is where it was commanded,
//! and the table pushes back with `stiffness_n_m` per metre below its
//! surface. It stands in for an arm where a test is about the controller.

use perimo_controller::{Controller, Feedback, Inputs, Output};

/// An elastic table under a point robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticTable {
    /// Height of the surface, m.
    pub height_m: f64,
    /// Stiffness, N/m.
    pub stiffness_n_m: f64,
    /// Coulomb friction coefficient against the motion along y.
    pub friction: f64,
    /// Amplitude of a 91 rad/s ripple on the normal force, N (a live
    /// sensor's reading never repeats bit for bit).
    pub ripple_n: f64,
}

impl ElasticTable {
    /// A 1000 N/m table at `height_m`, without friction or ripple.
    #[must_use]
    pub const fn at(height_m: f64) -> Self {
        Self {
            height_m,
            stiffness_n_m: 1000.0,
            friction: 0.0,
            ripple_n: 0.0,
        }
    }

    /// The normal force on a tool at height `z`, N.
    #[must_use]
    pub fn normal_force(&self, z: f64) -> f64 {
        if z < self.height_m {
            self.stiffness_n_m * (self.height_m - z)
        } else {
            0.0
        }
    }

    /// What the robot reports at time `t` with the tool at `pos` moving at
    /// `vel`, pushed along x with `push_n` (tool pointing down, 7 joints at 0).
    #[must_use]
    pub fn feedback(&self, t: f64, pos: [f64; 3], vel: [f64; 3], push_n: f64) -> Feedback {
        let fz = self.normal_force(pos[2]);
        let fy = if self.friction == 0.0 {
            0.0
        } else {
            -self.friction * fz * vel[1].signum()
        };
        let ripple = if self.ripple_n == 0.0 {
            0.0
        } else {
            self.ripple_n * (t * 91.0).sin()
        };
        Feedback {
            time: t,
            tool_position: pos,
            tool_orientation: [1.0, 0.0, 0.0, 0.0], // (x, y, z, w): pointing down
            tool_velocity: vel,
            wrench: [push_n, fy, fz + ripple, 0.0, 0.0, 0.0],
            q: [0.0; 7],
        }
    }
}

/// The demonstration the point-robot tests give: on every 4th cycle `k`
/// (at `t = (k + 1) dt`), a sample of a 0.8 Hz, ±8 cm wipe along y at
/// x = 0.55 m and height `z`, with the 4 `dt` since the previous one.
#[must_use]
pub fn wipe_demo(k: usize, dt: f64, z: f64) -> Option<([f64; 3], f64)> {
    let t = (k + 1) as f64 * dt;
    k.is_multiple_of(4).then(|| {
        (
            [0.55, 0.08 * (std::f64::consts::TAU * 0.8 * t).sin(), z],
            4.0 * dt,
        )
    })
}

/// One cycle of `c` on `fb` with the demonstration sample `demo` (if any)
/// and no coach.
pub fn step_demo(
    c: &mut Controller,
    fb: &Feedback,
    demo: Option<([f64; 3], f64)>,
    out: &mut Output,
) {
    let inputs = Inputs {
        demo,
        ..Inputs::default()
    };
    c.step(fb, &inputs, out);
}

//! The coaching error of a cycle, the same in task and joint space: the
//! gesture field's coupling plus the push, (26) or (32), and the marker
//! field (27).

use crate::{ControllerConfig, PushCoaching};

/// The coaching error per task-space DOF (`c_y` of the gesture field plus
/// the push and the markers) and whether a push or the markers coached.
///
/// With [`PushCoaching::PositionError`] the displacement (32) is learned
/// only while the wrist sensor feels a push, told from the contact and its
/// friction by the dead band of (26) ([`perimo_adapt::ForceCoaching`]). On
/// the compliant axis the sponge's friction holds the arm where a push left
/// it (up to `μ F_c / K_c`, 18 mm at 6 N and 200 N/m), so an ungated (32)
/// would learn that leftover displacement all over the period (measured:
/// 11.9 mm of change outside the pushed part, as much as inside).
pub(crate) fn coaching_error(
    cfg: &ControllerConfig,
    c_y: [f64; 3],
    measured: &[f64; 3],
    commanded: &[f64; 3],
    x: &[f64; 3],
    markers: Option<&[[f64; 3]]>,
) -> ([f64; 3], bool) {
    let mut err = c_y;
    let mut e = [0.0; 3];
    let pushed = cfg.force_coaching.error(measured, &mut e).unwrap_or(false);
    let mut coached = match cfg.push_coaching {
        PushCoaching::Force => pushed,
        PushCoaching::PositionError => {
            e = [0.0; 3];
            pushed
                && cfg
                    .position_coaching
                    .error(commanded, x, &mut e)
                    .unwrap_or(false)
        }
    };
    for (a, b) in err.iter_mut().zip(e) {
        *a += b;
    }
    if let Some(markers) = markers
        && let Ok(e) = cfg.markers.error(x, markers)
        && e != 0.0
    {
        err[cfg.marker_dof] += e;
        coached = true;
    }
    (err, coached)
}

/// The measured force `f` told apart along the surface's normal `n` (unit):
/// the part across the surface in the first two entries' place, the normal
/// force's magnitude in the third. On a table `n = ẑ` and `f` is returned
/// as it is; on a tilted one the normal force's horizontal part (`F_n sin θ`,
/// 1.6 N at 6 N on 15°) would otherwise look like a coach's push across
/// the wipe, on top of the friction along it.
pub(crate) fn in_surface_frame(f: &[f64; 3], n: &[f64; 3]) -> [f64; 3] {
    let f_n = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
    [f[0] - f_n * n[0], f[1] - f_n * n[1], f_n]
}

/// The unit normal (upwards) of the plane `z = a + s[0] x + s[1] y`.
pub(crate) fn normal_of_slope(s: [f64; 2]) -> [f64; 3] {
    let norm = (s[0] * s[0] + s[1] * s[1] + 1.0).sqrt();
    if norm.is_finite() {
        [-s[0] / norm, -s[1] / norm, 1.0 / norm]
    } else {
        [0.0, 0.0, 1.0]
    }
}

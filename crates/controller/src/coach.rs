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

//! The piece of an unbounded surface that is the table: the arm's contacts
//! with a sphere or cylinder collider count only inside the surface's
//! square footprint (0.7 m × 0.7 m, as [`crate::Surface`] documents).
//!
//! A ball of 5 m radius whose top is at the LWR-4's wiping centre reaches
//! under the robot's base: its top at x = 0 is 1–3 cm above the bottom of
//! `link_1` (for radii of about 3 m and more). `link_1` can only turn about
//! the vertical axis, so a contact on it with a near-vertical normal is a
//! constraint the multibody cannot meet (its effective mass along the
//! normal is almost zero): the solver's impulse grows to ~10¹⁸ and the arm
//! diverges as soon as joint 1 turns. rapier has no intersection of
//! shapes, so the ball stays a ball (one smooth contact point for the
//! sponge) and this hook drops the solver contacts outside the footprint.
//!
//! The hook flag is on the arm's link colliders, not on the surface's nor
//! the sponge's, and only while a surface has a footprint: rapier recycles
//! a pair's contacts between full updates only when no hook is involved,
//! and the sponge's contact keeps that (a flag on the sphere made every
//! step a full update and changed the checked-in metrics of a `curved:0.5`
//! run by ~0.5 %), as do the arm's links over a slab. The sponge wipes at
//! the centre of the square, so it is not clipped.

use rapier3d::prelude::{ActiveHooks, ColliderHandle, ContactModificationContext, PhysicsHooks};

/// The footprint of one surface collider: a rectangle in the x–y plane.
#[derive(Debug, Clone, Copy)]
pub(super) struct Footprint {
    pub(super) collider: ColliderHandle,
    /// Centre (m).
    pub(super) center: [f32; 2],
    /// cos and sin of the rectangle's first axis' angle from +x.
    pub(super) axis: [f32; 2],
    /// Half extents along the first axis and across it (m).
    pub(super) half: [f32; 2],
}

impl Footprint {
    /// The hook flag the arm's link colliders carry.
    pub(super) const HOOKS: ActiveHooks = ActiveHooks::MODIFY_SOLVER_CONTACTS;

    /// Whether the world point (x, y) is inside (the boundary included).
    pub(super) fn contains(&self, x: f32, y: f32) -> bool {
        let (dx, dy) = (x - self.center[0], y - self.center[1]);
        let [c, s] = self.axis;
        let along = c * dx + s * dy;
        let across = -s * dx + c * dy;
        along.abs() <= self.half[0] && across.abs() <= self.half[1]
    }
}

/// The hooks of a world step: the footprints of its surface colliders.
pub(super) struct FootprintHooks<'a>(pub(super) &'a [Footprint]);

impl PhysicsHooks for FootprintHooks<'_> {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (c1, c2) = (context.collider1, context.collider2);
        let Some((fp, first)) = self.0.iter().find_map(|f| {
            if f.collider == c1 {
                Some((f, true))
            } else if f.collider == c2 {
                Some((f, false))
            } else {
                None
            }
        }) else {
            return;
        };
        let Some(rigid) = context.rigid_mut() else {
            return;
        };
        // Inside the hook both anchors are world points; take the one on the surface.
        rigid.solver_contacts.retain(|sc| {
            let p = if first { sc.anchor1 } else { sc.anchor2 };
            fp.contains(p.x, p.y)
        });
    }
}

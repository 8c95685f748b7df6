//! The messages' layouts, pinned at compile time and listed at run time
//! (the Python ctypes mirrors are checked against them).

use super::{
    DemoPoseMsg, GestureMsg, MAX_JOINTS, MAX_MARKERS, MarkersMsg, Message, RestoreMsg,
    RobotCommandMsg, RobotStateMsg, StateMsg,
};
use core::mem::{align_of, offset_of, size_of};

// ----------------------------------------------------------------------------
// Layouts
// ----------------------------------------------------------------------------

/// One field of a message layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct FieldLayout {
    /// Field name (the same in the ctypes mirror).
    pub name: &'static str,
    /// Byte offset from the start of the struct.
    pub offset: usize,
    /// Size in bytes.
    pub size: usize,
}

/// Size, alignment and field offsets of a message type, for checking a
/// foreign (ctypes) mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct MessageLayout {
    /// Rust struct name (the ctypes class name).
    pub name: &'static str,
    /// iceoryx2 type name.
    pub type_name: &'static str,
    /// Service name below the transport prefix.
    pub service: &'static str,
    /// `size_of` in bytes.
    pub size: usize,
    /// `align_of` in bytes.
    pub align: usize,
    /// Every field in declaration order.
    pub fields: &'static [FieldLayout],
}

macro_rules! layout {
    ($ty:ident { $($field:ident : $fty:ty),* $(,)? }) => {{
        const FIELDS: &[FieldLayout] = &[
            $(FieldLayout {
                name: stringify!($field),
                offset: offset_of!($ty, $field),
                size: size_of::<$fty>(),
            }),*
        ];
        MessageLayout {
            name: stringify!($ty),
            type_name: <$ty as Message>::TYPE_NAME,
            service: <$ty as Message>::SERVICE,
            size: size_of::<$ty>(),
            align: align_of::<$ty>(),
            fields: FIELDS,
        }
    }};
}

const LAYOUTS: [MessageLayout; 7] = [
    layout!(GestureMsg {
        version: u32,
        gesture: u32,
        timestamp_ns: u64,
        hand: u32,
        reserved0: u32,
        left_wrist: [f64; 3],
        left_elbow: [f64; 3],
        right_wrist: [f64; 3],
        right_elbow: [f64; 3],
        target: [f64; 3],
    }),
    layout!(MarkersMsg {
        version: u32,
        count: u32,
        timestamp_ns: u64,
        positions: [[f64; 3]; MAX_MARKERS],
    }),
    layout!(RestoreMsg {
        version: u32,
        reserved0: u32,
        timestamp_ns: u64,
        sequence: u64,
    }),
    layout!(DemoPoseMsg {
        version: u32,
        reserved0: u32,
        timestamp_ns: u64,
        sequence: u64,
        position: [f64; 3],
        orientation: [f64; 4],
    }),
    layout!(StateMsg {
        version: u32,
        phase: u32,
        timestamp_ns: u64,
        time_s: f64,
        phi: f64,
        omega: f64,
        tool_position: [f64; 3],
        desired_position: [f64; 3],
        force: [f64; 3],
        desired_force: f64,
        period_index: u64,
        deadline_misses: u64,
        dropped_log_records: u64,
    }),
    layout!(RobotStateMsg {
        version: u32,
        dof: u32,
        timestamp_ns: u64,
        sequence: u64,
        q: [f64; MAX_JOINTS],
        qd: [f64; MAX_JOINTS],
        tool_position: [f64; 3],
        tool_orientation: [f64; 4],
        wrench: [f64; 6],
    }),
    layout!(RobotCommandMsg {
        version: u32,
        mode: u32,
        timestamp_ns: u64,
        sequence: u64,
        dof: u32,
        reserved0: u32,
        q: [f64; MAX_JOINTS],
        target_position: [f64; 3],
        target_orientation: [f64; 4],
        stiffness: [f64; 6],
    }),
];

/// The layouts of all message types, in declaration order.
#[must_use]
pub fn layouts() -> &'static [MessageLayout] {
    &LAYOUTS
}

/// Compile-time proof that a layout has no implicit padding: the fields tile
/// the struct exactly, in order.
const fn tiles_exactly(layout: &MessageLayout) -> bool {
    let mut end = 0;
    let mut i = 0;
    while i < layout.fields.len() {
        if layout.fields[i].offset != end {
            return false;
        }
        end += layout.fields[i].size;
        i += 1;
    }
    end == layout.size
}

const _: () = {
    assert!(size_of::<GestureMsg>() == 144);
    assert!(size_of::<MarkersMsg>() == 208);
    assert!(size_of::<RestoreMsg>() == 24);
    assert!(size_of::<DemoPoseMsg>() == 80);
    assert!(size_of::<StateMsg>() == 144);
    assert!(size_of::<RobotStateMsg>() == 240);
    assert!(size_of::<RobotCommandMsg>() == 192);
    assert!(offset_of!(GestureMsg, timestamp_ns) == 8);
    assert!(offset_of!(GestureMsg, left_wrist) == 24);
    assert!(offset_of!(GestureMsg, target) == 120);
    assert!(offset_of!(MarkersMsg, positions) == 16);
    assert!(offset_of!(RestoreMsg, sequence) == 16);
    assert!(offset_of!(DemoPoseMsg, orientation) == 48);
    assert!(offset_of!(StateMsg, force) == 88);
    assert!(offset_of!(StateMsg, dropped_log_records) == 136);
    assert!(offset_of!(RobotStateMsg, qd) == 80);
    assert!(offset_of!(RobotStateMsg, wrench) == 192);
    assert!(offset_of!(RobotCommandMsg, q) == 32);
    assert!(offset_of!(RobotCommandMsg, stiffness) == 144);
    let mut i = 0;
    while i < LAYOUTS.len() {
        assert!(LAYOUTS[i].align == 8);
        assert!(tiles_exactly(&LAYOUTS[i]));
        i += 1;
    }
};

//! Validation helpers of the messages' fields.

use super::{
    FUTURE_TOLERANCE_NS, MSG_VERSION, MsgError, POSITION_LIMIT_M, QUATERNION_NORM_TOLERANCE,
};

// ----------------------------------------------------------------------------
// Validation helpers
// ----------------------------------------------------------------------------

pub(crate) fn check_version(got: u32) -> Result<(), MsgError> {
    if got == MSG_VERSION {
        Ok(())
    } else {
        Err(MsgError::WrongVersion {
            expected: MSG_VERSION,
            got,
        })
    }
}

pub(crate) fn check_time(timestamp_ns: u64, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
    if timestamp_ns > now_ns {
        let ahead_ns = timestamp_ns - now_ns;
        if ahead_ns > FUTURE_TOLERANCE_NS {
            return Err(MsgError::FromTheFuture {
                ahead_ns,
                tolerance_ns: FUTURE_TOLERANCE_NS,
            });
        }
        return Ok(());
    }
    let age_ns = now_ns - timestamp_ns;
    if age_ns > max_age_ns {
        return Err(MsgError::Stale { age_ns, max_age_ns });
    }
    Ok(())
}

pub(crate) fn check_reserved(field: &'static str, value: u64) -> Result<(), MsgError> {
    if value == 0 {
        Ok(())
    } else {
        Err(MsgError::ReservedNonZero { field, value })
    }
}

pub(crate) fn check_enum(field: &'static str, value: u32, max: u32) -> Result<(), MsgError> {
    if value <= max {
        Ok(())
    } else {
        Err(MsgError::InvalidEnum { field, value, max })
    }
}

pub(crate) fn check_count(
    field: &'static str,
    value: u32,
    min: usize,
    max: usize,
) -> Result<usize, MsgError> {
    let n = value as usize;
    if (min..=max).contains(&n) {
        Ok(n)
    } else {
        Err(MsgError::CountOutOfRange {
            field,
            value,
            min: min as u32,
            max: max as u32,
        })
    }
}

pub(crate) fn check_finite(field: &'static str, values: &[f64]) -> Result<(), MsgError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(MsgError::NonFinite { field, index }),
    }
}

pub(crate) fn check_range(
    field: &'static str,
    values: &[f64],
    min: f64,
    max: f64,
) -> Result<(), MsgError> {
    check_finite(field, values)?;
    match values.iter().position(|v| *v < min || *v > max) {
        None => Ok(()),
        Some(index) => Err(MsgError::OutOfRange {
            field,
            index,
            value: values[index],
            min,
            max,
        }),
    }
}

pub(crate) fn check_position(field: &'static str, p: &[f64; 3]) -> Result<(), MsgError> {
    check_range(field, p, -POSITION_LIMIT_M, POSITION_LIMIT_M)
}

pub(crate) fn check_quaternion(field: &'static str, q: &[f64; 4]) -> Result<(), MsgError> {
    check_finite(field, q)?;
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE {
        Ok(())
    } else {
        Err(MsgError::NotUnitQuaternion { field, norm })
    }
}

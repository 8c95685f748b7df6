//! Serial-chain kinematics (being written).

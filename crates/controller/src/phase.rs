//! The phases of §5 ([`Phase`]) and the transitions between them.

use serde::{Deserialize, Serialize};

/// The phases of §5 (and a safe stop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Learning from the demonstration stream.
    Demonstrate,
    /// Replaying the learned skill in free space.
    Reproduce,
    /// Moving against the desired force at a limited speed until contact.
    SeekContact,
    /// In contact, adapting to the surface.
    Adapt,
    /// Being coached.
    Coach,
    /// Safe stop: holding the last safe position, no feedback, no learning.
    Hold,
}

impl Phase {
    /// Every phase, in the order of their wire codes (see `perimo-ipc`).
    pub const ALL: [Phase; 6] = [
        Phase::Demonstrate,
        Phase::Reproduce,
        Phase::SeekContact,
        Phase::Adapt,
        Phase::Coach,
        Phase::Hold,
    ];

    /// The name used everywhere: metrics, logs, the CLI and Python.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Phase::Demonstrate => "demonstrate",
            Phase::Reproduce => "reproduce",
            Phase::SeekContact => "seek-contact",
            Phase::Adapt => "adapt",
            Phase::Coach => "coach",
            Phase::Hold => "hold",
        }
    }
}

/// A change of phase and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Controller time, s.
    pub time: f64,
    /// Phase before.
    pub from: Phase,
    /// Phase after.
    pub to: Phase,
    /// Why (static, so a transition allocates nothing).
    pub reason: &'static str,
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Phase {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Phase::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!(
                    "`{s}` is not one of demonstrate, reproduce, seek-contact, adapt, coach, hold"
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::Phase;

    #[test]
    fn a_phase_is_spelled_one_way() {
        for p in Phase::ALL {
            assert_eq!(p.to_string().parse::<Phase>(), Ok(p));
            assert_eq!(serde_json::to_value(p).unwrap(), p.name());
        }
        assert_eq!(Phase::SeekContact.name(), "seek-contact");
        assert!("seek_contact".parse::<Phase>().is_err());
    }
}

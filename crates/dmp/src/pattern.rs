//! A periodic DMP's motion pattern, kept aside and put back: the paper's
//! Fig. 10, where "the new motion pattern was switched back to the
//! original motion pattern" after coaching.

use crate::dmp::PeriodicDmp;
use crate::error::{DmpError, Result, check_len};

/// What a [`PeriodicDmp`]'s limit cycle is made of: the weights `w_i` of
/// eq. (3), and the goal `g`, amplitude `r` and frequency `Ω` it runs
/// towards (the targets of its modulation, not the values it is gliding
/// through). The state (`y`, `z`, `φ`) is not part of it: the motion goes on
/// from where it is.
///
/// Sized once by [`Pattern::of`]; [`Pattern::capture`] and
/// [`Pattern::restore`] copy into existing buffers and allocate nothing, so
/// that a control loop may call them.
///
/// # Example
/// ```
/// use perimo_dmp::{DmpConfig, Pattern, PeriodicDmp};
/// let mut dmp = PeriodicDmp::new(DmpConfig::new(2, 10), 5.0).unwrap();
/// let original = Pattern::of(&dmp);
/// dmp.weights_mut()[3] = 1.0; // a coach changed DOF 0
/// dmp.weights_mut()[13] = 2.0; // something else changed DOF 1
/// original.restore(&mut dmp, &[true, false]).unwrap();
/// assert_eq!(dmp.weights()[3], 0.0);
/// assert_eq!(dmp.weights()[13], 2.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    n_kernels: usize,
    weights: Vec<f64>,
    goal: Vec<f64>,
    amplitude: Vec<f64>,
    frequency: f64,
}

impl Pattern {
    /// The pattern of `dmp` now (allocates its buffers).
    #[must_use]
    pub fn of(dmp: &PeriodicDmp) -> Self {
        let (goal, amplitude, frequency) = dmp.targets();
        Self {
            n_kernels: dmp.n_kernels(),
            weights: dmp.weights().to_vec(),
            goal: goal.to_vec(),
            amplitude: amplitude.to_vec(),
            frequency,
        }
    }

    /// Copies the pattern of `dmp` into this one (no allocation). Refused,
    /// changing nothing, for a DMP of another size.
    pub fn capture(&mut self, dmp: &PeriodicDmp) -> Result<()> {
        self.check_size(dmp)?;
        let (goal, amplitude, frequency) = dmp.targets();
        self.weights.copy_from_slice(dmp.weights());
        self.goal.copy_from_slice(goal);
        self.amplitude.copy_from_slice(amplitude);
        self.frequency = frequency;
        Ok(())
    }

    /// Puts this pattern back into `dmp` for the DOFs where `dofs` is true
    /// (no allocation): their weights at once, their goal and amplitude as
    /// targets that the DMP reaches smoothly (its modulation time
    /// constant), and the frequency (shared by all DOFs) likewise. The other
    /// DOFs keep what they have. Refused, changing nothing, for a DMP of
    /// another size or a mask of another length.
    pub fn restore(&self, dmp: &mut PeriodicDmp, dofs: &[bool]) -> Result<()> {
        self.check_size(dmp)?;
        check_len("dofs", self.goal.len(), dofs.len())?;
        let n = self.n_kernels;
        for (d, _) in dofs.iter().enumerate().filter(|(_, on)| **on) {
            dmp.weights_mut()[d * n..(d + 1) * n]
                .copy_from_slice(&self.weights[d * n..(d + 1) * n]);
        }
        let (goal, amplitude, frequency) = dmp.targets_mut();
        for (d, _) in dofs.iter().enumerate().filter(|(_, on)| **on) {
            goal[d] = self.goal[d];
            amplitude[d] = self.amplitude[d];
        }
        *frequency = self.frequency;
        Ok(())
    }

    /// The weights, row-major as [`PeriodicDmp::weights`].
    #[must_use]
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The goal per DOF.
    #[must_use]
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// The amplitude per DOF.
    #[must_use]
    pub fn amplitude(&self) -> &[f64] {
        &self.amplitude
    }

    /// The frequency `Ω`, rad/s.
    #[must_use]
    pub fn frequency(&self) -> f64 {
        self.frequency
    }

    fn check_size(&self, dmp: &PeriodicDmp) -> Result<()> {
        if dmp.n_kernels() != self.n_kernels {
            return Err(DmpError::SizeMismatch {
                what: "kernels of the DMP (the pattern's)",
                expected: self.n_kernels,
                got: dmp.n_kernels(),
            });
        }
        check_len(
            "DOFs of the DMP (the pattern's)",
            self.goal.len(),
            dmp.dof(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::Pattern;
    use crate::{DmpConfig, PeriodicDmp};

    fn dmp() -> PeriodicDmp {
        let mut d = PeriodicDmp::new(DmpConfig::new(3, 12), 5.0).unwrap();
        for (i, w) in d.weights_mut().iter_mut().enumerate() {
            *w = (i as f64 * 0.7).sin() * 40.0;
        }
        d.set_goal_immediate(&[0.5, 0.1, 0.3]).unwrap();
        d
    }

    /// The limit cycle settled from phase 0 (sampled at the same phases
    /// whatever the DMP's phase now).
    fn cycle(d: &PeriodicDmp) -> Vec<f64> {
        let mut out = vec![0.0; 3 * 100];
        let mut d = d.clone();
        d.set_phase(0.0).unwrap();
        d.limit_cycle(3, &mut out).unwrap();
        out
    }

    /// Coaching changes weights, goal and frequency of DOFs 0 and 1;
    /// restoring them brings the limit cycle back exactly, while DOF 2
    /// (adapted to a surface meanwhile) keeps its change.
    #[test]
    fn restoring_brings_the_limit_cycle_back_on_the_chosen_dofs() {
        let mut d = dmp();
        let before = cycle(&d);
        let original = Pattern::of(&d);
        for _ in 0..700 {
            d.step(0.002, &[]).unwrap();
        }
        for w in &mut d.weights_mut()[..24] {
            *w += 15.0;
        }
        d.weights_mut()[30] += 20.0;
        d.set_goal(&[0.55, 0.15, 0.3]).unwrap();
        d.set_frequency(2.5).unwrap();
        let coached = cycle(&d);
        let max_diff = |a: &[f64], b: &[f64], k: usize| {
            a.chunks(3)
                .zip(b.chunks(3))
                .map(|(x, y)| (x[k] - y[k]).abs())
                .fold(0.0, f64::max)
        };
        assert!(max_diff(&before, &coached, 0) > 0.01);
        assert!(max_diff(&before, &coached, 2) > 0.001);
        let z_weights: Vec<f64> = d.weights_of(2).to_vec();
        original.restore(&mut d, &[true, true, false]).unwrap();
        assert_eq!(d.weights_of(0), original.weights_of_dof(0));
        assert_eq!(d.weights_of(1), original.weights_of_dof(1));
        assert_eq!(d.weights_of(2), &z_weights[..]);
        assert_eq!(original.frequency(), 5.0);
        let restored = cycle(&d);
        for k in 0..2 {
            assert!(max_diff(&before, &restored, k) < 1e-9, "DOF {k}");
        }
        // DOF 2 kept what it had learned.
        assert!(max_diff(&before, &restored, 2) > 0.001);
    }

    #[test]
    fn capture_and_restore_refuse_another_size_and_change_nothing() {
        let d = dmp();
        let mut p = Pattern::of(&d);
        let other = PeriodicDmp::new(DmpConfig::new(3, 13), 5.0).unwrap();
        assert!(p.capture(&other).is_err());
        assert_eq!(p, Pattern::of(&d));
        let mut d2 = dmp();
        d2.weights_mut()[0] = 99.0;
        assert!(p.restore(&mut d2, &[true, true]).is_err());
        assert_eq!(d2.weights()[0], 99.0);
        let mut two = PeriodicDmp::new(DmpConfig::new(2, 12), 5.0).unwrap();
        assert!(p.restore(&mut two, &[true, true]).is_err());
    }

    impl Pattern {
        fn weights_of_dof(&self, d: usize) -> &[f64] {
            &self.weights[d * self.n_kernels..(d + 1) * self.n_kernels]
        }
    }
}

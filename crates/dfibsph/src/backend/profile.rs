//! Wall time per phase of a backend's work, summed since the backend took its state:
//! the profile that `dfibsph bench` prints. Reading the clock twice per phase and step
//! costs far less than a microsecond, against milliseconds per phase.

use std::time::{Duration, Instant};

/// The phases of a step that a host backend times.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Predictor, corrector and history shift (Eqs. 14-21).
    Integrate,
    /// Each particle's place relative to the nearest body outline.
    NearBody,
    /// Neighbour lists: the validity check, builds and the sort by cell.
    Lists,
    /// The per-particle values the sweeps read, and the pairs within the support.
    Pairs,
    /// The first neighbour sweep: corrections, density gradients, wall curvature.
    Moments,
    /// The second neighbour sweep: the rates.
    Rates,
    /// Virtual forcing, damping, removal, volume of solid, capture, checks.
    Elementwise,
}

impl Phase {
    pub const ALL: [Phase; 7] = [
        Phase::Integrate,
        Phase::NearBody,
        Phase::Lists,
        Phase::Pairs,
        Phase::Moments,
        Phase::Rates,
        Phase::Elementwise,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Integrate => "integrate",
            Phase::NearBody => "near-body",
            Phase::Lists => "lists",
            Phase::Pairs => "pairs",
            Phase::Moments => "moments",
            Phase::Rates => "rates",
            Phase::Elementwise => "elementwise",
        }
    }
}

/// Summed wall time per phase.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Profile {
    spent: [Duration; 7],
}

impl Profile {
    /// Add the time since `since` to `phase`; returns now, to start the next phase.
    #[inline]
    pub fn lap(&mut self, phase: Phase, since: Instant) -> Instant {
        let now = Instant::now();
        self.spent[phase as usize] += now - since;
        now
    }

    /// Add another profile's times to this one.
    pub fn add(&mut self, other: &Profile) {
        for (a, b) in self.spent.iter_mut().zip(other.spent) {
            *a += b;
        }
    }

    /// The time spent per phase since `earlier` (a profile of the same backend).
    pub fn since(&self, earlier: &Profile) -> Profile {
        let mut p = *self;
        for (a, b) in p.spent.iter_mut().zip(earlier.spent) {
            *a = a.saturating_sub(b);
        }
        p
    }

    /// Each phase with its summed time, in schedule order.
    pub fn phases(&self) -> Vec<(Phase, Duration)> {
        Phase::ALL
            .iter()
            .map(|&p| (p, self.spent[p as usize]))
            .collect()
    }

    pub fn total(&self) -> Duration {
        self.spent.iter().sum()
    }

    /// One line: each phase's share of the total, in per cent.
    pub fn shares(&self) -> String {
        let total = self.total().as_secs_f64().max(1e-12);
        self.phases()
            .iter()
            .filter(|(_, d)| !d.is_zero())
            .map(|(p, d)| format!("{} {:.1} %", p.name(), 100.0 * d.as_secs_f64() / total))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_add_to_their_phase_and_shares_sum_to_the_total() {
        let mut p = Profile::default();
        let t0 = Instant::now() - Duration::from_millis(30);
        let t1 = p.lap(Phase::Rates, t0);
        assert!(p.phases()[5].1 >= Duration::from_millis(30));
        p.lap(Phase::Lists, t1 - Duration::from_millis(10));
        let mut q = Profile::default();
        q.add(&p);
        q.add(&p);
        assert_eq!(q.total(), 2 * p.total());
        assert_eq!(q.since(&p), p);
        let shares = p.shares();
        assert!(
            shares.starts_with("lists ") && shares.contains("rates "),
            "{shares}"
        );
        let sum: f64 = shares
            .split(", ")
            .map(|s| s.split(' ').nth(1).unwrap().parse::<f64>().unwrap())
            .sum();
        assert!((sum - 100.0).abs() < 0.2, "{shares}");
    }
}

//! The reference evaluator: the cell list and the neighbour list (with the kernel factor
//! of each pair) rebuilt at every force evaluation, and the scheme's passes one after
//! the other (`scheme::Scheme::evaluate`). Particles are sorted by cell at every step;
//! sums run in cell order, so the particles' memory order is part of the state and
//! `download` keeps it.

use super::host::{Evaluator, Reorder};
use super::profile::{Phase, Profile};
use super::Setting;
use crate::equations::{Fields, NearBody};
use crate::neighbours::{CellGrid, CellList, NeighbourList};
use crate::particles::Particles;
use crate::scheme::{Rates, Scheme};
use std::time::Instant;

pub struct ReferenceEvaluator {
    scheme: Scheme,
    grid: CellGrid,
    period: glam::DVec2,
    nl: NeighbourList,
    profile: Profile,
}

impl ReferenceEvaluator {
    pub fn new(setting: &Setting) -> Self {
        let (lo, hi) = setting.domain;
        ReferenceEvaluator {
            scheme: setting.scheme,
            grid: CellGrid::with_period(lo, hi, setting.scheme.kernel.support(), setting.period),
            period: setting.period,
            nl: NeighbourList::default(),
            profile: Profile::default(),
        }
    }
}

impl Evaluator for ReferenceEvaluator {
    const NAME: &'static str = "reference";
    const DOWNLOAD_IN_ID_ORDER: bool = false;

    fn evaluate(&mut self, p: &Particles, near_body: &[NearBody], out: &mut Rates) {
        let t = Instant::now();
        let cells = CellList::build(self.grid, &p.x);
        self.nl.rebuild(&cells, &p.x, &self.scheme.kernel);
        let t = self.profile.lap(Phase::Lists, t);
        let fields = Fields::of(p, near_body, self.period);
        self.scheme.evaluate(&fields, &self.nl, out);
        self.profile.lap(Phase::Rates, t);
    }

    /// Sort by cell at every step and at the start; a resumed state keeps its order.
    fn reorder(&mut self, p: &mut Particles, when: Reorder) {
        if when == Reorder::Resume {
            return;
        }
        let cells = CellList::build(self.grid, &p.x);
        p.permute(cells.order());
    }

    fn bytes(&self) -> usize {
        self.nl.count.capacity() * 4 + self.nl.j.capacity() * 4 + self.nl.f.capacity() * 8
    }

    fn profile(&self) -> Profile {
        self.profile
    }
}

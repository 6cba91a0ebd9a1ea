//! `random`: uniform random search in the box, the baseline every method must beat.
//! It ignores the initial population on purpose (a pure baseline).

use crate::problem::Bound;
use crate::rng::{Purpose, Streams};

use super::unit::uniform;
use super::{Setup, Solver, Told};

/// Designs per batch (simulated in parallel); any size gives the same sequence of
/// designs, since design k always comes from stream (Method, k / BATCH, k % BATCH).
pub(crate) const BATCH: usize = 16;

/// Uniform random search.
pub struct RandomSearch {
    bounds: Vec<Bound>,
    streams: Streams,
    batch: usize,
}

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    Box::new(RandomSearch {
        bounds: setup.bounds.clone(),
        streams: Streams::new(setup.seed),
        batch: 0,
    })
}

impl Solver for RandomSearch {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        let designs = (0..BATCH)
            .map(|i| {
                let mut rng = self.streams.stream(Purpose::Method, self.batch, i);
                uniform(&self.bounds, &mut rng)
            })
            .collect();
        self.batch += 1;
        Some(designs)
    }

    fn tell(&mut self, _told: &Told<'_>) {}
}

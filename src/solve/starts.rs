//! Start points of the local methods (`nelder-mead`, `levenberg-marquardt`): the
//! experiment's initial chromosomes in order of their error (evaluated first, at the
//! method's cost), then uniform points (stream `Restart`, restart number, 0).

use crate::problem::Bound;
use crate::rng::{Purpose, Streams};

use super::unit::{ranked, to_unit, uniform};
use super::Evaluated;

/// The queue of start points, in unit coordinates, with their known outcomes.
pub struct Starts {
    queue: Vec<(Vec<f64>, Evaluated)>,
    next: usize,
    random: usize,
    streams: Streams,
}

impl Starts {
    /// Starts from the evaluated initial population (`points` with `results`).
    pub fn new(
        points: &[Vec<f64>],
        results: &[Evaluated],
        bounds: &[Bound],
        streams: Streams,
    ) -> Self {
        let costs: Vec<f64> = results.iter().map(|r| r.cost).collect();
        let queue = ranked(&costs)
            .into_iter()
            .map(|i| (to_unit(&points[i], bounds), results[i].clone()))
            .collect();
        Self {
            queue,
            next: 0,
            random: 0,
            streams,
        }
    }

    /// The next start: a ranked chromosome with its outcome, or a uniform point whose
    /// outcome the caller must ask for.
    pub fn next(&mut self, bounds: &[Bound]) -> (Vec<f64>, Option<Evaluated>) {
        if self.next < self.queue.len() {
            let (u, e) = self.queue[self.next].clone();
            self.next += 1;
            return (u, Some(e));
        }
        self.random += 1;
        let mut rng = self.streams.stream(Purpose::Restart, self.random, 0);
        (to_unit(&uniform(bounds, &mut rng), bounds), None)
    }
}

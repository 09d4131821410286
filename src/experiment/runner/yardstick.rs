//! The yardsticks a run computes once: the oracle (constant actions) and the optimum.

use super::Experiment;
use crate::error::Result;
use crate::experiment::constant::{self, EpisodeMeans};
use crate::math::Ensemble;
use crate::records::OracleRecord;
use rayon::prelude::*;

impl Experiment<'_> {
    /// The oracle: every constant action's episodes from rest, one per start of its ensemble
    /// (`report.oracle_starts`), at every weight the schedules use, ordered by weight, then
    /// action; each record holds the ensemble means and the 95 % interval of the return. Also
    /// returns the physics steps its episodes simulated.
    pub(crate) fn oracle(&self) -> Result<(Vec<OracleRecord>, u64)> {
        let weights = self.config.schedule_weights();
        let actions = &self.config.gait.actions_deg;
        let starts = self.config.report.oracle_starts as usize;
        let jobs: Vec<(usize, usize)> = (0..actions.len())
            .flat_map(|a| (0..starts).map(move |k| (a, k)))
            .collect();
        let runs: Vec<(EpisodeMeans, u64)> = jobs
            .par_iter()
            .map(|&(action, member)| {
                let run = constant::run(
                    self.factory.model(),
                    self.factory.env_config(),
                    actions[action],
                    constant::lift_of(member),
                    0,
                )?;
                Ok((
                    run.episode(&self.factory.task().normalization, self.config.velocity),
                    run.physics_steps,
                ))
            })
            .collect::<Result<_>>()?;
        let physics_steps = runs.iter().map(|(_, steps)| steps).sum();
        let episodes: Vec<EpisodeMeans> = runs.into_iter().map(|(e, _)| e).collect();
        let mut out = Vec::new();
        for &weight in &weights {
            for (action, &freq_deg) in actions.iter().enumerate() {
                let members: Vec<&EpisodeMeans> = jobs
                    .iter()
                    .zip(&episodes)
                    .filter(|((a, _), _)| *a == action)
                    .map(|(_, e)| e)
                    .collect();
                let mean = |f: fn(&EpisodeMeans) -> f64| {
                    members.iter().map(|e| f(e)).sum::<f64>() / members.len() as f64
                };
                let returns: Vec<f64> = members.iter().map(|e| e.return_u(weight)).collect();
                let ensemble = Ensemble::of(&returns);
                out.push(OracleRecord {
                    weight,
                    freq_deg,
                    return_u: ensemble.mean,
                    return_u_ci_low: ensemble.ci_low,
                    return_u_ci_high: ensemble.ci_high,
                    starts: starts as u32,
                    power_w: mean(|e| e.power_w),
                    velocity_mps: mean(|e| e.velocity_mps),
                    f_p: mean(|e| e.f_p),
                    f_v: mean(|e| e.f_v),
                });
            }
        }
        Ok((out, physics_steps))
    }

    /// The optimum (docs/DESIGN.md, "The optimum"; none when `optimum.enabled` is false) to the
    /// goal at every weight of the schedules
    /// and of `report.front_weights`, and over the long horizon at the schedules' weights;
    /// `done` sees each record and its wall time (seconds; `None` when taken from `known`) as soon
    /// as it is computed. A record of
    /// `known` (computed earlier with the same model and sequence settings) is taken, not
    /// searched again.
    pub fn optimum(
        &self,
        known: &[crate::records::OptimumRecord],
        done: &dyn Fn(&crate::records::OptimumRecord, Option<f64>),
    ) -> Result<Vec<crate::records::OptimumRecord>> {
        if !self.config.optimum.enabled {
            return Ok(Vec::new());
        }
        let schedule = self.config.schedule_weights();
        let mut weights: Vec<f64> = schedule
            .iter()
            .chain(&self.config.report.front_weights)
            .copied()
            .collect();
        weights.sort_by(f64::total_cmp);
        weights.dedup();
        crate::experiment::optimum::Search::new(
            &self.factory,
            &self.config.optimum,
            self.config.report.oracle_starts,
        )?
        .run(&weights, &schedule, known, done)
    }
}

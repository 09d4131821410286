//! The records of a run arranged once for every table and figure: per (method, scenario) by
//! seed, per (method, scenario, phase) by seed ([`PhaseSeries`], built once by
//! [`phase_series`] and shared by Table 4, the steady-state table, the claims, the curves and the
//! figures), and the one block mean that `curves.csv` and Fig. 8 / Fig. 10 both use: blocks of
//! `curve_block` episodes counted from each phase's start (docs/DESIGN.md, "Learning curves").

use super::stats::{self, Evaluation};
use crate::records::{EpisodeRecord, Method, Phase, RunDescription, RunRecords};

/// A numeric field of an episode record.
pub(crate) type Field = fn(&EpisodeRecord) -> f64;

/// Records of one (method, scenario), grouped by seed and ordered by episode.
struct MethodScenario<'a> {
    method: Method,
    scenario: usize,
    by_seed: Vec<Vec<&'a EpisodeRecord>>,
}

/// Sorted records grouped by (method, scenario), then by seed.
fn series(records: &[EpisodeRecord]) -> Vec<MethodScenario<'_>> {
    let mut out: Vec<MethodScenario<'_>> = Vec::new();
    for seed in records.chunk_by(|a, b| {
        (a.key.method, a.key.scenario, a.key.seed) == (b.key.method, b.key.scenario, b.key.seed)
    }) {
        let (method, scenario) = (seed[0].key.method, seed[0].key.scenario);
        if out
            .last()
            .is_none_or(|s| (s.method, s.scenario) != (method, scenario))
        {
            out.push(MethodScenario {
                method,
                scenario,
                by_seed: Vec::new(),
            });
        }
        out.last_mut()
            .expect("just pushed")
            .by_seed
            .push(seed.iter().collect());
    }
    out
}

/// One seed's records within one phase.
pub(crate) struct SeedPhase<'a> {
    /// The phase's training episodes, in order.
    pub episodes: Vec<&'a EpisodeRecord>,
    /// The greedy evaluations that followed them, in order.
    pub greedy: Vec<&'a EpisodeRecord>,
}

/// The records of one (method, scenario, phase), seed by seed.
pub(crate) struct PhaseSeries<'a> {
    /// Learner.
    pub method: Method,
    /// Index into the description's scenarios.
    pub scenario: usize,
    /// The phase.
    pub phase: Phase,
    /// One entry per seed, in seed order.
    pub seeds: Vec<SeedPhase<'a>>,
}

impl PhaseSeries<'_> {
    /// Per seed, the mean of `f` over the phase's last `window` training episodes.
    pub(crate) fn tail_means(&self, window: usize, f: Field) -> Vec<f64> {
        self.seeds
            .iter()
            .map(|seed| {
                let tail = &seed.episodes[seed.episodes.len().saturating_sub(window)..];
                tail.iter().map(|r| f(r)).sum::<f64>() / tail.len() as f64
            })
            .collect()
    }

    /// Per seed, the mean of `f` over the greedy evaluations that followed the phase's last
    /// `window` training episodes; `None` if a seed has none.
    pub(crate) fn greedy_tail_means(&self, window: u32, f: Field) -> Option<Vec<f64>> {
        let from = self.phase.end.saturating_sub(window).max(self.phase.start);
        self.seeds
            .iter()
            .map(|seed| {
                let tail: Vec<f64> = seed
                    .greedy
                    .iter()
                    .filter(|r| r.key.episode >= from)
                    .map(|r| f(r))
                    .collect();
                (!tail.is_empty()).then(|| stats::mean(&tail))
            })
            .collect()
    }

    /// Per seed, the greedy evaluations as (training episodes of the phase so far, return);
    /// `None` if a seed has none.
    pub(crate) fn evaluations(&self) -> Option<Vec<Vec<Evaluation>>> {
        self.seeds
            .iter()
            .map(|seed| {
                (!seed.greedy.is_empty()).then(|| {
                    seed.greedy
                        .iter()
                        .map(|r| Evaluation {
                            episodes: r.key.episode + 1 - self.phase.start,
                            return_u: r.outcome.return_u,
                        })
                        .collect()
                })
            })
            .collect()
    }

    /// `scenario/phase` with the method, for labels.
    pub(super) fn label(&self, run: &RunDescription) -> String {
        format!(
            "{}/{}/{}",
            self.method.name(),
            run.scenarios[self.scenario].name,
            self.phase.name
        )
    }
}

/// Every (method, scenario, phase) of the records, in table order.
pub(crate) fn phase_series<'a>(
    run: &RunDescription,
    records: &'a RunRecords,
) -> Vec<PhaseSeries<'a>> {
    let greedy = series(&records.greedy);
    let mut out = Vec::new();
    for s in series(&records.episodes) {
        let evaluated = greedy
            .iter()
            .find(|g| (g.method, g.scenario) == (s.method, s.scenario));
        for phase in run.scenarios[s.scenario].phases(run.episodes) {
            let range = phase.start..phase.end;
            let seeds = s
                .by_seed
                .iter()
                .map(|episodes| SeedPhase {
                    episodes: episodes
                        .iter()
                        .copied()
                        .filter(|r| range.contains(&r.key.episode))
                        .collect(),
                    greedy: evaluated
                        .and_then(|g| {
                            g.by_seed
                                .iter()
                                .find(|e| e[0].key.seed == episodes[0].key.seed)
                        })
                        .map(|e| {
                            e.iter()
                                .copied()
                                .filter(|r| range.contains(&r.key.episode))
                                .collect()
                        })
                        .unwrap_or_default(),
                })
                .collect();
            out.push(PhaseSeries {
                method: s.method,
                scenario: s.scenario,
                phase,
                seeds,
            });
        }
    }
    out
}

/// One block of a phase: episodes `start..end` (absolute episode numbers) of every seed.
pub(crate) struct Block<'s, 'a> {
    /// First episode of the block.
    pub start: u32,
    /// One past its last episode.
    pub end: u32,
    seeds: Vec<&'s [&'a EpisodeRecord]>,
}

impl Block<'_, '_> {
    /// Per seed, the mean of `f` over the block's episodes.
    pub(crate) fn seed_means(&self, f: Field) -> Vec<f64> {
        self.seeds
            .iter()
            .map(|episodes| episodes.iter().map(|r| f(r)).sum::<f64>() / episodes.len() as f64)
            .collect()
    }

    /// The block's middle, as an x coordinate.
    pub(crate) fn middle(&self) -> f64 {
        f64::from(self.start) + f64::from(self.end - self.start) / 2.0
    }
}

impl<'a> PhaseSeries<'a> {
    /// The phase's blocks of `block` episodes from its start (the last one may be shorter),
    /// over the episodes every seed has.
    pub(crate) fn blocks(&self, block: usize) -> Vec<Block<'_, 'a>> {
        let len = self
            .seeds
            .iter()
            .map(|s| s.episodes.len())
            .min()
            .unwrap_or(0);
        (0..len)
            .step_by(block.max(1))
            .map(|from| {
                let to = (from + block.max(1)).min(len);
                Block {
                    start: self.phase.start + from as u32,
                    end: self.phase.start + to as u32,
                    seeds: self.seeds.iter().map(|s| &s.episodes[from..to]).collect(),
                }
            })
            .collect()
    }
}

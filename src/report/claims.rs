//! `claims.csv`: the paper's claims C1-C6 (Section V) and ours, each answered from the records with
//! bootstrap intervals over seeds and a verdict (docs/DESIGN.md, "Claims"). A claim the run's data
//! cannot answer is a row with the verdict `skipped` and the reason in `note`.

use super::front::{constant_action_points, front_groups, BEST_KNOWN_FRONT, CONSTANT_ACTIONS};
use super::series::{Field, PhaseSeries};
use super::stats::{self, hypervolume, Better, Verdict};
use super::yardstick::best_known;
use super::Settings;
use crate::agents::registry::{Family, Origin, LEARNERS};
use crate::error::Result;
use crate::records::io::frame;
use crate::records::{
    optimum_at, oracle_at, EpisodeRecord, FrontRecord, Method, RunDescription, RunRecords,
};
use polars::prelude::{Column, DataFrame};

/// The paper's deep single-objective baselines (DQN, PPO, AC, VPG): the registry's deep
/// learners of the paper, in Table 4 order.
const DEEP: [Method; 4] = {
    let mut deep = [Method::Dqn; 4];
    let (mut i, mut n) = (0, 0);
    while i < LEARNERS.len() {
        let learner = &LEARNERS[i];
        if matches!(learner.family, Family::Deep) && matches!(learner.origin, Origin::Paper) {
            deep[n] = learner.method;
            n += 1;
        }
        i += 1;
    }
    assert!(n == 4, "the paper compares four deep learners");
    deep
};

/// One row of `claims.csv`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ClaimRow {
    /// `C1` .. `C6`.
    pub claim: &'static str,
    /// Scenario the numbers come from (empty when skipped).
    pub scenario: String,
    /// The phase of that scenario they come from (`before`, `after`, ...; empty when skipped).
    pub phase: String,
    /// The compared quantity (`episodes_to_oracle`, `return_u`, `power_w`, `velocity_mps`).
    pub metric: String,
    /// The method the claim is about.
    pub method_a: String,
    /// What it is compared with.
    pub method_b: String,
    /// The paper's statement, with its number.
    pub paper_value: String,
    /// A's and B's means and intervals, the oriented difference (positive favours A; for C6 the
    /// relative change), the probability of improvement, seeds, verdict and a note.
    pub numbers: Option<ClaimNumbers>,
    /// `holds`, `fails`, `inconclusive` or `skipped`.
    pub verdict: &'static str,
    /// Why a claim was skipped, or what was compared.
    pub note: String,
}

/// The numbers behind a verdict.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ClaimNumbers {
    /// A's mean and 95 % interval.
    pub a: stats::Summary,
    /// B's mean and 95 % interval.
    pub b: stats::Summary,
    /// Difference (or relative change) and its interval.
    pub diff: (f64, f64, f64),
    /// P(A better than B); `None` for a bound.
    pub prob_improvement: Option<f64>,
    /// Seeds per method: A's when B is one bar value (O1, O3, G1), else the fewer of the two.
    pub n_seeds: usize,
    /// The per-seed values compared, A's then B's, in seed order (`claim_seeds.csv`).
    pub values: [Vec<f64>; 2],
}

/// What re-convergence is measured against: the best constant action, or the optimum (a
/// search over action sequences, docs/DESIGN.md "The optimum").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Yardstick {
    Oracle,
    Optimum,
}

struct Context<'a> {
    run: &'a RunDescription,
    settings: &'a Settings,
    records: &'a RunRecords,
    series: &'a [PhaseSeries<'a>],
}

impl<'a> Context<'a> {
    fn phase(&self, method: Method, scenario: usize, phase: &str) -> Option<&PhaseSeries<'a>> {
        self.series
            .iter()
            .find(|p| p.method == method && p.scenario == scenario && p.phase.name == phase)
    }

    /// Per-seed episodes to `yardstick` at the phase's weight; `None` without evaluations or
    /// without that yardstick.
    fn episodes_to(&self, p: &PhaseSeries<'_>, yardstick: Yardstick) -> Option<Vec<f64>> {
        let (target_u, tolerance) = match yardstick {
            Yardstick::Oracle => (
                oracle_at(&self.records.oracle, p.phase.weight)?.0,
                self.settings.oracle_tolerance,
            ),
            Yardstick::Optimum => (
                optimum_at(&self.records.optimum, p.phase.weight)?.return_u,
                self.settings.optimum_tolerance,
            ),
        };
        let seeds = p.evaluations()?;
        Some(
            seeds
                .iter()
                .map(|evals| {
                    f64::from(
                        stats::episodes_to_oracle(
                            evals,
                            target_u,
                            tolerance,
                            self.settings.hold_evaluations as usize,
                            p.phase.end - p.phase.start,
                        )
                        .episodes,
                    )
                })
                .collect(),
        )
    }

    fn resamples(&self) -> u32 {
        self.settings.bootstrap_resamples
    }

    fn rng(&self, label: &str) -> rand_chacha::ChaCha8Rng {
        stats::stream(self.run.experiment_seed, &format!("claims/{label}"))
    }

    /// "A better than B" on per-seed values.
    fn compare(&self, label: &str, a: &[f64], b: &[f64], better: Better) -> Option<ClaimNumbers> {
        let mut rng = self.rng(label);
        let sa = stats::summarize(a, self.resamples(), &mut rng)?;
        let sb = stats::summarize(b, self.resamples(), &mut rng)?;
        let c = stats::compare(a, b, better, self.resamples(), &mut rng)?;
        Some(ClaimNumbers {
            a: sa,
            b: sb,
            diff: (c.diff_mean, c.diff_ci_low, c.diff_ci_high),
            prob_improvement: Some(c.prob_improvement),
            n_seeds: seeds_compared(a, b),
            values: [a.to_vec(), b.to_vec()],
        })
    }
}

/// The seeds a comparison rests on: A's against a bar (B one value), else the fewer of the two.
fn seeds_compared(a: &[f64], b: &[f64]) -> usize {
    if b.len() == 1 {
        a.len()
    } else {
        a.len().min(b.len())
    }
}

fn skipped(claim: &'static str, paper_value: &str, note: &str) -> ClaimRow {
    ClaimRow {
        claim,
        scenario: String::new(),
        phase: String::new(),
        metric: String::new(),
        method_a: String::new(),
        method_b: String::new(),
        paper_value: paper_value.into(),
        numbers: None,
        verdict: "skipped",
        note: note.into(),
    }
}

/// A compared claim's row, its verdict from the interval of the oriented difference.
fn compared(
    claim: &'static str,
    (scenario, phase): (&str, &str),
    metric: &str,
    (method_a, method_b): (&str, &str),
    paper_value: &str,
    numbers: Option<ClaimNumbers>,
    note: String,
) -> ClaimRow {
    let verdict = numbers.as_ref().map_or("skipped", |n| {
        Verdict::of_difference(n.diff.1, n.diff.2).name()
    });
    ClaimRow {
        claim,
        scenario: scenario.into(),
        phase: phase.into(),
        metric: metric.into(),
        method_a: method_a.into(),
        method_b: method_b.into(),
        paper_value: paper_value.into(),
        note: if numbers.is_none() {
            format!("{note}; no greedy evaluations or no oracle for this phase")
        } else {
            note
        },
        numbers,
        verdict,
    }
}

/// Every weight change of the run: (scenario, phase name, old w, new w).
fn changes(run: &RunDescription) -> Vec<(usize, String, f64, f64)> {
    let mut out = Vec::new();
    for (index, scenario) in run.scenarios.iter().enumerate() {
        let phases = scenario.phases(run.episodes);
        for pair in phases.windows(2) {
            out.push((index, pair[1].name.clone(), pair[0].weight, pair[1].weight));
        }
    }
    out
}

/// C1 / C2 / C3 (and S2): re-convergence after each change in `direction` (`1.0` up, `-1.0`
/// down, `0.0` both), `subject` against each of `rivals`.
fn reconvergence(
    cx: &Context<'_>,
    claim: &'static str,
    direction: f64,
    (subject, rivals): (Method, &[Method]),
    paper_value: &str,
) -> Vec<ClaimRow> {
    reconvergence_to(
        cx,
        claim,
        direction,
        (subject, rivals),
        paper_value,
        &[Yardstick::Oracle, Yardstick::Optimum],
    )
}

/// [`reconvergence`] against the `wanted` yardsticks only.
fn reconvergence_to(
    cx: &Context<'_>,
    claim: &'static str,
    direction: f64,
    (subject, rivals): (Method, &[Method]),
    paper_value: &str,
    wanted_yardsticks: &[Yardstick],
) -> Vec<ClaimRow> {
    let mut rows = Vec::new();
    let present = |m: Method| cx.run.methods.contains(&m);
    let wanted: Vec<_> = changes(cx.run)
        .into_iter()
        .filter(|(_, _, old, new)| direction == 0.0 || (new - old) * direction > 0.0)
        .collect();
    let rivals: Vec<Method> = rivals.iter().copied().filter(|&m| present(m)).collect();
    if !present(subject) || rivals.is_empty() {
        return vec![skipped(
            claim,
            paper_value,
            &format!("needs {} and its rivals in `methods`", subject.name()),
        )];
    }
    if wanted.is_empty() {
        return vec![skipped(
            claim,
            paper_value,
            "needs a scenario whose schedule changes w in this direction",
        )];
    }
    // the optimum's rows only where the records hold one, so older folders keep their claims
    let yardsticks: Vec<Yardstick> = (wanted_yardsticks.iter().copied())
        .filter(|&y| y == Yardstick::Oracle || !cx.records.optimum.is_empty())
        .collect();
    if yardsticks.is_empty() {
        return vec![skipped(
            claim,
            paper_value,
            "needs the optimum (`optimum.enabled`)",
        )];
    }
    for yardstick in yardsticks {
        let (metric, what) = match yardstick {
            Yardstick::Oracle => ("episodes_to_oracle", ""),
            Yardstick::Optimum => ("episodes_to_optimum", "; against the optimum"),
        };
        for (scenario, phase, old, new) in &wanted {
            let name = &cx.run.scenarios[*scenario].name;
            let a = cx
                .phase(subject, *scenario, phase)
                .and_then(|p| cx.episodes_to(p, yardstick));
            for &rival in &rivals {
                let b = cx
                    .phase(rival, *scenario, phase)
                    .and_then(|p| cx.episodes_to(p, yardstick));
                let label = match yardstick {
                    Yardstick::Oracle => format!("{claim}/{name}/{phase}/{}", rival.name()),
                    Yardstick::Optimum => {
                        format!("{claim}/{name}/{phase}/{}/optimum", rival.name())
                    }
                };
                let numbers = a
                    .as_ref()
                    .zip(b.as_ref())
                    .and_then(|(a, b)| cx.compare(&label, a, b, Better::Lower));
                rows.push(compared(
                    claim,
                    (name, phase),
                    metric,
                    (subject.name(), rival.name()),
                    paper_value,
                    numbers,
                    format!("after w {old} -> {new}; fewer episodes is better{what}"),
                ));
            }
        }
    }
    rows
}

/// C4 / C5 (and S1): steady values at w = 0.5 (the first scenario's first phase with that
/// weight), `subject` against each of `rivals`.
fn steady_at_half(
    cx: &Context<'_>,
    claim: &'static str,
    metric: (&str, Field, Better),
    (subject, rivals): (Method, &[(Method, &str)]),
) -> Vec<ClaimRow> {
    let found = cx.run.scenarios.iter().enumerate().find_map(|(index, s)| {
        s.phases(cx.run.episodes)
            .into_iter()
            .find(|p| p.weight == 0.5)
            .map(|p| (index, p.name))
    });
    let Some((scenario, phase)) = found else {
        return vec![skipped(claim, rivals[0].1, "needs a phase at w = 0.5")];
    };
    let (name, f, better) = metric;
    let window = cx.settings.steady_window as usize;
    let values = |m: Method| {
        cx.phase(m, scenario, &phase)
            .map(|p| p.tail_means(window, f))
    };
    let Some(a) = values(subject) else {
        return vec![skipped(
            claim,
            rivals[0].1,
            &format!("needs {} in `methods`", subject.name()),
        )];
    };
    let scenario_name = &cx.run.scenarios[scenario].name;
    let rows: Vec<ClaimRow> = rivals
        .iter()
        .filter_map(|&(rival, paper_value)| {
            let b = values(rival)?;
            let label = format!("{claim}/{scenario_name}/{name}/{}", rival.name());
            Some(compared(
                claim,
                (scenario_name, &phase),
                name,
                (subject.name(), rival.name()),
                paper_value,
                cx.compare(&label, &a, &b, better),
                format!(
                    "last {window} training episodes of phase {phase} (w = 0.5); {} is better",
                    match better {
                        Better::Higher => "higher",
                        Better::Lower => "lower",
                    }
                ),
            ))
        })
        .collect();
    if rows.is_empty() {
        vec![skipped(
            claim,
            rivals[0].1,
            "needs the compared methods in `methods`",
        )]
    } else {
        rows
    }
}

/// C6: the epsilon sweep, each epsilon in (0.1, 0.5] against 0.1, for every tabular method.
fn epsilon_sweep(cx: &Context<'_>) -> Vec<ClaimRow> {
    const PAPER: &str = "power changes < 3 %, velocity < 5 % for epsilon in [0.1, 0.5] against 0.1";
    let single: Vec<usize> = (0..cx.run.scenarios.len())
        .filter(|&i| cx.run.scenarios[i].schedule.len() == 1)
        .collect();
    let Some(&baseline) = single.iter().find(|&&i| cx.run.scenarios[i].epsilon == 0.1) else {
        return vec![skipped(
            "C6",
            PAPER,
            "needs one-weight scenarios that differ in tabular.epsilon, one of them 0.1",
        )];
    };
    let base = &cx.run.scenarios[baseline];
    let others: Vec<usize> = single
        .iter()
        .copied()
        .filter(|&i| {
            let s = &cx.run.scenarios[i];
            s.epsilon > 0.1 && s.epsilon <= 0.5 && s.schedule[0].w == base.schedule[0].w
        })
        .collect();
    if others.is_empty() {
        return vec![skipped(
            "C6",
            PAPER,
            "needs scenarios with epsilon in (0.1, 0.5] at the baseline's weight",
        )];
    }
    let window = cx.settings.steady_window as usize;
    let mut rows = Vec::new();
    for method in [Method::FiMorl, Method::FiSorl] {
        let tails = |scenario: usize, f: Field| {
            cx.phase(method, scenario, "before")
                .map(|p| p.tail_means(window, f))
        };
        for &other in &others {
            let metrics: [(&str, Field, f64); 2] = [
                ("power_w", |r| r.outcome.power_w, 0.03),
                ("velocity_mps", |r| r.outcome.velocity_mps, 0.05),
            ];
            for (metric, f, bound) in metrics {
                let (Some(a), Some(b)) = (tails(other, f), tails(baseline, f)) else {
                    continue;
                };
                let scenario = &cx.run.scenarios[other].name;
                let mut rng = cx.rng(&format!("C6/{}/{scenario}/{metric}", method.name()));
                let numbers = (|| {
                    Some(ClaimNumbers {
                        a: stats::summarize(&a, cx.resamples(), &mut rng)?,
                        b: stats::summarize(&b, cx.resamples(), &mut rng)?,
                        diff: stats::relative_change(&a, &b, cx.resamples(), &mut rng)?,
                        prob_improvement: None,
                        n_seeds: seeds_compared(&a, &b),
                        values: [a.clone(), b.clone()],
                    })
                })();
                rows.push(ClaimRow {
                    claim: "C6",
                    scenario: scenario.clone(),
                    phase: "before".into(),
                    metric: metric.into(),
                    method_a: method.name().into(),
                    method_b: method.name().into(),
                    paper_value: PAPER.into(),
                    verdict: numbers
                        .as_ref()
                        .map_or("skipped", |n| Verdict::of_bound(n.diff.1, n.diff.2, bound).name()),
                    numbers,
                    note: format!(
                        "epsilon {} against {} (scenario {}); diff is the relative change, bound {}",
                        cx.run.scenarios[other].epsilon, base.epsilon, base.name, bound
                    ),
                });
            }
        }
    }
    if rows.is_empty() {
        vec![skipped(
            "C6",
            PAPER,
            "needs FI-MORL or FI-SORL in `methods`",
        )]
    } else {
        rows
    }
}

/// Every claim's rows: the paper's C1 to C6, then ours (S1, S2 about FI-MORL-S; M1 to M3 about
/// MO-DQN).
pub(crate) fn claims<'a>(
    run: &'a RunDescription,
    settings: &'a Settings,
    records: &'a RunRecords,
    series: &'a [PhaseSeries<'a>],
) -> Vec<ClaimRow> {
    let cx = Context {
        run,
        settings,
        records,
        series,
    };
    let mut rows = reconvergence(
        &cx,
        "C1",
        1.0,
        (Method::FiMorl, &[Method::FiSorl]),
        "after 0.5 -> 0.9 FI-SORL needs about 1000 episodes; FI-MORL is faster",
    );
    rows.extend(reconvergence(
        &cx,
        "C2",
        -1.0,
        (Method::FiMorl, &[Method::FiSorl]),
        "after 0.5 -> 0.1 FI-SORL needs about 2000 episodes; FI-MORL is faster",
    ));
    rows.extend(reconvergence(
        &cx,
        "C3",
        0.0,
        (Method::FiMorl, &DEEP),
        "after a weight change FI-MORL reaches the best weighted sum faster than the deep learners",
    ));
    rows.extend(steady_at_half(
        &cx,
        "C4",
        ("return_u", |r| r.outcome.return_u, Better::Higher),
        (
            Method::FiMorl,
            &[
                (Method::Dqn, "FI-MORL's return 14 % above DQN, PPO, VPG"),
                (Method::Ppo, "FI-MORL's return 14 % above DQN, PPO, VPG"),
                (Method::Vpg, "FI-MORL's return 14 % above DQN, PPO, VPG"),
                (Method::Ac, "FI-MORL's return 1 % above AC and FI-SORL"),
                (Method::FiSorl, "FI-MORL's return 1 % above AC and FI-SORL"),
            ],
        ),
    ));
    for (metric, f, better, paper) in [
        (
            "power_w",
            (|r: &EpisodeRecord| r.outcome.power_w) as Field,
            Better::Lower,
            "FI-MORL uses 14 % less power than DQN, PPO, VPG",
        ),
        (
            "velocity_mps",
            |r: &EpisodeRecord| r.outcome.velocity_mps,
            Better::Higher,
            "FI-MORL is 11 % faster than DQN, PPO, VPG",
        ),
    ] {
        rows.extend(steady_at_half(
            &cx,
            "C5",
            (metric, f, better),
            (
                Method::FiMorl,
                &[
                    (Method::Dqn, paper),
                    (Method::Ppo, paper),
                    (Method::Vpg, paper),
                ],
            ),
        ));
    }
    rows.extend(epsilon_sweep(&cx));
    rows.extend(steady_at_half(
        &cx,
        "S1",
        ("return_u", |r| r.outcome.return_u, Better::Higher),
        (
            Method::FiMorlS,
            &[(Method::FiMorl, OURS_S1), (Method::FiSorl, OURS_S1)],
        ),
    ));
    rows.extend(reconvergence(
        &cx,
        "S2",
        0.0,
        (Method::FiMorlS, &[Method::FiMorl, Method::FiSorl]),
        OURS_S2,
    ));
    rows.extend(reconvergence(
        &cx,
        "M1",
        0.0,
        (Method::MoDqn, &[Method::FiMorl]),
        OURS_M1,
    ));
    rows.extend(steady_at_half(
        &cx,
        "M2",
        ("return_u", |r| r.outcome.return_u, Better::Higher),
        (Method::MoDqn, &DEEP.map(|m| (m, OURS_M2))),
    ));
    rows.extend(front_hypervolume(
        &cx,
        "M3",
        (Method::MoDqn, &[Method::FiMorl]),
        None,
        OURS_M3,
    ));
    rows.extend(gait_choice(&cx));
    rows.extend(near_optimum(&cx, Method::MoEc));
    rows.extend(reconvergence_to(
        &cx,
        "O2",
        0.0,
        (Method::MoEc, &[Method::FiMorl, Method::MoDqn]),
        OURS_O2,
        &[Yardstick::Optimum],
    ));
    rows.extend(front_hypervolume(
        &cx,
        "O3",
        (Method::MoEc, &[Method::FiMorl, Method::MoDqn]),
        Some(O3_BEST_KNOWN_FRACTION),
        OURS_O3,
    ));
    rows
}

/// O3's bar: this fraction of the best-known front's hypervolume.
const O3_BEST_KNOWN_FRACTION: f64 = 0.95;

/// O1: `subject`'s final greedy policy of each phase at its trained weight, per seed, against
/// the optimum there less `report.optimum_tolerance` (one value): at the shipped step from start 0
/// (what a greedy evaluation measures) and replayed on the reference step from the lifted starts
/// (what the robot does, the optimum's own measure).
fn near_optimum(cx: &Context<'_>, subject: Method) -> Vec<ClaimRow> {
    let tolerance = cx.settings.optimum_tolerance;
    let mut rows = Vec::new();
    for group in front_groups(&cx.records.front) {
        let first = &group[0][0];
        if first.method != subject {
            continue;
        }
        let Some(optimum) = optimum_at(&cx.records.optimum, first.w_trained) else {
            continue;
        };
        let scenario = &cx.run.scenarios[first.scenario];
        let phase = scenario.phase_of(first.episode, cx.run.episodes);
        let trained: Vec<&FrontRecord> = group
            .iter()
            .filter_map(|seed| seed.iter().find(|r| r.w_eval == r.w_trained))
            .collect();
        // a trained weight that is no front weight has no evaluation of the final policy
        if trained.is_empty() {
            continue;
        }
        let shipped: Vec<f64> = trained.iter().map(|r| r.return_u).collect();
        let reference: Option<Vec<f64>> = trained
            .iter()
            .map(|r| r.replays.map(|x| x.reference_return_u))
            .collect();
        let bar = optimum.return_u - tolerance;
        for (metric, values, measured) in [
            (
                "greedy_return_u",
                Some(shipped),
                "the shipped step from start 0",
            ),
            (
                "reference_return_u",
                reference,
                "the reference step, mean of the lifted starts",
            ),
        ] {
            let label = format!("O1/{}/{}/{metric}", scenario.name, phase.name);
            let within = values
                .as_ref()
                .map_or(0, |v| v.iter().filter(|&&u| u >= bar).count());
            let seeds = values.as_ref().map_or(0, Vec::len);
            let numbers = values
                .as_ref()
                .and_then(|v| cx.compare(&label, v, &[bar], Better::Higher));
            rows.push(compared(
                "O1",
                (&scenario.name, &phase.name),
                metric,
                (
                    subject.name(),
                    &format!("optimum - {tolerance} ({bar:.4})"),
                ),
                OURS_O1,
                numbers,
                format!(
                    "w = {}; the final greedy policy on {measured}; {within} of {seeds} seeds within {tolerance} of the optimum {:.4}",
                    first.w_trained, optimum.return_u
                ),
            ));
        }
    }
    if rows.is_empty() {
        vec![skipped(
            "O1",
            OURS_O1,
            &format!(
                "needs {} in `methods`, `front_weights` and the optimum",
                subject.name()
            ),
        )]
    } else {
        rows
    }
}

/// G1 (only for a run whose actions mix gait families): each learner's greedy return over the last
/// `steady_window` episodes of each phase against the best single family's constant gait at
/// the phase's weight (the best oracle value among one family's actions, best over families; one
/// value).
fn gait_choice(cx: &Context<'_>) -> Vec<ClaimRow> {
    let setup = &cx.run.setup;
    let mut families = setup.action_families.clone();
    families.sort();
    families.dedup();
    // a claim about gait choice only where the run offers one: other runs' tables keep their rows
    if families.len() < 2 {
        return Vec::new();
    }
    let best_single_family = |weight: f64| {
        (setup.actions_deg.iter().zip(&setup.action_families))
            .filter_map(|(&freq_deg, family)| {
                (cx.records.oracle.iter())
                    .find(|r| r.weight == weight && r.freq_deg == freq_deg)
                    .map(|r| (r.return_u, family, freq_deg))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    let mut rows = Vec::new();
    for p in cx.series {
        let scenario = &cx.run.scenarios[p.scenario].name;
        let a = p.greedy_tail_means(cx.settings.steady_window, |r| r.outcome.return_u);
        let best = best_single_family(p.phase.weight);
        let rival = best.map_or("best single family".to_string(), |(_, family, freq)| {
            format!("best single family ({family}, F = {freq})")
        });
        let label = format!("G1/{scenario}/{}/{}", p.phase.name, p.method.name());
        let numbers = a
            .zip(best)
            .and_then(|(a, (u, _, _))| cx.compare(&label, &a, &[u], Better::Higher));
        rows.push(compared(
            "G1",
            (scenario, &p.phase.name),
            "greedy_return_u",
            (p.method.name(), &rival),
            OURS_G1,
            numbers,
            format!(
                "w = {}; the family's best constant gait (oracle_u over its actions); higher is better",
                p.phase.weight
            ),
        ));
    }
    rows
}

/// M3: the per-seed hypervolume of `subject`'s front after each phase against each rival's
/// front after the same phase, and against the constant actions' (one value).
fn front_hypervolume(
    cx: &Context<'_>,
    claim: &'static str,
    (subject, rivals): (Method, &[Method]),
    best_known_fraction: Option<f64>,
    paper_value: &str,
) -> Vec<ClaimRow> {
    let groups = front_groups(&cx.records.front);
    let per_seed = |method: Method, scenario: usize, episode: u32| {
        groups
            .iter()
            .find(|g| {
                let r = &g[0][0];
                (r.method, r.scenario, r.episode) == (method, scenario, episode)
            })
            .map(|g| {
                g.iter()
                    .map(|seed| {
                        hypervolume(&seed.iter().map(|r| (r.f_p, r.f_v)).collect::<Vec<_>>())
                    })
                    .collect::<Vec<f64>>()
            })
    };
    let best = best_known(cx.records);
    let best_hypervolume = hypervolume(&best.iter().map(|b| (b.f_p, b.f_v)).collect::<Vec<_>>());
    let constant: Vec<(f64, f64)> = constant_action_points(&cx.records.oracle)
        .into_iter()
        .map(|(_, p, v)| (p, v))
        .collect();
    let mut rows = Vec::new();
    for group in groups.iter().filter(|g| g[0][0].method == subject) {
        let first = &group[0][0];
        let scenario = &cx.run.scenarios[first.scenario];
        let phase = scenario.phase_of(first.episode, cx.run.episodes);
        let Some(a) = per_seed(subject, first.scenario, first.episode) else {
            continue;
        };
        let mut against: Vec<(String, Vec<f64>)> = rivals
            .iter()
            .filter_map(|&rival| {
                per_seed(rival, first.scenario, first.episode).map(|b| (rival.name().into(), b))
            })
            .collect();
        if !constant.is_empty() {
            against.push((CONSTANT_ACTIONS.into(), vec![hypervolume(&constant)]));
        }
        if let Some(fraction) = best_known_fraction.filter(|_| !best.is_empty()) {
            against.push((
                format!("{fraction} x {BEST_KNOWN_FRONT}"),
                vec![fraction * best_hypervolume],
            ));
        }
        for (rival, b) in against {
            let label = format!("{claim}/{}/{}/{rival}", scenario.name, phase.name);
            rows.push(compared(
                claim,
                (&scenario.name, &phase.name),
                "hypervolume",
                (subject.name(), &rival),
                paper_value,
                cx.compare(&label, &a, &b, Better::Higher),
                format!(
                    "greedy front after phase {} (w = {}); higher is better",
                    phase.name, first.w_trained
                ),
            ));
        }
    }
    if rows.is_empty() {
        vec![skipped(
            claim,
            paper_value,
            &format!("needs {} in `methods` and `front_weights`", subject.name()),
        )]
    } else {
        rows
    }
}

/// Our claims, not the paper's (docs/RESULTS.md, "Our claims"): the scalarised bootstrap removes
/// eq. (21)'s bias without giving up the re-weighting.
const OURS_S1: &str =
    "ours, not the paper's: at w = 0.5 FI-MORL-S's return is at least FI-MORL's and FI-SORL's";
const OURS_S2: &str = "ours, not the paper's: after each change FI-MORL-S reaches the oracle no later than FI-MORL and FI-SORL";
/// Our claims about MO-DQN (docs/RESULTS.md, "Our claims"): a deep learner that re-weights at once.
const OURS_M1: &str =
    "ours, not the paper's: after each change MO-DQN reaches the oracle no later than FI-MORL";
const OURS_M2: &str = "ours, not the paper's: at w = 0.5 MO-DQN's return is no lower than the best single-objective deep learner's";
/// Our claim about learning across gait families (issue 34, docs/RESULTS.md, "Our claims").
const OURS_G1: &str = "ours, not the paper's: a learner that may switch gait families beats the best single family at each weight";
/// Our claims about MO-EC, the near-optimal learner (docs/RESULTS.md, "Our claims").
const OURS_O1: &str = "ours, not the paper's: MO-EC's final greedy return is within 0.02 of the optimum at every trained weight";
const OURS_O2: &str = "ours, not the paper's: after each change MO-EC gets within 0.02 of the optimum sooner than FI-MORL and MO-DQN";
const OURS_O3: &str = "ours, not the paper's: MO-EC's front has at least 0.95 of the best-known front's hypervolume and more than FI-MORL's and MO-DQN's";
const OURS_M3: &str = "ours, not the paper's: MO-DQN's front has a larger hypervolume than FI-MORL's and the constant actions'";

/// `claims.csv` (columns in the README) of [`claims`]' rows.
pub(crate) fn claims_frame(rows: &[ClaimRow]) -> Result<DataFrame> {
    let text = |name: &str, f: fn(&ClaimRow) -> String| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<String>>())
    };
    let number = |name: &str, f: fn(&ClaimNumbers) -> Option<f64>| {
        Column::new(
            name.into(),
            rows.iter()
                .map(|r| r.numbers.as_ref().and_then(f))
                .collect::<Vec<Option<f64>>>(),
        )
    };
    frame(vec![
        text("claim", |r| r.claim.into()),
        text("scenario", |r| r.scenario.clone()),
        text("phase", |r| r.phase.clone()),
        text("metric", |r| r.metric.clone()),
        text("method_a", |r| r.method_a.clone()),
        text("method_b", |r| r.method_b.clone()),
        text("paper_value", |r| r.paper_value.clone()),
        number("a_mean", |n| Some(n.a.mean)),
        number("a_ci_low", |n| Some(n.a.ci_low)),
        number("a_ci_high", |n| Some(n.a.ci_high)),
        number("b_mean", |n| Some(n.b.mean)),
        number("b_ci_low", |n| Some(n.b.ci_low)),
        number("b_ci_high", |n| Some(n.b.ci_high)),
        number("diff_mean", |n| Some(n.diff.0)),
        number("diff_ci_low", |n| Some(n.diff.1)),
        number("diff_ci_high", |n| Some(n.diff.2)),
        number("prob_improvement", |n| n.prob_improvement),
        Column::new(
            "n_seeds".into(),
            rows.iter()
                .map(|r| r.numbers.as_ref().map(|n| n.n_seeds as i64))
                .collect::<Vec<Option<i64>>>(),
        ),
        text("verdict", |r| r.verdict.into()),
        text("note", |r| r.note.clone()),
    ])
}

/// `claim_seeds.csv` (columns in the README): every per-seed value each compared claim row of
/// [`claims`] used, so that a reader of a folder without its training records can recompute the
/// intervals by hand.
pub(crate) fn claim_seeds_frame(rows: &[ClaimRow]) -> Result<DataFrame> {
    let mut keys: [Vec<String>; 5] = Default::default();
    let (mut role, mut seed, mut value) = (Vec::new(), Vec::new(), Vec::new());
    for row in rows {
        let Some(numbers) = &row.numbers else {
            continue;
        };
        for (side, (method, values)) in [("a", &row.method_a), ("b", &row.method_b)]
            .into_iter()
            .zip(&numbers.values)
            .map(|((side, method), values)| (side, (method, values)))
        {
            for (index, &v) in values.iter().enumerate() {
                for (column, key) in
                    keys.iter_mut()
                        .zip([row.claim, &row.scenario, &row.phase, &row.metric, method])
                {
                    column.push(key.to_string());
                }
                role.push(side);
                seed.push(index as i64);
                value.push(v);
            }
        }
    }
    let [claim, scenario, phase, metric, method] = keys;
    frame(vec![
        Column::new("claim".into(), claim),
        Column::new("scenario".into(), scenario),
        Column::new("phase".into(), phase),
        Column::new("metric".into(), metric),
        Column::new("side".into(), role),
        Column::new("method".into(), method),
        Column::new("seed".into(), seed),
        Column::new("value".into(), value),
    ])
}

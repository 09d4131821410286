//! Learning on the real environment (reduced episodes, fixed seeds): FI-MORL and FI-SORL against
//! a uniformly random policy and the best constant action, and after a weight change.

use crate::common::{policy_return, Constant, Uniform};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use snakegait::agents::{Agent, Observation, Transition};
use snakegait::experiment::config::ExperimentConfig;
use snakegait::experiment::runner::Experiment;
use snakegait::records::{EpisodeRecord, Method};

const CONFIG: &str = "experiments/smoke.toml";

/// These tests test learning, not physics: they run on the coarse 5 ms variant of the shipped
/// model (`[physics] timestep_s`), where their thresholds were measured (docs/DESIGN.md, "What the
/// learning tests assert"), at a fifth of the converged model's cost. Every physics test uses
/// the shipped model. Nor do they need the yardstick: the optimum and the phase-end replays at
/// the reference step are off (`[optimum] enabled`), which halves their cost.
const COARSE: [&str; 2] = ["physics.timestep_s=0.005", "optimum.enabled=false"];

fn config(overrides: &[&str]) -> ExperimentConfig {
    let overrides: Vec<&str> = COARSE
        .into_iter()
        .chain(overrides.iter().copied())
        .collect();
    crate::common::load_config(CONFIG, &overrides)
}

fn experiment(config: &ExperimentConfig) -> Experiment<'_> {
    crate::common::experiment(config, CONFIG)
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0), |(s, n), v| (s + v, n + 1));
    sum / n as f64
}

/// Follows an inner policy, but takes a uniformly random action with probability `epsilon`.
struct EpsilonGreedy<A: Agent> {
    inner: A,
    epsilon: f64,
    actions: usize,
}

impl<A: Agent + Clone + 'static> Agent for EpsilonGreedy<A> {
    fn act(&mut self, observation: &Observation, w: f64, rng: &mut ChaCha8Rng) -> usize {
        if rng.random::<f64>() < self.epsilon {
            rng.random_range(0..self.actions)
        } else {
            self.inner.act(observation, w, rng)
        }
    }
    fn greedy_action(&self, observation: &Observation, w: f64) -> usize {
        self.inner.greedy_action(observation, w)
    }
    fn learn(&mut self, _: &Transition<'_>, _: f64, _: &mut ChaCha8Rng) {}
    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(EpsilonGreedy {
            inner: self.inner.clone(),
            epsilon: self.epsilon,
            actions: self.actions,
        })
    }
}

/// One method's records of one scenario, split by seed.
fn by_seed(records: &[EpisodeRecord], method: Method, scenario: usize) -> Vec<Vec<EpisodeRecord>> {
    let mut by_seed: Vec<Vec<EpisodeRecord>> = Vec::new();
    for record in records
        .iter()
        .filter(|r| r.key.method == method && r.key.scenario == scenario)
    {
        if by_seed
            .last()
            .is_none_or(|seed| seed[0].key.seed != record.key.seed)
        {
            by_seed.push(Vec::new());
        }
        by_seed.last_mut().unwrap().push(*record);
    }
    by_seed
}

const TABULAR: &str = r#"methods=["FI-MORL", "FI-SORL"]"#;
const W05: &str = r#"scenarios=[{ name = "w05", schedule = [{ episode = 0, w = 0.5 }] }]"#;

#[test]
fn tabular_learners_beat_random_and_approach_the_best_constant_action() {
    let config = config(&["episodes=700", "seeds=3", W05, TABULAR]);
    let experiment = experiment(&config);
    let actions = config.gait.actions_deg.len();
    let constant: Vec<f64> = (0..actions)
        .map(|a| policy_return(&experiment, &mut Constant(a), 0.5, 1, 0))
        .collect();
    let best = (0..actions)
        .max_by(|&a, &b| constant[a].total_cmp(&constant[b]))
        .unwrap();
    // The learners keep exploring (epsilon = 0.1, as in the paper), so the fair brute-force reference
    // is the best constant action under the same exploration.
    let epsilon = config.tabular.epsilon;
    let mut explored_best = EpsilonGreedy {
        inner: Constant(best),
        epsilon,
        actions,
    };
    let explored_best = policy_return(&experiment, &mut explored_best, 0.5, 40, 1);
    let random = policy_return(&experiment, &mut Uniform(actions), 0.5, 40, 2);
    let records = experiment.run(&indicatif::ProgressBar::hidden()).unwrap();
    let mut failures = Vec::new();
    for method in [Method::FiMorl, Method::FiSorl] {
        let steady_of = |records: &[EpisodeRecord]| {
            mean(by_seed(records, method, 0).iter().map(|episodes| {
                mean(
                    episodes
                        .iter()
                        .filter(|r| r.key.episode >= 600)
                        .map(|r| r.outcome.return_u),
                )
            }))
        };
        // While learning, with epsilon-exploration; and the learned greedy policy, evaluated
        // without exploration like the constant actions.
        let (steady, greedy) = (steady_of(&records.episodes), steady_of(&records.greedy));

        let summary = format!(
            "{}: steady {steady:.4}, greedy {greedy:.4}, random {random:.4}, constant actions {constant:.4?}, best (index {best}) with epsilon {epsilon}: {explored_best:.4}",
            method.name()
        );
        println!("{summary}");
        // Thresholds from docs/DESIGN.md, "What the learning tests assert".
        let holds = steady > random + 0.02
            && steady >= 0.90 * explored_best
            && greedy >= 0.90 * constant[best];
        if !holds {
            failures.push(summary);
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn fi_morl_recovers_faster_than_fi_sorl_after_a_change_to_w_09() {
    let schedule = r#"scenarios=[{ name = "to_0.9", schedule = [{ episode = 0, w = 0.5 }, { episode = 300, w = 0.9 }] }]"#;
    let config = config(&[
        "episodes=600",
        "seeds=4",
        schedule,
        "report.steady_window=100",
        TABULAR,
    ]);
    let experiment = experiment(&config);
    let best_constant = (0..config.gait.actions_deg.len())
        .map(|a| policy_return(&experiment, &mut Constant(a), 0.9, 1, 0))
        .fold(f64::NEG_INFINITY, f64::max);
    let runs = experiment.run(&indicatif::ProgressBar::hidden()).unwrap();
    // the greedy policy at the first evaluation after the change (10 episodes in)
    let first_greedy = |method: Method| {
        mean(by_seed(&runs.greedy, method, 0).iter().map(|evaluations| {
            evaluations
                .iter()
                .find(|r| r.key.episode >= 300)
                .unwrap()
                .outcome
                .return_u
        }))
    };
    let records = runs.episodes;
    let after = |method: Method| {
        let by_seed = by_seed(&records, method, 0);
        let to_steady = mean(by_seed.iter().map(|episodes| {
            let returns: Vec<f64> = episodes[300..].iter().map(|r| r.outcome.return_u).collect();
            snakegait::report::stats::episodes_to_steady(&returns, 100, 0.02) as f64
        }));
        let steady = mean(
            by_seed
                .iter()
                .map(|episodes| mean(episodes[500..].iter().map(|r| r.outcome.return_u))),
        );
        (to_steady, steady)
    };
    let (morl, sorl) = (after(Method::FiMorl), after(Method::FiSorl));
    let greedy = (first_greedy(Method::FiMorl), first_greedy(Method::FiSorl));
    let summary = format!(
        "episodes to steady, steady return after the change: FI-MORL {morl:.4?}, FI-SORL {sorl:.4?}; \
         greedy 10 episodes after the change: {greedy:.4?}, best constant action {best_constant:.4}"
    );
    println!("{summary}");
    assert!(morl.0 < sorl.0, "{summary}");
    assert!(morl.1 >= sorl.1, "{summary}");
    // FI-MORL's tables already rank the actions for the new weight (full run: 0.900 vs 0.856 of
    // 0.901 fifty episodes after the change)
    assert!(greedy.0 > greedy.1, "{summary}");
    assert!(greedy.0 > 0.85 * best_constant, "{summary}");
}

#[test]
fn a_greedy_evaluation_measures_the_policy_exactly() {
    let config = config(&[W05, TABULAR]);
    let experiment = experiment(&config);
    let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(7);
    let mut agent = experiment
        .new_agent(Method::FiMorl, &config.tabular, &mut rng)
        .unwrap();
    let mut env = experiment.new_env().unwrap();
    for _ in 0..10 {
        experiment
            .run_episode(&mut env, agent.as_mut(), &mut rng, 0.5)
            .unwrap();
    }
    let first = experiment.evaluate_greedy(agent.as_ref(), 0.5).unwrap();
    let second = experiment.evaluate_greedy(agent.as_ref(), 0.5).unwrap();
    assert_eq!(first, second);
    // a constant policy's greedy evaluation is its episode from rest
    let constant = experiment.evaluate_greedy(&Constant(0), 0.5).unwrap();
    assert_eq!(
        constant.return_u,
        policy_return(&experiment, &mut Constant(0), 0.5, 1, 0)
    );
    assert!(constant.terminated && constant.distance_m >= 0.5);
}

/// Eq. (21) overvalues the start state; the scalarised bootstrap's estimate is close to the truth
/// (docs/DESIGN.md, "What the learning tests assert"). Measured on this set-up (4 seeds x 200
/// episodes at w = 0.5, coarse model), |estimate - true discounted return| at the last episode:
/// FI-MORL 2.25-3.29 (mean 2.90, always above the truth), FI-MORL-S 0.33-1.53 (mean 0.74).
#[test]
fn the_scalarised_bootstrap_estimates_its_return_better_than_eq_21() {
    use snakegait::records::DiagnosticKind;
    let config = config(&[
        "episodes=200",
        "seeds=4",
        W05,
        r#"methods=["FI-MORL", "FI-MORL-S"]"#,
        "report.greedy_every=50",
    ]);
    let records = experiment(&config)
        .run(&indicatif::ProgressBar::hidden())
        .unwrap();
    let final_estimates = |method: Method| -> Vec<(f64, f64)> {
        records
            .diagnostics
            .iter()
            .filter(|r| {
                r.method == method && r.kind == DiagnosticKind::Estimate && r.episode == 199
            })
            .map(|r| (r.estimate_u.unwrap(), r.true_u.unwrap()))
            .collect()
    };
    let (eq21, scalarised) = (
        final_estimates(Method::FiMorl),
        final_estimates(Method::FiMorlS),
    );
    assert_eq!((eq21.len(), scalarised.len()), (4, 4));
    let error = |(estimate, truth): &(f64, f64)| (estimate - truth).abs();
    for (seed, (a, b)) in eq21.iter().zip(&scalarised).enumerate() {
        assert!(
            a.0 > a.1 + 1.5,
            "seed {seed}: eq. (21) overvalues by > 1.5: {a:?}"
        );
        assert!(error(b) < error(a), "seed {seed}: {b:?} against {a:?}");
    }
    let mean_error = |v: &[(f64, f64)]| v.iter().map(error).sum::<f64>() / v.len() as f64;
    assert!(
        mean_error(&scalarised) < 0.5 * mean_error(&eq21),
        "{} against {}",
        mean_error(&scalarised),
        mean_error(&eq21)
    );
}

/// MO-DQN's two heads re-rank the actions at once after a weight change, where DQN must relearn
/// U (docs/DESIGN.md, "What the learning tests assert"). Measured (coarse model, 3 seeds x 300
/// episodes, change at 200): mean gap to the oracle over the evaluations of the 50 episodes after
/// 0.5 -> 0.9, MO-DQN 0.008 (the shipped, weight-conditioned variant; 0.091 without the weight
/// input), DQN 0.155. The test trains 250 episodes: the 50 after the change are all it reads, and
/// the evaluations in them are those of the 300-episode run (training is the same to episode 249).
#[test]
fn mo_dqn_holds_the_new_oracle_after_a_change_to_w_09_where_dqn_does_not() {
    const BOUND: f64 = 0.05;
    let schedule = r#"scenarios=[{ name = "to_0.9", schedule = [{ episode = 0, w = 0.5 }, { episode = 200, w = 0.9 }] }]"#;
    let config = config(&[
        "episodes=250",
        "seeds=3",
        schedule,
        r#"methods=["MO-DQN", "DQN"]"#,
        "report.greedy_every=10",
    ]);
    let experiment = experiment(&config);
    let oracle = (0..config.gait.actions_deg.len())
        .map(|a| policy_return(&experiment, &mut Constant(a), 0.9, 1, 0))
        .fold(f64::NEG_INFINITY, f64::max);
    let runs = experiment.run(&indicatif::ProgressBar::hidden()).unwrap();
    // per seed, the mean gap to the oracle of the greedy evaluations in the 50 episodes after
    // the change
    let gaps = |method: Method| -> Vec<f64> {
        by_seed(&runs.greedy, method, 0)
            .iter()
            .map(|evaluations| {
                mean(
                    evaluations
                        .iter()
                        .filter(|r| (200..250).contains(&r.key.episode))
                        .map(|r| oracle - r.outcome.return_u),
                )
            })
            .collect()
    };
    let (mo, single) = (gaps(Method::MoDqn), gaps(Method::Dqn));
    let summary = format!(
        "gap to the oracle ({oracle:.4}) over the 50 episodes after 0.5 -> 0.9, per seed: MO-DQN {mo:.4?}, DQN {single:.4?}"
    );
    println!("{summary}");
    assert!(mean(mo.iter().copied()) < BOUND, "{summary}");
    assert!(mean(single.iter().copied()) > BOUND, "{summary}");
    assert!(mo.iter().zip(&single).all(|(m, s)| m < s), "{summary}");
}

/// MO-EC climbs above the best constant action at its weight, never loses what it found while
/// the weight stays, and serves the next weight at once from its memory (docs/DESIGN.md, "What
/// the learning tests assert"). Measured (coarse model, 3 seeds x 300 episodes, the weight
/// changed at 200; every seed the same to 4 digits, so the test runs 2): greedy at w = 0.5 after 200 episodes 0.6281
/// against the best constant action's 0.5910; the policy trained at 0.5 only, evaluated at 0.9,
/// 0.8903 (best constant 0.8900) and at 0.1, 0.7405 (best constant 0.6477).
#[test]
fn mo_ec_beats_the_best_constant_action_and_re_weights_at_once() {
    let schedules = r#"scenarios=[{ name = "to_0.9", schedule = [{ episode = 0, w = 0.5 }, { episode = 200, w = 0.9 }] }, { name = "to_0.1", schedule = [{ episode = 0, w = 0.5 }, { episode = 200, w = 0.1 }] }]"#;
    let config = config(&[
        "episodes=300",
        "seeds=2",
        schedules,
        r#"methods=["MO-EC"]"#,
        "report.greedy_every=10",
    ]);
    let experiment = experiment(&config);
    let oracle = |w: f64| {
        (0..config.gait.actions_deg.len())
            .map(|a| policy_return(&experiment, &mut Constant(a), w, 1, 0))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let runs = experiment.run(&indicatif::ProgressBar::hidden()).unwrap();
    // the policy trained at w = 0.5 only, evaluated at the new weight (the front at the end of
    // the first phase), before any episode at it
    let at_once = |w: f64| -> Vec<f64> {
        let mut rows: Vec<_> = (runs.front.iter())
            .filter(|r| r.method == Method::MoEc && r.scenario == 0 && r.episode == 199)
            .filter(|r| r.w_eval == w)
            .collect();
        rows.sort_by_key(|r| r.seed);
        rows.iter().map(|r| r.return_u).collect()
    };
    let greedy = |scenario: usize| by_seed(&runs.greedy, Method::MoEc, scenario);
    let before: Vec<f64> = (greedy(0).iter())
        .map(|seed| {
            seed.iter()
                .find(|r| r.key.episode == 199)
                .unwrap()
                .outcome
                .return_u
        })
        .collect();
    let (w05, w09, w01) = (oracle(0.5), oracle(0.9), oracle(0.1));
    let summary = format!(
        "best constant action at 0.5 / 0.9 / 0.1: {w05:.4} / {w09:.4} / {w01:.4}; greedy at 0.5 after 200 episodes {before:.4?}; at once at 0.9 {:.4?}, at 0.1 {:.4?}",
        at_once(0.9),
        at_once(0.1)
    );
    println!("{summary}");
    assert_eq!(before.len(), 2, "{summary}");
    assert!(before.iter().all(|&u| u >= w05 + 0.02), "{summary}");
    // its memory holds every constant action's episode, so it is never below the best of them
    assert!(at_once(0.9).iter().all(|&u| u >= w09), "{summary}");
    assert!(at_once(0.1).iter().all(|&u| u >= w01 + 0.05), "{summary}");
    // while the weight stays, the greedy return never falls (it replays its best episode)
    for scenario in [0, 1] {
        for seed in greedy(scenario) {
            for pair in seed.windows(2) {
                let same_phase = (pair[0].key.episode < 200) == (pair[1].key.episode < 200);
                assert!(
                    !same_phase || pair[1].outcome.return_u >= pair[0].outcome.return_u,
                    "scenario {scenario} seed {}: {:.4} after episode {} fell to {:.4} after {}",
                    pair[0].key.seed,
                    pair[0].outcome.return_u,
                    pair[0].key.episode,
                    pair[1].outcome.return_u,
                    pair[1].key.episode
                );
            }
        }
    }
}

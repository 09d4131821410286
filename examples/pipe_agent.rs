//! Hands the learner's seat to another process over stdin/stdout, so that a reference
//! implementation (Stable-Baselines3's DQN in `scripts/reference/sb3_dqn.py`) learns on exactly
//! this environment: the same model, calibration, observation and reward U as `snakegait run`.
//! docs/RESULTS.md, "DQN against Stable-Baselines3", reports what it measured.
//!
//! `cargo run --release --example pipe_agent -- CONFIG W EPISODES [--set KEY=VALUE]...`
//!
//! Protocol, one line per message:
//! - out `obs v1 .. v24`: the observation an action is wanted for; in `A`: the action index;
//! - out `step r terminal episode_end v1 .. v24`: the slot's reward U, whether it ended the
//!   episode at the goal (no bootstrapping), whether the episode ends (goal or slot cap), and the
//!   next observation;
//! - out `episode return_u slots`: the episode's record, after its last `step`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use snakegait::agents::{Agent, Observation, Transition};
use snakegait::experiment::config::ExperimentConfig;
use std::io::{BufRead, Write};
use std::path::Path;
use std::process::ExitCode;

/// The peer's seat; `actions` is how many actions the config has (indices `0..actions`).
#[derive(Clone)]
struct PipeAgent {
    actions: usize,
}

fn send(line: String) {
    let mut out = std::io::stdout().lock();
    // A closed pipe means the peer has quit: there is nobody left to learn for.
    if writeln!(out, "{line}").and_then(|_| out.flush()).is_err() {
        std::process::exit(0);
    }
}

fn values(v: &[f64]) -> String {
    v.iter().map(|x| format!(" {x:e}")).collect()
}

impl Agent for PipeAgent {
    fn act(&mut self, observation: &Observation, _weight: f64, _rng: &mut ChaCha8Rng) -> usize {
        send(format!("obs{}", values(&observation.continuous)));
        let mut line = String::new();
        if std::io::stdin().lock().read_line(&mut line).unwrap_or(0) == 0 {
            std::process::exit(0);
        }
        match line.trim().parse::<usize>() {
            Ok(action) if action < self.actions => action,
            _ => {
                eprintln!(
                    "pipe_agent: expected an action index in 0..{}, got {:?}",
                    self.actions,
                    line.trim()
                );
                std::process::exit(2)
            }
        }
    }

    fn greedy_action(&self, _observation: &Observation, _weight: f64) -> usize {
        unreachable!("pipe_agent only trains")
    }

    fn learn(&mut self, t: &Transition<'_>, _weight: f64, _rng: &mut ChaCha8Rng) {
        send(format!(
            "step {:e} {} {}{}",
            t.reward_u,
            u8::from(t.terminal),
            u8::from(t.episode_end),
            values(&t.next_observation.continuous)
        ));
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [config, weight, episodes, rest @ ..] = args.as_slice() else {
        eprintln!("usage: pipe_agent CONFIG W EPISODES [--set KEY=VALUE]...");
        return ExitCode::from(2);
    };
    let mut overrides = Vec::new();
    for pair in rest.chunks(2) {
        match pair {
            [flag, value] if flag == "--set" => overrides.push(value.clone()),
            _ => {
                eprintln!(
                    "pipe_agent: expected --set KEY=VALUE, got {:?}",
                    pair.join(" ")
                );
                return ExitCode::from(2);
            }
        }
    }
    let (Ok(weight), Ok(episodes)) = (weight.parse::<f64>(), episodes.parse::<u32>()) else {
        eprintln!("pipe_agent: W must be a number and EPISODES a count");
        return ExitCode::from(2);
    };
    let run = || -> snakegait::error::Result<()> {
        let path = Path::new(config);
        let config = ExperimentConfig::load(path, &overrides)?;
        let (experiment, _) = snakegait::experiment::prepare(&config, path)?;
        let mut env = experiment.new_env()?;
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut agent = PipeAgent {
            actions: config.gait.actions_deg.len(),
        };
        for _ in 0..episodes {
            let record = experiment.run_episode(&mut env, &mut agent, &mut rng, weight)?;
            send(format!("episode {:e} {}", record.return_u, record.slots));
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pipe_agent: {e}");
            ExitCode::FAILURE
        }
    }
}

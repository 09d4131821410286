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

use snakegait::env::LearningEnv;
use snakegait::experiment::config::ExperimentConfig;
use std::io::{BufRead, Write};
use std::path::Path;
use std::process::ExitCode;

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

/// The peer's action for the observation just sent; `None` when it has hung up.
fn receive_action(line: &mut String) -> Option<Result<usize, String>> {
    line.clear();
    if std::io::stdin().lock().read_line(line).unwrap_or(0) == 0 {
        return None;
    }
    Some(
        line.trim()
            .parse()
            .map_err(|_| format!("expected an action index, got {:?}", line.trim())),
    )
}

/// `episodes` episodes of the peer's policy: a plain loop over the learning environment.
fn play(env: &mut LearningEnv, episodes: u32) -> Result<(), String> {
    let mut line = String::new();
    for _ in 0..episodes {
        let mut observation = env.reset(0).map_err(|e| e.to_string())?;
        let (mut slots, mut sum_u) = (0u32, 0.0);
        loop {
            send(format!("obs{}", values(&observation.continuous)));
            let Some(action) = receive_action(&mut line) else {
                return Ok(());
            };
            let step = env.step(action?).map_err(|e| e.to_string())?;
            send(format!(
                "step {:e} {} {}{}",
                step.reward_u,
                u8::from(step.terminated),
                u8::from(step.done()),
                values(&step.observation.continuous)
            ));
            slots += 1;
            sum_u += step.reward_u;
            if step.done() {
                break;
            }
            observation = step.observation;
        }
        send(format!("episode {:e} {slots}", sum_u / f64::from(slots)));
    }
    Ok(())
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
    let run = || -> Result<(), String> {
        let path = Path::new(config);
        let config = ExperimentConfig::load(path, &overrides).map_err(|e| e.to_string())?;
        let (experiment, _) =
            snakegait::experiment::prepare(&config, path).map_err(|e| e.to_string())?;
        let mut env = experiment.new_env().map_err(|e| e.to_string())?;
        env.set_weight(weight).map_err(|e| e.to_string())?;
        play(&mut env, episodes)
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("pipe_agent: {message}");
            ExitCode::FAILURE
        }
    }
}

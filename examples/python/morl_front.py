"""morl-baselines' Envelope Q-learning (Yang et al. 2019) on MOSnakeGaitEnv, and its front
evaluated at the weights of snakegait's `front.csv`, measured with snakegait's hypervolume.

    python examples/python/morl_front.py [--config experiments/weight_change.toml] \
        [--slots 20000 | --schedule 0.5:500,0.9:500] [--seed 0] [--set KEY=VALUE ...]

Without `--schedule` Envelope trains as its paper does, on a random weight per episode, for
`--slots` slots. With `--schedule W:EPISODES,...` it trains like snakegait's runner, at each
phase's weight for that many episodes, evaluating its greedy policy at the phase's weight every
`--greedy-every` episodes; each phase after the first reports its episodes to the oracle by the
rule of `episodes_to_oracle` (docs/DESIGN.md: the first window of `--hold` evaluations whose mean
is within `--tolerance` of the best constant action's U), and every phase its front.

Envelope is trained offline (`log=False`: morl-baselines' wandb set-up forces online mode) with
snakegait's `[dqn]` network size, discount and exploration schedule. Afterwards each front weight
w plays one greedy episode from the paper's start at the weight vector (w, 1 - w) over
(f_p, f_v); its point is the episode's mean objectives, as in `front.csv`. Prints one JSON line:
the front, its hypervolume, the constant actions' hypervolume for scale, slots and wall time.
BENCHMARKS.md ("Python") records a run.
"""

import argparse
import json
import time
import tomllib

import numpy as np
import torch
from morl_baselines.multi_policy.envelope.envelope import Envelope

import snakegait

# One thread: on the 2-core machines of BENCHMARKS.md torch's default thread count made these
# small networks 6-10x slower (sb3_agents.py dqn: 165 s against 25.8 s), and a multi-threaded
# reduction changed morl_front.py's hypervolume with the thread count (0.511 against 0.528).
torch.set_num_threads(1)

DEFAULT_FRONT_WEIGHTS = [round(0.05 * k, 2) for k in range(21)]


def front_weights(config):
    if config is None:
        return DEFAULT_FRONT_WEIGHTS
    with open(config, "rb") as file:
        return tomllib.load(file).get("report", {}).get("front_weights", DEFAULT_FRONT_WEIGHTS)


def greedy_point(agent, env, w):
    observation, _ = env.reset(options={"start": 0})
    weights = np.array([w, 1.0 - w], dtype=np.float32)
    sums, slots = np.zeros(2), 0
    while True:
        observation, reward, terminated, truncated, info = env.step(agent.eval(observation, weights))
        sums += [info["f_p"], info["f_v"]]
        slots += 1
        if terminated or truncated:
            return sums / slots, slots


def front_of(agent, env, weights):
    front = []
    for w in weights:
        (f_p, f_v), slots = greedy_point(agent, env, w)
        front.append({"w": w, "f_p": f_p, "f_v": f_v, "return_u": w * f_p + (1 - w) * f_v, "slots": slots})
    return front, snakegait.hypervolume([(p["f_p"], p["f_v"]) for p in front])


def episodes_to_oracle(evaluations, oracle_u, tolerance, hold, phase_episodes):
    """snakegait's rule (src/report/stats.rs): (episodes, censored)."""
    for j in range(len(evaluations) - hold + 1):
        window = [u for _, u in evaluations[j : j + hold]]
        if sum(window) / hold >= oracle_u - tolerance:
            return evaluations[j][0], False
    return phase_episodes, True


def run_schedule(agent, env, evaluation, args):
    constants = [evaluation.constant_action_episode(a) for a in range(evaluation.action_space.n)]
    phases = []
    started = time.perf_counter()
    for index, phase in enumerate(args.schedule.split(",")):
        w, episodes = float(phase.split(":")[0]), int(phase.split(":")[1])
        weight = np.array([w, 1.0 - w], dtype=np.float32)
        oracle_u = max(w * c["f_p"] + (1 - w) * c["f_v"] for c in constants)
        evaluations = []
        for done in range(args.greedy_every, episodes + 1, args.greedy_every):
            agent.train(
                total_timesteps=10**9,
                total_episodes=args.greedy_every,
                weight=weight,
                reset_num_timesteps=index == 0 and done == args.greedy_every,
                eval_env=None,
            )
            (f_p, f_v), _ = greedy_point(agent, evaluation, w)
            evaluations.append((done, w * f_p + (1 - w) * f_v))
        front, hv = front_of(agent, evaluation, front_weights(args.config))
        to, censored = episodes_to_oracle(evaluations, oracle_u, args.tolerance, args.hold, episodes)
        phases.append(
            {
                "w": w,
                "episodes": episodes,
                "oracle_u": oracle_u,
                "greedy_return_u": evaluations[-1][1],
                "episodes_to_oracle": None if index == 0 else to,
                "censored": censored,
                "hypervolume": hv,
                "slots_so_far": int(agent.global_step),
                "evaluations": evaluations,
                "front": front,
            }
        )
    return phases, time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--config", default=None)
    parser.add_argument("--slots", type=int, default=20_000)
    parser.add_argument("--schedule", default=None)
    parser.add_argument("--greedy-every", type=int, default=50)
    parser.add_argument("--tolerance", type=float, default=0.02)
    parser.add_argument("--hold", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    settings = snakegait.settings_of(args.set)
    env = snakegait.MOSnakeGaitEnv(config=args.config, **settings)
    agent = Envelope(
        env,
        learning_rate=1e-4,
        initial_epsilon=1.0,
        final_epsilon=0.05,
        epsilon_decay_steps=5000,
        target_net_update_freq=1000,
        buffer_size=100_000,
        net_arch=[64, 64],
        batch_size=32,
        learning_starts=100,
        gamma=0.9,
        max_grad_norm=10.0,
        log=False,
        seed=args.seed,
        device="cpu",
    )
    evaluation = snakegait.MOSnakeGaitEnv(config=args.config, **settings)
    if args.schedule is not None:
        phases, wall_s = run_schedule(agent, env, evaluation, args)
        print(json.dumps({"agent": "Envelope (morl-baselines)", "seed": args.seed, "wall_s": wall_s, "phases": phases}), flush=True)
        return
    started = time.perf_counter()
    agent.train(total_timesteps=args.slots, eval_env=None)
    wall_s = time.perf_counter() - started
    front, hv = front_of(agent, evaluation, front_weights(args.config))
    constants = [evaluation.constant_action_episode(a) for a in range(evaluation.action_space.n)]
    print(
        json.dumps(
            {
                "agent": "Envelope (morl-baselines)",
                "seed": args.seed,
                "slots": args.slots,
                "wall_s": wall_s,
                "hypervolume": hv,
                "constant_hypervolume": snakegait.hypervolume([(c["f_p"], c["f_v"]) for c in constants]),
                "front": front,
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()

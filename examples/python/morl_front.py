"""morl-baselines' Envelope Q-learning (Yang et al. 2019) on MOSnakeGaitEnv, and its front
evaluated at the weights of snakegait's `front.csv`, measured with snakegait's hypervolume.

    python examples/python/morl_front.py [--config experiments/weight_change.toml] \
        [--slots 20000] [--seed 0] [--set KEY=VALUE ...]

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
from morl_baselines.multi_policy.envelope.envelope import Envelope

import snakegait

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


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--config", default=None)
    parser.add_argument("--slots", type=int, default=20_000)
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
    started = time.perf_counter()
    agent.train(total_timesteps=args.slots, eval_env=None)
    wall_s = time.perf_counter() - started
    evaluation = snakegait.MOSnakeGaitEnv(config=args.config, **settings)
    front = []
    for w in front_weights(args.config):
        (f_p, f_v), slots = greedy_point(agent, evaluation, w)
        front.append({"w": w, "f_p": f_p, "f_v": f_v, "return_u": w * f_p + (1 - w) * f_v, "slots": slots})
    constants = [evaluation.constant_action_episode(a) for a in range(evaluation.action_space.n)]
    print(
        json.dumps(
            {
                "agent": "Envelope (morl-baselines)",
                "seed": args.seed,
                "slots": args.slots,
                "wall_s": wall_s,
                "hypervolume": snakegait.hypervolume([(p["f_p"], p["f_v"]) for p in front]),
                "constant_hypervolume": snakegait.hypervolume([(c["f_p"], c["f_v"]) for c in constants]),
                "front": front,
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()

"""Slots per second through the Python package: one SnakeGaitEnv, the vector environment with 2
and 8 environments, and (with `--swimmer`, needs `pip install "mo-gymnasium[mujoco]"`)
MO-Gymnasium's mo-swimmer-v5 on the official MuJoCo bindings for scale.

    python examples/python/bench_env.py [--slots 2000] [--swimmer]

Prints one JSON line per measurement. BENCHMARKS.md ("Python") compares them with the Rust
runner's own loop (`snakegait bench`, `env_steps_per_s` / physics steps per slot).
"""

import argparse
import json
import time

import numpy as np

import snakegait

# Long episodes: the goal and the slot cap out of the way, so resets do not dominate.
SETTINGS = {"env": {"goal_distance_m": 1000.0, "max_slots": 100_000}}


def single(slots):
    env = snakegait.SnakeGaitEnv(**SETTINGS)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 5, slots)
    started = time.perf_counter()
    for action in actions:
        env.step(action)
    return slots / (time.perf_counter() - started), env.unwrapped.core.physics_steps_per_slot


def vector(num_envs, slots):
    env = snakegait.SnakeGaitVectorEnv(num_envs=num_envs, **SETTINGS)
    env.reset(seed=0)
    rounds = max(1, slots // num_envs)
    actions = np.random.default_rng(0).integers(0, 5, (rounds, num_envs))
    started = time.perf_counter()
    for row in actions:
        env.step(row)
    return rounds * num_envs / (time.perf_counter() - started)


def swimmer(steps):
    import mo_gymnasium

    env = mo_gymnasium.make("mo-swimmer-v5")
    env.reset(seed=0)
    env.action_space.seed(0)
    started = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - started)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--slots", type=int, default=2000)
    parser.add_argument("--swimmer", action="store_true")
    args = parser.parse_args()
    per_s, physics_steps = single(args.slots)
    print(json.dumps({"env": "SnakeGaitEnv", "slots_per_s": per_s, "physics_steps_per_slot": physics_steps}))
    for n in (2, 8):
        print(json.dumps({"env": f"SnakeGaitVectorEnv({n})", "slots_per_s": vector(n, args.slots)}))
    if args.swimmer:
        print(json.dumps({"env": "mo-swimmer-v5", "steps_per_s": swimmer(20 * args.slots)}))


if __name__ == "__main__":
    main()

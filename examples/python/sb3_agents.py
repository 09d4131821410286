"""Stable-Baselines3's PPO or DQN learning on snakegait's environment, in process.

    python examples/python/sb3_agents.py {dqn,ppo} [--config experiments/smoke.toml] \
        [--w 0.5] [--episodes 300] [--seeds 0 1] [--set KEY=VALUE ...]

`--set` takes environment settings as in a config, the value in TOML/JSON syntax
(`--set velocity_point='"head"'`, `--set env.max_slots=200`). Prints one JSON line per seed: the
mean training return U over the last 100 episodes, the greedy (deterministic) episode's return U
at the end, slots, wall time and the share of it spent inside the environment's `step`. The
hyperparameters are snakegait's `[dqn]` and `[ppo]` defaults (src/agents/deep.rs), which follow
SB3's except where that file says. docs/RESULTS.md ("DQN against Stable-Baselines3") and
BENCHMARKS.md ("Python") report what it measured.
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.callbacks import BaseCallback

import snakegait

# One thread: on the 2-core machines of BENCHMARKS.md torch's default thread count made these
# small networks 6-10x slower (sb3_agents.py dqn: 165 s against 25.8 s), and a multi-threaded
# reduction changed morl_front.py's hypervolume with the thread count (0.511 against 0.528).
torch.set_num_threads(1)

TOTAL_TIMESTEPS = 10_000_000
EXPLORATION_SLOTS = 5000


class Timed(gym.Wrapper):
    """Counts episodes, their mean U, and the wall time spent in `step`."""

    def __init__(self, env):
        super().__init__(env)
        self.returns, self.step_s, self._sum, self._slots = [], 0.0, 0.0, 0

    def step(self, action):
        started = time.perf_counter()
        out = self.env.step(action)
        self.step_s += time.perf_counter() - started
        self._sum += out[1]
        self._slots += 1
        if out[2] or out[3]:
            self.returns.append(self._sum / self._slots)
            self._sum, self._slots = 0.0, 0
        return out


class StopAfterEpisodes(BaseCallback):
    def __init__(self, env, episodes):
        super().__init__()
        self.timed, self.episodes = env, episodes

    def _on_step(self):
        return len(self.timed.returns) < self.episodes


def make_agent(algo, env, seed):
    common = {"seed": seed, "device": "cpu", "policy_kwargs": {"net_arch": [64, 64]}, "gamma": 0.9}
    if algo == "dqn":
        return DQN(
            "MlpPolicy",
            env,
            learning_rate=1e-4,
            buffer_size=100_000,
            learning_starts=100,
            batch_size=32,
            train_freq=4,
            gradient_steps=1,
            target_update_interval=1000,
            exploration_initial_eps=1.0,
            exploration_final_eps=0.05,
            exploration_fraction=EXPLORATION_SLOTS / TOTAL_TIMESTEPS,
            max_grad_norm=10,
            **common,
        )
    return PPO(
        "MlpPolicy",
        env,
        learning_rate=3e-4,
        n_steps=512,
        batch_size=64,
        n_epochs=10,
        gae_lambda=0.95,
        clip_range=0.2,
        ent_coef=0.0,
        max_grad_norm=0.5,
        **common,
    )


def greedy_return(model, env):
    observation, _ = env.reset()
    total, slots = 0.0, 0
    while True:
        action, _ = model.predict(observation, deterministic=True)
        observation, reward, terminated, truncated, _ = env.step(action)
        total, slots = total + reward, slots + 1
        if terminated or truncated:
            return total / slots, slots


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("algo", choices=["dqn", "ppo"])
    parser.add_argument("--config", default=None)
    parser.add_argument("--w", type=float, default=0.5)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    settings = snakegait.settings_of(args.set)
    for seed in args.seeds:
        env = Timed(snakegait.SnakeGaitEnv(w=args.w, config=args.config, **settings))
        model = make_agent(args.algo, env, seed)
        started = time.perf_counter()
        model.learn(TOTAL_TIMESTEPS, callback=StopAfterEpisodes(env, args.episodes))
        wall_s = time.perf_counter() - started
        greedy_u, greedy_slots = greedy_return(model, env.env)
        print(
            json.dumps(
                {
                    "algo": args.algo,
                    "seed": seed,
                    "w": args.w,
                    "episodes": len(env.returns),
                    "slots": int(model.num_timesteps),
                    "last100_return_u": float(np.mean(env.returns[-100:])),
                    "greedy_return_u": greedy_u,
                    "greedy_slots": greedy_slots,
                    "wall_s": wall_s,
                    "env_share": env.step_s / wall_s,
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()

"""Stable-Baselines3's DQN learning on snakegait's own environment (examples/pipe_agent.rs).

    python scripts/reference/sb3_dqn.py CONFIG --weight 0.5 --episodes 300 --seeds 0 1 ...

Prints, per seed, the mean training return U over the last 100 episodes: the number
docs/RESULTS.md ("DQN against Stable-Baselines3") compares with snakegait's own DQN. The
hyperparameters are snakegait's `[dqn]` defaults (src/agents/deep.rs), which follow SB3's except
buffer 1e5, target update 1000 and an epsilon decay over 5000 slots.
"""

import argparse
import subprocess

import gymnasium as gym
import numpy as np
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback

OBSERVATION_LEN = 24
ACTIONS = 5
TOTAL_TIMESTEPS = 1_000_000
EXPLORATION_SLOTS = 5000


class PipeEnv(gym.Env):
    """The learner's seat of one `pipe_agent` process."""

    def __init__(self, command):
        self.process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
        )
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBSERVATION_LEN,), np.float32)
        self.action_space = gym.spaces.Discrete(ACTIONS)
        self.returns = []
        self.slots = []

    def _line(self, kind):
        while True:
            line = self.process.stdout.readline()
            if not line:
                raise EOFError("pipe_agent ended")
            fields = line.split()
            if fields[0] == "episode":
                self.returns.append(float(fields[1]))
                self.slots.append(int(fields[2]))
            elif fields[0] == kind:
                return [float(x) for x in fields[1:]]

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return np.array(self._line("obs"), dtype=np.float32), {}

    def step(self, action):
        self.process.stdin.write(f"{int(action)}\n")
        self.process.stdin.flush()
        fields = self._line("step")
        reward, terminal, episode_end = fields[0], fields[1] == 1.0, fields[2] == 1.0
        observation = np.array(fields[3:], dtype=np.float32)
        return observation, reward, terminal, episode_end and not terminal, {}

    def close(self):
        self.process.kill()
        self.process.wait()


class StopAfterEpisodes(BaseCallback):
    def __init__(self, env, episodes):
        super().__init__()
        self.pipe, self.episodes = env, episodes

    def _on_step(self):
        return len(self.pipe.returns) < self.episodes


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("config")
    parser.add_argument("--weight", type=float, default=0.5)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--binary", default="target/release/examples/pipe_agent")
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    for seed in args.seeds:
        command = [args.binary, args.config, str(args.weight), str(args.episodes + 1)]
        for override in args.set:
            command += ["--set", override]
        env = PipeEnv(command)
        model = DQN(
            "MlpPolicy",
            env,
            learning_rate=1e-4,
            buffer_size=100_000,
            learning_starts=100,
            batch_size=32,
            gamma=0.9,
            train_freq=4,
            gradient_steps=1,
            target_update_interval=1000,
            exploration_initial_eps=1.0,
            exploration_final_eps=0.05,
            exploration_fraction=EXPLORATION_SLOTS / TOTAL_TIMESTEPS,
            max_grad_norm=10,
            policy_kwargs={"net_arch": [64, 64]},
            seed=seed,
            device="cpu",
        )
        model.learn(TOTAL_TIMESTEPS, callback=StopAfterEpisodes(env, args.episodes))
        returns = env.returns[: args.episodes]
        print(f"seed {seed}: last-100 mean return {np.mean(returns[-100:]):.4f} "
              f"({len(returns)} episodes)", flush=True)
        env.close()


if __name__ == "__main__":
    main()

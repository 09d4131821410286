"""Writes one seeded random-action episode through the Python package as JSON (argv[1]), for
tests/it/python.rs to replay through the Rust LearningEnv: the settings, the start the seed drew,
each action and what Python returned for it.
"""

import json
import sys

from snakegait import SnakeGaitEnv

SETTINGS = {"env": {"max_slots": 40}, "calibration": {"slots": 20}}
W = 0.3

env = SnakeGaitEnv(w=W, start="random", **SETTINGS)
env.action_space.seed(2024)
observation, _ = env.reset(seed=2024)
start = env.episode_start
steps = []
while True:
    action = int(env.action_space.sample())
    observation, reward, terminated, truncated, info = env.step(action)
    steps.append(
        {
            "action": action,
            "observation": [float(x) for x in observation],
            "reward": reward,
            "terminated": terminated,
            "truncated": truncated,
            "power_w": info["power_w"],
            "fuzzy_state": info["fuzzy_state"],
        }
    )
    if terminated or truncated:
        break
json.dump({"settings": SETTINGS, "w": W, "start": start, "steps": steps}, open(sys.argv[1], "w"))

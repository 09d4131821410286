"""snakegait's snake robot as Gymnasium and MO-Gymnasium environments (README, "Python").

Importing the package registers ``snakegait/SnakeGait-v0`` (scalar reward U, with a vector entry
point) and ``snakegait/MOSnakeGait-v0`` (vector reward ``[f_p, f_v]``).
"""

import gymnasium

from snakegait._snakegait import RenderError, hypervolume
from snakegait.envs import (
    EnvState,
    MOSnakeGaitEnv,
    SnakeGaitEnv,
    SnakeGaitVectorEnv,
    default_model,
    settings_of,
)

__all__ = [
    "EnvState",
    "RenderError",
    "SnakeGaitEnv",
    "MOSnakeGaitEnv",
    "SnakeGaitVectorEnv",
    "default_model",
    "hypervolume",
    "settings_of",
]

# The environments' own slot cap (`env.max_slots`, 400 by default) truncates episodes; the spec
# says so to wrappers and trainers that read `spec.max_episode_steps`.
MAX_EPISODE_STEPS = 400

gymnasium.register(
    id="snakegait/SnakeGait-v0",
    entry_point="snakegait.envs:SnakeGaitEnv",
    vector_entry_point="snakegait.envs:SnakeGaitVectorEnv",
    max_episode_steps=MAX_EPISODE_STEPS,
)
gymnasium.register(
    id="snakegait/MOSnakeGait-v0",
    entry_point="snakegait.envs:MOSnakeGaitEnv",
    max_episode_steps=MAX_EPISODE_STEPS,
)

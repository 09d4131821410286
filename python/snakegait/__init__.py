"""snakegait's snake robot as Gymnasium and MO-Gymnasium environments (README, "Python").

Importing the package registers ``snakegait/SnakeGait-v0`` (scalar reward U, with a vector entry
point) and ``snakegait/MOSnakeGait-v0`` (vector reward ``[f_p, f_v]``).
"""

import gymnasium

from snakegait._snakegait import hypervolume
from snakegait.envs import (
    MOSnakeGaitEnv,
    SnakeGaitEnv,
    SnakeGaitVectorEnv,
    default_model,
    settings_of,
)

__all__ = [
    "SnakeGaitEnv",
    "MOSnakeGaitEnv",
    "SnakeGaitVectorEnv",
    "default_model",
    "hypervolume",
    "settings_of",
]

gymnasium.register(
    id="snakegait/SnakeGait-v0",
    entry_point="snakegait.envs:SnakeGaitEnv",
    vector_entry_point="snakegait.envs:SnakeGaitVectorEnv",
)
gymnasium.register(id="snakegait/MOSnakeGait-v0", entry_point="snakegait.envs:MOSnakeGaitEnv")

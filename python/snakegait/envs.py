"""Gymnasium and MO-Gymnasium environments of the snake robot (README, "Python").

Each class is a thin Python shell around a Rust object of ``snakegait._snakegait``, which
simulates with the interpreter released. Settings are the environment keys of snakegait's TOML
config (README, "Configuration"), given as keyword arguments: ``model``, ``velocity``,
``velocity_point``, ``terminal_at_goal`` and the sections ``gait``, ``env``, ``physics``,
``calibration`` and ``fuzzy`` as dicts, e.g. ``env={"max_slots": 200}``; ``config`` names a TOML
file whose environment keys are the base the keyword arguments override.
"""

from __future__ import annotations

import json
import operator
import os
import tomllib
from importlib import resources
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import EzPickle
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from snakegait import _snakegait

# Asked of the Rust core, not repeated here: the number of actions comes from each
# environment's config (``gait.actions_deg``), the observation's length from its model (three
# numbers per joint: 24 for the paper's 8-joint snake).
REWARD_DIM = _snakegait.REWARD_DIM
MAX_START = _snakegait.MAX_START


def default_model() -> str:
    """The package's copy of the repository's ``models/snake8.xml``."""
    return str(resources.files("snakegait") / "models" / "snake8.xml")


def _check_finite(value: Any, key: str) -> None:
    """Refuses a NaN or infinite number anywhere in a setting, naming its key (JSON has none)."""
    if isinstance(value, float) and not np.isfinite(value):
        raise ValueError(f"{key} = {value!r}: must be a finite number")
    if isinstance(value, dict):
        for inner, item in value.items():
            _check_finite(item, f"{key}.{inner}")
    elif isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            _check_finite(item, f"{key}[{index}]")


def _settings_json(config: str | os.PathLike | None, settings: dict[str, Any]) -> str:
    settings = {key: value for key, value in settings.items() if value is not None}
    if config is None:
        settings.setdefault("model", default_model())
    for key, value in settings.items():
        if isinstance(value, os.PathLike):
            settings[key] = os.fspath(value)
        _check_finite(settings[key], key)
    return json.dumps(settings)


def settings_of(assignments: list[str]) -> dict[str, Any]:
    """Keyword arguments of ``KEY=VALUE`` assignments as ``snakegait run --set`` takes them
    (the value in TOML syntax): ``["env.max_slots=200", 'velocity_point="head"']`` gives
    ``{"env": {"max_slots": 200}, "velocity_point": "head"}``.
    """
    settings: dict[str, Any] = {}
    for assignment in assignments:
        key, equals, value = assignment.partition("=")
        if not equals or not key.strip():
            raise ValueError(f"{assignment!r}: expected KEY=VALUE")
        try:
            parsed = tomllib.loads(f"value = {value}")["value"]
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"{assignment!r}: the value is not TOML ({err})") from None
        *sections, leaf = key.strip().split(".")
        table = settings
        for section in sections:
            table = table.setdefault(section, {})
        table[leaf] = parsed
    return settings


def _config_path(config: str | os.PathLike | None) -> str | None:
    return None if config is None else os.fspath(config)


def _start_of(start: int | str, rng: np.random.Generator) -> int:
    if start == "random":
        return int(rng.integers(0, MAX_START + 1))
    return start


def _check_start(start: int | str) -> int | str:
    if start == "random" or (isinstance(start, int) and 0 <= start <= MAX_START):
        return start
    raise ValueError(f"start = {start!r}: must be an integer in 0..={MAX_START} or 'random'")


def _observation_space(length: int) -> gym.spaces.Box:
    return gym.spaces.Box(-np.inf, np.inf, (length,), np.float32)


class SnakeGaitEnv(gym.Env, EzPickle):
    """The snake gait task with the scalar reward U = w f_p + (1 - w) f_v (eq. 15).

    Actions: ``Discrete(n)``, the ``n`` gait frequencies of ``gait.actions_deg`` (5 by default).
    Observation: the scaled joint values, three per joint (slot-mean torque, slot-mean angular
    velocity, angle): 24 for the paper's 8-joint snake, ``3 x joints`` for a generated model.
    ``reset(options={"w": w})`` changes the weight, ``options={"start": k}`` the start of the
    ensemble (0: the paper's start at rest; k: lifted by k x 0.1 um). ``start="random"`` draws
    each episode's start from the seeded ``np_random`` (``episode_start`` tells which).
    ``info`` holds the slot's power, both velocities, progress, fuzzy state and both objectives.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        w: float = 0.5,
        config: str | os.PathLike | None = None,
        start: int | str = 0,
        **settings: Any,
    ):
        EzPickle.__init__(self, w=w, config=config, start=start, **settings)
        self.start = _check_start(start)
        self.core = _snakegait.Env(_settings_json(config, settings), _config_path(config), float(w))
        self.action_space = gym.spaces.Discrete(self.core.actions)
        self.observation_space = _observation_space(self.core.observation_len)

    @property
    def w(self) -> float:
        """The weight of f_p in U."""
        return self.core.w

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "w" in options:
            self.core.w = float(options["w"])
        start = _check_start(options.get("start", self.start))
        self.episode_start = _start_of(start, self.np_random)
        observation = self.core.reset(self.episode_start)
        return np.asarray(observation, dtype=np.float32), {}

    def step(self, action):
        # operator.index: a Python or numpy integer; a float (2.7) is a TypeError, not action 2
        observation, reward_u, terminated, truncated, info = self.core.step(operator.index(action))
        return (
            np.asarray(observation, dtype=np.float32),
            self._reward(reward_u, info),
            terminated,
            truncated,
            info,
        )

    def _reward(self, reward_u: float, info: dict):
        return reward_u

    def constant_action_episode(self, action: int, start: int = 0) -> dict:
        """The runner's oracle episode of constant ``action`` from ``start`` (episode means)."""
        return self.core.constant_action_episode(operator.index(action), operator.index(start))

    def normalization(self) -> dict:
        """The eq. (14) bounds in use (calibrated unless fixed by ``calibration``)."""
        return self.core.normalization()


class MOSnakeGaitEnv(SnakeGaitEnv):
    """The same task with MO-Gymnasium's vector reward ``[f_p, f_v]`` (eq. 14), each in [0, 1].

    ``reward_space`` is ``Box(0, 1, (2,), float32)`` and ``reward_dim`` 2, as MO-Gymnasium's
    environments have them; ``w`` only sets ``info["reward_u"]``.
    """

    reward_dim = REWARD_DIM
    reward_space = gym.spaces.Box(0.0, 1.0, (REWARD_DIM,), np.float32)

    def _reward(self, reward_u: float, info: dict):
        return np.array([info["f_p"], info["f_v"]], dtype=np.float32)


class SnakeGaitVectorEnv(VectorEnv):
    """``num_envs`` :class:`SnakeGaitEnv` stepped together on Rust threads, with Gymnasium's
    default autoreset (``AutoresetMode.NEXT_STEP``): the step after an episode ends resets that
    environment, ignoring its action, and returns reward 0. ``reset(seed=s)`` seeds environment
    ``i`` with ``s + i``, as ``SyncVectorEnv`` does, so the vector equals ``num_envs`` single
    environments. Made by ``gymnasium.make_vec("snakegait/SnakeGait-v0", num_envs,
    vectorization_mode="vector_entry_point", ...)``.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        w: float = 0.5,
        config: str | os.PathLike | None = None,
        start: int | str = 0,
        **settings: Any,
    ):
        self.num_envs = operator.index(num_envs)
        self.start = _check_start(start)
        self.core = _snakegait.VectorEnv(
            _settings_json(config, settings), _config_path(config), float(w), self.num_envs
        )
        self.single_observation_space = _observation_space(self.core.observation_len)
        self.single_action_space = gym.spaces.Discrete(self.core.actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self._ended = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is not None:
            seeds = seed if isinstance(seed, (list, tuple)) else [seed + i for i in range(self.num_envs)]
            self._rngs = [gym.utils.seeding.np_random(s)[0] for s in seeds]
        options = options or {}
        if "w" in options:
            self.core.w = float(options["w"])
        start = _check_start(options.get("start", self.start))
        starts = [_start_of(start, rng) for rng in self._rngs]
        self._ended[:] = False
        return np.asarray(self.core.reset(starts), dtype=np.float32), {}

    def step(self, actions):
        actions = np.asarray(actions).reshape(self.num_envs)
        if not np.issubdtype(actions.dtype, np.integer):
            raise TypeError(f"actions must be integers, got {actions.dtype}")
        starts = [
            _start_of(self.start, rng) if ended else 0 for rng, ended in zip(self._rngs, self._ended)
        ]
        observations, rewards, terminated, truncated, reset, columns = self.core.step(
            [int(a) for a in actions], starts
        )
        terminated = np.array(terminated, dtype=bool)
        truncated = np.array(truncated, dtype=bool)
        self._ended = terminated | truncated
        stepped = ~np.array(reset, dtype=bool)
        info = {}
        for key, values in columns:
            info[key] = np.array(values, dtype=np.int64 if key == "fuzzy_state" else np.float64)
            info["_" + key] = stepped
        return (
            np.asarray(observations, dtype=np.float32),
            np.array(rewards, dtype=np.float64),
            terminated,
            truncated,
            info,
        )

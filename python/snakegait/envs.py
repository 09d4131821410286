"""Gymnasium and MO-Gymnasium environments of the snake robot (README, "Python").

Each class is a thin Python shell around a Rust object of ``snakegait._snakegait``, which
simulates with the interpreter released. Settings are the environment keys of snakegait's TOML
config (README, "Configuration"), given as keyword arguments: ``model``, ``velocity``,
``velocity_point``, ``terminal_at_goal`` and the sections ``gait``, ``env``, ``physics``,
``calibration`` and ``fuzzy`` as dicts, e.g. ``env={"max_slots": 200}``; ``config`` names a TOML
file whose environment keys are the base the keyword arguments override.
"""

from __future__ import annotations

import copy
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


RENDER_MODES = ["rgb_array", "human"]


def _check_render_mode(render_mode: str | None) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode = {render_mode!r}: must be None, 'rgb_array' or 'human'")
    return render_mode


class _Window:
    """The window of ``render_mode="human"``: pygame's, on a machine with a display."""

    def __init__(self):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise gym.error.Error(
                "render_mode='human' needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                "use render_mode='rgb_array', e.g. with gymnasium.wrappers.RecordVideo"
            )
        try:
            import pygame
        except ImportError as err:
            raise gym.error.DependencyNotInstalled(
                "render_mode='human' shows frames with pygame: pip install pygame"
            ) from err
        self.pygame = pygame
        self.screen = None

    def show(self, frame: np.ndarray) -> None:
        pygame = self.pygame
        if self.screen is None:
            # SDL's accelerated window framebuffer makes a GLX context current on the thread that
            # holds MuJoCo's EGL context; the X server refuses it (BadAccess) and Xlib ends the
            # process. The plain window surface needs no GL.
            os.environ.setdefault("SDL_FRAMEBUFFER_ACCELERATION", "0")
            pygame.init()
            self.screen = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
        pygame.event.pump()
        self.screen.blit(pygame.surfarray.make_surface(frame.swapaxes(0, 1)), (0, 0))
        pygame.display.flip()

    def close(self) -> None:
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None


class EnvState:
    """A snapshot of a :class:`SnakeGaitEnv` (``get_state``): MuJoCo's whole state, the gait's
    phase and slot, the weight and the episode's start. Opaque; ``set_state`` takes it."""

    __slots__ = ("core", "episode_start", "needs_reset")

    def __init__(self, core, episode_start, needs_reset):
        self.core = core
        self.episode_start = episode_start
        self.needs_reset = needs_reset


class _Frames:
    """Frames of one environment's model, made on first use (an OpenGL context costs about
    0.1 s), with the size and camera given to the environment."""

    def __init__(self, width: int, height: int, camera: str):
        self.width = operator.index(width)
        self.height = operator.index(height)
        self.camera = camera
        self.renderer = None

    def renderer_of(self, core):
        if self.renderer is None:
            self.renderer = _snakegait.Renderer(core, self.width, self.height, self.camera)
        return self.renderer

    def frame(self, data: bytes) -> np.ndarray:
        # a writable array of its own, as Gymnasium's MuJoCo environments return
        return np.frombuffer(data, dtype=np.uint8).reshape(self.height, self.width, 3).copy()


class SnakeGaitEnv(gym.Env, EzPickle):
    """The snake gait task with the scalar reward U = w f_p + (1 - w) f_v (eq. 15).

    Actions: ``Discrete(n)``, the ``n`` gait frequencies of ``gait.actions_deg`` (5 by default).
    Observation: the scaled joint values, three per joint (slot-mean torque, slot-mean angular
    velocity, angle): 24 for the paper's 8-joint snake, ``3 x joints`` for a generated model.
    ``reset(options={"w": w})`` changes the weight, ``options={"start": k}`` the start of the
    ensemble (0: the paper's start at rest; k: lifted by k x 0.1 um). ``start="random"`` draws
    each episode's start from the seeded ``np_random`` (``episode_start`` tells which).
    ``info`` holds the slot's power, both velocities, progress, fuzzy state and both objectives.

    Seeds: the simulation is deterministic and, with the default ``start=0``, every episode
    begins at the paper's start at rest, so ``reset(seed=...)`` changes nothing in a trajectory;
    the seed drives ``np_random``, which only ``start="random"`` uses. Multi-seed evaluations of
    this environment measure the learner's randomness, not the robot's.

    Episodes: a step is one 0.5 s slot; an episode ends at the 0.5 m goal (``truncated``, as the
    paper's goal is not a terminal state unless ``terminal_at_goal``) or at ``env.max_slots``
    (400, the registered ``max_episode_steps``). The project's metric is the mean U per slot of an
    episode, not its sum: a sum (SB3's ``ep_rew_mean``) grows with the episode's length and ranks
    the slowest gait best.

    Rendering: ``render_mode="rgb_array"`` makes ``render()`` return the current state as an
    ``(height, width, 3)`` ``uint8`` frame drawn by MuJoCo's renderer offscreen (``width``,
    ``height``, ``camera``: ``"tracking"``, ``"top"`` or ``"side"``); ``"human"`` shows it in a
    pygame window where a display exists. ``metadata["render_fps"]`` is one frame per slot.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 2}

    def __init__(
        self,
        w: float = 0.5,
        config: str | os.PathLike | None = None,
        start: int | str = 0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "tracking",
        **settings: Any,
    ):
        EzPickle.__init__(
            self,
            w=w,
            config=config,
            start=start,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
            **settings,
        )
        self.start = _check_start(start)
        self.render_mode = _check_render_mode(render_mode)
        self.core = _snakegait.Env(_settings_json(config, settings), _config_path(config), float(w))
        self.action_space = gym.spaces.Discrete(self.core.actions)
        self.observation_space = _observation_space(self.core.observation_len)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.core.slot_s}
        self._frames = _Frames(width, height, camera)
        self._window = _Window() if render_mode == "human" else None
        self._needs_reset = True
        self.episode_start = None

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
        self._needs_reset = False
        if self.render_mode == "human":
            self.render()
        return np.asarray(observation, dtype=np.float32), {}

    def step(self, action):
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        # operator.index: a Python or numpy integer; a float (2.7) is a TypeError, not action 2
        observation, reward_u, terminated, truncated, info = self.core.step(operator.index(action))
        if self.render_mode == "human":
            self.render()
        return (
            np.asarray(observation, dtype=np.float32),
            self._reward(reward_u, info),
            terminated,
            truncated,
            info,
        )

    def _reward(self, reward_u: float, info: dict):
        return reward_u

    def render(self):
        """The current state as an ``(height, width, 3)`` ``uint8`` frame (``"rgb_array"``), or
        shown in the window (``"human"``); ``None`` without a render mode."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array'")
            return None
        frame = self._frames.frame(self._frames.renderer_of(self.core).render(self.core))
        if self.render_mode == "human":
            self._window.show(frame)
            return None
        return frame

    def close(self):
        self._frames.renderer = None
        if self._window is not None:
            self._window.close()
        super().close()

    def get_state(self) -> EnvState:
        """A snapshot of the environment mid-episode; ``set_state`` of it continues bit for bit."""
        return EnvState(self.core.get_state(), self.episode_start, self._needs_reset)

    def set_state(self, state: EnvState) -> None:
        """Returns the environment to ``state``, a snapshot of this environment or of a copy of it
        (``copy.deepcopy``); a snapshot of another environment is a ``ValueError``."""
        if not isinstance(state, EnvState):
            raise TypeError(f"state must be an EnvState from get_state(), got {type(state).__name__}")
        self.core.set_state(state.core)
        self.episode_start = state.episode_start
        self._needs_reset = state.needs_reset

    def __deepcopy__(self, memo):
        # the copy continues the episode (EzPickle's pickling restarts it from the arguments)
        copied = type(self).__new__(type(self))
        memo[id(self)] = copied
        for key, value in self.__dict__.items():
            if key == "core":
                copied.core = self.core.copy()
            elif key == "_frames":
                copied._frames = _Frames(value.width, value.height, value.camera)
            elif key == "_window":
                copied._window = _Window() if value is not None else None
            else:
                setattr(copied, key, copy.deepcopy(value, memo))
        return copied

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

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 2,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        w: float = 0.5,
        config: str | os.PathLike | None = None,
        start: int | str = 0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "tracking",
        max_episode_steps: int | None = None,
        **settings: Any,
    ):
        # `make_vec` passes the spec's cap; an explicit `env.max_slots` wins over it
        if max_episode_steps is not None and isinstance(settings.get("env"), (dict, type(None))):
            env_section = dict(settings.get("env") or {})
            env_section.setdefault("max_slots", operator.index(max_episode_steps))
            settings["env"] = env_section
        self.num_envs = operator.index(num_envs)
        self.start = _check_start(start)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: must be None or 'rgb_array'")
        self.render_mode = render_mode
        self._frames = _Frames(width, height, camera)
        self._needs_reset = True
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
        self._needs_reset = False
        return np.asarray(self.core.reset(starts), dtype=np.float32), {}

    def render(self):
        """One ``(height, width, 3)`` ``uint8`` frame per environment (``"rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array'")
            return None
        if self._frames.renderer is None:
            self._frames.renderer = _snakegait.Renderer(
                self.core,
                self._frames.width,
                self._frames.height,
                self._frames.camera,
            )
        renderer = self._frames.renderer
        return tuple(
            self._frames.frame(renderer.render_vector(self.core, i)) for i in range(self.num_envs)
        )

    def close_extras(self, **kwargs):
        self._frames.renderer = None

    def step(self, actions):
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        actions = np.asarray(actions).reshape(self.num_envs)
        if not np.issubdtype(actions.dtype, np.integer):
            raise TypeError(f"actions must be integers, got {actions.dtype}")
        starts = [
            _start_of(self.start, rng) if ended else 0 for rng, ended in zip(self._rngs, self._ended)
        ]
        observations, rewards, terminated, truncated, reset, columns, joint_power_w = self.core.step(
            [int(a) for a in actions], starts
        )
        terminated = np.array(terminated, dtype=bool)
        truncated = np.array(truncated, dtype=bool)
        self._ended = terminated | truncated
        stepped = ~np.array(reset, dtype=bool)
        info = {}
        for key, values in columns:
            counted = key in ("slot", "fuzzy_state")
            info[key] = np.array(values, dtype=np.int64 if counted else np.float64)
            info["_" + key] = stepped
        info["joint_power_w"] = np.array(joint_power_w, dtype=np.float64)
        info["_joint_power_w"] = stepped
        return (
            np.asarray(observations, dtype=np.float32),
            np.array(rewards, dtype=np.float64),
            terminated,
            truncated,
            info,
        )

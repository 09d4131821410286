"""Type stubs of the Rust extension ``snakegait._snakegait`` (src/python/mod.rs).

Written by hand beside the Rust source; ``python/tests/test_envs.py`` checks that every name
declared here exists in the built module with the same kind.
"""

from os import PathLike
from typing import Any

MAX_START: int
REWARD_DIM: int

Info = dict[str, Any]

class Env:
    def __init__(self, settings: str, config: str | PathLike[str] | None, w: float) -> None: ...
    def reset(self, start: int) -> list[float]: ...
    def step(self, action: int) -> tuple[list[float], float, bool, bool, Info]: ...
    w: float
    @property
    def actions(self) -> int: ...
    @property
    def observation_len(self) -> int: ...
    @property
    def fuzzy_states(self) -> int: ...
    @property
    def physics_steps_per_slot(self) -> int: ...
    def normalization(self) -> dict[str, float]: ...
    def constant_action_episode(self, action: int, start: int) -> dict[str, float]: ...

class VectorEnv:
    def __init__(
        self, settings: str, config: str | PathLike[str] | None, w: float, num_envs: int
    ) -> None: ...
    @property
    def actions(self) -> int: ...
    @property
    def observation_len(self) -> int: ...
    def reset(self, starts: list[int]) -> list[list[float]]: ...
    def step(
        self, actions: list[int], starts: list[int]
    ) -> tuple[
        list[list[float]],
        list[float],
        list[bool],
        list[bool],
        list[bool],
        list[tuple[str, list[float]]],
    ]: ...
    w: float

def hypervolume(points: list[tuple[float, float]]) -> float: ...

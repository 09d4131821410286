"""The Python package's contract (README, "Python"): Gymnasium's and MO-Gymnasium's checkers, the
runner's oracle, the vector environment against single ones, pickling, rendering, state
snapshots, episode conventions and bad arguments.

Run by `cargo test --release` (tests/it/python.rs), which builds the package with maturin into
a virtualenv under target/ first.
"""

import os
import pickle
import shutil
import subprocess
import sys
import time

import gymnasium as gym
import mo_gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from mo_gymnasium.wrappers import LinearReward

import snakegait
from snakegait import MOSnakeGaitEnv, SnakeGaitEnv

# Short episodes keep the suite fast where the episode length is not what is tested.
SHORT = {"env": {"max_slots": 12}}


def play(env, actions, seed=None):
    """(observation, reward, terminated, truncated, info) of each step of one episode."""
    env.reset(seed=seed)
    steps = []
    for action in actions:
        steps.append(env.step(action))
        if steps[-1][2] or steps[-1][3]:
            break
    return steps


def test_gymnasium_checker_passes_on_the_scalar_environment():
    check_env(SnakeGaitEnv(**SHORT), skip_render_check=True)


def test_mo_gymnasium_checker_passes_through_linear_reward():
    env = MOSnakeGaitEnv(**SHORT)
    assert env.reward_space.shape == (2,) and env.reward_space.dtype == np.float32
    check_env(LinearReward(env, weight=np.array([0.3, 0.7], dtype=np.float32)), skip_render_check=True)


def test_both_environments_are_registered():
    env = gym.make("snakegait/SnakeGait-v0", w=0.9, **SHORT)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(1)
    assert reward == pytest.approx(0.9 * info["f_p"] + 0.1 * info["f_v"], abs=1e-15)
    mo = mo_gymnasium.make("snakegait/MOSnakeGait-v0", **SHORT)
    mo.reset(seed=0)
    _, vector, _, _, info = mo.step(1)
    assert vector.dtype == np.float32 and vector.shape == (2,)
    assert vector.tolist() == [np.float32(info["f_p"]), np.float32(info["f_v"])]


def test_info_holds_power_both_velocities_fuzzy_state_and_objectives():
    env = SnakeGaitEnv(w=0.25)
    env.reset()
    _, reward, _, _, info = env.step(4)
    assert info["power_w"] == pytest.approx(sum(info["joint_power_w"]), rel=1e-12)
    assert info["velocity_mps"] == info["com_velocity_mps"], "the default velocity point is the CoM"
    assert info["head_velocity_mps"] != info["com_velocity_mps"]
    assert 0 <= info["fuzzy_state"] < 81
    assert 0.0 <= info["f_p"] <= 1.0 and 0.0 <= info["f_v"] <= 1.0
    assert reward == info["reward_u"] == 0.25 * info["f_p"] + 0.75 * info["f_v"]


def test_a_constant_action_episode_equals_the_runners_oracle_episode_exactly():
    env = SnakeGaitEnv()
    for action in range(5):
        steps = play(env, [action] * 1000)
        sums = [0.0, 0.0, 0.0, 0.0]
        for _, _, _, _, info in steps:
            for k, key in enumerate(["power_w", "velocity_mps", "f_p", "f_v"]):
                sums[k] += info[key]
        oracle = env.constant_action_episode(action)
        assert oracle["slots"] == len(steps)
        means = [s / len(steps) for s in sums]
        assert means == [oracle[k] for k in ["power_w", "velocity_mps", "f_p", "f_v"]], action


def test_the_weight_changes_through_reset_options():
    env = SnakeGaitEnv(w=0.5, **SHORT)
    env.reset(options={"w": 0.9})
    assert env.w == 0.9
    _, reward, _, _, info = env.step(0)
    assert reward == 0.9 * info["f_p"] + (1 - 0.9) * info["f_v"]


def test_seeded_random_starts_repeat_and_differ_between_seeds():
    actions = [3] * 12
    first = play(SnakeGaitEnv(start="random", **SHORT), actions, seed=11)
    again = play(SnakeGaitEnv(start="random", **SHORT), actions, seed=11)
    other = play(SnakeGaitEnv(start="random", **SHORT), actions, seed=12)
    assert [s[4] for s in first] == [s[4] for s in again]
    assert [s[4]["power_w"] for s in first] != [s[4]["power_w"] for s in other]


def test_the_vector_environment_equals_single_environments_stepped_in_turn():
    n, seed = 3, 5
    settings = {"env": {"max_slots": 9}, "start": "random"}
    vector = gym.make_vec(
        "snakegait/SnakeGait-v0", num_envs=n, vectorization_mode="vector_entry_point", **settings
    )
    singles = [SnakeGaitEnv(**settings) for _ in range(n)]
    observations, _ = vector.reset(seed=seed)
    expected = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(observations, np.stack(expected))
    rng = np.random.default_rng(0)
    ended = [False] * n
    autoresets = 0
    for _ in range(25):
        actions = rng.integers(0, 5, n)
        observations, rewards, terminated, truncated, info = vector.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                # Gymnasium's next-step autoreset: the action is ignored, the episode restarts
                expected_obs, reward, term, trunc = env.reset()[0], 0.0, False, False
                assert not info["_power_w"][i]
                autoresets += 1
            else:
                expected_obs, reward, term, trunc, single_info = env.step(actions[i])
                assert info["_power_w"][i] and info["power_w"][i] == single_info["power_w"]
                assert info["fuzzy_state"][i] == single_info["fuzzy_state"]
            np.testing.assert_array_equal(observations[i], expected_obs)
            assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc)
            ended[i] = term or trunc
    assert autoresets >= n, "every environment went through an autoreset"
    vector.close()


def test_the_vector_environment_reports_its_spaces_and_autoreset_mode():
    vector = snakegait.SnakeGaitVectorEnv(num_envs=2, **SHORT)
    assert vector.action_space == gym.spaces.MultiDiscrete([5, 5])
    assert vector.observation_space.shape == (2, 24)
    assert vector.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


def test_a_three_action_config_gives_three_actions_in_the_single_and_the_vector_environment():
    three = {"gait": {"actions_deg": [10.0, 18.0, 31.0]}, **SHORT}
    env = SnakeGaitEnv(**three)
    assert env.action_space == gym.spaces.Discrete(3)
    vector = snakegait.SnakeGaitVectorEnv(num_envs=2, **three)
    assert vector.single_action_space == gym.spaces.Discrete(3)
    assert vector.action_space == gym.spaces.MultiDiscrete([3, 3])
    vector.reset(seed=0)
    vector.step(np.array([2, 0]))
    with pytest.raises(ValueError, match="must be in 0\\.\\.3"):
        vector.step(np.array([3, 0]))
    vector.close()
    assert MOSnakeGaitEnv(**SHORT).reward_dim == 2
    # the observation's length is the model's (three numbers per joint), asked of the core
    assert env.core.observation_len == env.observation_space.shape[0] == 24
    assert vector.single_observation_space.shape == (24,)
    assert env.core.fuzzy_states == 81


def test_a_mixed_family_config_gives_one_action_per_gait():
    # experiments/gait_choice.toml: linear progression and lateral rolling at two settings each
    env = SnakeGaitEnv(config="experiments/gait_choice.toml", env={"max_slots": 4})
    assert env.action_space == gym.spaces.Discrete(4)
    steps = play(env, [0, 1, 2, 3])
    assert len(steps) == 4
    assert all(np.isfinite(reward) for _, reward, *_ in steps)
    # the two families draw different power at once: each action plays its own gait
    powers = [info["power_w"] for *_, info in steps]
    assert len(set(np.round(powers, 6))) == 4, powers


def test_a_pickled_environment_replays_the_same_episode():
    env = SnakeGaitEnv(w=0.7, start=3, env={"max_slots": 6}, calibration={"slots": 10})
    copy = pickle.loads(pickle.dumps(env))
    assert copy.w == 0.7 and copy.normalization() == env.normalization()
    assert [s[4] for s in play(copy, [1, 2, 3, 4, 0, 1])] == [s[4] for s in play(env, [1, 2, 3, 4, 0, 1])]


def test_environments_run_in_subprocesses():
    make = [lambda: SnakeGaitEnv(**SHORT)] * 2
    vector = gym.vector.AsyncVectorEnv(make, context="spawn")
    vector.reset(seed=0)
    _, rewards, _, _, _ = vector.step(np.array([0, 4]))
    local = SnakeGaitEnv(**SHORT)
    expected = []
    for action in [0, 4]:
        local.reset(seed=0)
        expected.append(local.step(action)[1])
    assert rewards.tolist() == expected
    vector.close()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: SnakeGaitEnv(seeds=3), "seeds: not an environment setting"),
        (lambda: SnakeGaitEnv(env={"max_slot": 3}), "unknown field `max_slot`"),
        (lambda: SnakeGaitEnv(w=1.5), "invalid value for w: 1.5 (must be in [0, 1])"),
        (lambda: SnakeGaitEnv(model="no/such/model.xml"), 'model = "no/such/model.xml": model file not found'),
        (lambda: SnakeGaitEnv(env={"max_slots": 0}), "env.max_slots = 0: must be at least 1"),
        (lambda: SnakeGaitEnv(start=-1), "start = -1"),
        (lambda: SnakeGaitEnv(config="no/such/config.toml"), "no/such/config.toml"),
        (lambda: SnakeGaitEnv(env=[]), "env: expected a table"),
        (lambda: SnakeGaitEnv(env={"goal_distance_m": float("nan")}), "env.goal_distance_m = nan: must be a finite number"),
        (lambda: SnakeGaitEnv(gait={"actions_deg": [10.0, float("inf")]}), "gait.actions_deg[1] = inf: must be a finite number"),
        (lambda: snakegait.SnakeGaitVectorEnv(num_envs=2**40, **SHORT), "num_envs: 1099511627776 (must be in 1..=1024)"),
    ],
)
def test_bad_arguments_raise_one_line_errors(make, message):
    with pytest.raises(ValueError) as raised:
        make()
    assert message in str(raised.value)
    assert "\n" not in str(raised.value)


@pytest.mark.parametrize("action", [5, -1])
def test_an_action_outside_the_five_raises(action):
    env = SnakeGaitEnv(**SHORT)
    env.reset()
    with pytest.raises(ValueError, match=rf"^invalid value for action: {action} \(must be in 0\.\.5\)$"):
        env.step(action)
    with pytest.raises(ValueError, match="must be in \\[0, 1\\]"):
        env.reset(options={"w": -0.1})


def test_actions_are_integers_not_floats():
    env = SnakeGaitEnv(**SHORT)
    env.reset()
    with pytest.raises(TypeError):
        env.step(2.7)
    env.step(np.int64(2))
    vector = snakegait.SnakeGaitVectorEnv(num_envs=2, **SHORT)
    vector.reset()
    with pytest.raises(TypeError, match="actions must be integers, got float64"):
        vector.step([2.7, 1.0])
    vector.step(np.array([2, 1], dtype=np.int32))
    vector.close()


def test_set_assignments_become_keyword_arguments():
    assert snakegait.settings_of(["env.max_slots=200", 'velocity_point="head"']) == {
        "env": {"max_slots": 200},
        "velocity_point": "head",
    }
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        snakegait.settings_of(["env.max_slots"])


def test_the_hypervolume_is_the_reports():
    # the known answers of the Rust function's doctest (src/math.rs)
    assert snakegait.hypervolume([(1.0, 0.0), (0.0, 1.0)]) == 0.0
    assert snakegait.hypervolume([(1.0, 0.5), (0.5, 1.0), (0.25, 0.25)]) == 0.75


def test_a_config_file_is_the_base_that_keywords_override():
    env = SnakeGaitEnv(config="experiments/smoke.toml", env={"max_slots": 4})
    steps = play(env, [2] * 10)
    assert len(steps) == 4 and steps[-1][3], "truncated at the overridden slot cap"


def test_the_type_stubs_declare_what_the_extension_has():
    import ast
    import inspect
    from importlib import resources

    from snakegait import _snakegait

    stub = ast.parse((resources.files("snakegait") / "_snakegait.pyi").read_text())
    declared = 0
    for node in stub.body:
        if isinstance(node, ast.ClassDef):
            cls = getattr(_snakegait, node.name)
            assert inspect.isclass(cls), node.name
            for member in node.body:
                if isinstance(member, ast.Expr):
                    continue  # a class declared with `...` alone
                name = member.name if isinstance(member, ast.FunctionDef) else getattr(member.target, "id", None)
                if name and name != "__init__":
                    assert hasattr(cls, name), f"{node.name}.{name}"
                    declared += 1
        elif isinstance(node, ast.FunctionDef):
            assert callable(getattr(_snakegait, node.name)), node.name
            declared += 1
        elif isinstance(node, ast.AnnAssign) and node.target.id != "Info":
            assert isinstance(getattr(_snakegait, node.target.id), int), node.target.id
            declared += 1
    assert declared >= 15
    assert (resources.files("snakegait") / "py.typed").is_file()


def test_rgb_array_frames_have_the_documented_shape_and_show_the_robot_move():
    env = gym.make("snakegait/SnakeGait-v0", render_mode="rgb_array", width=96, height=72, camera="top", **SHORT)
    assert env.metadata["render_fps"] == 2.0 and "rgb_array" in env.metadata["render_modes"]
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (72, 96, 3) and first.dtype == np.uint8 and first.flags.writeable
    np.testing.assert_array_equal(env.render(), first)  # the same state, the same pixels
    for _ in range(4):
        env.step(3)
    assert not np.array_equal(env.render(), first)
    env.close()
    # without a render mode, render() warns and returns None (Gymnasium's convention)
    plain = SnakeGaitEnv(**SHORT)
    plain.reset()
    with pytest.warns(UserWarning):
        assert plain.render() is None


def test_record_video_writes_a_playable_clip_with_one_frame_per_slot(tmp_path):
    import imageio_ffmpeg
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("snakegait/SnakeGait-v0", render_mode="rgb_array", width=96, height=64, env={"max_slots": 6}),
        str(tmp_path),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    steps = play(env, [3] * 6, seed=0)
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(video))
    # the frame after reset and one per slot, at two frames (slots) per second
    assert (frames, seconds) == (len(steps) + 1, (len(steps) + 1) / 2)


def test_the_vector_environment_renders_one_frame_per_environment():
    vector = snakegait.SnakeGaitVectorEnv(num_envs=2, render_mode="rgb_array", width=64, height=48, **SHORT)
    vector.reset(seed=0)
    vector.step(np.array([0, 4]))
    frames = vector.render()
    assert len(frames) == 2 and frames[0].shape == (48, 64, 3)
    assert not np.array_equal(frames[0], frames[1]), "two gaits, two pictures"
    vector.close()


HUMAN_EPISODE = """
import gymnasium as gym, numpy as np, pygame, snakegait
env = gym.make("snakegait/SnakeGait-v0", render_mode="human", width=160, height=120, camera="side")
env.reset(seed=0)
for _ in range(3):
    env.step(2)
    assert env.render() is None
window = pygame.display.get_surface()
pixels = pygame.surfarray.array3d(window).reshape(-1, 3)
print(window.get_size(), len(np.unique(pixels, axis=0)))
env.close()
assert pygame.display.get_surface() is None
"""


def test_human_rendering_shows_the_frames_in_a_window_on_a_display():
    # a virtual X display (the set-up's xvfb package); the episode runs in a process of its own,
    # since an X error ends the process that gets it
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("needs Xvfb (the README set-up's xvfb package)")
    number = 90 + os.getpid() % 100
    server = subprocess.Popen(
        [xvfb, f":{number}", "-screen", "0", "640x480x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        socket = f"/tmp/.X11-unix/X{number}"
        for _ in range(100):
            if os.path.exists(socket):
                break
            time.sleep(0.1)
        episode = subprocess.run(
            [sys.executable, "-c", HUMAN_EPISODE],
            env={**os.environ, "DISPLAY": f":{number}"},
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        server.terminate()
        server.wait()
    assert episode.returncode == 0, episode.stderr
    size, colours = episode.stdout.split(")")
    # the window has the frame's size and shows the rendered scene, not a blank surface
    assert size.strip("(") == "160, 120"
    assert int(colours) > 50, episode.stdout


def test_human_rendering_without_a_display_raises_a_clear_error(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(gym.error.Error, match="needs a display"):
        SnakeGaitEnv(render_mode="human", **SHORT)
    with pytest.raises(ValueError, match="render_mode = 'ascii'"):
        SnakeGaitEnv(render_mode="ascii", **SHORT)


def test_a_machine_without_egl_gets_a_one_line_render_error(monkeypatch):
    monkeypatch.setenv("SNAKEGAIT_EGL_LIBRARY", "libEGL-missing.so.0")
    env = SnakeGaitEnv(render_mode="rgb_array", **SHORT)
    env.reset()
    with pytest.raises(snakegait.RenderError) as raised:
        env.render()
    assert "no EGL library" in str(raised.value) and "\n" not in str(raised.value)


def test_a_restored_state_continues_bit_for_bit_and_a_deepcopy_keeps_the_episode():
    import copy

    env = SnakeGaitEnv(w=0.3, **SHORT)
    env.reset(seed=0)
    for action in [4, 1, 3]:
        env.step(action)
    state = env.get_state()
    later = [env.step(action) for action in [0, 2, 4]]
    env.set_state(state)
    again = [env.step(action) for action in [0, 2, 4]]
    for (o1, r1, *_, i1), (o2, r2, *_, i2) in zip(later, again):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and i1 == i2
    env.set_state(state)
    twin = copy.deepcopy(env)
    for action in [0, 2]:
        (o1, r1, *_, i1), (o2, r2, *_, i2) = twin.step(action), env.step(action)
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and i1 == i2
    assert i1["slot"] == 5, "the copy went on from slot 3, not from rest"
    with pytest.raises(ValueError, match="another environment"):
        SnakeGaitEnv(**SHORT).set_state(state)


def test_step_before_reset_raises_and_the_spec_caps_episodes():
    with pytest.raises(gym.error.ResetNeeded):
        SnakeGaitEnv(**SHORT).step(0)
    with pytest.raises(gym.error.ResetNeeded):
        snakegait.SnakeGaitVectorEnv(num_envs=2, **SHORT).step(np.array([0, 0]))
    assert gym.spec("snakegait/SnakeGait-v0").max_episode_steps == 400
    assert gym.spec("snakegait/MOSnakeGait-v0").max_episode_steps == 400


def test_vector_info_holds_the_single_environments_keys():
    single = SnakeGaitEnv(**SHORT)
    single.reset(seed=0)
    single_info = single.step(2)[4]
    vector = snakegait.SnakeGaitVectorEnv(num_envs=2, **SHORT)
    vector.reset(seed=0)
    info = vector.step(np.array([2, 2]))[4]
    assert {k for k in info if not k.startswith("_")} == set(single_info)
    assert info["slot"].dtype == np.int64 and info["slot"][0] == single_info["slot"]
    np.testing.assert_array_equal(info["joint_power_w"][0], single_info["joint_power_w"])
    assert info["reward_u"][0] == single_info["reward_u"]
    vector.close()


def test_the_async_vector_environment_works_under_the_default_fork_start_method():
    import subprocess
    import sys

    script = (
        "import gymnasium as gym, numpy as np, snakegait\n"
        "v = gym.make_vec('snakegait/SnakeGait-v0', num_envs=2, vectorization_mode='async', env={'max_slots': 4})\n"
        "v.reset(seed=0)\n"
        "print(v.step(np.array([0, 4]))[1].tolist())\n"
        "v.close()\n"
    )
    # forked from a parent that made an environment (Gymnasium makes one to read the spaces)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    local = SnakeGaitEnv(env={"max_slots": 4})
    expected = []
    for action in [0, 4]:
        local.reset(seed=0)
        expected.append(local.step(action)[1])
    assert done.stdout.strip() == str(expected)

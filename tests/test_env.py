"""The Gymnasium environment mobo/Navigate-v0 (mobo.sim.env)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from mobo.control.catalogue import make_controller  # noqa: E402
from mobo.exceptions import ConfigError  # noqa: E402
from mobo.sim import env as mobo_env  # noqa: E402
from mobo.sim.loop import simulate  # noqa: E402
from mobo.sim.scenario import load_scenario  # noqa: E402


def _make(**kw):
    return gymnasium.make(mobo_env.ENV_ID, **kw)


def _rollout(env, seed, policy, limit=10_000):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(limit):
        obs, reward, terminated, truncated, info = env.step(policy(env, obs))
        out.append(obs)
        if terminated or truncated:
            return out, terminated, truncated, info
    raise AssertionError("episode did not end")


def test_check_env_passes():
    """Gymnasium's env checker accepts the environment (with rendering on)."""
    env = _make(scenario="corridor", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the physical-unit Box bounds are by design
        check_env(env.unwrapped)


def test_spaces_follow_the_sensor_and_the_plant():
    """The scan has one range per beam of the scenario's sensor; actions span the limits."""
    env = _make(scenario="corridor", plant="snake")
    scn = load_scenario("corridor")
    beams = scn.sensor.params["n_rays"]
    assert env.observation_space["scan"].shape == (beams,)
    spec = env.unwrapped.robot
    assert spec.v_min < 0  # the snake preset's reverse gait
    assert env.action_space.low.tolist() == [spec.v_min, -spec.omega_max]
    assert env.action_space.high.tolist() == [spec.v_max, spec.omega_max]
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert np.all(obs["scan"] <= env.unwrapped.max_range)


def test_same_seed_same_episode():
    """Two resets with the same seed give the same observations for the same actions."""
    env = _make(scenario="corridor")
    act = lambda e, o: np.array([0.15, 0.3])  # noqa: E731
    first = [env.reset(seed=5)[0]] + [env.step(act(env, None))[0] for _ in range(30)]
    again = [env.reset(seed=5)[0]] + [env.step(act(env, None))[0] for _ in range(30)]
    other = [env.reset(seed=6)[0]] + [env.step(act(env, None))[0] for _ in range(30)]
    assert all(np.array_equal(x["scan"], y["scan"]) for x, y in zip(first, again, strict=True))
    assert not all(np.array_equal(x["scan"], y["scan"])
                   for x, y in zip(first, other, strict=True))


def test_controller_policy_reproduces_simulate_bit_for_bit():
    """A controller on mobo_observation() runs exactly simulate(controller=...)'s episode."""
    env = _make(scenario="corridor")
    ctrl = make_controller("iwgp", env.unwrapped.robot, "grid", budget=None)
    ep = simulate("corridor", controller=ctrl, seed=2, solver="grid", record=False,
                  time_limit=20.0)
    env = _make(scenario="corridor", time_limit=20.0)
    ctrl.reset()

    def policy(e, _obs):
        cmd = ctrl.step(e.unwrapped.mobo_observation())
        return np.array([cmd.v, cmd.omega])

    _, terminated, truncated, info = _rollout(env, 2, policy)
    mine = env.unwrapped.episode()
    assert info["outcome"] == ep.outcome
    assert np.array_equal(mine.pose, ep.pose)
    assert np.array_equal(mine.command, ep.command)
    assert truncated == (ep.outcome == "timeout") and terminated != truncated


def test_time_limit_truncates_and_does_not_terminate():
    """Running out of time is truncated=True, terminated=False, outcome timeout."""
    env = _make(scenario="corridor", time_limit=1.0)
    _, terminated, truncated, info = _rollout(env, 0, lambda e, o: np.array([0.1, 0.0]))
    assert (terminated, truncated, info["outcome"]) == (False, True, "timeout")
    assert info["t"] == pytest.approx(1.0)


def test_contact_terminates_with_stop_on_contact():
    """Driving into the wall with stop_on_contact ends terminated as a collision."""
    env = _make(scenario="corridor", stop_on_contact=True)
    env.reset(seed=0)
    for _ in range(2000):
        _, reward, terminated, truncated, info = env.step(np.array([0.2, 1.0]))
        if terminated or truncated:
            break
    assert (terminated, truncated, info["outcome"]) == (True, False, "collision")
    assert info["contacts"] >= 1 and reward < 0


def test_step_after_the_end_and_bad_actions_are_refused():
    """A step after the episode ended, or a malformed action, raises."""
    period = _make(scenario="corridor").unwrapped.robot.period
    env = _make(scenario="corridor", time_limit=period)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    env.step(np.array([0.1, 0.0]))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.1, 0.0]))


def test_render_returns_an_rgb_frame():
    """render() gives an (H, W, 3) uint8 frame that is not blank."""
    env = _make(scenario="slalom", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.min() < 128 < frame.max()


def test_unknown_render_mode_is_refused():
    """render_mode must be None or rgb_array."""
    with pytest.raises(ConfigError, match="render_mode"):
        mobo_env.NavigateEnv("corridor", render_mode="human")


def test_randomize_world_changes_generated_layouts():
    """With randomize_world the generators re-expand per seed; without, the file's layout."""
    fixed = _make(scenario="clutter")
    fixed.reset(seed=1)
    a = fixed.unwrapped._loop.world.circles.copy()
    fixed.reset(seed=2)
    assert np.array_equal(a, fixed.unwrapped._loop.world.circles)
    moving = _make(scenario="clutter", randomize_world=True)
    moving.reset(seed=1)
    b = moving.unwrapped._loop.world.circles.copy()
    moving.reset(seed=2)
    assert not np.array_equal(b, moving.unwrapped._loop.world.circles)


def test_gym_policies_example_runs_one_episode(capsys):
    """examples/gym_policies.py evaluates a controller and prints its success rate."""
    import runpy
    from pathlib import Path

    path = Path(__file__).parents[1] / "examples" / "gym_policies.py"
    mod = runpy.run_path(str(path))
    mod["main"](["--scenarios", "corridor", "--methods", "weighted", "--seeds", "1",
                 "--time-limit", "5"])
    out = capsys.readouterr().out
    assert "weighted" in out and "success" in out


def test_missing_gymnasium_names_the_extra():
    """Without gymnasium, importing mobo.sim.env raises MissingDependency naming mobo[gym]."""
    import subprocess
    import sys

    code = ("import sys\n"
            "class Block:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] == 'gymnasium': raise ImportError(name)\n"
            "sys.meta_path.insert(0, Block())\n"
            "from mobo.exceptions import MissingDependency\n"
            "try:\n"
            "    import mobo.sim.env\n"
            "except MissingDependency as e:\n"
            "    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert 'pip install "mobo[gym]"' in out


def test_mobo_observation_carries_the_pose_for_the_reverse_recovery():
    """mobo_observation() has the pose: a reversing controller runs simulate's episode."""
    import dataclasses

    from mobo.sim.presets import get_preset

    env = _make(scenario="corridor", plant="snake", time_limit=4.0)
    spec = env.unwrapped.robot
    assert spec == dataclasses.replace(spec, **get_preset("snake").spec) and spec.v_min < 0
    ctrl = make_controller("iwgp", spec, "grid", budget=None)
    assert ctrl.recovery is not None
    ep = simulate("corridor", plant="snake", controller=ctrl, seed=1, solver="grid",
                  record=False, time_limit=4.0)
    ctrl.reset()
    env.reset(seed=1)
    poses = []

    def policy(e, _obs):
        o = e.unwrapped.mobo_observation()
        poses.append(np.asarray(o.pose, float))
        cmd = ctrl.step(o)
        return np.array([cmd.v, cmd.omega])

    _rollout(env, 1, policy)
    mine = env.unwrapped.episode()
    assert np.array_equal(np.array(poses), mine.pose[:len(poses)])
    assert np.array_equal(mine.pose, ep.pose)
    assert np.array_equal(mine.command, ep.command)

"""Size limits from small inputs (issue 13 item 9's remainder): snake links, sensor range, A* grid.

Each is refused up front with a ConfigError naming the field and the limit, or through a
scenario file with a ScenarioError naming the file, the key and its line.
"""

from __future__ import annotations

import re

import numpy as np
import pymunk
import pytest

from mobo.exceptions import ConfigError, ScenarioError
from mobo.lab import barn
from mobo.sim.guide import MAX_GRID_CELLS, CostToGo, GridSpec
from mobo.sim.plants.snake import MAX_LINKS, SnakePlant
from mobo.sim.scenario import load_scenario
from mobo.sim.sensors import MAX_RANGE, MAX_SCAN_LENGTH, InfraredSensor, Laser2D

HEADER = "[start]\nx = 0.0\ny = 0.0\nheading_deg = 0.0\n\n[goal]\nx = 4.0\ny = 0.0\n"


def _scenario_error(tmp_path, text: str) -> ScenarioError:
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert str(p) in str(info.value)
    return info.value


def test_snake_link_limit():
    """More than MAX_LINKS links is a ConfigError naming n_links and the limit."""
    with pytest.raises(ConfigError, match=rf"n_links.*{MAX_LINKS}"):
        SnakePlant(pymunk.Space(), n_links=MAX_LINKS + 1)
    with pytest.raises(ConfigError, match="n_links"):
        SnakePlant(pymunk.Space(), n_links=True)


def test_snake_link_limit_in_a_scenario_file(tmp_path):
    """A scenario asking for 10^7 links fails at load with the key and its line."""
    text = HEADER + "[plant]\nname = 'snake'\n[plant.params]\nn_links = 10000000\n"
    err = _scenario_error(tmp_path, text)
    assert err.key == "plant.params.n_links" and err.line == text.count("\n")
    assert str(MAX_LINKS) in str(err)


def test_sensor_range_limits():
    """max_range above MAX_RANGE, or rays x range above MAX_SCAN_LENGTH, is refused."""
    with pytest.raises(ConfigError, match=rf"max_range.*{MAX_RANGE:g}"):
        Laser2D(max_range=MAX_RANGE * 2)
    with pytest.raises(ConfigError, match="max_range.*ray length per scan"):
        InfraredSensor(n_rays=10_000, max_range=1.1 * MAX_SCAN_LENGTH / 10_000)
    assert Laser2D(beams=720, max_range=30.0).max_range == 30.0  # the BARN laser


def test_sensor_range_limit_in_a_scenario_file(tmp_path):
    """A laser of 10^6 m in a scenario fails at load with the key and its line."""
    text = HEADER + "[sensor]\nkind = 'laser'\n[sensor.params]\nmax_range = 1e6\n"
    err = _scenario_error(tmp_path, text)
    assert err.key == "sensor.params.max_range" and err.line == text.count("\n")
    assert f"{MAX_RANGE:g}" in str(err)


def test_astar_grid_limit():
    """A known-map grid of more than MAX_GRID_CELLS cells is refused before it is allocated."""
    with pytest.raises(ConfigError, match="resolution.*" + re.escape(f"{MAX_GRID_CELLS:g}")):
        GridSpec.covering((0.0, 0.0, 1e6, 1e6), 0.05)
    with pytest.raises(ConfigError, match="resolution"):
        CostToGo(np.array([[1.0, 1.0, 0.2]]), (5.0, 5.0), (0.0, 0.0, 1e6, 1e6), radius=0.2)
    with pytest.raises(ConfigError, match="shape.*MAX_GRID_CELLS"):
        GridSpec((0.0, 0.0), 0.05, (100_000, 100_000))
    with pytest.raises(ConfigError, match="resolution"):
        GridSpec.covering((0.0, 0.0, 1.0, 1.0), float("nan"))


def test_barn_known_map_resolution_limit():
    """The BARN known-map guide at 0.1 mm cells is refused, naming the resolution."""
    try:
        data = barn.load_barn()
    except barn.BarnDataError as e:
        pytest.skip(f"BARN data not available: {e}")
    with pytest.raises(ConfigError, match="resolution"):
        barn.world_guide(0, data, resolution=1e-4)

"""The C kernels of the laser and the scan map give numpy's results bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobo.sim import scan_kernels
from mobo.sim.guide import GridSpec
from mobo.sim.mapping import OccupancyGrid
from mobo.sim.mapping_edt import EdtOccupancyGrid
from mobo.sim.sensors import _cast_circles

pytestmark = pytest.mark.skipif(scan_kernels.status() != "native C kernels",
                                reason="no C compiler: the numpy path is the only one")


def _numpy(monkeypatch: pytest.MonkeyPatch, fn, *args):
    with monkeypatch.context() as m:
        m.setenv("MOBO_NATIVE", "0")
        assert scan_kernels.status().startswith("numpy")
        return fn(*args)


def _world(rng: np.random.Generator, k: int) -> np.ndarray:
    """k circles of radius 0.075 m (BARN's cylinders) and a few larger ones, around the origin."""
    c = np.column_stack((rng.uniform(-6, 6, k), rng.uniform(-6, 6, k), np.full(k, 0.075)))
    c[: k // 10, 2] = rng.uniform(0.2, 1.0, k // 10)
    return c


@pytest.mark.parametrize("seed", range(6))
def test_cast_circles_bit_identical(monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    """The C ray-circle cast returns exactly the numpy ranges (hits, misses, start inside)."""
    rng = np.random.default_rng(seed)
    circles = _world(rng, 260)
    if seed == 0:
        circles[0] = (0.1, 0.05, 0.3)  # the origin inside a circle: hits at 0
    th = np.linspace(-math.radians(135), math.radians(135), 720) + rng.uniform(-1, 1)
    d = np.column_stack((np.cos(th), np.sin(th)))
    r0 = np.where(rng.random(720) < 0.2, rng.uniform(0, 5, 720), np.inf)
    x, y = (0.0, 0.0) if seed == 0 else tuple(rng.uniform(-1, 1, 2))
    fast = _cast_circles(r0, x, y, d, circles, 30.0)
    slow = _numpy(monkeypatch, _cast_circles, r0, x, y, d, circles, 30.0)
    assert np.isfinite(fast).sum() > 100
    assert np.array_equal(fast, slow)
    if seed == 0:
        assert (fast == 0.0).any()


def _scan(rng: np.random.Generator, n: int) -> tuple[tuple[float, float, float], np.ndarray,
                                                       np.ndarray]:
    a = np.linspace(-math.radians(135), math.radians(135), n)
    r = rng.uniform(0.0, 5.0, n)
    r[rng.random(n) < 0.1] = np.inf
    r[rng.random(n) < 0.05] = np.nan
    pose = (float(rng.uniform(-1, 4)), float(rng.uniform(-1, 4)), float(rng.uniform(-3, 3)))
    return pose, a, r


@pytest.mark.parametrize("cls", [OccupancyGrid, EdtOccupancyGrid])
@pytest.mark.parametrize("seed", range(5))
def test_scan_cells_bit_identical(monkeypatch: pytest.MonkeyPatch, cls, seed: int) -> None:
    """The C ray sampler marks exactly the numpy sampler's free and hit cells."""
    rng = np.random.default_rng(100 + seed)
    grid = cls(GridSpec((-2.0, -1.5), 0.05, (106, 120)), hit_range=3.0)
    pose, a, r = _scan(rng, 720)
    sx, sy, th = pose
    fast = grid._scan_cells(sx, sy, th + a, r)
    slow = _numpy(monkeypatch, grid._scan_cells, sx, sy, th + a, r)
    assert fast[0].size > 500 and fast[1].size > 50
    for f, s in zip(fast, slow, strict=True):
        assert f.dtype == s.dtype and np.array_equal(f, s)


def test_scan_cells_on_cell_edges(monkeypatch: pytest.MonkeyPatch) -> None:
    """Samples exactly on cell boundaries (axis-aligned rays, decimal poses) land as numpy's."""
    grid = OccupancyGrid(GridSpec((0.0, 0.0), 0.05, (80, 80)), hit_range=3.0)
    a = np.array([0.0, math.pi / 2, math.pi, -math.pi / 2, math.pi / 4, 1e-17])
    r = np.array([2.0, np.inf, 1.0, 0.5, 3.0, 2.5])
    # decimal positions such as 0.15 m: 0.15 / 0.05 rounds below 3 and 0.15 * 20 does not
    edges = [x for x in np.round(np.arange(0.0, 4.0, 0.05), 2)
             if math.floor(x / 0.05) != math.floor(x * 20.0)]
    assert len(edges) > 10
    for sx, sy in ((1.0, 1.0), (0.05, 2.5), (0.0, 0.0), (3.95, 0.025),
                   *((float(x), float(y)) for x, y in zip(edges, edges[::-1], strict=True))):
        fast = grid._scan_cells(sx, sy, a, r)
        slow = _numpy(monkeypatch, grid._scan_cells, sx, sy, a, r)
        for f, s in zip(fast, slow, strict=True):
            assert np.array_equal(f, s)


def test_map_update_same_log_odds(monkeypatch: pytest.MonkeyPatch) -> None:
    """Twenty scans integrated natively give the numpy map's log-odds exactly."""
    rng = np.random.default_rng(7)
    scans = [_scan(rng, 720) for _ in range(20)]
    maps = []
    for native in (True, False):
        grid = EdtOccupancyGrid(GridSpec((-2.0, -1.5), 0.05, (120, 120)), hit_range=3.0)
        with monkeypatch.context() as m:
            if not native:
                m.setenv("MOBO_NATIVE", "0")
            for pose, a, r in scans:
                grid.update(pose, a, r)
        maps.append(grid.log_odds.copy())
    assert (maps[0] != 0).sum() > 1000
    assert np.array_equal(maps[0], maps[1])

"""Fuzz of the files mobo reads (issue 13): scenario TOML and BARN data.

Bounded for CI. Every mutated input must either load or raise one of mobo's own errors
(never a raw exception), and a ScenarioError must name the file.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mobo.exceptions import MoboError, ScenarioError
from mobo.sim.scenario import find_scenario, list_scenarios, load_scenario

SHIPPED = {n: find_scenario(n).read_bytes() for n in list_scenarios()
           if (find_scenario(n).parent / "maps").is_dir() or "map" not in n}


def _barn() -> Path | None:
    from mobo.lab.barn import data_path

    try:
        return data_path()
    except MoboError:
        return None


BARN = _barn()

mutation = st.tuples(st.sampled_from(["flip", "delete", "insert", "cut", "dup_line"]),
                     st.integers(0, 10**6), st.binary(min_size=1, max_size=8))


def mutate(data: bytes, op: str, at: int, blob: bytes) -> bytes:
    """One byte-level edit of ``data`` at a position derived from ``at``."""
    i = at % max(1, len(data))
    if op == "flip":
        if not data:  # an earlier cut emptied it: nothing to flip
            return data
        return data[:i] + bytes([data[i] ^ (1 << (at % 8))]) + data[i + 1:]
    if op == "delete":
        return data[:i] + data[i + 1 + at % 40:]
    if op == "insert":
        return data[:i] + blob + data[i:]
    if op == "cut":
        return data[:i]
    lines = data.split(b"\n")
    j = at % len(lines)
    return b"\n".join(lines[:j] + [lines[j]] * 2 + lines[j:])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(sorted(SHIPPED)), edits=st.lists(mutation, min_size=1, max_size=3))
def test_mutated_scenarios_fail_only_with_mobo_errors(tmp_path, name, edits):
    """A mutated shipped scenario loads or raises a MoboError; a ScenarioError names the file."""
    data = SHIPPED[name]
    for op, at, blob in edits:
        data = mutate(data, op, at, blob)
    src = find_scenario(name)
    f = tmp_path / src.name
    f.write_bytes(data)
    maps = src.parent / "maps"
    if maps.is_dir() and not (tmp_path / "maps").exists():
        (tmp_path / "maps").symlink_to(maps, target_is_directory=True)
    try:
        load_scenario(f)
    except ScenarioError as e:
        assert src.name in str(e)
    except MoboError:
        pass


@pytest.mark.skipif(BARN is None, reason="BARN data not found (set MOBO_BARN)")
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(edits=st.lists(mutation, min_size=1, max_size=2))
def test_mutated_barn_data_fails_only_with_mobo_errors(tmp_path, edits):
    """A mutated copy of the BARN file loads or raises a MoboError (BarnDataError)."""
    from mobo.lab.barn import load_barn

    assert BARN is not None
    data = BARN.read_bytes()
    for op, at, blob in edits:
        data = mutate(data, op, at, blob)
    f = tmp_path / "barn.npz"
    f.write_bytes(data)
    try:
        load_barn(f)
    except MoboError:
        pass

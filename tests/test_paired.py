"""Paired comparison (mobo/lab/paired.py): Wilson intervals and the exact McNemar test."""

from __future__ import annotations

import math

import pytest

from mobo.exceptions import ConfigError
from mobo.lab.paired import mcnemar_exact, paired_markdown, paired_table


def _rec(method, seed, success, preset=None):
    return {"method": method, "scenario": "clutter", "world_seed": seed, "seed": seed,
            "plant": "cylinder", "success": success, "contact_free": True, "preset": preset}


def test_mcnemar_exact_values():
    """Known values: no discordant pairs p = 1; 0 vs 6 p = 2/64; 2 vs 8 p = 0.109375."""
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64)
    assert mcnemar_exact(8, 2) == pytest.approx(2 * (1 + 10 + 45) / 1024)


def test_mcnemar_is_symmetric_and_at_most_one():
    """p(b, c) = p(c, b) and never exceeds 1 (b = c gives 1)."""
    for b in range(8):
        for c in range(8):
            assert mcnemar_exact(b, c) == mcnemar_exact(c, b) <= 1.0
    assert mcnemar_exact(5, 5) == 1.0


def test_pairs_by_episode_not_by_order():
    """Discordant pairs count episodes where exactly one of the two methods succeeded."""
    recs = [_rec("iwgp", s, s < 6) for s in range(10)]
    recs += [_rec("goal", s, s >= 4) for s in reversed(range(10))]
    rows = {r["method"]: r for r in paired_table(recs, "iwgp")}
    assert rows["goal"]["b"] == 4 and rows["goal"]["c"] == 4 and rows["goal"]["paired"] == 10
    assert rows["iwgp"]["p"] is None and rows["iwgp"]["rate"] == 0.6
    assert rows["goal"]["lo"] < 0.6 < rows["goal"]["hi"]


def test_by_preset_rows_and_markdown():
    """With by_preset the same method under two presets gives two rows, both in the table."""
    recs = [_rec("iwgp", s, True, "tuned") for s in range(4)]
    recs += [_rec("iwgp", s, s % 2 == 0, "paper") for s in range(4)]
    rows = paired_table(recs, "iwgp [tuned]", by_preset=True)
    paper = next(r for r in rows if r["method"] == "iwgp [paper]")
    assert (paper["b"], paper["c"]) == (0, 2) and math.isclose(paper["p"], 0.5)
    text = paired_markdown(rows, "iwgp [tuned]")
    assert "iwgp [paper]" in text and "(reference)" in text


def test_unknown_reference_is_an_error():
    """A reference method without records is a ConfigError naming --versus."""
    with pytest.raises(ConfigError, match="versus"):
        paired_table([_rec("goal", 0, True)], "iwgp")

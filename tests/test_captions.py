"""Table captions (mobo/lab/captions.py): what a table ran beyond the paper."""

from __future__ import annotations

from mobo.lab.captions import ALWAYS, beyond_paper


def _rec(preset, plant="cylinder", guide=None):
    return {"preset": preset, "plant": plant, "guide": guide, "method": "iwgp"}


def test_always_names_window_and_filter():
    """Every caption names the dynamic window and the safety filter."""
    text = beyond_paper([_rec("cylinder")])
    assert text.startswith("Beyond the paper: ")
    assert all(a in text for a in ALWAYS)


def test_cylinder_preset_parts():
    """The cylinder preset's memory, margin, projection and arrival cap are named."""
    text = beyond_paper([_rec("cylinder")])
    for part in ("arrival cap", "obstacle memory", "1 cm safety margin",
                 "inside-body projection to r + 1.5 cm", "hand-set closed-loop settings"):
        assert part in text


def test_snake_guide_and_mixed_presets():
    """Snake records name the dead time and turn radius; the guide mode; per-preset parts."""
    text = beyond_paper([_rec("snake", "snake", "stalled"), _rec("paper", "cylinder")])
    assert "0.7 s dead time" in text or "s dead time" in text
    assert "minimum turn radius" in text and "scan-map guide (stalled)" in text
    assert "paper: " in text and "the paper's literal behaviour settings" in text


def test_unknown_preset_is_named_not_an_error():
    """A preset this process does not know (a user's file) is named, not a crash."""
    assert "preset nosuch (not loaded here)" in beyond_paper([_rec("nosuch")])

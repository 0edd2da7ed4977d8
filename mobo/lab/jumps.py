"""How often a method's realised weights jump from one control cycle to the next.

Issue 14, item 4: the min-max reading of IWGP realises the maximising vertex of the weight
polytope W, which changes from cycle to cycle; the scheduled reading (``iwgp-scheduled``)
moves its weights through a first-order filter. :func:`weight_jumps` counts, over an
episode's consecutive cycles, the jumps of the weight vector by more than a threshold in the
L-infinity norm and the changes of the nearest vertex of W (docs/formulation.md, "A second
reading: scheduled weights").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: Default jump threshold (L-infinity, weight units).
JUMP_THRESHOLD = 0.1


@dataclass(frozen=True)
class WeightJumps:
    """Per-cycle changes of the realised weights over one or more episodes.

    Attributes:
        pairs: consecutive cycle pairs with finite weights in both.
        jumps: pairs whose weights differ by more than the threshold (L-infinity).
        vertex_changes: pairs whose nearest vertex of W differs (0 without vertices).
        linf_sum: the sum over pairs of the L-infinity change (for the mean).

    """

    pairs: int
    jumps: int
    vertex_changes: int
    linf_sum: float

    def __add__(self, other: WeightJumps) -> WeightJumps:
        return WeightJumps(self.pairs + other.pairs, self.jumps + other.jumps,
                           self.vertex_changes + other.vertex_changes,
                           self.linf_sum + other.linf_sum)

    @property
    def jump_rate(self) -> float:
        """Share of cycle pairs with a jump (NaN without pairs)."""
        return self.jumps / self.pairs if self.pairs else float("nan")

    @property
    def vertex_rate(self) -> float:
        """Share of cycle pairs whose nearest vertex changes (NaN without pairs)."""
        return self.vertex_changes / self.pairs if self.pairs else float("nan")

    @property
    def mean_change(self) -> float:
        """Mean L-infinity change per cycle pair (NaN without pairs)."""
        return self.linf_sum / self.pairs if self.pairs else float("nan")


def weight_jumps(weights: Mapping[str, ArrayLike], names: Sequence[str] | None = None,
                 vertices: ArrayLike | None = None,
                 threshold: float = JUMP_THRESHOLD) -> WeightJumps:
    """Count the weight jumps and vertex changes of one episode.

    Args:
        weights: behaviour name -> realised weight per cycle (N,) (``Episode.weights``);
            a cycle with a non-finite weight (e.g. a faulted one) breaks the pairs around it.
        names: the behaviours to compare, in the order of ``vertices`` (default: the
            mapping's order).
        vertices: the vertices (m, n) of W in that order
            (:func:`mobo.control.methods.iwgp.polytope_vertices`); ``None``: no vertex count.
        threshold: a jump is an L-infinity change > ``threshold``.

    Returns:
        The counts (:class:`WeightJumps`; add them over episodes).
    """
    keys = list(weights) if names is None else list(names)
    if not keys:
        return WeightJumps(0, 0, 0, 0.0)
    w = np.column_stack([np.asarray(weights[k], float).reshape(-1) for k in keys])
    ok = np.isfinite(w).all(axis=1)
    pair = ok[1:] & ok[:-1]
    change = np.abs(np.diff(w, axis=0)).max(axis=1) if w.shape[0] > 1 else np.zeros(0)
    change = change[pair]
    vertex_changes = 0
    if vertices is not None and w.shape[0] > 1:
        v = np.asarray(vertices, float)
        nearest = np.abs(w[:, None, :] - v[None, :, :]).max(axis=2).argmin(axis=1)
        vertex_changes = int((nearest[1:] != nearest[:-1])[pair].sum())
    return WeightJumps(int(pair.sum()), int((change > threshold).sum()), vertex_changes,
                       float(change.sum()))

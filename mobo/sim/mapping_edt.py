"""The scan-map guide with a Euclidean distance transform (for large maps such as BARN's).

:meth:`mobo.sim.mapping.OccupancyGrid.distance` stamps a disc of half a cell at every occupied
cell over a patch of the distance cap: its cost grows with the occupied cells times the
patch (about 0.3 s per plan on a BARN world's 106 x 276 map with 2000 occupied cells, 48 plans
an episode). :class:`EdtOccupancyGrid` gives the same field (the distance from each cell
centre to the nearest occupied cell centre, less half a cell, capped) with an exact
Euclidean distance transform (:func:`scipy.ndimage.distance_transform_edt`, about 1 ms); the
values agree with the stamped field to rounding (a test checks this). Its scan update marks
cells in a mask instead of sorting their codes (the same cells). :class:`EdtMapGuide`
is a :class:`~mobo.sim.mapping.MapGuide` on such a grid; everything else is the parent's.

Without scipy the stamped field is used (the same values, slower).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobo.sim.mapping import MapGuide, OccupancyGrid

__all__ = ["EdtMapGuide", "EdtOccupancyGrid"]


class EdtOccupancyGrid(OccupancyGrid):
    """An :class:`~mobo.sim.mapping.OccupancyGrid` whose distance field is a distance transform."""

    def distance(self, cap: float) -> np.ndarray:
        """Distance [m] from each cell centre to the nearest occupied cell's half-cell disc.

        Args:
            cap: largest distance returned [m].

        Returns:
            (nx, ny) array, ``cap`` everywhere when nothing is occupied; ``-resolution / 2``
            on occupied cells.

        """
        try:
            from scipy.ndimage import distance_transform_edt
        except ImportError:  # pragma: no cover - scipy ships with the dev install
            return super().distance(cap)
        occ = self.occupied_mask
        res = self.grid.resolution
        if not occ.any():
            return np.full(occ.shape, float(cap))
        d = distance_transform_edt(~occ) * res - 0.5 * res
        return np.minimum(d, float(cap))

    def _scan_cells(self, sx: float, sy: float, ang: np.ndarray,
                    r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The parent's free and hit cell codes, made unique with a cell mask, not a sort.

        Same arguments and the same (sorted, unique, disjoint) codes as
        :meth:`OccupancyGrid._scan_cells <mobo.sim.mapping.OccupancyGrid>`.
        """
        fast = self._native_scan_cells(sx, sy, ang, r)  # the same cells, marked in C
        if fast is not None:
            return fast
        (hi_, hj), (fi, fj) = self._ray_cells(sx, sy, ang, r)
        nx, ny = self.grid.shape
        hit_mask = np.zeros(nx * ny, bool)
        hit_mask[hi_ * ny + hj] = True
        free_mask = np.zeros(nx * ny, bool)
        free_mask[fi * ny + fj] = True
        free_mask &= ~hit_mask
        return np.flatnonzero(free_mask), np.flatnonzero(hit_mask)


@dataclass
class EdtMapGuide(MapGuide):
    """A :class:`~mobo.sim.mapping.MapGuide` on an :class:`EdtOccupancyGrid` (same parameters)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        old = self.occupancy
        self.occupancy = EdtOccupancyGrid(old.grid, hit_range=old.hit_range, hit=old.hit,
                                          miss=old.miss, clamp=old.clamp,
                                          occupied=old.occupied)
        self.reset()

"""Short-term obstacle memory: recent range returns kept in the world frame.

A fan of a few infrared rays sees a wall only while it is in front of the robot and
resolves a narrow gap only when close to it. :class:`ObstacleMemory` keeps the returns of
the last ``duration`` seconds in the world frame (one point per ``cell`` x ``cell``
square, the newest wins, at most ``max_points``), and every control period re-expresses
them in the current robot frame, so an obstacle seen earlier still constrains the arcs
once it has left the field of view (docs/metrics.md, "Closed-loop settings")::

    memory = ObstacleMemory()
    ranges = sensor.scan(space, sensor_pose)
    memory.update(t, sensor_pose, sensor.angles, ranges)
    points = memory.points(frame_pose)          # (M, 2) in the robot frame [m]

Only returns nearer than ``max_range`` are stored (the infrared noise grows outside its
effective band, docs/plants.md), points farther than ``keep_radius`` from the sensor are
dropped, and a stored point is forgotten when a current ray passes within ``clear_width``
of it and returns beyond it by at least ``clear_margin`` and ``clear_sigmas`` standard
deviations of the sensor's range noise at the point's range (``noise``): the space is seen
to be free (a moved obstacle or a noisy return), and a noisy long reading of a real wall
does not erase it (docs/results.md, "Remaining static contacts"). ``update(..., store=mask)``
stores only some returns (every ray still clears), and :meth:`ObstacleMemory.forget_within`
forgets what lies in a disc (the closed loop: the robot's body). Everything is
deterministic: no random numbers, and the order of the points depends only on the sequence
of updates.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mobo.exceptions import ConfigError
from mobo.types import to_frame

Pose = tuple[float, float, float]
#: A memory's points as columns: world xy (M, 2) [m], time (M,) [s], free votes (M,),
#: returns (M,) (updates that returned into the point's cell).
Columns = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass
class ObstacleMemory:
    """Obstacle points of the last few seconds, re-expressed in the robot frame each period.

    Args:
        duration: how long a return is remembered [s] (> 0).
        cell: side of the square cells [m] that keep one point each (> 0).
        max_points: most points kept; the oldest go first (>= 1).
        max_range: only returns nearer than this to the sensor are stored [m] (> 0).
        keep_radius: stored points farther than this from the sensor are dropped [m] (> 0).
        clear_width: a ray passing within this lateral distance of a stored point
            can clear it [m] (>= 0; 0 disables clearing).
        clear_margin: the ray must return (or see nothing) at least this far beyond
            the point [m] (>= 0).
        clear_sigmas: and at least this many noise standard deviations beyond it (>= 0;
            0, or no ``noise``, leaves ``clear_margin`` alone): with the infrared sensor's
            sigma of 10 cm at 8 cm range a fixed 10 cm margin lets one noisy long reading in
            six erase a real wall point beside the robot; with 2 sigmas one in 44.
        clear_votes: a point is forgotten only once rays of this many different updates
            have shown it free (>= 1; 1: the first such ray clears it). A ray grazing the
            edge of a wall or a post within ``clear_width`` of a stored edge point shows it
            "free" though the obstacle is there (docs/results.md, "The six reserved-set
            contacts classified"); a noise point in free space keeps being crossed.
        votes_by_returns: with ``True`` a point needs only ``min(clear_votes, returns)``
            votes, ``returns`` the number of updates whose returns fell in its cell: a single
            short noisy return (returned once) goes with the first ray through it, while a
            wall or post point returned again (a real surface) needs ``clear_votes``.
        body_slack: with a robot radius given to :meth:`forget_within` callers (the
            closed loop's :class:`~mobo.sim.stages.ObstacleMemoryStage`), stored points
            deeper than this [m] inside the robot's disc are forgotten: the robot occupies
            that space, so they were range noise (a touching obstacle penetrates well under
            a millimetre). ``None``: never (a plant whose body is not the controller's disc,
            e.g. the snake seen through its head).
        noise: range noise standard deviation [m] of the sensor at a true range [m]
            (array in, array out; e.g. :meth:`~mobo.sim.sensors.InfraredSensor.sigma_at`),
            or ``None`` (the closed loop sets the sensor's when it has one).

    Raises:
        ConfigError: a parameter out of range (the error names it).

    """

    duration: float = 3.0
    cell: float = 0.03
    max_points: int = 300
    max_range: float = 0.6
    keep_radius: float = 1.2
    clear_width: float = 0.02
    clear_margin: float = 0.10
    clear_sigmas: float = 0.0
    clear_votes: int = 1
    votes_by_returns: bool = False
    body_slack: float | None = None
    noise: Callable[[np.ndarray], np.ndarray] | None = field(default=None, repr=False)
    _xy: np.ndarray = field(init=False, repr=False)
    _t: np.ndarray = field(init=False, repr=False)
    _votes: np.ndarray = field(init=False, repr=False)
    _returns: np.ndarray = field(init=False, repr=False)
    _now: float = field(init=False, repr=False, default=-math.inf)

    def __post_init__(self) -> None:
        for name, strict in (("duration", True), ("cell", True), ("max_range", True),
                             ("keep_radius", True), ("clear_width", False),
                             ("clear_margin", False), ("clear_sigmas", False)):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) \
                    or x < 0 or (strict and x == 0):
                raise ConfigError(f"memory.{name}",
                                  f"must be a finite number {'>' if strict else '>='} 0, "
                                  f"got {x!r}")
            setattr(self, name, float(x))
        self.max_points = _count("max_points", self.max_points)
        self.clear_votes = _count("clear_votes", self.clear_votes)
        if not isinstance(self.votes_by_returns, bool | np.bool_):
            raise ConfigError("memory.votes_by_returns",
                              f"must be true or false, got {self.votes_by_returns!r}")
        self.votes_by_returns = bool(self.votes_by_returns)
        if self.body_slack is not None:
            b = self.body_slack
            if isinstance(b, bool) or not isinstance(b, int | float) or not math.isfinite(b) \
                    or b < 0:
                raise ConfigError("memory.body_slack", f"must be None or a finite number >= 0, "
                                                       f"got {b!r}")
            self.body_slack = float(b)
        self.reset()

    def reset(self) -> None:
        """Forget everything (start of an episode)."""
        self._xy = np.zeros((0, 2))
        self._t = np.zeros(0)
        self._votes = np.zeros(0, dtype=np.int64)
        self._returns = np.zeros(0, dtype=np.int64)
        self._now = -math.inf

    def __len__(self) -> int:
        """Number of stored points."""
        return int(self._t.shape[0])

    @property
    def world_points(self) -> np.ndarray:
        """Stored points (M, 2) in the world frame [m] (a copy)."""
        return self._xy.copy()

    def update(self, t: float, sensor_pose: Pose, angles: np.ndarray,
               ranges: np.ndarray, store: np.ndarray | None = None) -> None:
        """Add one scan taken at time ``t`` [s] from ``sensor_pose`` (world frame).

        Args:
            t: time of the scan [s]; must not decrease between calls.
            sensor_pose: sensor (x [m], y [m], heading [rad]) in the world frame.
            angles: (n,) ray angles relative to the sensor heading [rad].
            ranges: (n,) measured ranges [m]; ``inf`` (or nan) for no return.
            store: (n,) which returns may be stored (default all); every ray clears.

        Raises:
            ConfigError: time going backwards or mismatched ``angles`` / ``ranges`` /
                ``store``.

        """
        t = float(t)
        if not math.isfinite(t) or t < self._now:
            raise ConfigError("t", f"must be finite and not decrease (last {self._now}), got {t}")
        a = np.asarray(angles, dtype=float).reshape(-1)
        r = np.asarray(ranges, dtype=float).reshape(-1)
        if a.shape != r.shape:
            raise ConfigError("ranges", f"need one range per angle, got {r.shape} for {a.shape}")
        self._now = t
        sx, sy, sth = (float(p) for p in sensor_pose)
        cols = self._columns()
        if cols[1].size:  # age and distance
            xy, ts = cols[0], cols[1]
            cols = _take(cols, (ts >= t - self.duration - 1e-9) & (
                np.hypot(xy[:, 0] - sx, xy[:, 1] - sy) <= self.keep_radius))
        if cols[1].size and self.clear_width > 0 and a.size:
            xy, ts, votes, returns = cols
            votes = votes + self._seen_free(xy, (sx, sy, sth), a, r)
            need = np.minimum(returns, self.clear_votes) if self.votes_by_returns \
                else self.clear_votes
            cols = _take((xy, ts, votes, returns), votes < need)
        n_old = cols[1].size
        cols = _append(cols, t, self._new_returns(sx, sy, sth, a, r, store))
        if cols[1].size:
            cols = self._one_per_cell(cols, n_old)
        self._xy, self._t, self._votes, self._returns = cols

    def _columns(self) -> Columns:
        """The stored points as (xy, time, votes, returns)."""
        return self._xy, self._t, self._votes, self._returns

    def _new_returns(self, sx: float, sy: float, sth: float, a: np.ndarray, r: np.ndarray,
                     store: np.ndarray | None) -> np.ndarray:
        """World points (k, 2) of this scan's returns that may be stored."""
        hit = np.isfinite(r) & (r <= self.max_range)
        if store is not None:
            mask = np.asarray(store, bool).reshape(-1)
            if mask.shape != r.shape:
                raise ConfigError("store", f"need one flag per range, got {mask.shape} for "
                                           f"{r.shape}")
            hit &= mask
        ang = sth + a[hit]
        return np.column_stack((sx + r[hit] * np.cos(ang), sy + r[hit] * np.sin(ang)))

    def _one_per_cell(self, cols: Columns, n_old: int) -> Columns:
        """One point per cell, the newest (last) wins, at most ``max_points`` (the newest).

        The kept point's ``returns`` is the cell's old count plus one when this update
        returned into the cell (several rays of one scan count once).
        """
        xy, ts, votes, returns = cols
        cells = np.floor(xy / self.cell).astype(np.int64)
        _, idx, inv = np.unique(cells[::-1], axis=0, return_index=True, return_inverse=True)
        group = inv.reshape(-1)[::-1]
        counts = np.zeros(idx.size, dtype=np.int64)
        np.add.at(counts, group[:n_old], returns[:n_old])
        fresh = np.zeros(idx.size, dtype=bool)
        fresh[group[n_old:]] = True
        last = np.sort(ts.size - 1 - idx)
        cols = (xy[last], ts[last], votes[last], (counts + fresh)[group[last]])
        if ts.size > self.max_points:
            order = np.argsort(-cols[1], kind="stable")[: self.max_points]
            order.sort()
            cols = _take(cols, order)
        return cols

    def forget_within(self, x: float, y: float, radius: float) -> None:
        """Forget the stored points within ``radius`` [m] of (x, y) [m] (world frame).

        The closed loop calls it with the robot's body (less a slack): space the robot
        occupies is free, so a point stored there was range noise.
        """
        if self._t.size:
            keep = np.hypot(self._xy[:, 0] - x, self._xy[:, 1] - y) >= radius
            self._xy, self._t, self._votes, self._returns = _take(self._columns(), keep)

    def clearance_margin(self, along: np.ndarray) -> np.ndarray:
        """How far [m] beyond a stored point at range ``along`` [m] a ray must return to clear it.

        ``max(clear_margin, clear_sigmas * noise(along))``: a real obstacle at the point
        returns that far beyond it with probability ``Phi(-clear_sigmas)`` at most.
        """
        along = np.asarray(along, float)
        margin = np.full(along.shape, self.clear_margin)
        if self.noise is None or self.clear_sigmas <= 0:
            return margin
        sigma = np.asarray(self.noise(np.maximum(along, 0.0)), float)
        return np.maximum(margin, self.clear_sigmas * sigma)

    def _seen_free(self, xy: np.ndarray, sensor_pose: Pose, a: np.ndarray,
                   r: np.ndarray) -> np.ndarray:
        """Stored points (M,) a current ray shows to be free space (:meth:`clearance_margin`)."""
        rel = to_frame(xy, sensor_pose)  # x along the sensor heading
        ca, sa = np.cos(a), np.sin(a)
        along = rel[:, :1] * ca + rel[:, 1:] * sa  # (M, n)
        across = np.abs(-rel[:, :1] * sa + rel[:, 1:] * ca)
        beyond = np.where(np.isfinite(r), r, np.inf)[None, :]
        margin = self.clearance_margin(along)
        seen_free = (along > 0) & (across <= self.clear_width) & (beyond >= along + margin)
        # a ray with no return only proves free space up to the stored range limit
        seen_free &= np.isfinite(beyond) | (along + margin <= self.max_range)
        return np.asarray(seen_free.any(axis=1))

    def points(self, frame_pose: Pose, before: float | None = None) -> np.ndarray:
        """Stored points (M, 2) [m] in the frame of ``frame_pose`` (x forward, y left).

        Args:
            frame_pose: (x [m], y [m], heading [rad]) of the frame, world coordinates.
            before: only points stored strictly before this time [s] (e.g. the current
                scan's time, to merge with the fresh readings without duplicates).

        """
        xy = self._xy
        if before is not None:
            xy = xy[self._t < float(before)]
        if xy.shape[0] == 0:
            return np.zeros((0, 2))
        return to_frame(xy, frame_pose)


def _take(cols: Columns, which: np.ndarray) -> Columns:
    """The rows ``which`` (a mask or indices) of every column."""
    xy, ts, votes, returns = cols
    return xy[which], ts[which], votes[which], returns[which]


def _append(cols: Columns, t: float, new: np.ndarray) -> Columns:
    """``cols`` with the points ``new`` (k, 2) stored at time ``t``: no votes, one return."""
    if not new.shape[0]:
        return cols
    xy, ts, votes, returns = cols
    k = new.shape[0]
    return (np.vstack((xy, new)), np.concatenate((ts, np.full(k, t))),
            np.concatenate((votes, np.zeros(k, dtype=np.int64))),
            np.concatenate((returns, np.ones(k, dtype=np.int64))))


def _count(name: str, value: object) -> int:
    """``value`` as an int >= 1 (an ``int`` or numpy integer, not ``bool`` or a float)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ConfigError(f"memory.{name}", f"must be an integer >= 1, got {value!r}")
    return int(value)

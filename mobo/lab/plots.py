"""Figures of episodes: the paper's Fig. 5/6 style path plot with weight and score panels.

Reads :class:`~mobo.sim.loop.Episode` objects (recorded with ``record=True`` for the
obstacle and robot outlines) and cycle logs (:class:`~mobo.lab.cyclelog.CycleLogData`: the
``plot_log_*`` figures of ``mobo report FILE.jsonl``). matplotlib is imported lazily with
the ``Agg`` back end when no back end was chosen, so the functions work on headless machines.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

#: Colours of the decision methods (consistent across figures).
METHOD_COLOURS = {"weighted": "tab:blue", "hierarchical": "tab:orange", "goal": "tab:green",
                  "iwgp": "tab:red"}
#: Colours of the behaviours in the weight / score panels.
BEHAVIOUR_COLOURS = {"forward": "tab:blue", "heading": "tab:green", "clearance": "tab:red"}


def _plt() -> Any:
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - keep whatever back end is active
            pass
    import matplotlib.pyplot as plt

    return plt


def draw_obstacles(ax: Any, obstacles: Sequence[tuple[str, Any, float, bool]],
                   color: str = "0.45", alpha: float = 1.0) -> None:
    """Draw obstacle outlines ``(kind, xy, radius, moving)`` filled, world frame [m]."""
    from matplotlib.patches import Circle, Polygon

    for kind, xy, r, moving in obstacles:
        fc = "tab:purple" if moving else color
        if kind == "circle":
            ax.add_patch(Circle(tuple(np.asarray(xy, float)), r, fc=fc, ec="k", lw=0.5,
                                alpha=alpha))
        else:
            ax.add_patch(Polygon(np.asarray(xy, float), closed=True, fc=fc, ec="k", lw=0.5,
                                 alpha=alpha))


def _draw_outline(ax: Any, outline: Sequence[Sequence[tuple[float, float]]], color: str,
                  lw: float = 0.8, alpha: float = 0.6) -> list[Any]:
    arts = []
    for poly in outline:
        p = np.asarray(poly, float)
        if p.shape[0] >= 2:
            arts += ax.plot(p[:, 0], p[:, 1], color=color, lw=lw, alpha=alpha)
    return arts


def _path_axes(ax: Any, ep: Any, color: str = "tab:red", outline_every: float = 2.0,
               label: str | None = None, scene: bool = True, targets: bool = False) -> None:
    if scene:
        draw_obstacles(ax, ep.obstacles)
        gx, gy = ep.goal
        ax.add_patch(_circle((gx, gy), ep.goal_tolerance, fc="none", ec="tab:green", ls="--"))
        ax.plot(*ep.start[:2], "ks", ms=6)
        ax.plot(gx, gy, "g*", ms=12)
        for lab, x, y in ep.markers:
            ax.plot(x, y, "ko", ms=4)
            ax.annotate(lab, (x, y), xytext=(4, 4), textcoords="offset points", fontsize=11,
                        fontweight="bold")
    if outline_every > 0 and ep.outlines:
        next_t = 0.0
        for t, o in ep.outlines:
            if t + 1e-9 >= next_t:
                _draw_outline(ax, o, color)
                next_t = t + outline_every
        _draw_outline(ax, ep.outlines[-1][1], color, lw=1.2, alpha=0.9)
    ax.plot(ep.pose[:, 0], ep.pose[:, 1], color=color, lw=1.5, label=label)
    wps = getattr(ep, "targets", None)
    if targets and wps is not None and len(wps):
        # the guide's waypoints (the heading behaviour's target), one dot per second
        step = max(1, int(round(1.0 / ep.period)))
        ax.plot(wps[::step, 0], wps[::step, 1], ".", color="tab:purple", ms=3, alpha=0.7,
                label="guide waypoint (1 s apart)")
    for c in ep.contacts:
        ax.plot(c.x, c.y, "kx", ms=7, mew=2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _circle(xy: tuple[float, float], r: float, **kw: Any) -> Any:
    from matplotlib.patches import Circle

    return Circle(xy, r, **kw)


def _bounds(eps: Sequence[Any], margin: float = 0.3) -> tuple[float, float, float, float]:
    pts = []
    for ep in eps:
        pts.append(ep.pose[:, :2])
        pts.append(np.array([ep.start[:2], ep.goal]))
        for kind, xy, r, _ in ep.obstacles:
            a = np.asarray(xy, float).reshape(-1, 2)
            pts.append(np.vstack([a - r, a + r]) if kind == "circle" else a)
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def plot_episode(ep: Any, path: str | None = None, outline_every: float = 2.0,
                 title: str | None = None) -> Any:
    """Fig. 5/6-style path figure with the realised weights and behaviour scores under it.

    The top panel shows the obstacles, the path, the robot outline every ``outline_every``
    seconds, start, goal (with its tolerance circle), the scenario's markers and contacts
    (crosses); the two panels below plot the weights and the scores against time.

    Args:
        ep: an :class:`~mobo.sim.loop.Episode` recorded with ``record=True``.
        path: save to this file (PNG, PDF, ...) when given.
        outline_every: time between drawn robot outlines [s] (0: none).
        title: figure title (default: scenario, method, plant, outcome).

    Returns:
        The matplotlib figure.

    """
    plt = _plt()
    x0, x1, y0, y1 = _bounds([ep])
    width = 8.0
    h_path = min(max(0.85 * width * (y1 - y0) / max(x1 - x0, 1e-6), 2.0), 7.0)
    fig = plt.figure(figsize=(width, h_path + 4.2))
    gs = fig.add_gridspec(3, 1, height_ratios=[h_path, 1.6, 1.6], hspace=0.45)
    ax = fig.add_subplot(gs[0])
    _path_axes(ax, ep, METHOD_COLOURS.get(ep.method, "tab:red"), outline_every, targets=True)
    if len(getattr(ep, "targets", ())):
        ax.legend(loc="best", fontsize=8)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(title or f"{ep.scenario}: {ep.method}, {ep.plant} (seed {ep.seed}) - "
                 f"{ep.outcome} at {ep.end_time:.1f} s")
    tt = ep.t[1:]
    for row, (data, ylabel) in enumerate(((ep.weights, "weight"), (ep.scores, "score"))):
        a = fig.add_subplot(gs[row + 1])
        for name, vals in data.items():
            a.plot(tt[:len(vals)], vals, lw=1.0, label=name,
                   color=BEHAVIOUR_COLOURS.get(name))
        a.set_ylabel(ylabel)
        a.set_ylim(-0.05, 1.05)
        a.set_xlim(0, max(ep.end_time, ep.period))
        a.grid(alpha=0.3)
        if row == 0:
            a.legend(loc="upper right", ncol=len(data), fontsize=8)
        else:
            a.set_xlabel("t [s]")
    if path:
        fig.savefig(path, dpi=110, bbox_inches="tight")
    return fig


def plot_paths(eps: Sequence[Any], path: str | None = None, title: str | None = None,
               ax: Any = None, outline_every: float = 0.0) -> Any:
    """Overlay the paths of several episodes of one scenario (e.g. the four methods).

    Args:
        eps: episodes of the same scenario (obstacles are drawn from the first).
        path: save to this file when given.
        title: axes title (default: the scenario name).
        ax: draw into these axes (default: a new figure).
        outline_every: robot outline interval [s] (0: none).

    Returns:
        The matplotlib figure.

    """
    plt = _plt()
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 5.0))
    else:
        fig = ax.figure
    for i, ep in enumerate(eps):
        mark = {"success": "", "collision": " (collision)", "timeout": " (timeout)",
                "stuck": " (stuck)"}[ep.outcome]
        _path_axes(ax, ep, METHOD_COLOURS.get(ep.method, f"C{i}"), outline_every,
                   label=f"{ep.method}{mark}", scene=i == 0)
    x0, x1, y0, y1 = _bounds(eps)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title or eps[0].scenario)
    if path:
        fig.savefig(path, dpi=110, bbox_inches="tight")
    return fig


def _frame_indices(n: int, step: int, max_frames: int) -> list[int]:
    """Every ``step``-th of ``n`` outlines, at most ``max_frames`` of them, the last included."""
    idx = list(range(0, n, step))
    if len(idx) > max_frames:
        idx = list(np.linspace(0, n - 1, max_frames).round().astype(int))
    if idx[-1] != n - 1:
        idx.append(n - 1)
    return idx


def _animation_background(ax: Any, ep: Any) -> None:
    """The still part of an episode's animation: static obstacles, goal, start, bounds."""
    draw_obstacles(ax, [o for o in ep.obstacles if not o[3]])
    gx, gy = ep.goal
    ax.plot(gx, gy, "g*", ms=12)
    ax.plot(*ep.start[:2], "ks", ms=6)
    x0, x1, y0, y1 = _bounds([ep])
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")


def animate_episode(ep: Any, path: str, fps: int = 10, speed: float = 4.0,
                    max_frames: int = 400) -> int:
    """Write an animated GIF of an episode (matplotlib animation with ``PillowWriter``).

    Args:
        ep: an episode recorded with ``record=True``.
        path: output ``.gif`` file.
        fps: frames per second of the GIF.
        speed: simulated seconds per second of GIF.
        max_frames: cap on the number of frames (the time step grows to respect it).

    Returns:
        The number of frames written.

    """
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    if not ep.outlines:
        raise ValueError("the episode has no outlines: simulate with record=True")
    idx = _frame_indices(len(ep.outlines), max(1, int(round(speed / fps / ep.period))),
                         max_frames)
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    _animation_background(ax, ep)
    color = METHOD_COLOURS.get(ep.method, "tab:red")
    (trail,) = ax.plot([], [], color=color, lw=1.2)
    dynamic: list[Any] = []
    title = ax.set_title("")
    moving = dict(ep.moving_outlines) if ep.moving_outlines else {}
    moving_t = np.array(sorted(moving)) if moving else np.zeros(0)

    def frame(i: int) -> list[Any]:
        for a in dynamic:
            a.remove()
        dynamic.clear()
        t, outline = ep.outlines[i]
        k = min(i, ep.pose.shape[0] - 1)
        trail.set_data(ep.pose[: k + 1, 0], ep.pose[: k + 1, 1])
        dynamic.extend(_draw_outline(ax, outline, color, lw=1.5, alpha=1.0))
        if moving_t.size:
            j = int(np.argmin(np.abs(moving_t - t)))
            before = len(ax.patches)
            draw_obstacles(ax, moving[float(moving_t[j])])
            dynamic.extend(ax.patches[before:])
        title.set_text(f"{ep.scenario}: {ep.method}, {ep.plant}  t = {t:5.1f} s")
        return [trail, title, *dynamic]

    anim = FuncAnimation(fig, frame, frames=idx, blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return len(idx)



# ----------------------------------------------------------------------------- cycle logs
def _save(fig: Any, path: str) -> str:
    """Save ``fig`` to ``path`` and close it (a replay writes several figures)."""
    fig.savefig(path, dpi=110, bbox_inches="tight")
    _plt().close(fig)
    return path


def plot_log_path(data: Any, path: str,
                  obstacles: Sequence[tuple[str, Any, float, bool]] = ()) -> str:
    """The logged path over the world: obstacles, start, goal, guide waypoints, contacts.

    Args:
        data: a :class:`~mobo.lab.cyclelog.CycleLogData` (poses, header, end line).
        path: the image file to write.
        obstacles: outlines ``(kind, xy, radius, moving)`` at t = 0 (``()``: none drawn).

    Returns:
        ``path``.

    """
    plt = _plt()
    h, end = data.header, data.end or {}
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    draw_obstacles(ax, obstacles)
    xy = data.pose[:, :2]
    ax.plot(xy[:, 0], xy[:, 1], color=METHOD_COLOURS.get(h.get("method"), "tab:red"), lw=1.5,
            label="path")
    goal = h.get("goal_world")
    if isinstance(goal, list) and len(goal) == 2:
        ax.plot(goal[0], goal[1], "g*", ms=12, label="goal")
        if isinstance(h.get("goal_tolerance"), int | float):
            ax.add_patch(_circle((goal[0], goal[1]), float(h["goal_tolerance"]), fc="none",
                                 ec="tab:green", ls="--"))
    if len(xy) and np.isfinite(xy[0]).all():
        ax.plot(xy[0, 0], xy[0, 1], "ks", ms=6, label="start")
    wp = data.waypoint[np.isfinite(data.waypoint).all(axis=1)]
    if len(wp):
        step = max(1, int(round(1.0 / float(h.get("period") or 1.0))))
        ax.plot(wp[::step, 0], wp[::step, 1], ".", color="tab:purple", ms=3,
                label="guide waypoint (1 s apart)")
    for c in end.get("contacts") or []:
        if isinstance(c, dict) and {"x", "y"} <= set(c):
            ax.plot(c["x"], c["y"], "kx", ms=7, mew=2)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(f"{h.get('scenario')}: {h.get('method')}, {h.get('plant')} - "
                 f"{end.get('outcome', 'unfinished')}")
    return _save(fig, path)


def plot_log_series(t: np.ndarray, series: dict[str, np.ndarray], path: str,
                    ylabel: str) -> str:
    """Per-behaviour values over time (the realised weights or the scores of a log).

    Args:
        t: (N,) decision times [s].
        series: behaviour name -> (N,) values in [0, 1].
        path: the image file to write.
        ylabel: the y axis label (``weight``, ``score``).

    Returns:
        ``path``.

    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.0, 2.6))
    for name, vals in series.items():
        ax.plot(t, vals, lw=1.0, label=name, color=BEHAVIOUR_COLOURS.get(name))
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if series:
        ax.legend(loc="upper right", ncol=len(series), fontsize=8)
    return _save(fig, path)


def plot_log_command(data: Any, path: str) -> str:
    """Commanded and measured v [m/s] and omega [rad/s] of a cycle log over time.

    Cycles whose command the safety filter replaced (``braked``) are marked.

    Returns:
        ``path``.

    """
    plt = _plt()
    fig, axs = plt.subplots(2, 1, figsize=(8.0, 4.2), sharex=True)
    braked = np.array([s == "braked" for s in data.safety], bool)
    for i, (ax, lab) in enumerate(zip(axs, ("v [m/s]", "omega [rad/s]"), strict=True)):
        ax.plot(data.t, data.command[:, i], lw=1.0, color="tab:blue", label="command")
        ax.plot(data.t, data.measured[:, i], lw=0.8, color="0.5", ls="--", label="measured")
        if braked.any():
            ax.plot(data.t[braked], data.command[braked, i], "v", color="tab:red", ms=3,
                    label="braked by the safety filter")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[1].set_xlabel("t [s]")
    return _save(fig, path)

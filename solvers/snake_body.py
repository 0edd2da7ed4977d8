"""Body deviation from the head tip's past path, open loop, snake preset plant (frame=head)."""
import math, sys
import numpy as np, pymunk
from mobo.sim.plants.snake import SnakePlant

def seg_dist(q, poly):
    a, b = poly[:-1], poly[1:]; ab = b - a
    l2 = np.maximum((ab * ab).sum(1), 1e-300)
    t = np.clip(((q[:, None, :] - a[None]) * ab[None]).sum(2) / l2, 0, 1)
    d = q[:, None, :] - (a[None] + t[..., None] * ab[None])
    return np.sqrt((d ** 2).sum(2)).min(1)

def run(schedule, T=40.0, period=0.05, sub=10, rng=None):
    sp = pymunk.Space(); pl = SnakePlant(sp, (0, 0, 0), frame="head", radius=0.18)
    dt = period / sub; trail = [np.array(pl.pose()[:2])]; worst = np.zeros(11); k = 0; rows = []
    # the straight start layout: the body lies behind along the heading: seed the trail
    trail = [np.array([-s, 0.0]) for s in np.linspace(1.2, 0, 61)]
    t = 0.0
    while t < T:
        v, w = schedule(t); pl.apply(v, w)
        for _ in range(sub):
            pl.substep(dt); sp.step(dt)
        t += period
        p = np.array(pl.pose()[:2])
        if np.hypot(*(p - trail[-1])) >= 0.005: trail.append(p)
        if t > 3.0:
            joints = np.asarray(pl.joint_points())  # head tip, 9 joints, tail end
            d = seg_dist(joints, np.asarray(trail))
            worst = np.maximum(worst, d); rows.append((v, w, pl.velocity()[1], d.max()))
    return worst, rows

cases = {
  "straight": lambda t: (0.27, 0.0),
  "turn 0.3": lambda t: (0.27, 0.3),
  "turn 0.6": lambda t: (0.27, 0.6),
  "turn max": lambda t: (0.15, 0.69),
  "slow turn max": lambda t: (0.08, 0.69),
  "s-curve 4s": lambda t: (0.2, 0.6 if int(t / 4) % 2 == 0 else -0.6),
  "s-curve 2s": lambda t: (0.2, 0.69 if int(t / 2) % 2 == 0 else -0.69),
}
rng = np.random.default_rng(1000)
seq = [(rng.uniform(0.03, 0.27), rng.uniform(-0.69, 0.69)) for _ in range(40)]
cases["random 1s"] = lambda t: seq[int(t) % 40]
for name, sch in cases.items():
    worst, rows = run(sch)
    print(f"{name:14s} max dev per point (head..tail) [cm]:", " ".join(f"{100*x:4.1f}" for x in worst), flush=True)

"""Optional C kernels of the simulated laser and the scan map, compiled on first use.

With the challenge's laser (720 beams, 30 m) on a BARN world (about 260 cylinders) a closed-loop
step spends most of its time outside the controller: :func:`mobo.sim.sensors._cast_circles`
intersects every beam with every cylinder (a 720 x 260 numpy expression, about 2 ms) and
:meth:`mobo.sim.mapping.OccupancyGrid._scan_cells` samples every beam every half cell up to the
map's ``hit_range`` (87 000 samples at 3 m and 5 cm cells, about 2 ms). The kernels here do the
same arithmetic in a C loop:

* :func:`cast_circles`: the first hit of each ray on the circles, the numpy expression operation
  by operation (``b = dx mx + dy my``, ``t = -b - sqrt(b^2 - cc)``; ``sqrt`` is correctly
  rounded in both), so the ranges are bit-identical (a test checks it).
* :func:`ray_masks`: marks the cell of every ray sample ``sx + cos(a) (step k)`` (the cosines and
  sines come from numpy, so libm's differ nowhere) in a cell mask, the same ``floor`` of the same
  quotient: the same set of cells as the numpy sampling, bit for bit.

The kernels are built and loaded the way :mod:`mobo.control.native` builds its own (its
:func:`~mobo.control.native.compile_library`: a private cache directory, the library's SHA-256
checked on every load, ``-ffp-contract=off``), into their own library. Without a compiler, or
with ``MOBO_NATIVE=0``, the functions return ``None`` and the callers use numpy.
"""

from __future__ import annotations

import ctypes
import threading
from typing import Any

import numpy as np

from mobo.control import native
from mobo.exceptions import SolverError

__all__ = ["SOURCE", "cast_circles", "ray_masks", "status"]

SOURCE = r"""
#include <math.h>

/* r[i] = min(r[i], first t >= 0 at which ray i (unit direction d[2i], d[2i+1]) from the
   origin meets circle k; mx, my: origin minus centre, cc = mx^2 + my^2 - rad^2 (numpy's).
   Same expressions as mobo.sim.sensors._cast_circles. */
int mobo_cast_circles(long N, const double *d, long K, const double *mx, const double *my,
                      const double *cc, double *r) {
    for (long i = 0; i < N; ++i) {
        double dx = d[2 * i], dy = d[2 * i + 1];
        double best = INFINITY;
        for (long k = 0; k < K; ++k) {
            double b = dx * mx[k] + dy * my[k];
            double disc = b * b - cc[k];
            if (!(disc >= 0.0)) continue;
            double t = cc[k] <= 0.0 ? 0.0 : -b - sqrt(disc);
            if (t >= 0.0 && t < best) best = t;
        }
        if (best < r[i]) r[i] = best;
    }
    return 0;
}

/* Mark mask[i * ny + j] = 1 for the cell (i, j) = floor((s + c s_k - o) / res) of every
   sample s_k = step * k <= len[n] of every ray n (c, s: its cosine and sine), inside the
   nx x ny grid. Same expressions as mobo.sim.mapping.OccupancyGrid._ray_cells. */
static inline double cell_floor(double a, double res, double inv) {
    /* floor(a / res), exactly: a * inv is within a few ulp of a / res, so its floor is the
       same unless the quotient is within 1e-9 of an integer, where the division decides */
    double q = a * inv;
    if (!(fabs(q) < 1e15)) return floor(a / res);
    double f = (double)(long)q;  /* truncation, exact here; floor without a libm call */
    if (f > q) f -= 1.0;
    if (q - f < 1e-9 || f + 1.0 - q < 1e-9) return floor(a / res);
    return f;
}

int mobo_ray_masks(long N, const double *ca, const double *sa, const double *len, long M,
                   double step, double sx, double sy, double ox, double oy, double res,
                   long nx, long ny, unsigned char *mask) {
    double inv = 1.0 / res;
    for (long n = 0; n < N; ++n) {
        double c = ca[n], s = sa[n], fl = len[n];
        for (long k = 0; k < M; ++k) {
            double sk = step * (double)k;
            if (!(sk <= fl)) break;
            double x = sx + c * sk, y = sy + s * sk;
            double fi = cell_floor(x - ox, res, inv), fj = cell_floor(y - oy, res, inv);
            if (!(fi >= 0.0 && fj >= 0.0 && fi < (double)nx && fj < (double)ny)) continue;
            mask[(long)fi * ny + (long)fj] = 1;
        }
    }
    return 0;
}
"""

_lock = threading.Lock()
_state: dict[str, Any] = {}


def _functions() -> tuple[Any, Any] | None:
    """The two compiled functions, built (or loaded from the cache) once per process."""
    if not native.enabled():
        return None
    if "fns" in _state or "error" in _state:
        return _state.get("fns")
    with _lock:
        if "fns" not in _state and "error" not in _state:
            try:
                path, _ = native.compile_library(SOURCE, "mobo_scan", None, native.FLAGS,
                                                 native.cache_dir("native"))
                lib = ctypes.CDLL(str(path))
                p, lg, dbl = ctypes.c_void_p, ctypes.c_long, ctypes.c_double
                cast, masks = lib.mobo_cast_circles, lib.mobo_ray_masks
                cast.argtypes = [lg, p, lg, p, p, p, p]
                masks.argtypes = [lg, p, p, p, lg, dbl, dbl, dbl, dbl, dbl, dbl, lg, lg, p]
                cast.restype = masks.restype = ctypes.c_int
                _state["fns"] = (cast, masks)
            except (SolverError, OSError) as e:
                _state["error"] = str(e)
    return _state.get("fns")


def status() -> str:
    """One line for diagnostics: whether the scan kernels are native or numpy."""
    if not native.enabled():
        return "numpy (MOBO_NATIVE=0)"
    return "native C kernels" if _functions() is not None else f"numpy ({_state.get('error')})"


def cast_circles(r: np.ndarray, d: np.ndarray, mx: np.ndarray, my: np.ndarray,
                 cc: np.ndarray) -> np.ndarray | None:
    """Ranges ``r`` shortened to the rays' first hits on circles, or ``None`` (no kernel).

    Args:
        r: (N,) range of every ray so far [m] (``inf``: no hit yet).
        d: (N, 2) unit ray directions.
        mx: (K,) ray origin x minus circle centre x [m].
        my: (K,) ray origin y minus circle centre y [m].
        cc: (K,) ``mx^2 + my^2 - radius^2`` [m^2] (<= 0: the origin is inside).

    Returns:
        A new (N,) array [m].

    """
    fns = _functions()
    if fns is None:
        return None
    out = np.array(r, dtype=np.float64, copy=True, order="C")
    d = np.ascontiguousarray(d, dtype=np.float64)
    mx, my, cc = (np.ascontiguousarray(a, dtype=np.float64) for a in (mx, my, cc))
    fns[0](d.shape[0], d.ctypes.data, mx.shape[0], mx.ctypes.data, my.ctypes.data,
           cc.ctypes.data, out.ctypes.data)
    return out


def ray_masks(ca: np.ndarray, sa: np.ndarray, length: np.ndarray, samples: int, step: float,
              sensor: tuple[float, float], origin: tuple[float, float], resolution: float,
              shape: tuple[int, int]) -> np.ndarray | None:
    """Flat cell mask of the ray samples ``sensor + (ca, sa) step k``, or ``None`` (no kernel).

    Args:
        ca: (N,) cosines of the world-frame ray angles.
        sa: (N,) sines.
        length: (N,) last sampled distance of each ray [m] (samples with ``step k <= length``).
        samples: most samples per ray (k < samples).
        step: sample spacing [m].
        sensor: ray origin (x, y) [m].
        origin: the grid's lower-left corner [m].
        resolution: cell side [m].
        shape: (nx, ny) cells.

    Returns:
        (nx * ny,) boolean mask, true on every cell holding a sample (row-major codes).

    """
    fns = _functions()
    if fns is None:
        return None
    nx, ny = shape
    mask = np.zeros(nx * ny, dtype=np.uint8)
    ca, sa, length = (np.ascontiguousarray(a, dtype=np.float64) for a in (ca, sa, length))
    fns[1](ca.shape[0], ca.ctypes.data, sa.ctypes.data, length.ctypes.data, int(samples),
           float(step), float(sensor[0]), float(sensor[1]), float(origin[0]), float(origin[1]),
           float(resolution), int(nx), int(ny), mask.ctypes.data)
    return mask.view(bool)

"""Optional native (C) kernels for the controller's hot loop, compiled on first use.

The exact arc distance (:func:`mobo.control.geometry.arc_distance`) is evaluated for every
candidate command against every obstacle point several times per control cycle. In
numpy its cost is mostly fixed per-call overhead (about 25 temporaries per call), so a
small C loop over (candidate, point) pairs is 5 to 10 times faster for the batches the
controller uses (docs/performance.md). The kernel is the same closed form, operation by
operation, as :func:`mobo.control.geometry.point_arc_distance`, compiled without floating-point
contraction (``-ffp-contract=off``) so that arithmetic is rounded as numpy rounds it.
The only differences come from the math library: numpy may use vectorised ``atan2`` and
``asin`` (SVML on AVX-512 machines) that differ from the C library in the last bit; the
tests bound the difference (<= 1e-12 m).

The library is built with ``$CC`` (default ``cc``/``gcc``) into the cache directory
``$MOBO_CACHE/native`` (default ``~/.cache/mobo/native``), named by a hash of the source
and the compiler command, so later processes only load it: after checking that the
directory and the files are this user's and not group/world-writable, and that the
library's SHA-256 equals the one recorded when it was built (:func:`compile_library`).
A refused cache (another user's, or writable by others) falls back to numpy and
:func:`status` says why. Without a compiler, or with
``MOBO_NATIVE=0`` in the environment, :func:`arc_kernel` returns ``None`` and the numpy
implementation is used: results agree to rounding, speed differs.

The convex polygon's sweep (:meth:`mobo.control.footprint.Polygon.arc_distance`, the Jackal's
rectangle) has its own kernels, :func:`polygon_distance` and :func:`polygon_turn`: the same
expressions as the numpy code, with the disc kernel's nearest-first early exit (bounded by
the polygon's circumradius) and exact tests that skip points which cannot shorten the
distance (their circle about the arc's centre misses the polygon, or their turn to the
polygon's angular sector exceeds the smallest contact turn found, ``arc_min`` in the C
source); agreement with numpy is tested (<= 1e-12 m), and the distances are bit-identical to
those of the kernel before these tests (``solvers/bench_polygon.py --check``,
docs/performance.md). :func:`polygon_inside` is ``Polygon.contains`` in C.

A further kernel, :func:`dijkstra`, is the cost-to-go field of :class:`mobo.sim.guide.CostToGo`
(Dijkstra's algorithm on an 8-connected grid), built the same way into its own library.
It repeats the pure-Python loop step for step (same pop order, same arithmetic, the edge
factors passed in from Python), so its result is bit-identical to the fallback.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import stat
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

from mobo.exceptions import SolverError

#: Compiler flags of the native kernels: optimised, IEEE rounding as numpy does it.
FLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math")

ARC_SOURCE = r"""
#include <math.h>
#include <stdlib.h>

#define STRAIGHT_KAPPA 1e-9
#define TWO_PI (2.0 * 3.14159265358979311599796346854)

/* Arc length before a disc of radius r moving along curvature k touches (x, y); see
   mobo/geometry.py, point_arc_distance (same expression, same order of operations). */
static double point_arc(double k, double x, double y, double r2, double L) {
    double kx = k * x, ky = 1.0 - k * y;
    double q2 = kx * kx + ky * ky;
    /* cheap exclusion, no sqrt: the point is more than r (plus a relative 1e-6 guard band,
       so that the exact test below decides every borderline case) off the path circle:
       q^2 = kappa^2 |P - C|^2 outside [(1 - |k| r)^2, (1 + |k| r)^2] */
    double akr = fabs(k) * sqrt(r2);
    double hi = 1.0 + akr;
    if (q2 > hi * hi * (1.0 + 1e-6)) return L;
    if (akr < 1.0) {
        double lo = 1.0 - akr;
        if (q2 < lo * lo * (1.0 - 1e-6) && x * x + y * y > r2) return L;
    }
    double q = sqrt(q2);
    double delta = (k * (x * x + y * y) - 2.0 * y) / (1.0 + q);
    double slack = r2 - delta * delta;
    double out = L;
    if (slack >= 0.0) {
        double root = sqrt(slack), start;
        if (fabs(k) < STRAIGHT_KAPPA) {
            start = x - root;
            if (start < -1e-15) start = INFINITY;
        } else {
            double ak = fabs(k);
            double ang = atan2(k * x, 1.0 - k * y) * (k > 0.0 ? 1.0 : -1.0);
            double psi = (ang < 0.0 ? ang + TWO_PI : ang) / ak;
            double z = ak * root / (2.0 * sqrt(q > 1e-300 ? q : 1e-300));
            double half = 2.0 * asin(z < 1.0 ? z : 1.0) / ak;
            start = psi - half;
            if (start < 0.0) start = 0.0; /* the contact interval contains s = 0: touching */
        }
        out = start < 0.0 ? 0.0 : (start > L ? L : start);
    }
    if (x * x + y * y <= r2) out = 0.0;
    return out;
}

static int by_norm(const void *a, const void *b) {
    double x = ((const double *)a)[0], y = ((const double *)b)[0];
    return (x > y) - (x < y);
}

/* out[i] = min over the M points of the arc distance of command (v[i], w[i]).
   Turning in place / standing still (v = 0) or an overflowing curvature: 0 if a point is
   inside the disc, else L (the v -> 0+ limit). Backing up (v < 0): the forward arc of
   (-v, -w), the same curvature w / v, through the mirrored points (-x, y). pts is (M, 2)
   row-major.
   Points are visited nearest first: the disc's centre is within path length s of the start,
   so a point P cannot be touched before s = |P| - r, and the scan stops once |P| - r is at
   least the smallest distance found (exact: skipped points cannot give less). */
int mobo_arc_distance(long K, const double *v, const double *w, long M, const double *pts,
                      double r, double L, double *out) {
    double r2 = r * r;
    int inside = 0;
    /* rows of (|P| - r, x, y), sorted by the bound */
    double *s = (double *)malloc(sizeof(double) * 3 * (M > 0 ? M : 1));
    if (s == NULL) return -1;
    long n = 0;
    for (long m = 0; m < M; ++m) {
        double x = pts[2 * m], y = pts[2 * m + 1];
        double n2 = x * x + y * y;
        if (n2 <= r2) inside = 1;
        double b = sqrt(n2) - r;
        if (b >= L) continue;  /* beyond the range: never touched before L */
        s[3 * n] = b; s[3 * n + 1] = x; s[3 * n + 2] = y;
        ++n;
    }
    qsort(s, (size_t)n, 3 * sizeof(double), by_norm);
    for (long i = 0; i < K; ++i) {
        double k = v[i] > 0.0 || v[i] < 0.0 ? w[i] / v[i] : INFINITY;
        if (!(v[i] > 0.0 || v[i] < 0.0) || !isfinite(k)) {
            out[i] = inside ? 0.0 : L;
            continue;
        }
        double mirror = v[i] < 0.0 ? -1.0 : 1.0;
        double d = inside ? 0.0 : L;
        for (long m = 0; m < n && s[3 * m] < d; ++m) {
            double e = point_arc(k, mirror * s[3 * m + 1], s[3 * m + 2], r2, L);
            if (e < d) d = e;
        }
        out[i] = d;
    }
    free(s);
    return 0;
}
"""


POLYGON_SOURCE = r"""
#include <math.h>
#include <stdlib.h>

#define STRAIGHT_KAPPA 1e-9
#define TWO_PI (2.0 * 3.14159265358979311599796346854)

/* The sweep of a convex polygon (E vertices, counter-clockwise, row-major (E, 2)) along arcs;
   see mobo/control/footprint.py, Polygon (same expressions, same order of operations). */

static int polygon_contains(long E, const double *a, double x, double y) {
    for (long e = 0; e < E; ++e) {
        long f = (e + 1) % E;
        double ex = a[2 * f] - a[2 * e], ey = a[2 * f + 1] - a[2 * e + 1];
        if (ex * (y - a[2 * e + 1]) - ey * (x - a[2 * e]) < -1e-12) return 0;
    }
    return 1;
}

/* The polygon relative to a rotation centre c: per edge (acx, acy, ex, ey, qa, qb, |ac|^2) and
   the squared distances from c of its nearest and farthest point (lo2, hi2, with a relative
   1e-9 guard band), and the squared radii of the annulus about c that holds the polygon. */
typedef struct { double acx, acy, ex, ey, qa, qb, ac2, lo2, hi2; } edge;

static void edges_about(long E, const double *a, double cx, double cy, edge *g,
                        double *lo2, double *hi2) {
    double hi = 0.0, lo = INFINITY;
    int inside = polygon_contains(E, a, cx, cy);
    for (long e = 0; e < E; ++e) {
        long f = (e + 1) % E;
        edge *h = &g[e];
        h->acx = a[2 * e] - cx; h->acy = a[2 * e + 1] - cy;
        h->ex = a[2 * f] - a[2 * e]; h->ey = a[2 * f + 1] - a[2 * e + 1];
        h->qa = h->ex * h->ex + h->ey * h->ey;
        h->qb = 2.0 * (h->acx * h->ex + h->acy * h->ey);
        h->ac2 = h->acx * h->acx + h->acy * h->acy;
        double bx = a[2 * f] - cx, by = a[2 * f + 1] - cy;
        double b2 = bx * bx + by * by;
        double t = -(h->acx * h->ex + h->acy * h->ey) / h->qa;  /* closest point of the edge */
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
        double dx = h->acx + t * h->ex, dy = h->acy + t * h->ey;
        double d2 = dx * dx + dy * dy;
        h->lo2 = d2 * (1.0 - 1e-9);
        h->hi2 = (h->ac2 > b2 ? h->ac2 : b2) * (1.0 + 1e-9);
        if (h->ac2 > hi) hi = h->ac2;
        if (d2 < lo) lo = d2;
    }
    *hi2 = hi;
    *lo2 = inside ? 0.0 : lo;
}

/* A number increasing with the angle of (y, x) over [0, 2 pi): 0..4 by quadrant. */
static double pseudo_angle(double y, double x) {
    double p = x / (fabs(x) + fabs(y));  /* in [-1, 1] */
    return y >= 0.0 ? 1.0 - p : 3.0 + p;
}

/* Whether the pseudo-angle of (y, x) exceeds P, without the division (rounding aside,
   pseudo_angle(y, x) > P; the callers' guard bands cover the difference). */
static int above(double y, double x, double P) {
    double n = fabs(x) + fabs(y);
    if (y >= 0.0) return P < 2.0 && x < (1.0 - P) * n;
    return P < 2.0 || x > (P - 3.0) * n;
}

/* The rotation angle [rad] in [0, 2 pi) of (y, x), as numpy's atan2 and mod: an angle within
   1e-12 of 2 pi is 0 (touching now). */
static double turn_of(double y, double x) {
    double ang = fmod(atan2(y, x), TWO_PI);
    if (ang < 0.0) ang += TWO_PI;
    if (ang == 0.0) ang = 0.0;
    if (fabs(ang - TWO_PI) < 1e-12) ang = 0.0;
    return ang;
}

/* Rotation [rad] in [0, 2 pi] of the point q (relative to c) about c until it meets an edge;
   the point turns clockwise for sign > 0 (a left turn of the robot). The contacts are
   compared by their pseudo-angle and only the first is converted (atan2 once); a contact just
   short of a full turn (within 1e-11 rad, where numpy rounds to 0) is converted at once.
   Per edge, of the circle's two crossings of the edge's line only the one where a point
   turning with sign enters the polygon's side (h . e < 0 for sign > 0, the root -qb - sqrt)
   can be a first contact (a point outside the polygon meets its boundary first where it
   enters it); the other is also evaluated where rounding could make it the first: near
   tangency (a small root), at an end of the edge (t within 1e-9 of 0 or 1) or with q on the
   edge's line (within 1e-9 relative), so the first contact is the one numpy finds.
   A first contact whose pseudo-angle exceeds limit is not converted: 2 pi is returned (the
   caller passes the pseudo-angle beyond which a contact cannot change its minimum; 5: none).
   *pa receives the first contact's pseudo-angle (5 when there is none or it was not
   converted, -1 for the contact at once). */
static double rotation(long E, const edge *g, double qx, double qy, double sign,
                       double limit, double *pa) {
    double rho2 = qx * qx + qy * qy, best = 5.0, by = 0.0, bx = 0.0;
    int enter = sign > 0.0 ? 0 : 1;  /* the root where a turning point enters the edge's side */
    *pa = 5.0;
    for (long e = 0; e < E; ++e) {
        const edge *h = &g[e];
        if (rho2 > h->hi2 || rho2 < h->lo2) continue;
        double qc = h->ac2 - rho2;
        double disc = h->qb * h->qb - 4.0 * h->qa * qc;
        if (!(disc >= 0.0)) continue;
        double root = sqrt(disc), den = 2.0 * h->qa;
        for (int r = 0; r < 2; ++r) {
            /* t = num / den in [0, 1] exactly when num in [0, den] (den > 0): tested first */
            double num = r == 0 ? (-h->qb - root) : (-h->qb + root);
            if (!(num >= 0.0 && num <= den)) continue;
            if (r != enter && num > 1e-9 * den && num < (1.0 - 1e-9) * den
                && root > 1e-6 * (h->qa + fabs(h->qb))) {
                double cl = h->ex * (qy - h->acy) - h->ey * (qx - h->acx);  /* q off the line */
                if (cl * cl > 1e-18 * h->qa * (1.0 + rho2)) continue;
            }
            double t = num / den;
            double hx = h->acx + t * h->ex, hy = h->acy + t * h->ey;
            double cr = qx * hy - qy * hx, dt = qx * hx + qy * hy;
            double y = sign > 0.0 ? -cr : cr;
            if (y < 0.0 && dt > 0.0 && -y <= 1e-11 * dt) {
                if (turn_of(y, dt) == 0.0) { *pa = -1.0; return 0.0; }
            }
            if (above(y, dt, limit)) continue;  /* beyond the limit: not the answer */
            double p = pseudo_angle(y, dt);
            if (p < best) { best = p; by = y; bx = dt; }
        }
    }
    if (best > 4.0 || best > limit) return TWO_PI;
    *pa = best;
    return turn_of(by, bx);
}

/* The pseudo-angle a contact must not exceed to shorten a minimum turn of ang [rad]: that of
   ang plus a guard band of 1e-9 rad (a pseudo-angle grows by at least half a radian per
   radian, so the band covers the rounding of both); 5 (no bound) when ang + 1e-9 >= 2 pi. */
static double pseudo_limit(double ang) {
    if (!(ang + 1e-9 < TWO_PI)) return 5.0;
    return pseudo_angle(sin(ang + 1e-9), cos(ang + 1e-9)) + 1e-9;
}

/* The angular sector of the polygon seen from c, for points turning with sign (clockwise for
   sign > 0): *ux, *uy the leading vertex U (relative to c; the first direction of the sector
   a turning point meets) and *p_in the pseudo-angle of the turn from the trailing vertex W to
   U, less a guard band: a point whose turn to U is above *p_in lies inside the sector. Every
   point of the polygon is seen within the sector, so a point's first contact needs at least
   its turn to U when that is below *p_in. Returns 0 (no sector) when c is not outside the
   polygon (lo2 = 0). g is the polygon about c (edges_about). */
static int sector_about(long E, const edge *g, double sign, double lo2, double *ux,
                        double *uy, double *p_in) {
    if (!(lo2 > 0.0)) return 0;
    long u = -1, w = -1;
    for (long i = 0; i < E; ++i) {
        int lead = 1, trail = 1;
        for (long j = 0; j < E; ++j) {
            double cr = g[i].acx * g[j].acy - g[i].acy * g[j].acx;  /* > 0: j ccw of i */
            if (sign * cr > 0.0) lead = 0;
            if (sign * cr < 0.0) trail = 0;
        }
        if (lead && u < 0) u = i;
        if (trail && w < 0) w = i;
    }
    if (u < 0 || w < 0) return 0;
    *ux = g[u].acx; *uy = g[u].acy;
    double cr = g[w].acx * g[u].acy - g[w].acy * g[u].acx;
    double dt = g[w].acx * g[u].acx + g[w].acy * g[u].acy;
    *p_in = pseudo_angle(sign > 0.0 ? -cr : cr, dt) - 1e-9;
    return 1;
}

/* Travel [m] along +x before (x, y) meets an edge; INFINITY if never. */
static double straight(long E, const double *a, double x, double y) {
    double best = INFINITY;
    for (long e = 0; e < E; ++e) {
        long f = (e + 1) % E;
        double ex = a[2 * f] - a[2 * e], ey = a[2 * f + 1] - a[2 * e + 1];
        double t = (y - a[2 * e + 1]) / ey;
        if (!(isfinite(t) && t >= 0.0 && t <= 1.0)) continue;
        double s = x - (a[2 * e] + t * ex);
        if (s >= -1e-12) {
            s = s > 0.0 ? s : 0.0;
            if (s < best) best = s;
        }
    }
    return best;
}

static int by_bound(const void *p, const void *q) {
    double x = ((const double *)p)[0], y = ((const double *)q)[0];
    return (x > y) - (x < y);
}

/* The path length [m] along the arc of curvature 1 / cy (|k| = ak, sign its sign) before the
   polygon (g: its edges about the centre (0, cy), lo2 and hi2 its annulus, guarded) touches
   one of the n points s (rows (|P| - R, x, y) by increasing bound), capped at L. Points are
   visited by their bound |P| - R (none can be touched earlier) while it is below the smallest
   distance found and below |cy| + hi - R (beyond, the point's circle about the centre lies
   outside the annulus). A point is skipped, exactly, when its circle misses the annulus or
   when its turn to the polygon's angular sector (sector_about) exceeds the smallest contact
   turn found (pseudo-angles, guarded); a contact is converted to an angle only when it can
   shorten that turn (rotation's limit). So the minimum is that of every point, whatever the
   order: the point *hint (the one that bound the previous arc of the batch, a neighbour in
   the window) is swept first, so that the bound starts near the minimum; *hint receives the
   point that bound this arc. */
static double arc_min(long n, const double *s, long E, const edge *g, double cy, double ak,
                      double sign, double lo2, double hi2, double R, double L, long *hint) {
    double d = L, ux = 0.0, uy = 0.0, p_in = 0.0;
    double reach = (fabs(cy) + sqrt(hi2) - R) * (1.0 + 1e-9) + 1e-9;
    int cone = sector_about(E, g, sign, lo2, &ux, &uy, &p_in);
    double limit = pseudo_limit(d * ak);
    long first = *hint >= 0 && *hint < n ? *hint : -1, best = -1;
    for (long j = first < 0 ? 0 : -1; j < n; ++j) {
        long m = j < 0 ? first : j;
        if (j >= 0 && !(s[3 * m] < d && s[3 * m] < reach)) break;
        if (m == first && j >= 0) continue;
        double qx = s[3 * m + 1], qy = s[3 * m + 2] - cy;
        double rho2 = qx * qx + qy * qy;
        if (rho2 > hi2 || rho2 < lo2) continue;
        if (cone) {
            double cr = qx * uy - qy * ux, dt = qx * ux + qy * uy, gy = sign > 0.0 ? -cr : cr;
            if (above(gy, dt, limit) && !above(gy, dt, p_in)) continue;
        }
        double pa, ang = rotation(E, g, qx, qy, sign, limit, &pa);
        if (ang < TWO_PI) {
            double e = ang / ak;
            if (e < d) {
                d = e;
                best = m;
                limit = pa < 0.0 ? -1.0 : pa + 1e-9;
            }
        }
    }
    if (best >= 0) *hint = best;
    return d;
}

/* The M points (row-major (M, 2)) as rows (|P| - R, x, y) by increasing bound into s (3 M):
   R is the polygon's circumradius, so a point P cannot be touched before the reference point
   has travelled |P| - R. Returns M, or -1 when a point is inside the polygon. */
long mobo_polygon_prepare(long M, const double *pts, long E, const double *a, double R,
                          double *s) {
    for (long m = 0; m < M; ++m) {
        if (polygon_contains(E, a, pts[2 * m], pts[2 * m + 1])) return -1;
    }
    for (long m = 0; m < M; ++m) {
        double x = pts[2 * m], y = pts[2 * m + 1];
        s[3 * m] = sqrt(x * x + y * y) - R; s[3 * m + 1] = x; s[3 * m + 2] = y;
    }
    qsort(s, (size_t)M, 3 * sizeof(double), by_bound);
    return M;
}

/* out[i]: path length of the reference point along the arc of (v[i], w[i]) before the
   polygon touches one of the n points s (mobo_polygon_prepare's rows: none inside), capped
   at L; rows with v <= 0 get L (the caller handles turning in place). Points are visited by
   their bound and the scan stops once it reaches the smallest distance found (arc_min; the
   straight distance likewise). Returns 0, or -1 out of memory. */
int mobo_polygon_sweep(long K, const double *v, const double *w, long n, const double *s,
                       long E, const double *a, double R, double L, double *out) {
    edge *g = (edge *)malloc(sizeof(edge) * (E > 0 ? E : 1));
    if (g == NULL) return -1;
    double line = -1.0;  /* the straight distance, computed once */
    long hint = -1;  /* the point that bound the last arc: swept first */
    for (long i = 0; i < K; ++i) {
        if (!(v[i] > 0.0)) { out[i] = L; continue; }
        double k = w[i] / v[i];
        if (fabs(k) < STRAIGHT_KAPPA) {
            if (line < 0.0) {
                line = L;
                for (long m = 0; m < n && s[3 * m] < line; ++m) {
                    double d = straight(E, a, s[3 * m + 1], s[3 * m + 2]);
                    if (d < line) line = d;
                }
            }
            out[i] = line;
            continue;
        }
        double cy = 1.0 / k, ak = fabs(k), sign = k > 0.0 ? 1.0 : -1.0, lo2, hi2;
        edges_about(E, a, 0.0, cy, g, &lo2, &hi2);
        hi2 *= 1.0 + 1e-9;
        lo2 *= 1.0 - 1e-9;
        out[i] = arc_min(n, s, E, g, cy, ak, sign, lo2, hi2, R, L, &hint);
    }
    free(g);
    return 0;
}

/* mobo_polygon_prepare then mobo_polygon_sweep: returns 1 (and out = 0) when a point is
   inside the polygon, 0 otherwise, -1 out of memory. */
int mobo_polygon_distance(long K, const double *v, const double *w, long M, const double *pts,
                          long E, const double *a, double R, double L, double *out) {
    double *s = (double *)malloc(sizeof(double) * 3 * (M > 0 ? M : 1));
    if (s == NULL) return -1;
    if (mobo_polygon_prepare(M, pts, E, a, R, s) < 0) {
        for (long i = 0; i < K; ++i) out[i] = 0.0;
        free(s);
        return 1;
    }
    int r = mobo_polygon_sweep(K, v, w, M, s, E, a, R, L, out);
    free(s);
    return r;
}

/* The rotation [rad] in place (sign of direction) before the polygon meets a point (2 pi if
   none); out[0] receives it. Returns 1 (and out = 0) when a point is inside the polygon, -1
   out of memory, else 0. */
int mobo_polygon_turn(long M, const double *pts, long E, const double *a, double direction,
                      double *out) {
    for (long m = 0; m < M; ++m) {
        if (polygon_contains(E, a, pts[2 * m], pts[2 * m + 1])) { out[0] = 0.0; return 1; }
    }
    edge *g = (edge *)malloc(sizeof(edge) * (E > 0 ? E : 1));
    if (g == NULL) return -1;
    double lo2, hi2, best = TWO_PI, sign = direction > 0.0 ? 1.0 : -1.0;
    edges_about(E, a, 0.0, 0.0, g, &lo2, &hi2);
    for (long m = 0; m < M; ++m) {
        double qx = pts[2 * m], qy = pts[2 * m + 1];
        double rho2 = qx * qx + qy * qy;
        if (rho2 > hi2 * (1.0 + 1e-9)) continue;
        double pa, ang = rotation(E, g, qx, qy, sign, 5.0, &pa);
        if (ang < best) best = ang;
    }
    out[0] = best;
    free(g);
    return 0;
}

/* inside[m] = 1 when point m (row-major (M, 2)) lies inside or on the polygon (the cross
   products of Polygon.contains, the same tolerance), else 0. */
void mobo_polygon_inside(long M, const double *pts, long E, const double *a,
                         unsigned char *inside) {
    for (long m = 0; m < M; ++m) inside[m] = (unsigned char)polygon_contains(E, a, pts[2 * m],
                                                                           pts[2 * m + 1]);
}
"""


DIJKSTRA_SOURCE = r"""
#include <math.h>
#include <stdlib.h>

/* A binary min-heap of (dist, index) entries ordered as Python orders the tuples: by dist,
   ties by the smaller index. A vertex is pushed again only with a strictly smaller dist, so
   no two entries are equal and any correct heap pops them in the same order as heapq. */
typedef struct { double d; long i; } entry;

static int less(entry a, entry b) { return a.d < b.d || (a.d == b.d && a.i < b.i); }

static void sift_up(entry *h, long n) {
    entry x = h[n];
    while (n > 0) {
        long p = (n - 1) / 2;
        if (!less(x, h[p])) break;
        h[n] = h[p];
        n = p;
    }
    h[n] = x;
}

static void sift_down(entry *h, long n) {
    entry x = h[0];
    long k = 0;
    for (;;) {
        long c = 2 * k + 1;
        if (c >= n) break;
        if (c + 1 < n && less(h[c + 1], h[c])) ++c;
        if (!less(h[c], x)) break;
        h[k] = h[c];
        k = c;
    }
    h[k] = x;
}

/* Dijkstra from the flat index src over an (nx, ny) row-major grid of step costs (inf:
   blocked); see mobo/guide.py, CostToGo._dijkstra_python (same loop, same order of
   operations). Moves m = 0..7 are (di[m], dj[m]) with edge factor half[m]; the cost of a
   move u -> v is half * (step[u] + step[v]). cut = 0 skips a diagonal move when either
   orthogonal neighbour is blocked. dist (nx * ny) receives the result. */
int mobo_dijkstra(long nx, long ny, const double *step, long src, const long *di,
                  const long *dj, const double *half, int cut, double *dist) {
    long n = nx * ny, cap = 1024, size = 0;
    entry *h = (entry *)malloc(sizeof(entry) * cap);
    if (h == NULL) return -1;
    for (long k = 0; k < n; ++k) dist[k] = INFINITY;
    dist[src] = 0.0;
    h[size].d = 0.0; h[size].i = src; ++size;
    while (size > 0) {
        entry top = h[0];
        --size;
        if (size > 0) { h[0] = h[size]; sift_down(h, size); }
        double d = top.d;
        long u = top.i;
        if (d > dist[u]) continue;
        long i = u / ny, j = u % ny;
        double su = step[u];
        for (int m = 0; m < 8; ++m) {
            long a = i + di[m], b = j + dj[m];
            if (a < 0 || a >= nx || b < 0 || b >= ny) continue;
            long v = a * ny + b;
            double sv = step[v];
            if (sv == INFINITY) continue;
            if (!cut && di[m] != 0 && dj[m] != 0
                && (step[a * ny + j] == INFINITY || step[i * ny + b] == INFINITY)) continue;
            double nd = d + half[m] * (su + sv);
            if (nd < dist[v]) {
                dist[v] = nd;
                if (size == cap) {
                    entry *g = (entry *)realloc(h, sizeof(entry) * 2 * cap);
                    if (g == NULL) { free(h); return -1; }
                    h = g;
                    cap *= 2;
                }
                h[size].d = nd; h[size].i = v;
                sift_up(h, size);
                ++size;
            }
        }
    }
    free(h);
    return 0;
}
"""


def cache_dir(kind: str, option: str | os.PathLike[str] | None = None) -> Path:
    """Directory of compiled libraries of one kind (``"native"``, ``"compiled"``).

    ``option`` is an explicit directory from a Python caller; otherwise
    ``$MOBO_CACHE/<kind>`` (default ``~/.cache/mobo/<kind>``). Never from a data file.
    """
    if option is not None:
        return Path(option)
    base = os.environ.get("MOBO_CACHE")
    return (Path(base) if base else Path.home() / ".cache" / "mobo") / kind


#: Suffix of the digest file written next to each built library.
DIGEST_SUFFIX = ".sha256"


def digest_path(lib: Path) -> Path:
    """The sidecar file holding the SHA-256 of ``lib`` as built (``<lib>.sha256``)."""
    return lib.with_name(lib.name + DIGEST_SUFFIX)


def file_digest(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_private(path: Path, what: str) -> None:
    """Refuse ``path`` unless it is owned by this user and not writable by group or others.

    A library another user can write (or plant in a directory they can write) would run
    its code in this process when loaded, so the cache directory, each library and its
    digest file must be private (``chmod go-w`` fixes a directory created with a lax umask).

    Raises:
        SolverError: naming the path and what is wrong with it.

    """
    st = os.stat(path)
    uid = os.geteuid() if hasattr(os, "geteuid") else None
    if uid is not None and st.st_uid != uid:
        raise SolverError(f"refusing {what} {path}: owned by uid {st.st_uid}, not by this user "
                          f"(uid {uid}); set $MOBO_CACHE to a directory of your own")
    if st.st_mode & 0o022:
        raise SolverError(f"refusing {what} {path}: writable by group or others (mode "
                          f"{stat.filemode(st.st_mode)}); chmod go-w it or set $MOBO_CACHE")


def verified(lib: Path) -> bool:
    """Whether ``lib`` exists, is private and matches the digest recorded when it was built.

    Raises:
        SolverError: ``lib`` or its digest file is not private (:func:`check_private`).

    """
    side = digest_path(lib)
    if not (lib.is_file() and side.is_file()):
        return False
    check_private(lib, "library")
    check_private(side, "digest file")
    return side.read_text().strip() == file_digest(lib)


def compile_library(source: str, name: str, compiler: str | None, flags: tuple[str, ...],
                    directory: Path, key_extra: str = "") -> tuple[Path, bool]:
    """Compile C ``source`` into a shared library cached by content hash, verified on reuse.

    The library is built in a private temporary directory inside ``directory``, its SHA-256
    is written to a sidecar file (:func:`digest_path`) and both are moved into place
    atomically. A cached library is reused only if ``directory``, the library and the
    sidecar are owned by this user and not group/world-writable (:func:`check_private`)
    and the library's digest matches the sidecar; a mismatch or a missing sidecar (a
    planted, truncated or foreign file) is rebuilt over it. docs/performance.md,
    "Cached native code".

    Args:
        source: C source text.
        name: library name prefix.
        compiler: C compiler command; ``None``: ``$CC`` or ``gcc``. A Python caller's
            argument or the environment, never a value read from a data file.
        flags: compiler flags (``-fPIC -shared`` are added).
        directory: cache directory (created private, mode 0700, if missing).
        key_extra: more text that must change the cache key (e.g. a library version).

    Returns:
        (path of the library, whether it was built now (False: loaded from the cache)).

    Raises:
        SolverError: no compiler, a failed compilation, or a cache directory or file that
            is not private.

    """
    cc = compiler or os.environ.get("CC") or "gcc"
    if shutil.which(cc) is None:
        raise SolverError(f"C compiler {cc!r} not found (set $CC)")
    cmd = [cc, *flags, "-fPIC", "-shared"]
    key = "\0".join([source, " ".join(cmd), key_extra])
    lib = directory / f"{name}-{hashlib.sha256(key.encode()).hexdigest()[:20]}.so"
    directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    check_private(directory, "cache directory")
    if verified(lib):
        return lib, False
    with tempfile.TemporaryDirectory(dir=directory) as tmp:  # mode 0700
        src = Path(tmp) / f"{name}.c"
        src.write_text(source)
        out = Path(tmp) / lib.name
        r = subprocess.run([*cmd, str(src), "-o", str(out), "-lm"], capture_output=True,
                           text=True, check=False)
        if r.returncode != 0:
            raise SolverError(f"{cc} failed to compile {name}: {r.stderr.strip()[:400]}")
        os.chmod(out, 0o755)
        side = Path(tmp) / digest_path(lib).name
        side.write_text(file_digest(out) + "\n")
        os.chmod(side, 0o644)
        # atomic: concurrent builders and loaders never see a partial file; a loader that
        # sees the new digest next to an old library finds a mismatch and rebuilds
        os.replace(side, digest_path(lib))
        os.replace(out, lib)
    return lib, True


_lock = threading.Lock()
_state: dict[str, Any] = {}


def enabled() -> bool:
    """Whether native kernels are allowed (``MOBO_NATIVE`` is not ``0``/``false``/``no``)."""
    return os.environ.get("MOBO_NATIVE", "1").strip().lower() not in ("0", "false", "no", "off")


def _kernel(key: str, source: str, name: str, symbol: str, argtypes: list[Any]) -> Any:
    """Build (or load from the cache) one C function once per process, or ``None``.

    ``_state[key]`` holds the ctypes function (``None`` after a failed build, whose message
    is kept in ``_state[key + "_error"]`` and reported by :func:`status`).
    """
    if not enabled():
        return None
    fn = _state.get(key)
    if fn is not None or f"{key}_error" in _state:
        return fn
    with _lock:
        if key in _state or f"{key}_error" in _state:
            return _state.get(key)
        try:
            path, _ = compile_library(source, name, None, FLAGS, cache_dir("native"))
            f = getattr(ctypes.CDLL(str(path)), symbol)
            f.argtypes = argtypes
            f.restype = ctypes.c_int
            _state[key] = f
        except (SolverError, OSError) as e:
            _state[f"{key}_error"] = str(e)
            _state[key] = None
    return _state[key]


def arc_kernel() -> Any:
    """The compiled ``mobo_arc_distance`` function, or ``None`` (disabled or no compiler).

    Built (or loaded from the cache) once per process; a failed build is remembered and
    reported once by :func:`status`.
    """
    p = ctypes.c_void_p
    return _kernel("arc", ARC_SOURCE, "mobo_arc", "mobo_arc_distance",
                   [ctypes.c_long, p, p, ctypes.c_long, p, ctypes.c_double, ctypes.c_double, p])


def status() -> str:
    """One line for diagnostics: which implementation ``arc_distance`` uses."""
    if not enabled():
        return "numpy (MOBO_NATIVE=0)"
    fn = arc_kernel()
    return "native C kernel" if fn is not None else f"numpy ({_state.get('arc_error')})"


def arc_distance(v: np.ndarray, omega: np.ndarray, pts: np.ndarray, radius: float,
                 max_range: float) -> np.ndarray | None:
    """Native arc distance for flat float64 ``v``, ``omega`` (K,) and ``pts`` (M, 2).

    Returns:
        (K,) distances, or ``None`` when the kernel is unavailable.

    """
    fn = arc_kernel()
    if fn is None:
        return None
    v = np.ascontiguousarray(v, dtype=np.float64)
    omega = np.ascontiguousarray(omega, dtype=np.float64)
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    out = np.empty(v.shape[0])
    if fn(v.shape[0], v.ctypes.data, omega.ctypes.data, pts.shape[0], pts.ctypes.data,
          float(radius), float(max_range), out.ctypes.data) != 0:
        raise MemoryError("mobo_arc_distance: out of memory")
    return out


#: The polygon kernels: Python name -> (C symbol, argument types).
_POLYGON_FNS: dict[str, tuple[str, list[Any]]] = {
    "distance": ("mobo_polygon_distance", [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p,
                                           ctypes.c_long, ctypes.c_void_p, ctypes.c_long,
                                           ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_void_p]),
    "prepare": ("mobo_polygon_prepare", [ctypes.c_long, ctypes.c_void_p, ctypes.c_long,
                                         ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p]),
    "sweep": ("mobo_polygon_sweep", [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p,
                                     ctypes.c_long, ctypes.c_void_p, ctypes.c_long,
                                     ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                     ctypes.c_void_p]),
    "turn": ("mobo_polygon_turn", [ctypes.c_long, ctypes.c_void_p, ctypes.c_long,
                                   ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p]),
    "inside": ("mobo_polygon_inside", [ctypes.c_long, ctypes.c_void_p, ctypes.c_long,
                                       ctypes.c_void_p, ctypes.c_void_p]),
}


def polygon_kernels() -> dict[str, Any] | None:
    """The compiled polygon functions by name (:data:`_POLYGON_FNS`), or ``None``.

    Built (or loaded from the cache) once per process, like :func:`arc_kernel`; a failed
    build is remembered (``_state["polygon_error"]``).
    """
    fns = _state.get("polygon_fns")
    if fns is not None and enabled():
        return fns
    out = {}
    for name, (symbol, argtypes) in _POLYGON_FNS.items():
        key = "polygon" if name == "distance" else f"polygon_{name}"
        fn = _kernel(key, POLYGON_SOURCE, "mobo_polygon", symbol, argtypes)
        if fn is None:
            return None
        out[name] = fn
    out["prepare"].restype = ctypes.c_long
    _state["polygon_fns"] = out
    return out


def polygon_distance(v: np.ndarray, omega: np.ndarray, pts: np.ndarray, vertices: np.ndarray,
                     circumradius: float, max_range: float) -> np.ndarray | None:
    """Native sweep of a convex polygon along arcs (``Polygon.arc_distance``).

    :func:`polygon_prepare` then :func:`polygon_sweep`.

    Args:
        v: flat speeds (K,) [m/s].
        omega: flat turn rates (K,) [rad/s].
        pts: obstacle points (M, 2) [m].
        vertices: the polygon (E, 2) [m], counter-clockwise.
        circumradius: its largest vertex distance from the origin [m].
        max_range: cap [m].

    Returns:
        (K,) distances (rows with v <= 0: ``max_range``, or 0 when a point is inside the
        polygon), or ``None`` when the kernel is unavailable.

    """
    rows = polygon_prepare(pts, vertices, circumradius)
    if rows is None:
        return None
    return polygon_sweep(v, omega, rows, vertices, circumradius, max_range)


def polygon_prepare(pts: np.ndarray, vertices: np.ndarray,
                    circumradius: float) -> np.ndarray | None:
    """The points as the sweep takes them: rows (|P| - R, x, y) by increasing bound.

    Args:
        pts: obstacle points (M, 2) [m].
        vertices: the polygon (E, 2) [m], counter-clockwise.
        circumradius: its largest vertex distance R from the origin [m].

    Returns:
        (M, 3) rows, or an array of shape (1, 0) when a point is inside the polygon (every
        distance is then 0); ``None`` when the kernel is unavailable.

    """
    fns = polygon_kernels()
    if fns is None:
        return None
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    a = np.ascontiguousarray(vertices, dtype=np.float64)
    rows = np.empty((pts.shape[0], 3))
    if fns["prepare"](pts.shape[0], pts.ctypes.data, a.shape[0], a.ctypes.data,
                      float(circumradius), rows.ctypes.data) < 0:
        return np.empty((1, 0))
    return rows


def polygon_sweep(v: np.ndarray, omega: np.ndarray, rows: np.ndarray, vertices: np.ndarray,
                  circumradius: float, max_range: float) -> np.ndarray | None:
    """Native sweep along arcs through :func:`polygon_prepare`'s rows (see there).

    Returns:
        (K,) distances [m] (rows with v <= 0: ``max_range``; all 0 when a point is inside),
        or ``None`` when the kernel is unavailable (e.g. ``MOBO_NATIVE=0`` since the rows were
        prepared).

    Raises:
        MemoryError: the kernel could not allocate its scratch.

    """
    fns = polygon_kernels()
    if fns is None:
        return None
    v = np.ascontiguousarray(v, dtype=np.float64)
    if rows.shape[1] == 0:
        return np.zeros(v.shape[0])
    omega = np.ascontiguousarray(omega, dtype=np.float64)
    a = np.ascontiguousarray(vertices, dtype=np.float64)
    out = np.empty(v.shape[0])
    if fns["sweep"](v.shape[0], v.ctypes.data, omega.ctypes.data, rows.shape[0],
                    rows.ctypes.data, a.shape[0], a.ctypes.data, float(circumradius),
                    float(max_range), out.ctypes.data) < 0:
        raise MemoryError("mobo_polygon_sweep: out of memory")
    return out


def polygon_turn(pts: np.ndarray, vertices: np.ndarray, direction: float) -> float | None:
    """Native rotation [rad] in place before the polygon meets a point (``2 pi``: none).

    0 when a point is inside (or on) the polygon; ``None`` when the kernel is unavailable.
    """
    fns = polygon_kernels()
    if fns is None:
        return None
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    a = np.ascontiguousarray(vertices, dtype=np.float64)
    out = np.empty(1)
    if fns["turn"](pts.shape[0], pts.ctypes.data, a.shape[0], a.ctypes.data, float(direction),
              out.ctypes.data) < 0:
        raise MemoryError("mobo_polygon_turn: out of memory")
    return float(out[0])


def polygon_inside(pts: np.ndarray, vertices: np.ndarray) -> np.ndarray | None:
    """Which points (M, 2) [m] lie inside or on the polygon (``Polygon.contains``), or ``None``.

    ``None`` when the kernel is unavailable.
    """
    fns = polygon_kernels()
    if fns is None:
        return None
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    a = np.ascontiguousarray(vertices, dtype=np.float64)
    out = np.empty(pts.shape[0], np.uint8)
    fns["inside"](pts.shape[0], pts.ctypes.data, a.shape[0], a.ctypes.data, out.ctypes.data)
    return out.view(np.bool_)


def dijkstra_kernel() -> Any:
    """The compiled ``mobo_dijkstra`` function, or ``None`` (disabled or no compiler).

    Built (or loaded from the cache) once per process, like :func:`arc_kernel`; a failed
    build is remembered (``_state["dijkstra_error"]``).
    """
    p = ctypes.c_void_p
    return _kernel("dijkstra", DIJKSTRA_SOURCE, "mobo_dijkstra", "mobo_dijkstra",
                   [ctypes.c_long, ctypes.c_long, p, ctypes.c_long, p, p, p, ctypes.c_int, p])


def dijkstra(step: np.ndarray, source: int, moves: np.ndarray, halves: np.ndarray,
             corner_cutting: bool) -> np.ndarray | None:
    """Native cost-to-go field of :class:`mobo.sim.guide.CostToGo` (Dijkstra from one cell).

    Args:
        step: (nx, ny) step cost of each cell (``inf``: blocked).
        source: flat (row-major) index of the source cell.
        moves: (8, 2) integer moves (di, dj), in the order the neighbours are relaxed.
        halves: (8,) edge factor of each move (half its length [m]); the cost of a move
            u -> v is ``half * (step[u] + step[v])``.
        corner_cutting: allow a diagonal move past a blocked orthogonal neighbour.

    Returns:
        (nx, ny) cost-to-go (``inf``: unreachable), or ``None`` when the kernel is
        unavailable.

    Raises:
        MemoryError: the kernel could not allocate its heap.

    """
    fn = dijkstra_kernel()
    if fn is None:
        return None
    step = np.ascontiguousarray(step, dtype=np.float64)
    nx, ny = step.shape
    mv = np.ascontiguousarray(moves, dtype=np.int64).reshape(8, 2)
    di = np.ascontiguousarray(mv[:, 0], dtype=ctypes.c_long)
    dj = np.ascontiguousarray(mv[:, 1], dtype=ctypes.c_long)
    hv = np.ascontiguousarray(halves, dtype=np.float64).reshape(8)
    out = np.empty((nx, ny))
    if fn(nx, ny, step.ctypes.data, int(source), di.ctypes.data, dj.ctypes.data,
          hv.ctypes.data, int(bool(corner_cutting)), out.ctypes.data) != 0:
        raise MemoryError("mobo_dijkstra: out of memory")
    return out

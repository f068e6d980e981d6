"""The compiled step of the motion estimate (numba, optional): one joint sample of
:meth:`hexrun.detect.motion.MotionEstimate.update` (the feet's heights, the window's rigid
fit and each leg's allowance) in one call instead of a few hundred Python operations. The
arithmetic is the reference's (plain floats, :mod:`hexrun.detect.contacts` and
:mod:`hexrun.detect.motion`), operation by operation and in its order, so the heights, the
twist and the widening agree with it to rounding and the decisions are the same
(tests/test_motion.py). Plain Python here (no numba import): :func:`hexrun.kernels.compiled`
compiles it in place.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("_mean", "motion_step")
"""The functions :func:`hexrun.kernels.compiled` compiles."""

# indices of the float state ``fs`` and the integer state ``ns``
T_FIT, STANCE, N_FLOAT = 0, 1, 2
COUNT, BASE, FRESH, KNOWN, VERSION, N_INT = 0, 1, 2, 3, 4, 5


def motion_step(t: float, tips: np.ndarray, roll: float, pitch: float, on_tol: float,
                off_tol: float, window: float, outlier: float, cycle_stance: float,
                centres: np.ndarray, reach: np.ndarray, fs: np.ndarray, ns: np.ndarray,
                ring_t: np.ndarray, ring_xy: np.ndarray, down: np.ndarray, low: np.ndarray,
                height: np.ndarray, was_down: np.ndarray, since: np.ndarray,
                low_since: np.ndarray, held: np.ndarray, current: np.ndarray,
                foothold: np.ndarray, travel: np.ndarray, widening: np.ndarray,
                twist: np.ndarray, landed: np.ndarray, feet: np.ndarray) -> None:
    """One sample at ``t`` [s] of tips (L, 3) in B [m], B tilted by ``roll``, ``pitch``
    [rad]; updates every state array in place (``landed``, ``feet``: scratch)."""
    n = tips.shape[0]
    ring = ring_t.shape[0]
    # ---- the feet's heights (HeightContacts.update)
    if not (math.isfinite(roll) and math.isfinite(pitch)):
        roll = 0.0
        pitch = 0.0
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    zl = np.empty(n)
    for i in range(n):
        zl[i] = -sp * tips[i, 0] + cp * sr * tips[i, 1] + cp * cr * tips[i, 2]
    s = np.sort(zl)
    ref = (s[0] + s[1] + s[2]) / 3.0
    k = 0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(n):
        if zl[i] - ref <= on_tol:
            mx += tips[i, 0]
            my += tips[i, 1]
            mz += tips[i, 2]
            k += 1
    plane = False
    a = 0.0
    b = 0.0
    c = 0.0
    if k >= 3:
        mx, my, mz = mx / k, my / k, mz / k
        sxx = syy = sxy = sxz = syz = 0.0
        for i in range(n):
            if zl[i] - ref <= on_tol:
                dx, dy, dz = tips[i, 0] - mx, tips[i, 1] - my, tips[i, 2] - mz
                sxx += dx * dx
                syy += dy * dy
                sxy += dx * dy
                sxz += dx * dz
                syz += dy * dz
        det = sxx * syy - sxy * sxy
        if det > 1e-3 * max(sxx, syy) ** 2:
            a = (sxz * syy - syz * sxy) / det
            b = (syz * sxx - sxz * sxy) / det
            c = mz - a * mx - b * my
            plane = True
    fresh = ns[FRESH] != 0
    for i in range(n):
        h = tips[i, 2] - (a * tips[i, 0] + b * tips[i, 1] + c) if plane else zl[i] - ref
        down[i] = h <= on_tol or (not fresh and down[i] and h < off_tol)
        low[i] = down[i] and h <= on_tol
        height[i] = h
    ns[FRESH] = 0
    # ---- stances, landings and lift-offs (MotionEstimate.update)
    for i in range(n):
        landed[i] = down[i] and not was_down[i]
        if not low[i]:
            low_since[i] = math.inf
        elif low_since[i] == math.inf:
            low_since[i] = t
        if landed[i]:
            since[i] = t
        elif was_down[i] and not down[i]:
            length = t - since[i]
            if math.isfinite(length):
                fs[STANCE] = min(max(length, 0.5 * cycle_stance), 4.0 * cycle_stance)
            held[i, 0], held[i, 1] = current[i, 0], current[i, 1]
            current[i, 0] = 0.0
            current[i, 1] = 0.0
            since[i] = math.inf
        was_down[i] = down[i]
    slot = ns[COUNT] % ring
    ring_t[slot] = t
    for i in range(n):
        ring_xy[slot, i, 0] = tips[i, 0]
        ring_xy[slot, i, 1] = tips[i, 1]
    ns[COUNT] += 1
    # ---- the window's fit (MotionEstimate._fit)
    newest = ns[COUNT] - 1
    base = max(ns[BASE], newest - ring + 1)
    while base < newest and t - ring_t[(base + 1) % ring] >= window:
        base += 1
    ns[BASE] = base
    k0 = base % ring
    if base >= newest or t - ring_t[k0] < window:
        return
    t0 = ring_t[k0]
    m = 0
    for i in range(n):
        if low[i] and low_since[i] <= t0:
            feet[m] = i
            m += 1
    if m < 3:
        return
    while True:
        px = np.empty(m)
        py = np.empty(m)
        dx = np.empty(m)
        dy = np.empty(m)
        for q in range(m):
            i = feet[q]
            px[q] = (ring_xy[k0, i, 0] + ring_xy[slot, i, 0]) / 2
            py[q] = (ring_xy[k0, i, 1] + ring_xy[slot, i, 1]) / 2
            dx[q] = ring_xy[slot, i, 0] - ring_xy[k0, i, 0]
            dy[q] = ring_xy[slot, i, 1] - ring_xy[k0, i, 1]
        mpx, mpy, mdx, mdy = _mean(px), _mean(py), _mean(dx), _mean(dy)
        num = den = 0.0
        for q in range(m):
            rx, ry = px[q] - mpx, py[q] - mpy
            num += rx * (dy[q] - mdy) - ry * (dx[q] - mdx)
            den += rx * rx + ry * ry
        w = num / den if den > 0 else 0.0
        ax, ay = mdx + w * mpy, mdy - w * mpx
        worst = 0
        worst_miss = -1.0
        for q in range(m):
            miss = math.hypot(dx[q] - ax + w * py[q], dy[q] - ay - w * px[q])
            if miss > worst_miss:
                worst, worst_miss = q, miss
        if worst_miss <= outlier:
            break
        if m <= 3:  # no rigid motion explains three of them: no twist
            return
        for q in range(worst, m - 1):
            feet[q] = feet[q + 1]
        m -= 1
    dt = t - t0
    twist[0], twist[1], twist[2] = ax / dt, ay / dt, w / dt
    ns[KNOWN] = 1
    # ---- each leg's allowance
    vx, vy, wz = twist[0], twist[1], twist[2]
    half = 0.5 * fs[STANCE]
    step = t - fs[T_FIT] if math.isfinite(fs[T_FIT]) else 0.0
    fs[T_FIT] = t
    changed = False
    for i in range(n):
        cx, cy = centres[i, 0], centres[i, 1]
        for j in range(2):
            speed = abs(vx - wz * cy) if j == 0 else abs(vy + wz * cx)
            if landed[i]:
                foothold[i, j], travel[i, j] = speed * half, 0.0
            travel[i, j] += speed * step
            bound = max(foothold[i, j], travel[i, j] - foothold[i, j]) if down[i] \
                else speed * half
            current[i, j] = max(current[i, j], bound - reach[i, j])
            value = max(held[i, j], current[i, j])
            if value != widening[i, j]:
                widening[i, j] = value
                changed = True
    if changed:
        ns[VERSION] += 1


def _mean(v: np.ndarray) -> float:
    """The mean of ``v``, summed in order (as Python's ``sum``)."""
    total = 0.0
    for x in v:
        total += x
    return total / len(v)

"""Compiled inner loops of registration (numba): transform a model's points, count eq. 7.

Everything here works on flat arrays so that numba compiles it once (``cache=True`` keeps the
machine code beside the module, so later runs start at once).

Conventions (``poolcap.body``): a segment's local frame has its proximal joint at the origin and
its axis along +u; a local point ``q`` at absolute angle ``theta`` lands at
``J + (q_u cos t + q_v sin t, -q_u sin t + q_v cos t)`` — eq. 1-3 of the thesis with the rotation
measured from the horizontal.

The objective is eq. 7, ``E = sum |f - g|``, over the valid (under-water) region. With
``cost = 1 - 2 f`` there and 0 elsewhere, ``E = |f| + sum over the model's covered pixels of cost``;
the kernels return that sum. A pixel covered twice counts once (a stamp image marks the pixels
already counted for the current candidate). The tracker's own search loops are in
:mod:`.search`; these are the shared pieces (chain, whole-pose objective, statistics).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def eval_poses(cost, stamp, tag, pts, off, parent, joint_off, order, poses, out):
    """Full objective (minus the constant |f|) for each pose row ``(root_u, root_v, theta...)``.

    Used by the population searches (PSO, GA), which move every parameter at once.
    """
    n = parent.shape[0]
    h, w = cost.shape
    cover = np.zeros((1, 1), np.int16)
    for i in range(poses.shape[0]):
        th = poses[i, 2:]
        J = np.zeros((n, 2))
        J[order[0], 0] = poses[i, 0]
        J[order[0], 1] = poses[i, 1]
        for k in range(1, n):
            m = order[k]
            p = parent[m]
            r = np.deg2rad(th[p])
            c = np.cos(r)
            s = np.sin(r)
            J[m, 0] = J[p, 0] + joint_off[m, 0] * c + joint_off[m, 1] * s
            J[m, 1] = J[p, 1] - joint_off[m, 0] * s + joint_off[m, 1] * c
        tag += 1
        total = 0.0
        for k in range(n):
            m = order[k]
            r = np.deg2rad(th[m])
            c = np.cos(r)
            s = np.sin(r)
            for q in range(off[m], off[m + 1]):
                u = int(np.floor(J[m, 0] + pts[q, 0] * c + pts[q, 1] * s + 0.5))
                v = int(np.floor(J[m, 1] - pts[q, 0] * s + pts[q, 1] * c + 0.5))
                if u < 0 or v < 0 or u >= w or v >= h:
                    continue
                if stamp[v, u] == tag:
                    continue
                stamp[v, u] = tag
                total += cost[v, u]
        out[i] = total
    return tag


@njit(cache=True, nogil=True)
def render_bits(bits, pts, off, theta, joints):
    """``bits`` |= 1 << segment under every point: which segments cover each pixel. Returns the
    rows written, (first, last + 1), so that a caller reusing ``bits`` clears only those."""
    h, w = bits.shape
    n = off.shape[0] - 1
    lo = h
    hi = 0
    for m in range(n):
        r = np.deg2rad(theta[m])
        c = np.cos(r)
        s = np.sin(r)
        b = np.int32(1) << m
        for q in range(off[m], off[m + 1]):
            u = int(np.floor(joints[m, 0] + pts[q, 0] * c + pts[q, 1] * s + 0.5))
            v = int(np.floor(joints[m, 1] - pts[q, 0] * s + pts[q, 1] * c + 0.5))
            if u < 0 or v < 0 or u >= w or v >= h:
                continue
            bits[v, u] |= b
            lo = min(lo, v)
            hi = max(hi, v + 1)
    return lo, max(hi, lo)


@njit(cache=True, nogil=True)
def segment_stats(sil, valid, bits, others, front, pts, off, theta, joints, out):
    """Per segment: points, points in frame and valid, of those on the silhouette, exposed (no
    segment outside its own chain neighbourhood covers them: ``others[m]`` is the bit mask of
    the segments that may hide segment m, ``bits`` from :func:`render_bits`), and exposed to the
    camera (``front[m]``: only the segments nearer the camera than m count)."""
    h, w = sil.shape
    n = off.shape[0] - 1
    for m in range(n):
        r = np.deg2rad(theta[m])
        c = np.cos(r)
        s = np.sin(r)
        tot = 0
        val = 0
        on = 0
        exp_ = 0
        vis = 0
        for q in range(off[m], off[m + 1]):
            tot += 1
            u = int(np.floor(joints[m, 0] + pts[q, 0] * c + pts[q, 1] * s + 0.5))
            v = int(np.floor(joints[m, 1] - pts[q, 0] * s + pts[q, 1] * c + 0.5))
            if u < 0 or v < 0 or u >= w or v >= h:
                continue
            if not valid[v, u]:
                continue
            val += 1
            if sil[v, u]:
                on += 1
            if (bits[v, u] & others[m]) == 0:
                exp_ += 1
            if (bits[v, u] & front[m]) == 0:
                vis += 1
        out[m, 0] = tot
        out[m, 1] = val
        out[m, 2] = on
        out[m, 3] = exp_
        out[m, 4] = vis


@njit(cache=True, nogil=True)
def chain_joints(root_uv0, root_uv1, theta, parent, joint_off, order, J):
    """Proximal joints of all segments (eq. 4-5 along the tree) into ``J`` (S, 2)."""
    J[order[0], 0] = root_uv0
    J[order[0], 1] = root_uv1
    for k in range(1, order.shape[0]):
        m = order[k]
        p = parent[m]
        r = np.deg2rad(theta[p])
        c = np.cos(r)
        s = np.sin(r)
        J[m, 0] = J[p, 0] + joint_off[m, 0] * c + joint_off[m, 1] * s
        J[m, 1] = J[p, 1] - joint_off[m, 0] * s + joint_off[m, 1] * c




@njit(cache=True, nogil=True)
def cost_map(sil, valid, out, v0, v1, u0, u1):
    """``out`` = 1 - 2 f where valid, else 0, over rows v0:v1 and columns u0:u1: eq. 7's
    per-pixel cost of covering a pixel.

    Takes the masks as uint8 views (0/1) and writes int8 as uint8 (-1 wraps to 255): one row at
    a time as slices, which the compiler vectorises (10 us for a 430 x 360 box, against 120-190
    us for three numpy passes over the strided box, and 220 us for a loop over the bools)."""
    one = np.uint8(1)
    for v in range(v0, v1):
        s = sil[v, u0:u1]
        va = valid[v, u0:u1]
        o = out[v, u0:u1]
        for u in range(s.shape[0]):
            a = va[u]
            o[u] = a - ((s[u] & a) << one)

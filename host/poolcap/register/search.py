"""The default tracker's search, compiled (numba): one sweep over the root and the chain.

See :mod:`.track` for the design. Arrays follow :class:`.rig.Rig`. ``mark`` is the stamp image
of :mod:`.kernels` folded together with the cover: a pixel covered by a segment outside the
subtree being searched holds ``BIG``, so one comparison (``mark >= tag``) skips both the pixels
already counted for this candidate and those the rest of the body covers (eq. 7 over the union).
"""

from __future__ import annotations

import numpy as np
from numba import njit

BIG = np.int32(2**31 - 1)
LIMIT_PX_PER_DEG = 200.0
PRIOR_RELATIVE = True


@njit(cache=True, nogil=True)
def _ang(du, dv):
    return np.rad2deg(np.arctan2(-dv, du))


@njit(cache=True, nogil=True)
def _turn(a, b):
    """How far a re-aimed segment turns: the plain difference of the two directions' angles.

    Across the +-180° cut of ``arctan2`` this is off by a whole turn, which puts the segment
    outside its joint limits, so that candidate is rejected and the move is left to the 1-D
    searches. Wrapping it instead was measured worse on the rendered scenes (make
    bench-register).
    """
    return a - b


@njit(cache=True, nogil=True)
def _place(J, th, members, parent, joint_off):
    for k in range(1, members.shape[0]):
        m = members[k]
        p = parent[m]
        r = np.deg2rad(th[p])
        c = np.cos(r)
        s = np.sin(r)
        J[m, 0] = J[p, 0] + joint_off[m, 0] * c + joint_off[m, 1] * s
        J[m, 1] = J[p, 1] - joint_off[m, 0] * s + joint_off[m, 1] * c


@njit(cache=True, nogil=True)
def _count(cost, mark, tag, pts, off, members, th, J, buf):
    total = 0.0
    for k in range(members.shape[0]):
        m = members[k]
        total += _count_one(cost, mark, tag, -1, pts, off, m, th[m], J[m, 0], J[m, 1], buf)
    return total


@njit(cache=True, nogil=True)
def _count_one(cost, mark, tag, skip, pts, off, m, th_m, ju, jv, buf):
    """:func:`_count` for one segment at angle ``th_m`` with its joint at (ju, jv), also skipping
    pixels marked ``skip`` (a segment counted before it in the same pose, kept across poses).

    Two passes: the points' pixel indices into ``buf`` (-1 outside the image), then the marks.
    The first has no dependence between points, so the compiler vectorises it; in one loop the
    read-and-write of ``mark`` kept it scalar (2 passes: 3.0-3.3 against 4.1-4.5 ns a point,
    the same pixels, as the arithmetic is the same)."""
    h, w = cost.shape
    r = np.deg2rad(th_m)
    c = np.cos(r)
    s = np.sin(r)
    _pixels(pts, off[m], off[m + 1], ju + 0.5, jv + 0.5, c, s, w, h, buf)
    mf = mark.reshape(-1)
    cf = cost.reshape(-1)
    total = 0.0
    for i in range(off[m + 1] - off[m]):
        q = buf[i]
        if q < 0:
            continue
        k = mf[q]
        if k >= tag or k == skip:
            continue
        mf[q] = tag
        total += cf[q]
    return total


@njit(cache=True, nogil=True)
def _pixels(pts, a, b, ju, jv, c, s, w, h, out):
    """Row-major pixel index of points a:b turned by (c, s) about the joint (ju, jv), -1 off the
    image."""
    for n in range(a, b):
        fu = ju + pts[n, 0] * c + pts[n, 1] * s
        fv = jv - pts[n, 0] * s + pts[n, 1] * c
        # the same test as int(fu) < w for fu >= 0, on the floats: a NaN point is outside
        inside = (fu >= 0.0) & (fv >= 0.0) & (fu < w) & (fv < h)
        out[n - a] = np.int32(np.int64(fv) * w + np.int64(fu)) if inside else np.int32(-1)


@njit(cache=True, nogil=True)
def scratch(off_a, off_b):
    """The index buffer :func:`_count_one` needs: the largest segment of either point set."""
    n = 1
    for off in (off_a, off_b):
        for m in range(off.shape[0] - 1):
            n = max(n, off[m + 1] - off[m])
    return np.empty(n, np.int32)


@njit(cache=True, nogil=True)
def clear_cover(cover, mark, rows, v0, v1, u0, u1):
    """Empty the cover over rows v0:v1, columns u0:u1. Only covered pixels hold a mark that
    matters (BIG); the searches' tags only grow, so an older tag left in ``mark`` reads as not yet
    counted and need not be cleared (reading the cover beats writing both arrays). Only the rows
    :func:`render` has drawn on since (``rows``) are read: scanning the whole box the searches can
    reach, eight times a frame, was 8.3 % of the tracker's time on front crawl, 2.0 % now."""
    for v in range(v0, v1):
        if rows[v] == 0:
            continue
        rows[v] = 0
        for u in range(u0, u1):
            if cover[v, u] != 0:
                cover[v, u] = 0
                mark[v, u] = 0


@njit(cache=True, nogil=True)
def render(cover, mark, rows, pts, off, members, th, J, delta):
    h, w = cover.shape
    for k in range(members.shape[0]):
        m = members[k]
        r = np.deg2rad(th[m])
        c = np.cos(r)
        s = np.sin(r)
        for n in range(off[m], off[m + 1]):
            fu = J[m, 0] + 0.5 + pts[n, 0] * c + pts[n, 1] * s
            fv = J[m, 1] + 0.5 - pts[n, 0] * s + pts[n, 1] * c
            if fu < 0.0 or fv < 0.0:
                continue
            u = int(fu)
            v = int(fv)
            if u >= w or v >= h:
                continue
            cover[v, u] += delta
            mark[v, u] = BIG if cover[v, u] > 0 else 0
            if delta > 0:
                rows[v] = 1


@njit(cache=True, nogil=True)
def prior(th, pred, lam, limited, parent, rel_min, rel_max, w0, w1, wrest, wk):
    e = 0.0
    for i in range(th.shape[0]):
        d = th[i] - pred[i]
        if PRIOR_RELATIVE and parent[i] >= 0:
            d -= th[parent[i]] - pred[parent[i]]
        e += lam * d * d
    for k in range(limited.shape[0]):
        m = limited[k]
        rel = th[m] - th[parent[m]]
        # outside the joint's range: a steep penalty per degree, not a wall, so that a limb
        # that got outside (a frame where it was hidden) is pulled back rather than frozen
        if rel < rel_min[k]:
            e += LIMIT_PX_PER_DEG * (rel_min[k] - rel)
        elif rel > rel_max[k]:
            e += LIMIT_PX_PER_DEG * (rel - rel_max[k])
    if w0 >= 0:
        rel = th[w0] - th[w1] - wrest
        e += wk * rel * rel
    return e


@njit(cache=True, nogil=True)
def _eval(cost, mark, tag, pts, off, parent, joint_off, members, J0, start_u, start_v, th, Jw, scale, buf):
    for i in range(J0.shape[0]):
        Jw[i, 0] = J0[i, 0]
        Jw[i, 1] = J0[i, 1]
    seg = members[0]
    Jw[seg, 0] = start_u
    Jw[seg, 1] = start_v
    _place(Jw, th, members, parent, joint_off)
    return scale * _count(cost, mark, tag, pts, off, members, th, Jw, buf)


@njit(cache=True, nogil=True)
def _coupled(th, J, seg, c, d, joint_off, distal_local, out):
    """Turn ``seg`` by d while its main child ``c`` keeps its far end still (the joint slides)."""
    for i in range(th.shape[0]):
        out[i] = th[i]
    out[seg] = th[seg] + d
    if c < 0:
        return
    r = np.deg2rad(th[c])
    co = np.cos(r)
    si = np.sin(r)
    Du = J[c, 0] + distal_local[c, 0] * co + distal_local[c, 1] * si
    Dv = J[c, 1] - distal_local[c, 0] * si + distal_local[c, 1] * co
    r = np.deg2rad(out[seg])
    co = np.cos(r)
    si = np.sin(r)
    cu = J[seg, 0] + joint_off[c, 0] * co + joint_off[c, 1] * si
    cv = J[seg, 1] - joint_off[c, 0] * si + joint_off[c, 1] * co
    out[c] = th[c] + _turn(_ang(Du - cu, Dv - cv), _ang(Du - J[c, 0], Dv - J[c, 1]))


@njit(cache=True, nogil=True)
def _lift(cover, mark, rows, pts_f, off_f, parent, joint_off, order, members, root_uv, th):
    """The joints of pose ``th``, with the subtree ``members`` taken out of the cover (it is the
    part being searched: its own pixels must count, not hide)."""
    J = np.zeros((th.shape[0], 2))
    J[order[0], 0] = root_uv[0]
    J[order[0], 1] = root_uv[1]
    _place(J, th, order, parent, joint_off)
    render(cover, mark, rows, pts_f, off_f, members, th, J, -1)
    return J


@njit(cache=True, nogil=True)
def search_segment(cost, cover, mark, rows, tagbox, pts_c, off_c, pts_h, off_h, pts_f, off_f, parent, joint_off, distal_local,
                   order, members, main_child, root_uv, th, pred, half_range, coarse_step, fine_only, coupled_half,
                   lam, limited, rel_min, rel_max, w0, w1, wrest, wk):
    """Angle of ``members[0]`` (its subtree follows); ``th`` is updated in place."""
    n = th.shape[0]
    seg = members[0]
    J = _lift(cover, mark, rows, pts_f, off_f, parent, joint_off, order, members, root_uv, th)
    Jw = np.zeros((n, 2))
    buf = scratch(off_c, off_f)
    cand = th.copy()
    best = th.copy()
    su = J[seg, 0]
    sv = J[seg, 1]
    if half_range > 2.0 and not fine_only:
        k = int(2.0 * half_range / coarse_step) + 1
        be = 1e300
        for i in range(k):
            d = -half_range + i * coarse_step
            for j in range(n):
                cand[j] = th[j]
            for j in range(members.shape[0]):
                cand[members[j]] += d  # the subtree turns as one
            pe = prior(cand, pred, lam, limited, parent, rel_min, rel_max, w0, w1, wrest, wk)
            if pe >= 1e12:
                continue
            tagbox[0] += 1
            e = _eval(cost, mark, tagbox[0], pts_c, off_c, parent, joint_off, members, J, su, sv, cand, Jw, 4.0, buf) + pe
            if e < be:
                be = e
                for j in range(n):
                    best[j] = cand[j]
        for j in range(n):
            th[j] = best[j]
    # fine: the segment alone, then against its main child
    known = 1e300  # eq. 7 of the current pose on the fine points, once a stage has counted it
    for stage in range(2):
        if fine_only and stage == 0:
            continue
        half = 1.0 if stage == 0 else 0.25
        step = 0.5 if stage == 0 else 0.125
        k = int(round(2.0 * half / step)) + 1
        be = 1e300
        for i in range(k):
            d = -half + i * step
            if d == 0.0 and known < 1e299:
                e = known  # the pose the last stage ended on, counted on the same points
                for j in range(n):
                    cand[j] = th[j]
            else:
                for j in range(n):
                    cand[j] = th[j]
                cand[seg] += d
                pe = prior(cand, pred, lam, limited, parent, rel_min, rel_max, w0, w1, wrest, wk)
                if pe >= 1e12:
                    continue
                tagbox[0] += 1
                e = _eval(cost, mark, tagbox[0], pts_h, off_h, parent, joint_off, members, J, su, sv, cand, Jw, 1.0, buf) + pe
            if e < be:
                be = e
                for j in range(n):
                    best[j] = cand[j]
        for j in range(n):
            th[j] = best[j]
        known = be
    c = main_child[seg]
    if c >= 0 and coupled_half > 0.0:
        # the joint to the main child slides while the child's far end stays: an upper arm and
        # forearm wrong by +7 and -12 (the elbow bent where the arm is straight) keep the hand in
        # place, so each alone is at its best; only this move undoes it. Wide on the coarse points
        # at 2 deg first (first sweep: a wide move shifts interiors too), then +-1 deg at 0.25 on
        # the outline band (+-0.5 in later sweeps).
        for sub in range(2):
            if sub == 0 and (fine_only or coupled_half <= 1.0):
                continue
            wide = sub == 0
            if wide:
                half, step = coupled_half, 2.0
            else:
                half, step = (0.5 if fine_only else 1.0), 0.25
            _place(J, th, order, parent, joint_off)
            k = int(round(2.0 * half / step)) + 1
            be = 1e300
            for i in range(k):
                d = -half + i * step
                if d == 0.0 and known < 1e299 and not wide:
                    e = known
                    for j in range(n):
                        cand[j] = th[j]
                else:
                    _coupled(th, J, seg, c, d, joint_off, distal_local, cand)
                    pe = prior(cand, pred, lam, limited, parent, rel_min, rel_max, w0, w1, wrest, wk)
                    if pe >= 1e12:
                        continue
                    tagbox[0] += 1
                    if wide:
                        e = _eval(cost, mark, tagbox[0], pts_c, off_c, parent, joint_off, members, J, su, sv, cand, Jw, 4.0, buf) + pe
                    else:
                        e = _eval(cost, mark, tagbox[0], pts_h, off_h, parent, joint_off, members, J, su, sv, cand, Jw, 1.0, buf) + pe
                if e < be:
                    be = e
                    for j in range(n):
                        best[j] = cand[j]
            for j in range(n):
                th[j] = best[j]
            known = 1e300 if wide else be
    _place(J, th, order, parent, joint_off)
    render(cover, mark, rows, pts_f, off_f, members, th, J, +1)


@njit(cache=True, nogil=True)
def search_root(cost, mark, tagbox, pts_c, off_c, pts_h, off_h, parent, joint_off, distal_local, order,
                main_child, prox_children, root_uv, th, pred, steps, joint_steps, hip_coarse, hip_search, lam, limited, rel_min,
                rel_max, w0, w1, wrest, wk):
    """Root joint position and hip angle, the whole body counted (no cover); in place.
    ``hip_search`` False leaves the hip angle to :func:`search_core`."""
    n = th.shape[0]
    root = order[0]
    J = np.zeros((n, 2))
    Jw = np.zeros((n, 2))
    buf = scratch(off_c, off_h)
    cand = th.copy()
    best = th.copy()
    du = np.array([0.0, 1.0, -1.0, 0.0, 0.0, 1.0, 1.0, -1.0, -1.0])
    dv = np.array([0.0, 0.0, 0.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    # 1. the whole body translates (the centre of each pattern is the last one's best: its value
    # is carried over rather than counted again)
    e_c = 1e300
    for si in range(steps.shape[0]):
        s = steps[si]
        for it in range(4):
            J[root, 0] = root_uv[0]
            J[root, 1] = root_uv[1]
            _place(J, th, order, parent, joint_off)
            be = e_c
            bi = 0
            for i in range(5):
                if i == 0 and e_c < 1e299:
                    continue
                tagbox[0] += 1
                e = _eval(cost, mark, tagbox[0], pts_c, off_c, parent, joint_off, order, J,
                          root_uv[0] + s * du[i], root_uv[1] + s * dv[i], th, Jw, 4.0, buf)
                if e < be:
                    be = e
                    bi = i
            root_uv[0] += s * du[bi]
            root_uv[1] += s * dv[bi]
            e_c = be
            if bi == 0:
                break
    # 2. the root joint alone: the segments meeting there re-aim at their far ends
    mc = main_child[root]
    e_c = 1e300
    for si in range(joint_steps.shape[0]):
        s = joint_steps[si]
        for it in range(3):
            J[root, 0] = root_uv[0]
            J[root, 1] = root_uv[1]
            _place(J, th, order, parent, joint_off)
            be = e_c
            bi = 0
            for i in range(5):
                if i == 0 and e_c < 1e299:
                    continue
                nu = root_uv[0] + s * du[i]
                nv = root_uv[1] + s * dv[i]
                for j in range(n):
                    cand[j] = th[j]
                if mc >= 0:
                    cand[root] = th[root] + _turn(_ang(J[mc, 0] - nu, J[mc, 1] - nv),
                                                  _ang(J[mc, 0] - J[root, 0], J[mc, 1] - J[root, 1]))
                r = np.deg2rad(cand[root])
                co = np.cos(r)
                sn = np.sin(r)
                for kk in range(prox_children.shape[0]):
                    c = prox_children[kk]
                    r2 = np.deg2rad(th[c])
                    Du = J[c, 0] + distal_local[c, 0] * np.cos(r2) + distal_local[c, 1] * np.sin(r2)
                    Dv = J[c, 1] - distal_local[c, 0] * np.sin(r2) + distal_local[c, 1] * np.cos(r2)
                    cu = nu + joint_off[c, 0] * co + joint_off[c, 1] * sn
                    cv = nv - joint_off[c, 0] * sn + joint_off[c, 1] * co
                    cand[c] = th[c] + _turn(_ang(Du - cu, Dv - cv), _ang(Du - J[c, 0], Dv - J[c, 1]))
                pe = prior(cand, pred, lam, limited, parent, rel_min, rel_max, w0, w1, wrest, wk)
                if pe >= 1e12:
                    continue
                tagbox[0] += 1
                e = _eval(cost, mark, tagbox[0], pts_h, off_h, parent, joint_off, order, J, nu, nv, cand, Jw, 1.0, buf) + pe
                if e < be:
                    be = e
                    bi = i
                    for j in range(n):
                        best[j] = cand[j]
            root_uv[0] += s * du[bi]
            root_uv[1] += s * dv[bi]
            for j in range(n):
                th[j] = best[j] if bi != 0 else th[j]
            e_c = be
            if bi == 0:
                break
    # 3. the hip angle: alone (children carried) and against the trunk (the waist slides)
    for stage in range(2 if hip_search else 0):
        if stage == 0 and not hip_coarse:
            continue
        half = 2.0 if stage == 0 else 0.5
        step = 0.5 if stage == 0 else 0.25
        J[root, 0] = root_uv[0]
        J[root, 1] = root_uv[1]
        _place(J, th, order, parent, joint_off)
        k = int(round(2.0 * half / step)) + 1
        be = 1e300
        for j in range(n):
            best[j] = th[j]
        for mode in range(2):
            for i in range(k):
                d = -half + i * step
                if mode == 0:
                    for j in range(n):
                        cand[j] = th[j]
                    cand[root] += d
                else:
                    _coupled(th, J, root, mc, d, joint_off, distal_local, cand)
                pe = prior(cand, pred, lam, limited, parent, rel_min, rel_max, w0, w1, wrest, wk)
                if pe >= 1e12:
                    continue
                tagbox[0] += 1
                if stage == 0:
                    e = _eval(cost, mark, tagbox[0], pts_c, off_c, parent, joint_off, order, J, root_uv[0],
                              root_uv[1], cand, Jw, 4.0, buf) + pe
                else:
                    e = _eval(cost, mark, tagbox[0], pts_h, off_h, parent, joint_off, order, J, root_uv[0],
                              root_uv[1], cand, Jw, 1.0, buf) + pe
                if e < be:
                    be = e
                    for j in range(n):
                        best[j] = cand[j]
        for j in range(n):
            th[j] = best[j]


@njit(cache=True, nogil=True)
def search_limb_grid(cost, cover, mark, rows, tagbox, pts_c, off_c, pts_f, off_f, parent, joint_off, order, members,
                     child_members, counted, root_uv, th, a_half, a_step, r_lo, r_hi, r_step, tie_lam, limited,
                     rel_min, rel_max, out_th, out_e):
    """A limb's first two segments searched jointly on a grid: the limb's angle (``members[0]``,
    its subtree turning as one) within ``a_half`` of its current angle, times its main child's
    joint angle over ``[r_lo, r_hi]`` (the child's subtree following).

    One 1-D search at a time cannot find a limb whose joint is folded wrongly (a forearm doubled
    back over the upper arm after the recovery fits the silhouette as well as a straight one, and
    no turn of either segment alone improves it); the grid sees the whole limb's shapes. Only the
    ``counted`` segments (the two on the grid) count: a hand or foot at a wrong joint angle would
    favour a wrong forearm or shank that puts it right; it is re-aimed afterwards. The rest of
    the body is the cover (its pixels count zero), the joint limits apply, the prediction does
    not (this is what finds a limb the prediction lost) but for a tie-break (``tie_lam`` px/deg^2
    toward the current angles: above water or inside the body many candidates fit equally, and
    the current pose is the better guess there). The best distinct candidates go to
    ``out_th`` (K, S) / ``out_e`` (K,), best first; ``th`` is left unchanged.
    """
    n = th.shape[0]
    seg = members[0]
    child = child_members[0]
    J = _lift(cover, mark, rows, pts_f, off_f, parent, joint_off, order, members, root_uv, th)
    Jw = np.zeros((n, 2))
    buf = scratch(off_c, off_f)
    cand = th.copy()
    K = out_e.shape[0]
    ka = np.zeros(K)
    kr = np.zeros(K)
    for i in range(K):
        out_e[i] = 1e300
    na = int(2.0 * a_half / a_step) + 1
    nr = int((r_hi - r_lo) / r_step) + 1
    rel0 = th[child] - th[seg]
    for ia in range(na):
        da = -a_half + ia * a_step
        # the limb's first segment depends on its angle only: counted once per angle, its pixels
        # marked with their own tag that every elbow/knee angle's count then skips (the same
        # union count as counting both together, exactly)
        for j in range(n):
            cand[j] = th[j]
        for j in range(members.shape[0]):
            cand[members[j]] += da
        for j in range(n):
            Jw[j, 0] = J[j, 0]
            Jw[j, 1] = J[j, 1]
        _place(Jw, cand, members, parent, joint_off)
        tagbox[0] += 1
        tag_a = tagbox[0]
        e_a = _count_one(cost, mark, tag_a, -1, pts_c, off_c, seg, cand[seg], Jw[seg, 0], Jw[seg, 1], buf)
        cu = Jw[child, 0]
        cv = Jw[child, 1]
        base_child = cand[child]
        for ir in range(nr):
            r = r_lo + ir * r_step
            dr = r - (base_child - cand[seg])
            for j in range(child_members.shape[0]):
                cand[child_members[j]] = th[child_members[j]] + da + dr
            pe = prior(cand, th, 0.0, limited, parent, rel_min, rel_max, -1, -1, 0.0, 0.0)
            pe += tie_lam * (da * da + (r - rel0) * (r - rel0))
            tagbox[0] += 1
            e = 4.0 * (e_a + _count_one(cost, mark, tagbox[0], tag_a, pts_c, off_c, child, cand[child], cu, cv, buf)) + pe
            if e >= out_e[K - 1]:
                continue
            # a near neighbour of a kept candidate replaces it (if better): distinct candidates only
            slot = -1
            for k in range(K):
                if out_e[k] < 1e300 and abs(ka[k] - da) <= 3.0 * a_step and abs(kr[k] - r) <= 3.0 * r_step:
                    slot = k
                    break
            if slot >= 0:
                if e >= out_e[slot]:
                    continue
            else:
                slot = K - 1
            out_e[slot] = e
            ka[slot] = da
            kr[slot] = r
            for j in range(n):
                out_th[slot, j] = cand[j]
            # keep best first (one bubble pass moves the new entry into place)
            k = slot
            while k > 0 and out_e[k] < out_e[k - 1]:
                te = out_e[k]; out_e[k] = out_e[k - 1]; out_e[k - 1] = te
                te = ka[k]; ka[k] = ka[k - 1]; ka[k - 1] = te
                te = kr[k]; kr[k] = kr[k - 1]; kr[k - 1] = te
                for j in range(n):
                    te = out_th[k, j]; out_th[k, j] = out_th[k - 1, j]; out_th[k - 1, j] = te
                k -= 1
    render(cover, mark, rows, pts_f, off_f, members, th, J, +1)


@njit(cache=True, nogil=True)
def search_core(cost, mark, tagbox, pts, off, parent, joint_off, order, core, root_uv, th, pred, steps_px,
                steps_deg, lam, limited, rel_min, rel_max, w0, w1, wrest, wk):
    """The body's core — the root joint's position and the angles of ``core`` (hip, trunk, head) —
    by a pattern search counting the core's own points only; in place.

    The limbs are the cover (``mark`` holds ``BIG`` where they are; their pixels count zero) and
    follow their joints. Counting the whole body here, as the translation of :func:`search_root`
    does, lets a misplaced arm or leg tilt the trunk and shift the hip to put itself right; the
    core measured on its own outline does not wander with them. Moves: each parameter alone, and
    the core turning as one about the root joint (the waist is stiff).
    """
    n = th.shape[0]
    nc = core.shape[0]
    J = np.zeros((n, 2))
    buf = scratch(off, off)
    cand = th.copy()
    uv = np.array([root_uv[0], root_uv[1]])
    cuv = np.zeros(2)
    nd = 3 + nc  # u, v, each core angle, all core angles together
    e_best = 0.0
    for si in range(steps_px.shape[0]):
        sp = steps_px[si]
        sd = steps_deg[si]
        for it in range(8):
            if si == 0 and it == 0:  # later, the centre is the last pattern's best: its value is known
                tagbox[0] += 1
                e_best = _core_cost(cost, mark, tagbox[0], pts, off, parent, joint_off, order, core, uv, th, J, pred,
                                    lam, limited, rel_min, rel_max, w0, w1, wrest, wk, buf)
            bd = -1
            bs = 0.0
            for d in range(nd):
                for sgn in range(2):
                    s = 1.0 if sgn == 0 else -1.0
                    for j in range(n):
                        cand[j] = th[j]
                    cuv[0] = uv[0]
                    cuv[1] = uv[1]
                    _core_move(d, s, sp, sd, core, cuv, cand)
                    tagbox[0] += 1
                    e = _core_cost(cost, mark, tagbox[0], pts, off, parent, joint_off, order, core, cuv, cand, J, pred,
                                   lam, limited, rel_min, rel_max, w0, w1, wrest, wk, buf)
                    if e < e_best - 1e-9:
                        e_best = e
                        bd = d
                        bs = s
            if bd < 0:
                break
            _core_move(bd, bs, sp, sd, core, uv, th)
    root_uv[0] = uv[0]
    root_uv[1] = uv[1]


@njit(cache=True, nogil=True)
def _core_move(d, s, sp, sd, core, uv, th):
    """Move ``d`` of :func:`search_core` by ``s`` steps: the root along u or v, one core angle, or
    all of them together."""
    nc = core.shape[0]
    if d == 0:
        uv[0] += s * sp
    elif d == 1:
        uv[1] += s * sp
    elif d < 2 + nc:
        th[core[d - 2]] += s * sd
    else:
        for j in range(nc):
            th[core[j]] += s * sd


@njit(cache=True, nogil=True)
def _core_cost(cost, mark, tag, pts, off, parent, joint_off, order, core, uv, th, J, pred, lam, limited, rel_min,
               rel_max, w0, w1, wrest, wk, buf):
    J[order[0], 0] = uv[0]
    J[order[0], 1] = uv[1]
    _place(J, th, order, parent, joint_off)
    return _count(cost, mark, tag, pts, off, core, th, J, buf) + prior(th, pred, lam, limited, parent, rel_min, rel_max,
                                                                 w0, w1, wrest, wk)

"""The transform chain of eq. 1-5, generalised to a profile's segment tree.

A :class:`Rig` is a body model prepared for registration: every segment's pixels expressed in
its local frame (proximal joint at the origin, axis along +u), each child's joint in its parent's
local frame. A pose is the root's proximal joint ``root_uv`` and every segment's absolute angle
``theta`` (body.py convention). Eq. 1 places the root by the translation of its centroid
``(t_u, t_v)`` and a rotation about it; :meth:`Rig.root_from_centroid` converts between the two
parameterisations, which describe the same transform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import body
from ..model.model_file import Model


# Anatomical range of a segment's angle relative to its parent (child - parent, degrees, body.py
# convention: athlete facing +u, seen from the right). "rest" ranges are about the key frame's
# relative angle. Joints not listed (shoulders, the waist) are free here. The hip is limited only
# loosely, 110° either way from the key frame: no stroke or stride comes near that, but a thigh
# tracked back 500 frames through a demo recording turned up through the trunk and the legs spun
# for a second (12 recordings re-registered, mean RMSE: shanks 18 / 19 -> 15 / 16°, far foot
# 26 -> 19°, near thigh 6 -> 5°; the arms within +-3° either way, chaos; the rendered bench scenes
# never reach the limit: identical).
JOINT_LIMITS = {
    "knee": ("abs", -170.0, 15.0),  # the shank folds back behind the thigh
    "elbow": ("abs", -150.0, 15.0),  # the forearm folds no closer than ~30° to the upper arm
    "wrist": ("rest", -90.0, 90.0),
    "ankle": ("rest", -65.0, 65.0),
    "neck": ("rest", -60.0, 60.0),
    "hip": ("rest", -110.0, 110.0),
}


# Two points per model pixel (see _quincunx): exact at the key frame and hole-free when turned
# (a turned pixel grid rounded back to pixels loses 2.4 % of them at 10°, 17 % at 45°, and eq. 7
# counts the holes), but measured worse when tracking the rendered scenes (make bench-register),
# so off. Measured again against the tracker of December 2026 (bench, three renderings each):
# sprint hip 2.71 -> 1.99° and front crawl hip 1.47 -> 1.30°, but the near forearm lost for a
# stretch (3.64 -> 8.01°), the sprint's far leg worse (shank 2.07 -> 3.57°), 128 -> 83 frames/s;
# only for the core's search: sprint hip 2.17°, 65 frames of swapped legs in front crawl.
# Two hole-free alternatives without the fattening (quincunx makes thin segments 5-8 % larger)
# measured on 21 December 2026 (bench renderings, one sprint, three front crawl): turning the pixels
# by three shears (Paeth; one-to-one, each pixel within a pixel of its place) lowered eq. 7 at the
# true pose by ~90 px but made it jagged in the angle: sprint hip 2.53 -> 6.81°, front crawl shanks
# 0.8 -> 6.8°; every segment drawn anew at every 3° (area within 2 %, the rest turned at most 1.5°):
# sprint hip 1.91 -> 3.99° (three sweeps), front crawl forearms 2.6 / 1.5 -> 4.7 / 4.6°. The tracker's settings were
# found with the holes in eq. 7; an exact eq. 7 would need them found again.
QUINCUNX = False
BAND_PX = 3.0  # fine searches count only the points this close to a segment's outline


def _outline_band(p: np.ndarray, width: float) -> np.ndarray:
    """Which of a segment's pixels lie within ``width`` of its outline.

    Moving a segment by a pixel or two changes eq. 7 only along its outline; the interior stays
    inside the silhouette, so the fine searches skip it (same minimum, a fraction of the work).
    """
    import cv2

    ip = np.round(p).astype(int)
    lo = ip.min(axis=0) - 2
    size = ip.max(axis=0) - lo + 3
    m = np.zeros((size[1], size[0]), np.uint8)
    m[ip[:, 1] - lo[1], ip[:, 0] - lo[0]] = 1
    d = cv2.distanceTransform(m, cv2.DIST_L2, 5)
    keep = d[ip[:, 1] - lo[1], ip[:, 0] - lo[0]] <= width
    if keep.sum() < 3:
        keep[:] = True
    return keep


def _quincunx(p: np.ndarray, origin: np.ndarray, Rinv: np.ndarray) -> np.ndarray:
    """Model pixels in the local frame; optionally two per pixel, a quarter pixel either way along
    the diagonal (QUINCUNX).

    A pixel grid turned by an angle and rounded back to pixels leaves holes (and doubles); eq. 6
    would count the holes as mismatches, so the objective's minimum would wander with the angle.
    With two points per pixel every target pixel is hit (the stamp counts it once), and eq. 7 at
    the true pose is the true pose's value.
    """
    if not QUINCUNX:
        return (p - origin) @ Rinv.T
    d = np.array([0.25, 0.25])
    both = np.concatenate([p - d, p + d])
    return (both - origin) @ Rinv.T


def rot(theta_deg):
    """2x2 matrices (..., 2, 2) turning local (q_u, q_v) into image (du, dv), eq. 1-3."""
    t = np.deg2rad(np.asarray(theta_deg, float))
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


# Tried and left out: an ankle end 20° past in line toward the calf, so that a foot at the
# surface cannot escape into the air turned back (where it costs nothing). On the rendered scenes
# the feet measured better (front crawl 3.5 / 4.1 -> 2.8 / 3.2° mean RMSE), but on the demo's
# device recording the leg then escaped by the knee instead, the whole body's fit followed, and
# the arms were lost: stroke rate 24-29 instead of 34-37 cycles/min (true 36) in 3 of 3 runs.


def facing(prof, rest) -> int:
    """Which way the athlete's front faces once stood upright in the image plane: +1 toward +u.

    A runner's foot points forward from the shank (its joint angle is about +90 facing +u); a
    swimmer's feet are stretched in line, so the swimming profiles (front crawl, butterfly: prone)
    face the way the trunk points (head to the right: +u).
    """
    names = prof.names
    for foot, shank in (("foot_r", "shank_r"), ("foot", "shank"), ("foot_l", "shank_l")):
        if foot in names and shank in names:
            rel = (rest[names.index(foot)] - rest[names.index(shank)] + 180.0) % 360.0 - 180.0
            if abs(rel) > 45.0:
                return 1 if rel > 0 else -1
    trunk = names.index("trunk") if "trunk" in names else int(np.nonzero(prof.parent_index() < 0)[0][0])
    return 1 if np.cos(np.deg2rad(rest[trunk])) >= 0 else -1


# A swimmer's knee bends far less than a runner's: a flutter or dolphin kick flexes it by some
# 30-80°; 110° leaves room. With the runner's 170°, the lower legs that the segmentation lost at
# the image's edge as a demo swimmer came into view were tracked folded back along the thighs
# (shanks 130-150° off for 40 frames). Five demo recordings re-registered, RMSE: shanks
# 5-34° -> 3-8°, feet 22-45° -> 5-25°, arms within ±2° but for chaos either way (one far forearm
# 22 -> 28°, one near hand 36 -> 15°); the rendered bench scenes (knees -2 to -32°) change by
# 0.05° at most but for one near shank's largest error, 1.8 -> 3.3°.
JOINT_LIMITS_BY_PROFILE = {"front_crawl": {"knee": ("abs", -110.0, 15.0)},
                           "butterfly": {"knee": ("abs", -110.0, 15.0)}}


def _limits(prof, rest, parent) -> dict:
    face = facing(prof, rest)
    limits = {**JOINT_LIMITS, **JOINT_LIMITS_BY_PROFILE.get(prof.name, {})}
    lim, lo, hi = [], [], []
    for i, s in enumerate(prof.segments):
        key = s.joint.split("_")[0]
        if parent[i] < 0 or key not in limits:
            continue
        kind, a, b = limits[key]
        if kind == "rest":
            base = (rest[i] - rest[parent[i]] + 180.0) % 360.0 - 180.0
            a, b = base + a, base + b
        elif face < 0:  # the mirror image: relative angles change sign
            a, b = -b, -a
        lim.append(i)
        lo.append(a)
        hi.append(b)
    return {"limited": np.array(lim, np.int64), "rel_min": np.array(lo), "rel_max": np.array(hi),
            "facing": face}


# Which side of the athlete faces the camera. A segment is hidden (its angle unmeasurable) only
# where segments nearer the camera cover it: the near arm swinging across the trunk is in front
# of it and is still measured (the tracker follows it there: the silhouette's outline still
# moves with it), the far arm behind the trunk is not. ``None`` treats every overlap as hiding.
NEAR_SIDE = "r"


@dataclass
class Rig:
    model: Model
    prof: body.Profile
    parent: np.ndarray  # (S,) int64, -1 for the root
    order: np.ndarray  # (S,) parents before children
    pts: np.ndarray  # (P, 2) float64 local points, segments concatenated
    off: np.ndarray  # (S + 1,) int64 offsets into pts
    pts_coarse: np.ndarray  # every other pixel in u and v: a quarter of the points
    off_coarse: np.ndarray
    pts_int: np.ndarray  # the rest: the interior, held in the cover during the fine steps
    off_int: np.ndarray
    pts_half: np.ndarray  # the band along each segment's outline (BAND_PX wide): what small moves change
    off_half: np.ndarray
    joint_off: np.ndarray  # (S, 2) proximal joint in the parent's local frame (root: 0)
    distal_local: np.ndarray  # (S, 2)
    length_px: np.ndarray  # (S,)
    rest_deg: np.ndarray  # (S,)
    root_centroid_local: np.ndarray  # (2,)
    subtrees: list[np.ndarray]  # members of each segment's subtree, parent first
    main_child: np.ndarray  # (S,) first child attached at the distal end, -1 for none
    root_proximal_children: list[int]  # segments hanging from the root's proximal joint (thighs)
    hiders: np.ndarray  # (S,) int32 bit mask of the segments that can hide each one (not itself,
    #                     its parent or its children, whose overlap at a joint is the model's own)
    limbs: list[int]  # arm and leg segments, parents first: the ones a tracker can lose
    limited: np.ndarray  # segments with a joint limit against their parent
    rel_min: np.ndarray
    rel_max: np.ndarray
    facing: int  # +1: the athlete's front faces +u once upright (joint limits mirror for -1)
    waist: tuple[int, int]  # (root, its main child): the joint the silhouette hardly sees
    waist_rest: float  # their angle difference in the key frame
    front_hiders: np.ndarray | None = None  # (S,) the hiders nearer the camera (see depth_order)
    near_side: str | None = NEAR_SIDE  # the athlete's side facing the camera ("r", "l"; None: unknown)

    @classmethod
    def from_model(cls, model: Model, near_side: str | None = NEAR_SIDE) -> "Rig":
        prof = model.prof
        n = len(prof.segments)
        parent = prof.parent_index().astype(np.int64)
        rest = model.rest_deg.copy()
        # unwrap along the tree: each child within +-180 of its parent, so that relative angles
        # (joint angles, joint limits) are continuous from the start
        for i in range(n):
            if parent[i] >= 0:
                rest[i] = rest[parent[i]] + (rest[i] - rest[parent[i]] + 180.0) % 360.0 - 180.0
        Rinv = rot(-rest)  # image -> local
        pts, pts_c, off, off_c, pts_h, off_h, pts_i, off_i = [], [], [0], [0], [], [0], [], [0]
        for i in range(n):
            p = np.asarray(model.points[i], float)
            q = (p - model.proximal[i]) @ Rinv[i].T
            pts.append(_quincunx(p, model.proximal[i], Rinv[i]))
            keep = (np.round(p[:, 0]).astype(int) % 2 == 0) & (np.round(p[:, 1]).astype(int) % 2 == 0)
            if keep.sum() < 3:
                keep[:] = True
            pts_c.append(q[keep])
            half = _outline_band(p, BAND_PX)
            pts_h.append(_quincunx(p[half], model.proximal[i], Rinv[i]))
            pts_i.append(_quincunx(p[~half], model.proximal[i], Rinv[i]) if (~half).any() else np.zeros((0, 2)))
            off_h.append(off_h[-1] + len(pts_h[-1]))
            off_i.append(off_i[-1] + len(pts_i[-1]))
            off.append(off[-1] + len(pts[-1]))
            off_c.append(off_c[-1] + int(keep.sum()))
        joint_off = np.zeros((n, 2))
        for i in range(n):
            if parent[i] >= 0:
                j = parent[i]
                joint_off[i] = Rinv[j] @ (model.proximal[i] - model.proximal[j])
        dist_local = np.stack([Rinv[i] @ (model.distal[i] - model.proximal[i]) for i in range(n)])
        root = int(np.nonzero(parent < 0)[0][0])
        cen = Rinv[root] @ (model.points[root].mean(axis=0) - model.proximal[root])
        children = [[k for k in range(n) if parent[k] == i] for i in range(n)]

        def subtree(i):
            out, todo = [], [i]
            while todo:
                k = todo.pop(0)
                out.append(k)
                todo.extend(children[k])
            return np.array(out, np.int64)

        order = subtree(root)
        main_child = np.full(n, -1, np.int64)
        for i in range(n):
            kids = [k for k in children[i] if prof.segments[k].attach == "distal"]
            if kids:
                main_child[i] = kids[0]
        return cls(model=model, prof=prof, parent=parent, order=order,
                   pts=np.ascontiguousarray(np.concatenate(pts)), off=np.array(off, np.int64),
                   pts_coarse=np.ascontiguousarray(np.concatenate(pts_c)), off_coarse=np.array(off_c, np.int64),
                   pts_half=np.ascontiguousarray(np.concatenate(pts_h)), off_half=np.array(off_h, np.int64),
                   pts_int=np.ascontiguousarray(np.concatenate(pts_i)), off_int=np.array(off_i, np.int64),
                   joint_off=joint_off, distal_local=dist_local, length_px=np.hypot(*dist_local.T),
                   rest_deg=rest, root_centroid_local=cen, subtrees=[subtree(i) for i in range(n)],
                   main_child=main_child, **_limits(prof, rest, parent),
                   hiders=np.array([((1 << n) - 1) & ~((1 << i) | (1 << int(parent[i]) if parent[i] >= 0 else 0)
                                     | sum(1 << k for k in children[i])) for i in range(n)], np.int32),
                   limbs=[int(k) for k in order if prof.segments[k].joint.split("_")[0]
                          in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist") and parent[k] >= 0],
                   root_proximal_children=[k for k in children[root] if prof.segments[k].attach == "proximal"],
                   waist=(root, int(main_child[root])),
                   waist_rest=float(rest[root] - rest[main_child[root]]) if main_child[root] >= 0 else 0.0,
                   front_hiders=_front_hiders(prof, parent, children, near_side), near_side=near_side)

    def in_front(self, seg: int) -> bool:
        """Whether segment ``seg`` lies in front of the body seen from the camera: a near-side
        segment, or an unpaired one (butterfly's arm stands for both, the near one in view)."""
        side = self.prof.segments[seg].side
        return side is None or side == self.near_side

    @property
    def n(self) -> int:
        return len(self.parent)

    @property
    def root(self) -> int:
        return int(self.order[0])

    def rest_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The key frame's pose: (root_uv, theta)."""
        return self.model.proximal[self.root].copy(), self.rest_deg.copy()

    def joints(self, root_uv, theta) -> np.ndarray:
        """Proximal joint of every segment (S, 2): eq. 4-5 along the tree."""
        theta = np.asarray(theta, float)
        R = rot(theta)
        J = np.zeros((self.n, 2))
        J[self.root] = root_uv
        for m in self.order[1:]:
            p = self.parent[m]
            J[m] = J[p] + R[p] @ self.joint_off[m]
        return J

    def distal(self, theta, joints) -> np.ndarray:
        R = rot(theta)
        return joints + np.einsum("sij,sj->si", R, self.distal_local)

    def world_points(self, root_uv, theta, seg: int, joints=None) -> np.ndarray:
        """Segment ``seg``'s points in the image at a pose (float; rounded where counted).
        ``joints``: the pose's :meth:`joints`, when several segments of one pose are placed."""
        J = self.joints(root_uv, theta) if joints is None else joints
        q = self.pts[self.off[seg]:self.off[seg + 1]]
        return q @ rot(theta[seg]).T + J[seg]

    def labels(self, root_uv, theta, shape) -> np.ndarray:
        """The transformed model image g-bar (eq. 6) as labels (0 = none, i + 1 = segment i)."""
        out = np.zeros(shape, np.uint8)
        J = self.joints(root_uv, theta)
        for i in self.order:
            p = np.floor(self.world_points(root_uv, theta, i, joints=J) + 0.5).astype(int)
            ok = (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] < shape[1]) & (p[:, 1] < shape[0])
            out[p[ok, 1], p[ok, 0]] = i + 1
        return out

    # ---- eq. 1 parameterisation ------------------------------------------------------------
    def centroid_from_root(self, root_uv, theta_root) -> np.ndarray:
        return np.asarray(root_uv, float) + rot(theta_root) @ self.root_centroid_local

    def root_from_centroid(self, t_uv, theta_root) -> np.ndarray:
        return np.asarray(t_uv, float) - rot(theta_root) @ self.root_centroid_local



def depth_order(prof: body.Profile, near_side: str | None = NEAR_SIDE) -> list[int]:
    """Segments from the farthest from the camera to the nearest: the far-side limbs, the
    midline, the near-side limbs; arms over legs and over the trunk (a side view)."""
    far = {"r": "l", "l": "r"}.get(near_side or "")

    def rank(i):
        s = prof.segments[i]
        arm = any(k in s.name for k in ("arm", "hand"))
        if s.side is not None and s.side == far:
            return (0, arm)
        if s.side is not None:
            return (2, arm)
        return (3 if arm else 1, 0)  # butterfly's single arm is over the trunk

    return sorted(range(len(prof.segments)), key=rank)


def _front_hiders(prof, parent, children, near_side) -> np.ndarray:
    n = len(prof.segments)
    own = [(1 << i) | (1 << int(parent[i]) if parent[i] >= 0 else 0) | sum(1 << k for k in children[i])
           for i in range(n)]
    if near_side is None:
        return np.array([((1 << n) - 1) & ~own[i] for i in range(n)], np.int32)
    pos = {s: k for k, s in enumerate(depth_order(prof, near_side))}
    return np.array([sum(1 << k for k in range(n) if pos[k] > pos[i]) & ~own[i] for i in range(n)], np.int32)

"""From a track (pixels) and a calibration to joint angles, CoM, velocity, cycles and metrics.

The order is the practitioner's: image points -> plane of motion (lens, DLT) -> canonical frame
(direction of travel) -> segment and joint angles -> CoM (de Leva) -> smoothed CoM and its velocity
-> cycles -> metrics -> per-cycle curves on non-dimensional time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import body
from ..errors import UserError
from ..runs import true_runs
from . import anthropometry, cycles, joints, running, smoothing, swimming
from .track import Track


@dataclass
class Options:
    sex: str = "male"
    direction: str = "auto"  # "auto", "+x" or "-x" (direction of travel in world coordinates)
    side_filmed: str = "auto"  # "right", "left", "auto": recorded; the near side for reports
    smoothing: str = "butterworth"  # or "spline"
    cutoff_hz: float | None = None  # None: automatic (residual whiteness)
    spline_smooth: float | None = None
    belt_speed_mps: float | None = None  # running on a treadmill
    contact_speed_fraction: float = 0.3  # a foot is on the ground below this x running speed
    cycle_arm: str = "r"  # swimming: the arm whose passages define the cycle
    cycle_foot: str = "r"  # running: the foot whose strikes define the stride
    resample: tuple[int, ...] = (24, 101)

    @classmethod
    def from_params(cls, p: dict) -> "Options":
        known = set(cls.__dataclass_fields__)
        bad = set(p) - known - {"track"}
        if bad:
            raise UserError(f"kinematics parameters: unknown {', '.join(sorted(bad))}; known: {', '.join(sorted(known))}")
        kw = {k: v for k, v in p.items() if k in known}
        if "resample" in kw:
            kw["resample"] = tuple(int(n) for n in kw["resample"])
        o = cls(**kw)
        if o.direction not in ("auto", "+x", "-x"):
            raise UserError(f"kinematics: direction {o.direction!r}: use auto, +x or -x")
        if o.side_filmed not in ("auto", "right", "left"):
            raise UserError(f"kinematics: side_filmed {o.side_filmed!r}: use auto, right or left")
        return o


@dataclass
class Result:
    profile: body.Profile
    time_s: np.ndarray
    direction: int  # +1: travels towards world +x
    proximal_m: np.ndarray  # (F, S, 2) canonical frame, metres
    distal_m: np.ndarray
    segment_deg: np.ndarray  # (F, S) canonical
    joints: dict[str, np.ndarray]
    com_m: np.ndarray  # (F, 2) raw
    com_smooth_m: np.ndarray  # (F, 2)
    com_v_mps: np.ndarray  # (F, 2)
    smoothing: dict
    cycle_starts_s: np.ndarray
    metrics: dict
    per_cycle: dict = field(default_factory=dict)  # "n24"/"n101" -> name -> (C, n)
    side_filmed: str = "right"


def _foot_points(prof: body.Profile, prox, dist) -> dict[str, list[np.ndarray]]:
    """Per foot: the ankle and the toe-tip trajectories (F, 2)."""
    return {(s.side or "r"): [prox[:, i], dist[:, i]] for i, s in enumerate(prof.segments) if s.name.startswith("foot")}


# A swimmer's CoM is low-passed at this multiple of the stroke frequency unless a cut-off is given.
SWIM_COM_HARMONICS = 6.0

# Frames missing from a track (dropped by the camera, or not registered: a silhouette too small)
# up to this long are put back by interpolation; a longer gap ends the stretch analysed.
MAX_GAP_S = 0.1


def _in_view(track: Track) -> tuple[Track, tuple[int, int] | None]:
    """The longest stretch of frames with every joint position known (the athlete in view, gaps
    filled) and no frames missing for longer than ``MAX_GAP_S``, put on a uniform time base.

    The smoothing filter, the derivatives and the exports (C3D, TRC: one frame rate) all take the
    samples as evenly spaced; a track with 30 frames missing treated as if they were consecutive
    puts the swimmer's 0.2 m of progress into one frame (the demo's recording starts with islands
    of frames between gaps of 30, where the half-entered body was not registered)."""
    ok = np.isfinite(track.proximal_uv).all(axis=(1, 2)) & np.isfinite(track.distal_uv).all(axis=(1, 2))
    t = track.time_s
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    # a frame after a long gap starts a new stretch
    cut = np.r_[False, np.diff(t) > MAX_GAP_S]
    if ok.all() and not cut.any() and np.allclose(np.diff(t), dt, rtol=0.25):
        return track, None
    runs = [(a + i0, a + i1) for a, b in true_runs(ok)
            for i0, i1 in _split(b - a, np.flatnonzero(cut[a:b]))]
    if not runs:
        raise UserError("the track has no frame with every joint position known: run gap filling ('fill') first")
    a, b = max(runs, key=lambda r: t[r[1] - 1] - t[r[0]])
    if b - a < 12:
        raise UserError(f"the longest stretch of frames with every joint known is {b - a} frames: too short; "
                        "run gap filling ('fill') first")
    sl = slice(a, b)
    sub = Track(track.profile, t[sl], track.angles_deg[sl], track.proximal_uv[sl], track.distal_uv[sl],
                track.image_size, None if track.above_water is None else track.above_water[sl],
                None if track.filled is None else track.filled[sl], dict(track.meta))
    return _uniform(sub, dt), (int(a), int(b))


def _split(n: int, cuts: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of the pieces of range(n) that begin at each index in ``cuts``."""
    edges = [0, *[int(c) for c in cuts if 0 < c < n], n]
    return list(zip(edges[:-1], edges[1:]))


def _uniform(track: Track, dt: float) -> Track:
    """The track sampled every ``dt`` from its first frame: missing frames interpolated (joint
    positions linearly, angles the short way round) and flagged as filled."""
    t = track.time_s
    n = int(round((t[-1] - t[0]) / dt)) + 1
    grid = t[0] + dt * np.arange(n)
    if n == len(t) and np.allclose(t, grid, atol=0.25 * dt):
        return track
    # the nearest frame of each grid time: the one after it or the one before
    after = np.searchsorted(t, grid).clip(1, len(t) - 1)
    nearest = np.where(np.abs(t[after] - grid) < np.abs(t[after - 1] - grid), after, after - 1)
    present = np.abs(t[nearest] - grid) < 0.25 * dt

    def interp(x):
        flat = x.reshape(len(t), -1)
        return np.stack([np.interp(grid, t, flat[:, j]) for j in range(flat.shape[1])], axis=1).reshape((n, *x.shape[1:]))

    ang = np.degrees(np.unwrap(np.radians(track.angles_deg), axis=0))
    angles = (interp(ang) + 180.0) % 360.0 - 180.0
    filled = ~present[:, None] | (np.zeros((n, track.angles_deg.shape[1]), bool) if track.filled is None
                                 else track.filled[nearest])
    return Track(track.profile, grid, angles, interp(track.proximal_uv), interp(track.distal_uv), track.image_size,
                 None if track.above_water is None else track.above_water[nearest], filled, dict(track.meta))


def analyse(track: Track, to_world, opts: Options | None = None) -> Result:
    """``to_world(points_px (..., 2), image_size) -> (..., 2) mm`` is the calibration's mapping."""
    opts = opts or Options()
    prof = track.profile
    notes = []
    track, kept = _in_view(track)
    if kept is not None:
        notes.append(f"analysed frames {kept[0]}..{kept[1] - 1}: the longest stretch with every joint known")
    t = track.time_s
    fs = track.fps
    prox = to_world(track.proximal_uv, track.image_size) / 1000.0
    dist = to_world(track.distal_uv, track.image_size) / 1000.0
    if track.image_size is None:
        notes.append("the track does not say which image size its pixels refer to: taken as the calibration's")
    if opts.direction == "auto":
        d = joints.direction_of_travel(prof, prox, dist)
        travel = float(np.median(prox[-5:, 0, 0]) - np.median(prox[:5, 0, 0]))
        if prof.name == "running" and abs(travel) > 1.0:
            # overground: the way the hips go is surer than the feet's direction (a foot badly
            # registered in a few frames); on a treadmill the posture alone decides
            d = 1 if travel > 0 else -1
    else:
        d = 1 if opts.direction == "+x" else -1
    if d < 0:  # mirror into the canonical frame
        prox = prox * [-1, 1]
        dist = dist * [-1, 1]
    side = opts.side_filmed
    if side == "auto":
        # an unmirrored camera sees the right side of an athlete who moves to the right of the image
        # (prone swimmer or upright runner alike)
        flip = [1, -1]  # image v down -> y up
        d_img = joints.direction_of_travel(prof, track.proximal_uv * flip, track.distal_uv * flip)
        side = "right" if d_img > 0 else "left"
    phi = joints.segment_angles(prox, dist)
    ja = joints.joint_angles(prof, phi)
    com = anthropometry.centre_of_mass(prof, prox, dist, opts.sex)

    # cycles first: their frequency bounds the smoothing of the CoM from below
    if prof.name == "running":
        if opts.belt_speed_mps:
            speed = float(opts.belt_speed_mps)
        else:
            speed = abs(float(np.polyfit(t, com[:, 0], 1)[0]))  # overground: the mean CoM speed
        cts = {k: running.contacts(t, pts, speed_mps=speed, belt_speed_mps=opts.belt_speed_mps,
                                   fraction=opts.contact_speed_fraction)
               for k, pts in _foot_points(prof, prox, dist).items()}
        if opts.cycle_foot not in cts:
            raise UserError(f"kinematics: cycle_foot {opts.cycle_foot!r}: use r or l")
        starts = np.asarray([c[0] for c in cts[opts.cycle_foot]])
    else:
        arm = "upper_arm" if prof.mirrored else f"upper_arm_{opts.cycle_arm}"
        if arm not in prof.names:
            raise UserError(f"kinematics: cycle_arm {opts.cycle_arm!r}: the {prof.name} profile has no {arm}")
        starts = cycles.rotation_cycles(t, phi[:, prof.index(arm)])
        arm_idx = [prof.index(s.name) for s in prof.segments if s.name.startswith("upper_arm")]
        # the stroke frequency from the frames where the arms were measured, not gap-filled
        measured = None if track.filled is None else [~track.filled[:, i] for i in arm_idx]
        period = cycles.rotation_period(t, [phi[:, i] for i in arm_idx], measured=measured)
        span = float(t[-1] - t[0])
        if not cycles.consistent(starts, period, span_s=span):
            starts = cycles.fill_missed_cycles(starts, period)
        if not cycles.consistent(starts, period, span_s=span):
            # the passages disagree with the trial's period (the arm lost or swapped for a while):
            # the cycles come from the arm's phase over the whole trial instead
            starts = cycles.phase_locked_starts(t, phi[:, prof.index(arm)], period)
            notes.append("cycle starts from the stroke period and the arm's phase over the trial: the arm's "
                         "passages were not all measured (per-cycle variation is not shown)")
    if len(starts) < 2:
        raise UserError("fewer than two cycle starts found: record at least one complete cycle "
                        "(two or more for metrics)")
    f_cycle = 1.0 / float(np.median(np.diff(starts)))
    cutoff = opts.cutoff_hz
    rule = "given" if cutoff is not None else "residual whiteness"
    if cutoff is None and prof.name != "running" and opts.smoothing == "butterworth":
        # A swimmer's CoM: the cut-off from the stroke, not from the residual. Its surge lies at
        # the stroke frequency's first harmonics (two pulls a cycle in front crawl, two kicks in
        # butterfly), and the registration's error is coloured, strongest at 2-5 Hz and falling
        # above: the whitest residual lies far above the signal's band (the demo's recording:
        # 16-20 Hz, a velocity CV of 66-121 % where the swimmer's is 18 %; at 6 x the stroke
        # frequency 20-27 %).
        cutoff, rule = SWIM_COM_HARMONICS * f_cycle, f"{SWIM_COM_HARMONICS:g} x the stroke frequency"
    sm = smoothing.smooth(com, fs, method=opts.smoothing, cutoff_hz=cutoff,
                          spline_smooth=opts.spline_smooth, min_cutoff_hz=6 * f_cycle)
    info = {"method": sm.method, "cutoff_hz": sm.cutoff_hz, "whiteness": sm.whiteness,
            "cutoff_rule": rule if sm.method == "butterworth" else None,
            "min_cutoff_hz": 6 * f_cycle if sm.method == "butterworth" and cutoff is None else None}

    if prof.name == "running":
        metrics = running.run_metrics(t, cts, com_x=sm.value[:, 0], belt_speed_mps=opts.belt_speed_mps,
                                      reference=opts.cycle_foot)
    else:
        hands = {}
        for s in prof.segments:
            if s.name.startswith("hand"):
                i = prof.index(s.name)
                # the hand's centre: halfway along the hand segment
                c = 0.5 * (prox[:, i] + dist[:, i])
                # the hand's own cut-off (it turns faster than the CoM surges): by residual
                # whiteness, from 10 x the stroke frequency up
                vx = smoothing.smooth(c[:, 0], fs, method="butterworth", min_cutoff_hz=10 * f_cycle).derivative
                if track.above_water is not None:
                    above = track.above_water[:, i]
                else:
                    sh = prox[:, prof.index(s.parent.replace("forearm", "upper_arm"))]
                    above = c[:, 1] > sh[:, 1]
                hands[s.side or ""] = {"vx": vx, "above": above}
        feet = [dist[:, i, 1] for i, s in enumerate(prof.segments) if s.name.startswith("foot")]
        metrics = swimming.swim_metrics(t, starts, sm.value[:, 0], sm.derivative[:, 0], hands=hands, feet=feet,
                                        crawl=prof.name == "front_crawl")
    metrics["com_velocity_smoothing"] = info
    if prof.name != "running":
        # the whole trial's stroke period: a check on the passages (they disagree when the
        # registration lost the arms for a while)
        metrics["stroke_rate_from_period_cpm"] = float(60.0 / period) if period else float("nan")
    metrics["direction_of_travel"] = "+x" if d > 0 else "-x"
    metrics["side_filmed"] = side
    if notes:
        metrics["notes"] = notes

    res = Result(prof, t, d, prox, dist, phi, ja, com, sm.value, sm.derivative, info, starts, metrics,
                 side_filmed=side)
    if len(starts) >= 2:
        series = {**ja, "com_vx_mps": sm.derivative[:, 0], "com_vy_mps": sm.derivative[:, 1]}
        series.update({f"{n}_segment_deg": phi[:, i] for i, n in enumerate(prof.names)})
        for n in opts.resample:
            res.per_cycle[f"n{n}"] = {k: cycles.resample(t, _continuous(k, v), starts, n) for k, v in series.items()}
    return res


def _continuous(name: str, v: np.ndarray) -> np.ndarray:
    """Angles that go round (segment angles, the crawl shoulder) are unwrapped before interpolation."""
    if name.endswith("_deg") or name.startswith("shoulder"):
        return np.degrees(np.unwrap(np.radians(v)))
    return v

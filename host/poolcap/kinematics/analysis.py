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


def _in_view(track: Track) -> tuple[Track, tuple[int, int] | None]:
    """The longest run of frames with every joint position known (the athlete in view, gaps
    filled); the whole track when nothing is missing."""
    ok = np.isfinite(track.proximal_uv).all(axis=(1, 2)) & np.isfinite(track.distal_uv).all(axis=(1, 2))
    if ok.all():
        return track, None
    runs = swimming._runs(ok)
    if not runs:
        raise UserError("the track has no frame with every joint position known: run gap filling ('fill') first")
    a, b = max(runs, key=lambda r: r[1] - r[0])
    if b - a < 12:
        raise UserError(f"the longest stretch of frames with every joint known is {b - a} frames: too short; "
                        "run gap filling ('fill') first")
    sl = slice(a, b)
    sub = Track(track.profile, track.time_s[sl], track.angles_deg[sl], track.proximal_uv[sl], track.distal_uv[sl],
                track.image_size, None if track.above_water is None else track.above_water[sl],
                None if track.filled is None else track.filled[sl], dict(track.meta))
    return sub, (int(a), int(b))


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
    sm = smoothing.smooth(com, fs, method=opts.smoothing, cutoff_hz=opts.cutoff_hz,
                          spline_smooth=opts.spline_smooth, min_cutoff_hz=6 * f_cycle)
    info = {"method": sm.method, "cutoff_hz": sm.cutoff_hz, "whiteness": sm.whiteness,
            "min_cutoff_hz": 6 * f_cycle if sm.method == "butterworth" and opts.cutoff_hz is None else None}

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
                vx = smoothing.smooth(c[:, 0], fs, method="butterworth",
                                      cutoff_hz=sm.cutoff_hz or 10 * f_cycle).derivative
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

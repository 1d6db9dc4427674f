"""Default registration: track the previous pose, coarse to fine, segment by segment.

Design (measured against the thesis-faithful PSO of :mod:`.faithful` by ``make bench-register``):

1. **Predict** every parameter from the two previous frames (damped constant velocity).
2. **Root** (:func:`.search.search_root`): pattern search on the root joint's position with the
   whole body moving, then on the root joint alone (the hip segment and the thighs re-aim at the
   waist and the knees, which stay), then the hip angle alone and against the trunk.
3. **Along the chain**, parents first (:func:`.search.search_segment`): each segment's angle by
   exhaustive 1-D search around the prediction — first turning its whole subtree rigidly (a
   quarter of the points, 1.5° steps: a limb swings as one), then the segment alone (half of the
   points, 0.5° then 0.125°), then against its main child (the joint between them slides).
4. A second sweep repeats the fine steps. Then segments that are under water but fit badly are
   **re-searched** over the full circle (the fit degraded: a limb lost in a fast recovery).

The objective is eq. 7 exactly: pixels covered by the rest of the body count zero, so the far leg
cannot settle on the near leg's pixels. A weak pull to the prediction decides where the
silhouette says nothing (above water, hidden); joint limits keep knees and elbows from folding
the wrong way; the waist is stiff, because turning the hip while the trunk compensates leaves the
silhouette almost unchanged (the thesis saw the same, 3.4.1).

Per frame and segment the tracker reports the angle, the share of its points under water, on the
silhouette, and not covered by other segments; :mod:`.results` turns them into flags.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from . import kernels as K
from . import search as S
from .knees import exchanged_knees, leg_pair
from .rig import Rig
from .twoway import AGREE_DEG as TWO_WAY_AGREE_DEG, GAIN_PX as TWO_WAY_GAIN_PX, MEAN_MARGIN_PX as TWO_WAY_MEAN_MARGIN_PX


# How stiff the waist is by default, per profile (pixels of eq. 7 per deg^2 of hip-trunk angle
# away from the key frame's): front crawl barely bends there; the butterfly's body wave does, by
# some 15°; a runner's pelvis tilts by ~10° over a stride, and beside the long head-arms-trunk
# the silhouette shows it well: any stiffness there measured worse (jog and sprint: hip 2.7 and
# 11.9° RMSE at 1.0, 2.1 and 3.2° free). Measured on rendered scenes (make bench-register).
# It pulls toward the key frame's angle, and in butterfly that biases the hip: the bench's key frame
# bends the waist by 11.7° where the stroke's mean is 4.5° (hip +1.7°, trunk -0.6° mean error on
# three renderings). Pulling toward the mean of the angles tracked so far (the last 150 or 300
# frames) took the bias away but flattened the body wave about its mean instead: hip RMSE 2.21 /
# 2.22 / 2.24 -> 2.08 / 1.76 / 1.95°, ICC 0.965 / 0.961 / 0.958 -> 0.926 / 0.941 / 0.925; softer
# (0.1-0.2) or toward the last frame's angle, worse still (ICC 0.79-0.95). Not kept. Softer with
# the whole body tracked both ways (TWO_WAY), whose mean stands in for the stiffness's smoothing:
# at 0.2 hip 1.71 / 1.65 / 1.50° RMSE, ICC 0.974 / 0.974 / 0.978, trunk 0.75 / 0.75 / 0.64°; at 0.15
# hip 1.42 / 1.39 / 1.37°, ICC 0.975-0.984, but rendering 8 lost the arm for a stretch there (upper
# arm 10.7°, forearm 8.2° RMSE; 0.9 / 1.4° at 0.2); at 0.1 hip 1.48 / 1.31 / 1.48°, ICC 0.964-0.973.
WAIST = {"front_crawl": 3.0, "butterfly": 0.2, "running": 0.0}
# A front crawler's waist hardly bends (1.2° SD over the bench's stroke), so there the pull is
# toward the mean of the last 300 frames' tracked angles instead of the key frame's, which put part
# of the key frame's bend into every frame. Ten device recordings re-analysed (make
# bench-recordings, seeds 1-5 and 6-10, ARGS="--again F", F holding [register] waist_follow_frames),
# key frame's -> mean: hip, trunk and head pooled RMSE better or equal on all ten (hip 1.8-2.2 ->
# 1.4-2.0°), thighs and shanks better on seven (3.4-5.9 -> 2.2-5.0°), arms better on seven (seeds
# 6-10 16.6 / 9.3 / 6.6 / 21.0 / 20.5 -> 7.1 / 10.6 / 4.8 / 7.8 / 12.9°), the legs' stretches
# exchanged against the truth on seeds 6-10 five (on three) -> none, stroke rate 33.7-36.0 ->
# 34.7-36.0 cycles/min (true 36). The bench's nine front crawl renderings: hip 1.46 -> 1.34°, hand_l 2.38 ->
# 2.04°, shank_l 0.84 -> 0.71°, but near upper arm 1.55 -> 1.68°, near forearm 1.99 -> 2.02° (over its
# 2° target; the near forearm moves by +-0.3° between sets of renderings, and with the key frame's
# angle weighed as 60 or 120 frames of the mean it read 1.94 / 2.23°, while the recordings lost a
# thigh and the feet for long stretches on two of ten), head 1.34 -> 1.42°, foot_l 1.86 -> 2.17°.
WAIST_FOLLOW = {"front_crawl": 300}
# How far an elbow slides (the hand held) in a frame's first sweep, per profile. Butterfly's arms
# are both in view and bend in step: +-10° undoes the elbow bent where the arm is straight (6
# renderings, mean RMSE upper arm 2.22 -> 1.76°, forearm 2.83 -> 2.18°). In front crawl the far
# arm's forearm is behind the trunk half the time, nothing holds its elbow there, and the wide
# slide lost more than it won (9 renderings: far arm 2.46 -> 2.96°), so it stays at +-1°.
COUPLED = {"front_crawl": 1.0, "butterfly": 10.0, "running": 1.0}
# Sweeps over the body per frame, per profile. A sprinter's shanks and feet turn up to 12-16° a
# frame at 120 fps (front crawl's forearms and hands 8°), and a third sweep settles the pelvis
# between the legs: sprint hip
# 2.53 -> 1.91° RMSE (ICC 0.895 -> 0.922), thighs 1.20 / 1.49 -> 1.00 / 1.05°, shank_l 1.89 ->
# 1.21°; jog hip 1.37 -> 1.23°; a runner has 8 segments, so it costs less than front crawl's two.
# Front crawl and butterfly stay at two (the 120 frames/s target is on front crawl).
SWEEPS = {"front_crawl": 2, "butterfly": 2, "running": 3}
# What is tracked the other way in time too (twoway.py), per profile. A runner's pelvis is a short,
# wide segment hidden between the trunk and the thighs: eq. 7 is nearly flat in its angle, and
# where the tracker settles in that valley depends on the frames before (sprint hip errors with
# the model's key frame at the start, the middle or the end correlated 0.05-0.23 with each other).
# So a runner's whole body is tracked both ways and each frame takes the mean pose: three sprint
# renderings (a throw-away loop over register_sequence and the bench's finishing), near arm ->
# body: hip RMSE 2.23 / 1.99 / 1.80 -> 1.61 / 1.28 / 1.55°, ICC 0.863 / 0.875 / 0.898 -> 0.940 /
# 0.959 / 0.934, hat, thighs and shanks better on all three (shank_l 1.17 / 1.36 / 1.16 -> 0.84 /
# 0.90 / 0.83°); jog hip 1.38 -> 1.04° (ICC 0.884 -> 0.943). It doubles a runner's CPU (~230 ->
# ~115 frames/s). Front crawl keeps the near arm alone: the 120 frames/s target is on it, and
# there the whole body (one rendering, before the truth's quarter-pixel fix: trunk 0.93 -> 0.70°,
# near forearm 1.76 -> 1.24°) would read ~85.
# Butterfly's whole body too, so that its waist can be softer (WAIST; three renderings, near arm at
# 0.3 -> body at 0.2: hip 2.21 / 2.22 / 2.24 -> 1.71 / 1.65 / 1.50° RMSE, ICC 0.965 / 0.961 / 0.958 ->
# 0.974 / 0.974 / 0.978), at twice its CPU.
TWO_WAY = {"front_crawl": "near_arm", "butterfly": "body", "running": "body"}
# Tracks of the model drawn at this many sub-pixel phases, averaged (phases.py), per profile: a
# runner's pelvis is decided by where its pixels fall against the grid (sprint hip ICC 0.934-0.959
# -> 0.969-0.973 over three renderings with two); a track each, so swimmers keep one.
PHASES = {"front_crawl": 1, "butterfly": 1, "running": 2}
# On where the model's legs are the profile's capsules (22 December 2026, TrackParams.knee_exchange
# None), off for legs split from the key frame's silhouette. The numbers below were all with
# silhouette-split legs on the recordings, where the near and far legs' models differ; with the
# same 18 recordings' models made from the same clicks with template capsules (make
# bench-recordings SEEDS="1 ... 18" ARGS="--again F", F holding [model] shapes = "template"), the
# exchange off -> on: thighs and shanks 4.5-17.4 -> 3.1-6.1° (seed 11 17.4 -> 3.6, seed 2 7.4 ->
# 3.9°), hip and trunk 1.6-1.8° both, arms 8.3-30.4 -> 6.7-21.6°, feet exchanged against the truth
# on 11 recordings -> 5; against silhouette-split legs without it (the default until then): thighs
# and shanks 4.0-6.8 -> 3.1-6.1°, hip and trunk 1.8-3.9 -> 1.6-1.8°, arms 7.6-39.9 -> 6.7-21.6°.
# Both legs tried with the thighs
# exchanged (knees.py). Out of a flutter kick's crossing the model's legs can come with each knee in
# the other's place, the feet where they belong and the shanks crossed (front crawl rendering 7: 30
# frames, eq. 7 185-660 px worse than the truth, no one-leg move out of it). The candidate: thighs
# exchanged, shanks re-aimed +-40° without the prediction's pull, feet kept; kept when eq. 7 beats
# both the pose and the same re-aim without the exchange by 4 % of the legs' points, and refused
# when it moves each ankle to the other's place (eq. 7 preferred legs exchanged whole by 150 px on a
# recording: the near and far leg models differ); tried where 4-12 % of the legs' points miss the
# silhouette (0.7 % of the CPU). 18 front crawl renderings: thighs 1.33 -> 0.82°, shanks 1.58 / 1.50
# -> 0.80 / 0.68°, every exchange a correction; the bench's lowest shank ICC 0.940 -> 0.998. Six
# recordings through the daemon (the demo's scene three times, seeds 2-4 once), shanks RMSE: two
# unchanged, 7.0 / 4.8 -> 15.2 / 15.7° (a right exchange, then the legs exchanged whole for 160
# frames, longer than poolcap.sides mends), 7.7 / 10.1 -> 7.6 / 10.0, 12.9 / 13.2 -> 14.5 / 15.6,
# 10.0 / 9.3 -> 8.4 / 11.5°; five more (make bench-recordings, --again), thighs and shanks pooled:
# 6.1 / 6.5 / 9.2 / 8.1 / 13.1 -> 6.8 / 5.7 / 13.3 / 8.1 / 6.8°. Exchanging the shanks too chose
# crossed shanks where the feet were lost in the splash. On the sprint the one exchange swapped the
# legs whole (hip 1.91 -> 2.03°). Again with poolcap.leg_pairing in the sides stage, 18 recordings
# (make bench-recordings SEEDS="1 ... 18" ARGS="--again ..."): legs better on six (18.1 -> 11.4°
# the most), worse on ten (5.3 -> 14.2, 12.0 -> 18.0°). Once more with poolcap.leg_period (22
# December, the same 18): thighs and shanks better on six (11.7 -> 6.0, 6.3 -> 3.8, 4.0 -> 2.3°),
# worse on five (6.1 -> 8.1, 4.8 -> 6.3, 4.6 -> 5.7°), mean 5.51 -> 5.12°; but the feet worse on four
# (foot_r 9.1 -> 18.4, 9.2 -> 19.3, 6.6 -> 22.7°), better on two (10.0 -> 5.4, 16.6 -> 9.8°), and feet
# exchanged against the truth on eight recordings instead of five.


@dataclass
class TrackParams:
    prior_px_per_deg2: float = 0.05  # pull toward the prediction (pixels of eq. 7 per deg^2)
    waist_stiffness_px_per_deg2: float | None = None  # hip against trunk; None = the profile's (WAIST)
    waist_follow_frames: int | None = None  # ... about the mean of the last this many frames' tracked
    # angles (0: about the key frame's); None = the profile's (WAIST_FOLLOW)
    velocity_damping: float = 0.9  # share of the last frame's angular velocity carried over
    coarse_step_deg: float = 1.5
    min_range_deg: float = 6.0
    max_range_deg: float = 40.0
    root_steps_px: tuple = (3.0, 1.5, 0.75)
    root_joint_steps_px: tuple = (0.75, 0.375)  # the root joint alone (the hip re-aimed at the waist)
    refit_below: float = 0.6  # re-search a segment whose under-water pixels fit worse than this
    above_water_below: float = 0.5  # under-water share of a segment's points below which it is above water
    occluded_below: float = 0.25  # exposed share below which a segment is occluded
    sweeps: int | None = None  # passes over the body per frame; None = the profile's (SWEEPS)
    coupled_limbs: bool = True  # also slide the joints between limb segments (not only the waist)
    coupled_range_deg: float | None = None  # ... this far in a frame's first sweep (arms; None = the profile's, COUPLED)
    coupled_wide_legs: bool = False  # ... and the legs too
    unexplained_share: float = 0.03  # re-search lost segments when this share of the silhouette is unexplained
    recover_gain_px: float = 15.0  # ... and keep a new angle only if eq. 7 drops by this much
    recover_gain_share: float = 0.1  # ... or by this share of the limb's points, if more
    recover_prior_share: float = 0.0  # the pull to the prediction while re-searching, relative
    recover_backoff: int = 4  # frames before a limb whose re-search found nothing is tried again
    recover_min_fit: float = 0.8  # ... and only if most of the limb's under-water points are on the silhouette
    recover_child_range_deg: float = 90.0  # a re-searched limb's distal segments are re-aimed within this range
    root_hip_search: bool = True  # the root search also turns the hip (else the core search alone does)
    hold_hidden_joints: bool = True  # a segment inside the body's silhouette keeps its joint angle
    hidden_below: float = 0.2  # ... when less than this share of its under-water points is its own
    core_refine: bool = True  # the core (root, hip, trunk, head) refined on its own outline, limbs as cover
    core_steps: tuple = ((2.0, 2.0), (1.0, 1.0), (0.5, 0.5), (0.25, 0.25))  # (px, deg) per stage
    recover_blob_share: float = 0.01  # an unexplained blob this share of the model's points makes the limbs near it suspect
    recover_grid_step_deg: float = 4.0  # a lost limb's grid: its angle at this step, its main child's joint at twice it
    recover_max_partner_share: float = 0.5  # ... nor one lying mostly on the other side's same leg
    recover_max_partner_share_arm: float = 0.3  # ... or arm (arms in opposition hardly overlap; legs do)
    recover_min_partner_deg_arm: float = 30.0  # ... nor an arm re-placed this close to the other arm's angle
    recover_tie_px_per_deg2: float = 0.002  # the grid's tie-break toward the current angles
    recover_candidates: int = 4  # the grid's best distinct candidates refined and compared by eq. 7
    recover_refine_deg: float = 6.0  # ... each refined within this range by the 1-D searches
    recover_velocity_reset_deg: float = 10.0  # a segment re-placed this far starts the next frame at rest
    knee_exchange: bool | None = None  # try both legs with the thighs exchanged (knees.py; None: where the
    # model's legs are the profile's capsules, model.notes["shapes"] == "template"; see the note at SWEEPS) ...
    knee_exchange_miss_share: float = 0.04  # ... in a frame where this share of the legs' under-water
    # points are off the silhouette ...
    knee_exchange_miss_max: float = 0.12  # ... and no more (legs further off are lost, not exchanged:
    # the lost-limb search's case)
    knee_exchange_gain_share: float = 0.04  # ... kept if eq. 7 drops by this share of the legs' points
    knee_exchange_range_deg: float = 40.0  # ... the shanks re-aimed within this range
    retrace: bool = True  # a re-placed limb is tracked back over the frames before it (retrace.py)
    retrace_max_frames: int = 60  # ... at most this far
    retrace_gain_px: float = 3.0  # ... its angles kept where eq. 7 drops by this much
    retrace_misses: int = 3  # ... until this many frames in a row gain nothing
    two_way: str | None = None  # these limbs tracked the other way in time too (twoway.py): "near_arm"
    # (the one in front of the body), "arms", "limbs" (legs too), "body" (the whole body, every
    # frame's mean pose where the two agree) or "off"; None = the profile's (TWO_WAY)
    model_phases: int | None = None  # the model drawn at this many sub-pixel phases, a track each,
    # averaged (phases.py; only for capsule models); None = the profile's (PHASES)
    two_way_agree_deg: float = TWO_WAY_AGREE_DEG  # ... within this; further apart, the one eq. 7 prefers
    two_way_gain_px: float = TWO_WAY_GAIN_PX  # ... by this much (else the main track)
    two_way_mean_margin_px: float | None = TWO_WAY_MEAN_MARGIN_PX  # where they agree, the mean unless
    # eq. 7 prefers one of the two by more than this (twoway.MEAN_MARGIN_PX; None: the mean)

    @classmethod
    def from_dict(cls, d: dict) -> "TrackParams":
        return cls(**{k: v for k, v in d.items() if k in cls.__dataclass_fields__})


@dataclass
class PoseResult:
    root_uv: np.ndarray
    theta: np.ndarray  # (S,) degrees, continuous (not wrapped)
    objective: float  # eq. 7 (pixels)
    stats: np.ndarray  # (S, 4): points, under water, on silhouette, exposed
    refits: int = 0
    replaced: tuple = ()  # limbs (their first segment) the lost-limb search re-placed this frame

    @property
    def under_water(self) -> np.ndarray:
        return self.stats[:, 1] / np.maximum(self.stats[:, 0], 1)

    @property
    def fit(self) -> np.ndarray:
        return self.stats[:, 2] / np.maximum(self.stats[:, 1], 1)

    @property
    def exposed(self) -> np.ndarray:
        return self.stats[:, 3] / np.maximum(self.stats[:, 1], 1)


def cost_map(sil: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """1 - 2 f inside the valid region, 0 outside (see :mod:`.kernels`)."""
    c = np.empty(sil.shape, np.int8)
    h, w = c.shape
    K.cost_map(np.ascontiguousarray(sil, np.bool_).view(np.uint8), np.ascontiguousarray(valid, np.bool_).view(np.uint8),
               c.view(np.uint8), 0, h, 0, w)
    return c


class Tracker:
    def __init__(self, rig: Rig, shape: tuple[int, int], params: TrackParams | None = None):
        self.rig = rig
        self.shape = tuple(shape)
        self.p = params or TrackParams()
        from dataclasses import replace

        if self.p.waist_stiffness_px_per_deg2 is None:
            self.p = replace(self.p, waist_stiffness_px_per_deg2=WAIST.get(rig.prof.name, 1.0))
        if self.p.coupled_range_deg is None:
            self.p = replace(self.p, coupled_range_deg=COUPLED.get(rig.prof.name, 1.0))
        if self.p.sweeps is None:
            self.p = replace(self.p, sweeps=SWEEPS.get(rig.prof.name, 2))
        if self.p.waist_follow_frames is None:
            self.p = replace(self.p, waist_follow_frames=WAIST_FOLLOW.get(rig.prof.name, 0))
        if self.p.two_way is None:
            self.p = replace(self.p, two_way=TWO_WAY.get(rig.prof.name, "near_arm"))
        if self.p.model_phases is None:
            self.p = replace(self.p, model_phases=PHASES.get(rig.prof.name, 1))
        # model points per pixel (int8: a pixel holds a few points of a few segments at most, and the
        # cover is scanned clear several times a frame: half of int16's bytes)
        self.cover = np.zeros(self.shape, np.int8)
        self.rows = np.zeros(self.shape[0], np.uint8)  # rows the cover was drawn on (search.clear_cover)
        # eq. 7's per-pixel cost (-1, 0, 1; int8: the searches read it at random points, and a quarter
        # of float32's size stays in cache), see _frame
        self._cost = np.zeros(self.shape, np.int8)
        self._cost_box = (0, 0, 0, 0)  # where _cost was last filled
        self.mark = np.zeros(self.shape, np.int32)
        self._box = (slice(0, self.shape[0]), slice(0, self.shape[1]))
        # how far any model point can be from the root joint, whatever the angles
        chain = np.zeros(rig.n)
        for m in rig.order[1:]:
            chain[m] = chain[rig.parent[m]] + float(np.hypot(*rig.joint_off[m]))
        self._reach = max(chain[m] + float(np.hypot(*rig.pts[rig.off[m]:rig.off[m + 1]].T).max(initial=0.0))
                          for m in range(rig.n))
        self.tag = np.zeros(1, np.int64)
        self.stamp = np.zeros(self.shape, np.int32)  # for kernels.* (stats, objective)
        self._bits = np.zeros(self.shape, np.int32)  # which segments cover each pixel (stats)
        self._bits_rows = (0, 0)
        self.stamp_tag = 0
        self.history: list[tuple[np.ndarray, np.ndarray]] = []
        # where the waist's stiffness pulls (waist_follow_frames): the mean of the last frames this
        # tracker fitted, in whichever direction; the pipeline's backward half starts with the
        # forward half's mean, nearer the stroke's than the key frame's bend
        self._waist_rest = float(rig.waist_rest)
        self._waist_seen = deque([self._waist_rest], maxlen=max(int(self.p.waist_follow_frames), 1))
        self._all = rig.order.astype(np.int64)
        self._frames = 0  # frames fitted, for the re-search back-off
        self._retry_at = np.zeros(rig.n, int)
        self._prox_children = np.array(rig.root_proximal_children, np.int64)
        # a limb's first segment: its parent is not a limb segment (upper arms, thighs)
        self._limb_tops = [int(s) for s in rig.limbs if int(rig.parent[s]) not in rig.limbs]
        self._velocity_reset = np.zeros(rig.n, bool)
        self._hidden = np.zeros(rig.n, bool)
        names = rig.prof.names
        self._sub_bits = [int(sum(1 << int(m) for m in rig.subtrees[i])) for i in range(rig.n)]
        swap = {"_r": "_l", "_l": "_r"}
        self._partner = {i: names.index(n[:-2] + swap[n[-2:]]) for i, n in enumerate(names)
                         if n[-2:] in swap and n[:-2] + swap[n[-2:]] in names}
        arm = [any(k in n for k in ("arm", "hand")) for n in names]
        self._max_partner = [self.p.recover_max_partner_share_arm if arm[i] else self.p.recover_max_partner_share
                             for i in range(rig.n)]
        import cv2

        widths = [(rig.off[m + 1] - rig.off[m]) / max(rig.length_px[m], 1.0) for m in rig.limbs]
        k = max(3, int(round(0.6 * min(widths, default=5.0))) | 1)
        self._blob_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        limbset = set(rig.limbs)
        self._core = np.array([int(s) for s in rig.order if int(s) not in limbset], np.int64)
        self._limbs_all = np.array([int(s) for s in rig.order if int(s) in limbset], np.int64)
        self._pre_recover = np.zeros(rig.n)
        self._arm_tops = {t for t in self._limb_tops if arm[t]}
        self._replaced: list[int] = []
        self._thighs = leg_pair(rig)
        # legs exchanged only where they are alike: template capsules (see SWEEPS)
        self._knee_exchange = (self.p.knee_exchange if self.p.knee_exchange is not None
                               else rig.model.capsule_shapes)
        self._leg_segments = np.array([] if self._thighs is None else
                                      [int(m) for t in self._thighs for m in rig.subtrees[t]], np.int64)
        self._leg_points = int(sum(rig.off[m + 1] - rig.off[m] for m in self._leg_segments))
        # how far the joint to a segment's main child slides in the first sweep: wide for the
        # arms (an elbow bent where the arm is straight, the hand in place), not for the legs,
        # which cross each other every kick in a side view: the other leg's pixels hold a knee
        # bent that way just as well (front crawl: thigh and shank 15° off over 8 frames)
        wide = self.p.coupled_range_deg if self.p.coupled_wide_legs else 1.0
        self._coupled_half = np.array([0.0 if not self.p.coupled_limbs else
                                       (self.p.coupled_range_deg if arm[i] else wide) for i in range(rig.n)])

    def two_way_tops(self) -> list[int]:
        """The first segments of the limbs :mod:`.twoway` tracks the other way in time
        (``TrackParams.two_way``)."""
        which = self.p.two_way
        pick = {"near_arm": lambda t: t in self._arm_tops and self.rig.in_front(t),
                "arms": lambda t: t in self._arm_tops, "limbs": lambda t: True, "body": lambda t: True,
                "off": lambda t: False}
        if which not in pick:
            raise UserError(f"register: two_way = {which!r} is not a choice: use one of {', '.join(map(repr, pick))}")
        return [t for t in self._limb_tops if pick[which](t)]

    # ---- state ----------------------------------------------------------------------------------
    def reset(self, root_uv, theta) -> None:
        self.history = [(np.asarray(root_uv, float).copy(), np.asarray(theta, float).copy())]

    def predict(self):
        # Tried, not yet kept (21 December 2026): a front-crawl arm predicted to turn at least 0.8 of
        # its mean rate over the last 60 frames (where the silhouette cannot decide, an arm in its
        # recovery or over the body stalls under the damped velocity and falls behind the stroke).
        # Re-analysed recordings, the arms better on all eight (near upper arm on the demo scene 16.6
        # / 15.8 / 13.4 -> 11.6 / 8.7 / 6.0°; five bench-recordings, arms pooled 20.7 / 18.2 / 18.0 /
        # 22.4 / 21.7 -> 13.0 / 8.2 / 16.1 / 15.6 / 18.8°), but the legs worse on six of the eight
        # (demo scene shanks 5.2 / 2.5 / 7.0 -> 13.5 / 6.4 / 11.5°; bench-recordings legs pooled 6.1 /
        # 6.5 / 9.2 / 8.1 / 13.1 -> 14.1 / 7.7 / 15.5 / 6.5 / 8.0°): on the one looked at, the legs
        # came out exchanged whole for 160 frames, longer than poolcap.sides mends (120). At 0.3 one
        # recording lost both arms (107°). Letting poolcap.sides mend crossings up to 2 s did not save
        # the legs (13.5 / 7.7 / 15.0 / 6.5 / 8.8°). Then on eight recordings no setting had been
        # chosen on (make bench-recordings SEEDS="6 ... 13", ARGS="--again ..."), the arms were worse
        # on six of them (7.6 / 18.7 / 23.7 / 23.0 / 18.9 / 17.2 -> 13.0 / 31.8 / 30.5 / 111 / 26.8 /
        # 27.3°): the gains above were the recordings it was tuned on. Not a lead any more.
        r1, t1 = self.history[-1]
        if len(self.history) < 2:
            return r1.copy(), t1.copy(), np.zeros_like(t1)
        r0, t0 = self.history[-2]
        k = self.p.velocity_damping
        pred = t1 + k * (t1 - t0)
        if self.p.hold_hidden_joints and self._hidden.any():
            # a segment inside the body's silhouette (a hand over the hip) shows nothing of its own
            # angle: its joint is held where it was rather than carried on by its last velocity,
            # which would let it drift round (front crawl near hand at the push, 60° over 25 frames)
            rig = self.rig
            for m in rig.order[1:]:
                if self._hidden[m]:
                    pa = rig.parent[m]
                    pred[m] = pred[pa] + (t1[m] - t1[pa])
        return r1 + k * (r1 - r0), pred, t1 - t0

    def joints(self, root_uv, theta) -> np.ndarray:
        rig = self.rig
        J = np.empty((rig.n, 2))
        K.chain_joints(float(root_uv[0]), float(root_uv[1]), np.asarray(theta, float), rig.parent,
                       rig.joint_off, rig.order, J)
        return J

    # ---- searches -------------------------------------------------------------------------------
    def _prior_args(self, lam=None):
        rig, p = self.rig, self.p
        w0, w1 = rig.waist
        return (p.prior_px_per_deg2 if lam is None else lam, rig.limited, rig.rel_min, rig.rel_max, w0, w1, self._waist_rest,
                p.waist_stiffness_px_per_deg2)

    def _check_tags(self):
        if self.tag[0] > 2**31 - 2**24:
            self.tag[0] = 0
            self.mark[:] = np.where(self.cover > 0, S.BIG, 0)

    def _clear_cover(self):
        # only the box the body can reach this frame (see fit): clearing whole frames was a tenth
        # of the tracker's time; the tag is not reset (see search.clear_cover)
        self._clear(self._box)

    def _clear(self, b) -> None:
        S.clear_cover(self.cover, self.mark, self.rows, b[0].start or 0, b[0].stop, b[1].start or 0, b[1].stop)

    def _set_box(self, root_uv) -> None:
        """The region every pose of this frame can touch: the root within the searches' reach of
        where it starts, every model point within the rig's reach of the root."""
        h, w = self.shape
        r = self._reach + 64.0
        u, v = float(root_uv[0]), float(root_uv[1])
        if not (np.isfinite(u) and np.isfinite(v)):
            new = (slice(0, h), slice(0, w))
        else:
            new = (slice(int(np.clip(v - r, 0, h)), int(np.clip(v + r + 1, 0, h))),
                   slice(int(np.clip(u - r, 0, w)), int(np.clip(u + r + 1, 0, w))))
        # what the last frame left outside the new box goes too
        self._clear(self._box)
        self._box = new

    def _sweep(self, cost, root_uv, theta, pred, rng, fine_only):
        rig = self.rig
        self._clear_cover()
        steps = np.array(self.p.root_steps_px[-1:] if fine_only else self.p.root_steps_px, float)
        joint_steps = np.array(self.p.root_joint_steps_px[-1:] if fine_only else self.p.root_joint_steps_px, float)
        S.search_root(cost, self.mark, self.tag, rig.pts_coarse, rig.off_coarse, rig.pts_half, rig.off_half,
                      rig.parent, rig.joint_off, rig.distal_local, rig.order, rig.main_child,
                      self._prox_children, root_uv, theta, pred, steps, joint_steps, not fine_only,
                      self.p.root_hip_search, *self._prior_args())
        if self.p.core_refine and len(self._core):
            self._core_search(cost, root_uv, theta, pred, fine_only)
            self._clear_cover()
        J = self.joints(root_uv, theta)
        S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, self._all, theta, J, 1)
        for seg in rig.order[1:]:
            self._segment(cost, root_uv, theta, pred, int(seg), float(rng[seg]), fine_only)

    def _core_search(self, cost, root_uv, theta, pred, fine_only):
        rig, p = self.rig, self.p
        self._clear_cover()
        J = self.joints(root_uv, theta)
        S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, self._limbs_all, theta, J, 1)
        steps = p.core_steps[-2:] if fine_only else p.core_steps
        S.search_core(cost, self.mark, self.tag, rig.pts_half, rig.off_half, rig.parent, rig.joint_off, rig.order,
                      self._core, root_uv, theta, pred, np.array([s[0] for s in steps], float),
                      np.array([s[1] for s in steps], float), *self._prior_args())

    def _segment(self, cost, root_uv, theta, pred, seg, half_range, fine_only, lam=None):
        rig = self.rig
        self._check_tags()
        S.search_segment(cost, self.cover, self.mark, self.rows, self.tag, rig.pts_coarse, rig.off_coarse,
                         rig.pts_half, rig.off_half, rig.pts, rig.off, rig.parent, rig.joint_off,
                         rig.distal_local, rig.order, rig.subtrees[seg], rig.main_child, root_uv, theta,
                         pred, half_range, self.p.coarse_step_deg if half_range <= 60 else 3.0,
                         fine_only, self._coupled_half[seg], *self._prior_args(lam))

    def stats(self, sil, valid, root_uv, theta, *, internal: bool = False) -> np.ndarray:
        """Per segment (S, 4): points, in the valid region, on the silhouette, exposed to the camera
        (not covered by nearer segments, :func:`.rig.depth_order`). ``internal``: the last column
        counts every other segment's cover instead (a limb merged into the body may be lost)."""
        rig = self.rig
        J = self.joints(root_uv, theta)
        # one buffer, cleared where the last call drew (a fresh full-frame int32 array, two or
        # three a frame, was 3-4 % of the tracker's time); _last_bits is valid until the next call
        bits = self._bits
        bits[self._bits_rows[0]:self._bits_rows[1]] = 0
        self._bits_rows = K.render_bits(bits, rig.pts, rig.off, theta, J)
        out = np.zeros((rig.n, 5), np.int64)
        front = rig.hiders if rig.front_hiders is None else rig.front_hiders
        K.segment_stats(sil, valid, bits, rig.hiders, front, rig.pts, rig.off, theta, J, out)
        self._last_bits = bits  # which segments cover each pixel, for _recover
        self._last_front = out[:, [0, 1, 2, 4]]
        self._last_theta = np.array(theta, float)
        return out[:, :4] if internal else self._last_front

    def measure(self, sil, valid, root_uv, theta) -> tuple[np.ndarray, float]:
        """A pose's statistics (:meth:`stats`) and eq. 7 (pixels, |f| included), for a pose set
        after tracking (retrace, two-way); the cost map only over the box the body can reach."""
        sil, valid, cost, root_uv = self._frame(sil, valid, root_uv)
        e = self.objective(cost, root_uv, theta) + float(np.count_nonzero(np.logical_and(sil, valid)))
        return self.stats(sil, valid, root_uv, theta), e

    def objectives(self, sil, valid, root_uv, *thetas) -> list[float]:
        """Eq. 7 (minus |f|) of several poses sharing a frame and a root position."""
        sil, valid, cost, root_uv = self._frame(sil, valid, root_uv)
        return [self.objective(cost, root_uv, t) for t in thetas]

    def objectives_at(self, sil, valid, poses) -> list[float]:
        """Eq. 7 (minus |f|) of several poses of one frame, each ``(root_uv, theta)`` at its own
        root, from one cost map: the roots lie a few pixels apart and the map's box (the
        searches' reach plus 64 px, :meth:`_set_box`) covers them all."""
        sil, valid, cost, _ = self._frame(sil, valid, poses[0][0])
        return [self.objective(cost, np.asarray(r, float), t) for r, t in poses]

    def objective(self, cost, root_uv, theta) -> float:
        """Eq. 7 minus the constant |f| (pixels), over the whole model."""
        rig = self.rig
        out = np.empty(1)
        pose = np.concatenate([np.asarray(root_uv, float), np.asarray(theta, float)])[None]
        if self.stamp_tag > 2**31 - 1000:
            self.stamp[:] = 0
            self.stamp_tag = 0
        self.stamp_tag = K.eval_poses(cost, self.stamp, self.stamp_tag, rig.pts, rig.off, rig.parent,
                                      rig.joint_off, rig.order, pose, out)
        return float(out[0])

    # ---- one frame ------------------------------------------------------------------------------
    def fit(self, sil: np.ndarray, valid: np.ndarray, root_uv, theta, *, omega=None,
            wide: bool = False, ranges=None) -> PoseResult:
        """Register one silhouette starting from a pose (the prediction)."""
        rig, p = self.rig, self.p
        self._frames += 1
        sil, valid, cost, root_uv = self._frame(sil, valid, root_uv)
        theta = np.array(theta, float)
        pred = theta.copy()
        rng = self._ranges(theta, omega)
        if wide:
            rng[:] = 180.0
        if ranges is not None:
            rng = np.asarray(ranges, float)
        for sweep in range(p.sweeps):
            self._sweep(cost, root_uv, theta, pred, rng, fine_only=sweep > 0)
        st = self.stats(sil, valid, root_uv, theta, internal=True)
        refits = 0
        self._replaced = []
        if not wide:
            theta, st, refits = self._recover(sil, valid, cost, root_uv, theta, st)
            if self._thighs is not None and self._knee_exchange and (
                    p.knee_exchange_miss_share <= self._legs_miss(st) <= p.knee_exchange_miss_max):
                theta, st = self._untangle_knees(sil, valid, cost, root_uv, theta, st)
        # inside the rest of the body (every other segment counts here, near or far)
        self._hidden = st[:, 3] < p.hidden_below * np.maximum(st[:, 1], 1)
        if np.array_equal(self._last_theta, theta):
            st = self._last_front  # the last stats() call was at the final pose
        else:
            st = self.stats(sil, valid, root_uv, theta)
        e = self.objective(cost, root_uv, theta) + float(np.count_nonzero(np.logical_and(sil, valid)))
        return PoseResult(root_uv, theta, e, st, refits, tuple(self._replaced))

    def _frame(self, sil, valid, root_uv):
        """A frame's inputs as the kernels take them, its cost map, and the box the body can reach."""
        sil = np.ascontiguousarray(sil, dtype=np.bool_)
        valid = np.ascontiguousarray(valid, dtype=np.bool_)
        old = self._cost_box
        self._set_box(root_uv)
        (v0, v1), (u0, u1) = ((b.start or 0, b.stop) for b in self._box)
        # the cost only where this frame's poses can reach, in a buffer kept across frames (a
        # fresh full-frame map was a tenth of a frame's time, mostly first-touch page faults)
        if old != (v0, v1, u0, u1):
            self._cost[old[0]:old[1], old[2]:old[3]] = 0
        K.cost_map(sil.view(np.uint8), valid.view(np.uint8), self._cost.view(np.uint8), v0, v1, u0, u1)
        self._cost_box = (v0, v1, u0, u1)
        return sil, valid, self._cost, np.array(root_uv, float)

    def _ranges(self, theta, omega):
        """Each segment's search range: wider for a segment that was moving fast."""
        p = self.p
        omega = np.zeros_like(theta) if omega is None else np.abs(omega)
        return np.clip(p.min_range_deg + 2.0 * omega, p.min_range_deg, p.max_range_deg)

    def fit_limb(self, sil: np.ndarray, valid: np.ndarray, root_uv, theta, pred, top: int, *, omega=None):
        """Re-fit one limb (``top`` and the segments below it) from ``pred`` with the rest of the
        body held at ``theta``; returns the new angles and eq. 7 of both poses (minus |f|), new
        first. The same 1-D chain searches as a frame's sweeps, for :mod:`.retrace`."""
        new = self.fit_limbs(sil, valid, root_uv, theta, pred, (top,), omega=omega)
        cost, root_uv = self._cost, np.array(root_uv, float)
        return new, self.objective(cost, root_uv, new), self.objective(cost, root_uv, np.array(theta, float))

    def fit_limbs(self, sil: np.ndarray, valid: np.ndarray, root_uv, theta, pred, tops, *, omega=None) -> np.ndarray:
        """Re-fit limbs ``tops`` (each with the segments below it) from ``pred``, each with the rest
        of the body, the other limbs too, held at ``theta``; returns the new angles (one frame's
        cost map and cover for them all, for :mod:`.twoway`). Held, not at their new angles:
        searched against the other limbs' new angles, front crawl's far foot and near thigh came
        out worse (18 renderings: 2.79 -> 3.06°, 1.25 -> 1.52°)."""
        rig, p = self.rig, self.p
        sil, valid, cost, root_uv = self._frame(sil, valid, root_uv)
        held = np.array(theta, float)
        pred = np.asarray(pred, float)
        out = held.copy()
        rng = self._ranges(held, omega)
        J_held = self.joints(root_uv, held)
        self._clear_cover()
        S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, self._all, held, J_held, 1)
        for top in tops:
            sub = rig.subtrees[top]
            members = set(int(x) for x in sub)
            chain = [int(m) for m in rig.order if int(m) in members]
            new = held.copy()
            new[chain] = pred[chain]
            guide = new.copy()
            # the cover holds the body at ``held``: this limb moves to its prediction, is searched
            # (each segment lifts itself out of the cover and back), then goes back to ``held``
            S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, sub, held, J_held, -1)
            S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, sub, new, self.joints(root_uv, new), 1)
            for sweep in range(p.sweeps):
                for seg in chain:
                    self._segment(cost, root_uv, new, guide, seg, float(rng[seg]), sweep > 0)
            S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, sub, new, self.joints(root_uv, new), -1)
            S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, sub, held, J_held, 1)
            out[chain] = new[chain]
        return out

    def _recover(self, sil, valid, cost, root_uv, theta, st):
        """Re-search lost segments.

        A segment is suspect when its under-water, exposed points fit badly; a limb is suspect when a blob of
        the silhouette that no segment explains lies within its reach (a forearm folded back over
        its upper arm fits where it is, so only the pixels it left behind show the loss). Suspects
        are searched only when some of the silhouette is unexplained, a segment with a child
        jointly with it on a grid (:func:`.search.search_limb_grid`), a hand or foot over the full
        circle; the new pose is kept only if eq. 7 drops and the limb lands on silhouette.
        """
        rig, p = self.rig, self.p
        uw = st[:, 1] / np.maximum(st[:, 0], 1)
        fitq = st[:, 2] / np.maximum(st[:, 1], 1)
        expo = st[:, 3] / np.maximum(st[:, 1], 1)
        # within the box the body can reach this frame (see fit): silhouette beyond it (a bubble
        # cloud, another swimmer) no segment could explain, and scanning whole frames for it was a
        # tenth of the tracker's time
        b = self._box
        seen = sil[b] & valid[b]
        lost = seen & (self._last_bits[b] == 0)
        unexplained = np.count_nonzero(lost)
        if unexplained < p.unexplained_share * max(np.count_nonzero(seen), 1):
            return theta, st, 0
        ready = self._frames >= self._retry_at
        # above water or hidden alone is no reason (nothing better can be found there, and the far
        # arm is hidden half the time): a limb re-entering the water leaves a blob
        suspect = {int(s) for s in rig.limbs if ready[s] and uw[s] >= p.above_water_below
                   and expo[s] >= p.occluded_below and fitq[s] < p.refit_below}
        suspect |= {s for s in self._limbs_near_blobs(lost, root_uv, theta) if ready[s]}
        if not suspect:
            return theta, st, 0
        e_best = self.objective(cost, root_uv, theta)
        kept = 0
        lam = p.prior_px_per_deg2 * p.recover_prior_share
        for seg in [int(s) for s in rig.limbs if s in suspect]:
            sub = rig.subtrees[seg]
            n_pts = sum(rig.off[m + 1] - rig.off[m] for m in sub)
            found = False
            for trial in self._limb_candidates(cost, root_uv, theta, seg, lam):
                e = self.objective(cost, root_uv, trial)
                if e < e_best - max(p.recover_gain_px, p.recover_gain_share * n_pts):
                    st_t = self.stats(sil, valid, root_uv, trial, internal=True)
                    uw_pts = st_t[sub, 1].sum()
                    # Tried and left out: refusing an arm re-placed mostly inside the rest of the
                    # body (under 35 % of its points its own). On a recording of seed 4 the near arm
                    # re-placed into the trunk started a swap of both arms over 190 frames, and the
                    # rule mended it (arms 72 -> 9-24° RMSE), but on two of the demo's three
                    # recordings both arms were then lost for the whole recording (110°). Only for
                    # an arm that was above water before the search: the same on seed 4, five
                    # bench-recordings mixed (arms 20.7 / 18.2 / 18.0 / 22.4 / 21.7 -> 20.7 / 18.8 /
                    # 18.0 / 21.2 / 24.3°), and one of the demo scene's three lost both arms (110°).
                    if (uw_pts > 0 and st_t[sub, 2].sum() >= p.recover_min_fit * uw_pts
                            and self._share_on_partner(seg, valid) <= self._max_partner[seg]
                            and not self._on_partner_angle(seg, trial)):
                        theta, e_best, found = trial, e, True
            if found:
                kept += 1
                self._replaced.append(seg)
                moved = np.abs(theta - self._pre_recover) > p.recover_velocity_reset_deg
                self._velocity_reset |= moved
            else:
                # nothing better: a limb above water or hidden stays so for a while; try again later
                self._retry_at[seg] = self._frames + p.recover_backoff
        if kept:
            st = self.stats(sil, valid, root_uv, theta, internal=True)
        return theta, st, kept

    def _legs_miss(self, st) -> float:
        """Share of the legs' under-water points off the silhouette (``st`` from :meth:`stats`).
        With the knees exchanged the shanks cross and a median 7 % of the legs' points miss; in
        nine frames of ten of the rest under 3 % (front crawl renderings 1-3, 7, 11, 13, 15)."""
        legs = self._leg_segments
        return float((st[legs, 1] - st[legs, 2]).sum()) / max(float(st[legs, 1].sum()), 1.0)

    def _untangle_knees(self, sil, valid, cost, root_uv, theta, st):
        """Both legs with the thighs exchanged (:mod:`.knees`), kept when eq. 7 drops by a large
        share of the legs' points; the legs then start the next frame at rest. Not traced back
        (:mod:`.retrace`): the exchange is found where the wrong stretch begins in the tracking's
        order (18 front crawl renderings: the same result with and without)."""
        p = self.p
        cand, gain = exchanged_knees(self, cost, root_uv, theta, self._thighs)
        if gain < p.knee_exchange_gain_share * self._leg_points:
            return theta, st
        self._velocity_reset |= np.abs(cand - theta) > p.recover_velocity_reset_deg
        return cand, self.stats(sil, valid, root_uv, cand, internal=True)

    def _on_partner_angle(self, seg: int, theta) -> bool:
        """An arm re-placed along the other arm (their first segments within
        ``recover_min_partner_deg_arm``). In front crawl the arms are half a turn apart; an
        arm searched for while above water (the recovery) finds the other arm's pixels when that
        arm's model has sunk into the trunk, which the pixel-share test cannot see (the demo: the
        near arm on the far one for 81 frames)."""
        partner = self._partner.get(seg)
        lim = self.p.recover_min_partner_deg_arm
        if partner is None or not lim or seg not in self._arm_tops:
            return False
        return abs((theta[seg] - theta[partner] + 180.0) % 360.0 - 180.0) < lim

    def lies_on_partner(self, sil, valid, root_uv, theta, top: int) -> bool:
        """Arm ``top`` at ``theta`` lies on the other arm, by the lost-limb search's tests: too
        much of its pixels on it, or along it. Legs are not tested: they cross every kick, and a
        thigh behind the other is what a side view shows (the re-traced legs lost 0.2° of thigh
        RMSE over 9 front crawl renderings when they were)."""
        if top not in self._arm_tops:
            return False
        sil = np.ascontiguousarray(sil, dtype=np.bool_)
        valid = np.ascontiguousarray(valid, dtype=np.bool_)
        self.stats(sil, valid, np.asarray(root_uv, float), np.asarray(theta, float), internal=True)
        return (self._share_on_partner(top, valid) > self._max_partner[top]
                or self._on_partner_angle(top, theta))

    def _share_on_partner(self, seg: int, valid) -> float:
        """Share of the limb's under-water pixels (at the pose of the last :meth:`stats`) lying on
        the other side's same limb: an arm re-placed onto the other arm explains pixels the other
        arm's model misses, but it is a swap, not a recovery (with arms in opposition the two
        cross only near the shoulder)."""
        partner = self._partner.get(seg)
        if partner is None:
            return 0.0
        bits = self._last_bits
        mine = (bits & self._sub_bits[seg]) != 0
        mine &= valid
        n = np.count_nonzero(mine)
        if n == 0:
            return 0.0
        return np.count_nonzero(mine & ((bits & self._sub_bits[partner]) != 0)) / n

    def _limbs_near_blobs(self, lost, root_uv, theta) -> set[int]:
        """Limbs (their first segment) within whose reach an unexplained blob of silhouette lies
        (``lost``: the unexplained pixels of the frame's box, ``self._box``)."""
        import cv2

        rig, p = self.rig, self.p
        # a lost limb leaves a blob as thick as a limb; the thin slivers along the body's outline
        # (its shape never matches the silhouette to the pixel) are no reason to search
        x0, y0, w0, h0 = cv2.boundingRect(lost.view(np.uint8))  # the work is where the lost pixels are
        if w0 == 0:
            return set()
        roi = np.ascontiguousarray(lost[y0:y0 + h0, x0:x0 + w0]).view(np.uint8)
        thick = cv2.morphologyEx(roi, cv2.MORPH_OPEN, self._blob_kernel)
        if not cv2.countNonZero(thick):  # only slivers: so on seven frames in ten of front crawl
            return set()
        n, _, stats, _ = cv2.connectedComponentsWithStats(thick, connectivity=8, ltype=cv2.CV_32S)
        stats[:, 0] += x0 + (self._box[1].start or 0)  # ``lost`` is the box's (see _recover)
        stats[:, 1] += y0 + (self._box[0].start or 0)
        min_px = p.recover_blob_share * rig.off[-1]
        blobs = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_px]
        if not blobs:
            return set()
        J = self.joints(root_uv, theta)
        out = set()
        for s in self._limb_tops:
            reach = rig.length_px[rig.subtrees[s]].sum()
            for b in blobs:
                x, y, w, h = stats[b, :4]
                # the blob's nearest point to the joint (its box) within the limb's reach
                du = max(x - J[s, 0], 0.0, J[s, 0] - (x + w))
                dv = max(y - J[s, 1], 0.0, J[s, 1] - (y + h))
                if np.hypot(du, dv) <= reach:
                    out.add(int(s))
                    break
        return out

    def _limb_candidates(self, cost, root_uv, theta, seg, lam):
        """Poses that re-place the limb from ``seg`` down, each refined by the 1-D searches."""
        rig, p = self.rig, self.p
        self._pre_recover = theta.copy()
        child = int(rig.main_child[seg])
        raw = []
        if child >= 0:
            k = np.nonzero(rig.limited == child)[0]
            rel = theta[child] - theta[seg]
            r_lo, r_hi = (rig.rel_min[k[0]], rig.rel_max[k[0]]) if len(k) else (rel - 90.0, rel + 90.0)
            out_th = np.zeros((p.recover_candidates, rig.n))
            out_e = np.zeros(p.recover_candidates)
            J = self.joints(root_uv, theta)
            self._clear_cover()
            S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, self._all, theta, J, 1)
            self._check_tags()
            S.search_limb_grid(cost, self.cover, self.mark, self.rows, self.tag, rig.pts_coarse, rig.off_coarse, rig.pts,
                               rig.off, rig.parent, rig.joint_off, rig.order, rig.subtrees[seg], rig.subtrees[child],
                               np.array([seg, child], np.int64),
                               np.asarray(root_uv, float), theta, 180.0, p.recover_grid_step_deg, r_lo, r_hi,
                               p.recover_grid_step_deg * 2.0, p.recover_tie_px_per_deg2, rig.limited, rig.rel_min, rig.rel_max, out_th, out_e)
            # the current pose competes too: often only the hand or foot was lost
            raw = [theta.copy()] + [out_th[i].copy() for i in range(len(out_e)) if out_e[i] < 1e299]
        else:
            raw = [theta.copy()]
        for trial in raw:
            J = self.joints(root_uv, trial)
            self._clear_cover()
            S.render(self.cover, self.mark, self.rows, rig.pts, rig.off, self._all, trial, J, 1)
            # no pull to the prediction here (the prediction is what was lost)
            first = True
            for m in rig.subtrees[seg]:
                if child < 0 and first:
                    rng = 180.0  # a hand or foot alone: the full circle
                elif first or m == child:
                    rng = p.recover_refine_deg
                else:
                    # deeper segments were not on the grid: re-aimed within their joint's range
                    rng = p.recover_child_range_deg
                self._segment(cost, root_uv, trial, trial.copy(), int(m), rng, False, lam=lam)
                first = False
            yield trial

    def step(self, sil: np.ndarray, valid: np.ndarray) -> PoseResult:
        root_uv, theta, omega = self.predict()
        self._velocity_reset[:] = False
        res = self.fit(sil, valid, root_uv, theta, omega=omega)
        if self._velocity_reset.any():
            # a re-placed limb: the jump is no motion, so the next prediction starts it at rest
            r_prev, t_prev = self.history[-1]
            t_prev = t_prev.copy()
            t_prev[self._velocity_reset] = res.theta[self._velocity_reset]
            self.history[-1] = (r_prev, t_prev)
        self.history.append((res.root_uv, res.theta))
        if self.p.waist_follow_frames > 0:
            w0, w1 = self.rig.waist
            self._waist_seen.append(float(res.theta[w0] - res.theta[w1]))
            self._waist_rest = float(np.mean(self._waist_seen))
        if len(self.history) > 3:
            self.history.pop(0)
        return res

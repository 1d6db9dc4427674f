"""kinematics: joint angles, CoM and its velocity, cycles, stroke/stride metrics, exports.

Input: the track of the latest of the ``fill``, ``sides`` or ``register`` stages that has run
(a ``.npz`` in the layout of :mod:`poolcap.kinematics.track`), or ``track = "path.npz"`` in the
parameters (relative to the session folder); and the ``calib`` stage's ``calibration.json``.

Parameters (section ``[kinematics]``): every field of :class:`poolcap.kinematics.analysis.Options`
— ``sex`` (de Leva table, ``male``/``female``), ``direction`` (``auto``/``+x``/``-x``),
``side_filmed``, ``smoothing`` (``butterworth``/``spline``), ``cutoff_hz`` (none = automatic),
``spline_smooth``, ``belt_speed_mps`` (treadmill), ``contact_speed_fraction``, ``cycle_arm``,
``cycle_foot``, ``resample`` (default ``[24, 101]``).

Outputs: ``metrics.json``, ``joint_angles.csv``, ``segment_angles.csv``, ``joint_positions.csv``,
``com.csv``, ``cycles_n24.npz``/``cycles_n101.npz`` with ``cycles_*_mean.csv``, and the exports
``joint_angles.mot`` (OpenSim), ``joint_positions.trc`` (OpenSim, Kinovea), ``kinematics.c3d``.
"""

from __future__ import annotations

from ..calib import calibration as calib_file
from . import analysis, export
from .track import find_track
from .track import load as load_track

NAME = "kinematics"
REQUIRES = ["fill", "calib"]  # the track: fill's, or sides' or register's if fill has not run


def run(ctx) -> None:
    opts = analysis.Options.from_params(dict(ctx.params))
    track_path = find_track(ctx, NAME)
    track = load_track(track_path)
    cal = calib_file.load(ctx.input("calib") / "calibration.json")
    res = analysis.analyse(track, cal.to_world, opts)
    files = export.write_all(res, ctx.out)
    m = res.metrics
    keys = ("mean_speed_mps", "stroke_rate_cpm", "stroke_rate_from_period_cpm", "stroke_length_m", "velocity_cv_pct", "index_of_coordination_pct",
            "kicks_per_cycle", "stride_frequency_hz", "stride_length_m", "contact_time_s", "flight_time_s",
            "stride_angle_deg", "cycles", "strides")
    ctx.record(outputs=files, track=str(track_path.name), summary={k: m[k] for k in keys if k in m})

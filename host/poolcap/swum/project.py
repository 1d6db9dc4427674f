"""A Swumsuit project (the three input files of a sample) and how to read one."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from .dynamics import Swimmer
from .files import BodyGeometry, JointMotion, read_body_geometry, read_joint_motion, read_settings
from .fluid import FluidModel


@dataclass
class Project:
    """A Swumsuit project: the three input files."""

    geometry: BodyGeometry
    motion: JointMotion
    settings: dict

    def swimmer(self, *, fluid: FluidModel | None = None, steps_per_cycle: int | None = None,
                rescale_to_weight: bool = False, interpolation: str = "spline",
                harmonics: int | None = None) -> Swimmer:
        s = self.settings
        return Swimmer(self.geometry, self.motion, float(s["cycle"]),
                       fluid=fluid or FluidModel.from_settings(s),
                       steps_per_cycle=int(steps_per_cycle or s.get("time_step", 72)),
                       divl=int(s.get("divl", 10)), rescale_to_weight=rescale_to_weight,
                       interpolation=interpolation, harmonics=harmonics)


def load_project(folder: str | Path) -> Project:
    folder = Path(folder)
    names = ("body_geometry.dat", "joint_motion.dat", "analysis_settings.dat")
    missing = [n for n in names if not (folder / n).is_file()]
    if missing:
        raise UserError(f"{folder} is not a Swumsuit project: missing {', '.join(missing)}")
    settings = read_settings(folder / "analysis_settings.dat")
    if "cycle" not in settings:
        raise UserError(f"{folder / 'analysis_settings.dat'}: no 'cycle=' (stroke cycle in seconds)")
    return Project(read_body_geometry(folder / "body_geometry.dat"),
                   read_joint_motion(folder / "joint_motion.dat"), settings)

"""SWUM-style swimming dynamics: fluid forces, speed and efficiency from the measured motion.

Our own implementation of the model of Nakashima et al. (2007) as reconstructed in the project's
research notes (swum-spec): 21 truncated elliptic cones, per-element normal drag, tangential
drag, added mass and buoyancy with the free surface, and a free-floating base solved by
Newton–Euler with the added mass on the left-hand side.

Public API::

    project = load_project(folder)              # Swumsuit body_geometry / joint_motion / settings
    swimmer = project.swimmer()                  # or Swimmer(geom, motion, cycle, fluid=...)
    result = simulate(swimmer, cycles=5, settings=project.settings)
    result.summary["speed_mps"], result.summary["efficiency"]
"""

from __future__ import annotations

# Names resolve on first use (PEP 562): the dynamics pull in scipy, and ``poolcap --help`` or a
# command that only reads files should not wait for it.
from .._lazy import lazy_attributes

_WHERE = {
    "Project": "project", "load_project": "project", "Swimmer": "dynamics", "FluidModel": "fluid",
    "simulate": "simulate", "Result": "simulate", "BodyGeometry": "files", "JointMotion": "files",
    "read_body_geometry": "files", "read_joint_motion": "files", "read_settings": "files",
    "write_body_geometry": "files", "write_joint_motion": "files", "write_settings": "files",
}
__all__ = list(_WHERE)

__getattr__ = lazy_attributes(__name__, _WHERE)

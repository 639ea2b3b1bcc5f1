"""rmplan: reflected-mass-aware motion planning for robot arms.

The math lives in Rust (the ``rmplan`` core crate); this package converts numpy arrays and forwards.

* :class:`Robot` — a serial chain from a URDF: reflected mass (RM) and its gradient, worst-case direction,
  forward kinematics, for one configuration ``(dof,)`` or a batch ``(N, dof)``.
* :func:`plan` — the planners of ``rmplan plan`` (rrtstar, rrtstar-rm, dm, dm-rm, clik-rm, ...), returning the
  command line's JSON as a dict with numpy arrays.
* :mod:`rmplan.iso15066` — ISO/TS 15066 transient-contact speed limits from RM.
* :mod:`rmplan.ompl` — pieces for scripts that plan with PyPI ``ompl`` 2.0.1 (imported on first use, so that
  ``import rmplan`` does not need PyPI ``ompl``).
"""

import importlib

from . import iso15066
from ._rmplan import DEFAULT_RM_CAP_KG, Robot, __version__, plan, planner_names

__all__ = ["DEFAULT_RM_CAP_KG", "Robot", "__version__", "iso15066", "ompl", "plan", "planner_names"]


def __getattr__(name):
    # rmplan.ompl needs PyPI ompl: import it only when a script asks for it.
    if name == "ompl":
        return importlib.import_module(".ompl", __name__)
    raise AttributeError(f"module 'rmplan' has no attribute '{name}'")

"""An oracle independent of ``planner/``: a dense path checker and a reference optimum.

Nothing here imports ``planner``; it reads only a scenario's data (airspace, terrain peaks or
height grid, no-fly cylinders, vehicles, constraints), as the attributes of a ``Scenario``
object.  Tests and benchmarks import it as ``bench.oracle`` (``from bench.oracle import checker``;
benchmarks run from the repository root as ``python -m bench.NAME``).
"""
from .checker import FreeSpace, Violation, check_path, check_plan, plan_motion, separation, shift_breaches

__all__ = ["FreeSpace", "Violation", "check_path", "check_plan", "plan_motion", "separation", "shift_breaches"]

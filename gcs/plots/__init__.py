"""The pictures: of a plan (``gcs plan``) and of a replayed flight (``gcs replay``), drawn with
matplotlib on its headless Agg backend (set here, before any picture module loads pyplot).
Plotting lives here and never inside the planner, the link or the flight.

Which module answers what:

* ``plan``: the paths over the terrain (3-D), the top view, the altitude profiles, and
  :func:`plot_plan`, which writes every picture of a plan;
* ``convergence``: the best route cost per colony against the iteration (the paper's figures 7, 9);
* ``separation``: every pair's distance over time against d_ss(t) (eq. 2), planned and flown;
* ``tracks``: a replay's flown tracks against the plan, the threats and the swaps in flight;
* ``animation``: ``replay.gif``, the flight with its threats and swaps as they happen;
* ``replay``: :func:`plot_replay`, which writes every picture of a replay;
* ``depth``: which pieces of a path a no-fly cylinder hides in the 3-D view (geometry, no drawing);
* ``base``: what they share: sizes, colours, the top-view background, titles, writing a PNG.

Each picture has a ``fig_*`` form (the figure, for notebooks and tests) and a ``plot_*`` form
(writes a PNG of a fixed pixel size, returns its path).  Units: km in the scenario's local frame,
s, m/s.
"""
import matplotlib

matplotlib.use("Agg")  # headless: no display is needed or wanted

from .plan import PLAN_PICTURES, plot_plan  # noqa: E402
from .replay import plot_replay  # noqa: E402

__all__ = ["PLAN_PICTURES", "plot_plan", "plot_replay"]

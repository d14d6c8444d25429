"""The live page's trails, kept cheap for the browser and bounded however long the flight.

Each vehicle's trail is drawn in two parts, each a multi-line source with a row per vehicle
(``xs``, ``ys``, ``colour``, ``sysid``): its older part (:attr:`gcs.view.page.Page.trails`, replaced
rarely) and its newest part (``Page.trails_new``: from the older part's last point on, replaced at
each update, so the trail reaches the marker).  Once a vehicle's newest part has ``new_points``
points, every newest part moves onto the older one, which keeps the newest ``max_points`` points
of each vehicle.  So an update sends the browser a few points a vehicle and it strokes two rows a
vehicle, however long the flight; the older part (``max_points`` a vehicle) goes now and then.
Coordinates are the page's (:class:`gcs.view.scene.Frame`), sent as float32 arrays.
"""
from __future__ import annotations

import numpy as np

TRAIL_POINTS = 1200  # trail points per vehicle the page keeps, the newest (20 min at a point a second)
NEW_POINTS = 60      # points of a vehicle's newest part before it moves onto the older part


def _rows(parts: dict, colour) -> dict:
    order = sorted(parts)
    return {"xs": [parts[s][0] for s in order], "ys": [parts[s][1] for s in order],
            "colour": [colour(s) for s in order], "sysid": order}


class TrailFeed:
    """Sends each vehicle's trail points to the page's two trail sources (module docstring), in
    ``frame``'s coordinates, ``colour(sysid)`` its colour."""

    def __init__(self, older, newest, frame, colour, *, max_points: int = TRAIL_POINTS,
                 new_points: int = NEW_POINTS):
        self.older, self.newest, self.frame, self.colour = older, newest, frame, colour
        self.max_points, self.new_points = max_points, new_points
        self.old: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # sysid -> the older part's x, y
        self.new: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # sysid -> the newest part's x, y
        self.moves = 0  # times the newest parts moved onto the older

    def add(self, points: dict) -> None:
        """``points``: {sysid: [(t_s, x_km, y_km), ...]} the trail points not sent yet, in time order."""
        got = False
        for s, pts in points.items():
            if not len(pts):
                continue
            a = np.asarray(pts, float)
            x, y = (np.asarray(c, np.float32) for c in self.frame.xy(a[:, 1], a[:, 2]))
            nx, ny = self.new.get(s, (np.zeros(0, np.float32), np.zeros(0, np.float32)))
            self.new[s] = (np.concatenate([nx, x])[-self.max_points:], np.concatenate([ny, y])[-self.max_points:])
            got = True
        if not got:
            return
        if max(len(x) for x, _ in self.new.values()) > self.new_points:
            self._move()
        self.newest.data = _rows(self.new, self.colour)

    def _move(self) -> None:
        """Every vehicle's newest part onto its older part; the newest parts start at its last point."""
        for s, (nx, ny) in self.new.items():
            ox, oy = self.old.get(s, (np.zeros(0, np.float32), np.zeros(0, np.float32)))
            skip = 1 if len(ox) else 0  # the newest part starts at the older part's last point
            self.old[s] = (np.concatenate([ox, nx[skip:]])[-self.max_points:],
                           np.concatenate([oy, ny[skip:]])[-self.max_points:])
            self.new[s] = (self.old[s][0][-1:], self.old[s][1][-1:])
        self.older.data = _rows(self.old, self.colour)
        self.moves += 1

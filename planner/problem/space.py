"""Validity: is a point or a straight segment free?  (OMPL's "state validity checker".)

Free means: inside the airspace's x/y bounds, at or below z_max, at or above terrain + clearance,
and outside every no-fly cylinder.  Segments are checked on the continuous terrain by sampling
along them (10 m by default), not only at their ends.
"""
from __future__ import annotations

import numpy as np

from ..scenario import Scenario

TOL_KM = 1e-6  # 1 mm: floating-point slack on every inequality
SAMPLE_KM = 0.01  # the 10 m sampling of the final check


class Space:
    """The free airspace of a scenario; every method is vectorised over points."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.terrain = scenario.terrain
        a = scenario.airspace
        self.x_km = a.x_km
        self.y_km = a.y_km
        self.z_max_km = a.z_max_km
        self.clearance_km = scenario.constraints.clearance_km
        nf = scenario.no_fly
        self._nf = np.array([[z.x_km, z.y_km, z.radius_km, z.top_km] for z in nf], float).reshape(-1, 4)

    def ground_km(self, x, y):
        return self.terrain.height_km(x, y)

    def margin_km(self, p: np.ndarray) -> np.ndarray:
        """Signed distance-like margin (km) of points (..., 3): >= 0 is free.

        The minimum of: height above terrain + clearance, depth below z_max, distance inside the
        x/y bounds, and, per no-fly cylinder, the larger of horizontal distance outside its radius
        and height above its top.
        """
        p = np.asarray(p, float)
        return self.margin_at(self.column_parts(p[..., 0], p[..., 1]), p[..., 2])

    def column_parts(self, x, y):
        """The z-independent parts of :meth:`margin_km` at (x, y) km: (terrain + clearance, margin
        inside the x/y bounds, per no-fly cylinder the horizontal distance outside its radius).
        Points above one another share them, so the lattice computes them once per column."""
        floor = self.terrain.height_km(x, y) + self.clearance_km
        hb = np.minimum(np.minimum(x - self.x_km[0], self.x_km[1] - x), np.minimum(y - self.y_km[0], self.y_km[1] - y))
        outs = [np.hypot(x - cx, y - cy) - r for cx, cy, r, _top in self._nf]
        return floor, hb, outs

    def margin_at(self, parts, z):
        """:meth:`margin_km` from :meth:`column_parts` (broadcast against heights ``z`` km)."""
        floor, hb, outs = parts
        m = np.minimum(np.minimum(z - floor, self.z_max_km - z), hb)
        for out, top in zip(outs, self._nf[:, 3]):
            m = np.minimum(m, np.maximum(out, z - top))
        return m

    def points_ok(self, p: np.ndarray) -> np.ndarray:
        return self.margin_km(p) >= -TOL_KM

    def segments_margin(self, a: np.ndarray, b: np.ndarray, step_km: float = SAMPLE_KM, chunk: int = 400_000,
                        refine: bool = True) -> np.ndarray:
        """Minimum margin (km) along each segment a[i] -> b[i], sampled at most ``step_km`` apart;
        with ``refine``, segments that come within 2 steps of a limit are searched between the
        samples around their lowest one (golden section)."""
        a = np.atleast_2d(np.asarray(a, float))
        b = np.atleast_2d(np.asarray(b, float))
        a, b = np.broadcast_arrays(a, b)
        n = len(a)
        out = np.empty(n)
        length = np.linalg.norm(b - a, axis=1)
        counts = np.maximum(2, np.ceil(length / step_km).astype(int) + 1)
        order = np.argsort(counts)
        sc = counts[order]
        i = 0
        while i < n:
            # group segments of similar sample count so the padded block stays small
            c = sc[i]
            j = max(i + 1, int(np.searchsorted(sc, max(c * 2, c + 8), side="right")))
            big = np.nonzero((np.arange(i + 1, j) - i + 1) * sc[i + 1:j] > chunk)[0]
            j = i + 1 + int(big[0]) if len(big) else j
            idx = order[i:j]
            k = counts[idx].max()
            t = np.linspace(0.0, 1.0, k)
            pts = a[idx, None, :] + (b[idx] - a[idx])[:, None, :] * t[None, :, None]
            m = self.margin_km(pts)
            w = np.argmin(m, axis=1)
            out[idx] = m[np.arange(len(idx)), w]
            # the margin can dip between samples only where it comes near the limit there
            near = np.nonzero(refine & (out[idx] < 2.0 * step_km))[0]
            if len(near):
                r, wn = idx[near], w[near]
                out[r] = np.minimum(out[r], self._refine(a[r], b[r], t[np.maximum(wn - 1, 0)], t[np.minimum(wn + 1, k - 1)]))
            i = j
        return out

    def _refine(self, a, b, lo, hi, iters: int = 9):
        """Golden-section search of the margin on [lo, hi] of each segment (around its lowest
        sample): a clip of a cylinder's rim or a terrain crest between two samples is found too."""
        g = 0.5 * (np.sqrt(5.0) - 1.0)
        d = b - a
        t1, t2 = hi - g * (hi - lo), lo + g * (hi - lo)
        m1 = self.margin_km(a + d * t1[:, None])
        m2 = self.margin_km(a + d * t2[:, None])
        best = np.minimum(m1, m2)
        for _ in range(iters):  # one new point per step: the other inner point is kept
            left = m1 < m2
            hi = np.where(left, t2, hi)
            lo = np.where(left, lo, t1)
            tn = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
            mn = self.margin_km(a + d * tn[:, None])
            best = np.minimum(best, mn)
            t1, t2 = np.where(left, tn, t2), np.where(left, t1, tn)
            m1, m2 = np.where(left, mn, m2), np.where(left, m1, mn)
        return best

    def segments_ok(self, a, b, step_km: float = SAMPLE_KM) -> np.ndarray:
        return self.segments_margin(a, b, step_km) >= -TOL_KM

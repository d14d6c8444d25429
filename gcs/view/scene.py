"""What the web view draws that does not move: the terrain (a hillshade and contour lines computed
from the scenario's terrain), the airspace, the planned paths, starts and goals, the no-fly zones
and the threats' definitions (where each is at a given time is :func:`threat_rows`).

Everything is in one :class:`Frame`: the scenario's local km (x east, y north) by default, or
Web Mercator metres when a basemap is drawn under it (``tiles``), so the view's geometry sits on
the tiles.  Heights km above the datum, times s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import contourpy
import numpy as np

from ..mission.geodesy import local_to_latlon_e7

PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
           "#bcbd22", "#17becf")  # one colour per vehicle, as the pictures (matplotlib's tab10)
EARTH_M = 6378137.0  # Web Mercator's sphere
# hypsometric colours of the terrain, low to high (green lowland, sand, brown, snow)
TERRAIN_STOPS = ((0.0, (0.45, 0.78, 0.50)), (0.35, (0.93, 0.91, 0.62)), (0.7, (0.70, 0.56, 0.44)),
                 (1.0, (0.97, 0.96, 0.95)))


@dataclass(frozen=True)
class Frame:
    """Local km -> the page's coordinates: km as they are, or Web Mercator metres around the
    scenario's origin (``mercator``)."""

    origin: object = None
    mercator: bool = False

    def xy(self, x_km, y_km) -> tuple[np.ndarray, np.ndarray]:
        x, y = np.asarray(x_km, float), np.asarray(y_km, float)
        if not self.mercator:
            return x, y
        lat, lon = local_to_latlon_e7(x, y, self.origin)
        lat, lon = np.radians(lat / 1e7), np.radians(lon / 1e7)
        return EARTH_M * lon, EARTH_M * np.log(np.tan(math.pi / 4 + lat / 2))

    def per_km(self) -> float:
        """Page units per km at the origin (1, or Mercator's metres per km east there)."""
        if not self.mercator:
            return 1.0
        x, _ = self.xy([0.0, 1.0], [0.0, 0.0])
        return float(x[1] - x[0])

    @property
    def units(self) -> str:
        return "Web Mercator m" if self.mercator else "km"


@dataclass
class Scene:
    """The static layers of the view (module docstring) in ``frame``'s coordinates."""

    title: str
    frame: Frame
    bounds: tuple[float, float, float, float]  # x0, y0, x1, y1 of the airspace
    terrain_rgba: np.ndarray                   # (n, n) uint32, row 0 at the south
    contours: dict                             # {"xs", "ys", "level_km"} one entry per line
    contour_labels: dict                       # {"x", "y", "text"}
    vehicles: list[dict]                       # sysid, colour, label, path xs/ys/zs (km), length, speed
    no_fly: dict                               # {"x", "y", "r", "text"}
    threats: list = field(default_factory=list)  # planner Threat objects (their own local km)
    horizon_s: float = 0.0                     # the plan's latest arrival
    scenario: object = None

    def colour(self, sysid: int) -> str:
        return self._colours.get(sysid, "#000000")

    @cached_property
    def _colours(self) -> dict:
        return {v["sysid"]: v["colour"] for v in self.vehicles}


def hillshade(z_km: np.ndarray, cell_km: tuple[float, float], azimuth_deg: float = 315.0,
              altitude_deg: float = 45.0) -> np.ndarray:
    """Horn's hillshade in [0, 1] of a height grid (row 0 south, km) lit from ``azimuth_deg``
    (clockwise from north) at ``altitude_deg`` above the horizon."""
    dzdy, dzdx = np.gradient(z_km, cell_km[1], cell_km[0])
    slope = np.arctan(np.hypot(dzdx, dzdy))
    aspect = np.arctan2(-dzdx, -dzdy)  # the downhill direction, clockwise from north
    zen, az = math.radians(90.0 - altitude_deg), math.radians(azimuth_deg)
    shade = math.cos(zen) * np.cos(slope) + math.sin(zen) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)


def terrain_image(z_km: np.ndarray, shade: np.ndarray, alpha: float = 1.0) -> np.ndarray:
    """Hypsometric colours times the hillshade, packed as Bokeh's RGBA uint32 image."""
    lo, hi = float(z_km.min()), float(z_km.max())
    h = (z_km - lo) / (hi - lo) if hi > lo else np.zeros_like(z_km)
    at = [s for s, _ in TERRAIN_STOPS]
    rgb = np.stack([np.interp(h, at, [c[k] for _, c in TERRAIN_STOPS]) for k in range(3)], axis=-1)
    rgb *= (0.55 + 0.45 * shade)[..., None]
    img = np.empty(z_km.shape, dtype=np.uint32)
    view = img.view(dtype=np.uint8).reshape(*z_km.shape, 4)
    view[..., :3] = np.clip(255 * rgb, 0, 255).astype(np.uint8)
    view[..., 3] = int(255 * alpha)
    return img


def contour_lines(X, Y, Z, frame: Frame, n_levels: int = 8) -> tuple[dict, dict]:
    """Contour lines at round heights (contourpy), and one label per level on its longest line."""
    lo, hi = float(Z.min()), float(Z.max())
    if hi - lo < 1e-9:
        return {"xs": [], "ys": [], "level_km": []}, {"x": [], "y": [], "text": []}
    step = _round_step((hi - lo) / n_levels)
    levels = np.arange(math.floor(lo / step) * step + step, hi, step)
    gen = contourpy.contour_generator(X, Y, Z, line_type="Separate")
    lines, labels = {"xs": [], "ys": [], "level_km": []}, {"x": [], "y": [], "text": []}
    for lv in levels:
        segs = [s for s in gen.lines(float(lv)) if len(s) > 2]
        for s in segs:
            x, y = frame.xy(s[:, 0], s[:, 1])
            lines["xs"].append(np.round(x, 4))  # arrays: sent to the page as binary, not as JSON lists
            lines["ys"].append(np.round(y, 4))
            lines["level_km"].append(float(lv))
        if segs:  # on its longest line, at a place that differs from level to level
            s = max(segs, key=len)
            j = int(len(s) * ((0.13 + 0.38 * len(labels["text"])) % 1.0))
            x, y = frame.xy(s[j, 0], s[j, 1])
            labels["x"].append(float(x))
            labels["y"].append(float(y))
            labels["text"].append(f"{lv:g} km")
    return lines, labels


def _round_step(raw: float) -> float:
    mag = 10 ** math.floor(math.log10(raw))
    return min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=10 * mag)


def build_scene(scenario, plan, *, tiles: bool = False, grid: int = 200) -> Scene:
    """The scene of ``plan`` (a PlanResult, or None: the scenario's starts and goals only) over
    ``scenario``; ``tiles``: in Web Mercator metres, for a basemap under it."""
    frame = Frame(scenario.origin, tiles)
    (x0, x1), (y0, y1) = scenario.airspace.x_km, scenario.airspace.y_km
    xs, ys = np.linspace(x0, x1, grid), np.linspace(y0, y1, grid)
    X, Y = np.meshgrid(xs, ys)
    Z = np.asarray(scenario.terrain.height_km(X, Y), float)
    img = terrain_image(Z, hillshade(Z, (xs[1] - xs[0], ys[1] - ys[0])), alpha=0.6 if tiles else 1.0)
    lines, labels = contour_lines(X, Y, Z, frame)
    bx, by = frame.xy([x0, x1], [y0, y1])
    vehicles = []
    for i, v in enumerate(plan.vehicles if plan is not None else []):
        p = np.asarray(v.path_km, float)
        px, py = frame.xy(p[:, 0], p[:, 1])
        vehicles.append({"sysid": v.sysid, "colour": PALETTE[i % len(PALETTE)], "xs": px.tolist(), "ys": py.tolist(),
                         "zs": p[:, 2].tolist(), "label": f"UAV {v.sysid}: {v.length_km:.2f} km, {v.speed_m_s:.1f} m/s",
                         "length_km": v.length_km, "speed_m_s": v.speed_m_s})
    if plan is None:
        for i, v in enumerate(scenario.vehicles):
            s, g = np.asarray(v.start_km, float), np.asarray(v.goal_km, float)
            px, py = frame.xy([s[0], g[0]], [s[1], g[1]])
            vehicles.append({"sysid": v.sysid, "colour": PALETTE[i % len(PALETTE)], "xs": px.tolist(),
                             "ys": py.tolist(), "zs": [s[2], g[2]], "label": f"UAV {v.sysid}: start and goal (not planned)",
                             "length_km": math.nan, "speed_m_s": math.nan})
    nx, ny = frame.xy([z.x_km for z in scenario.no_fly], [z.y_km for z in scenario.no_fly])
    no_fly = {"x": nx.tolist(), "y": ny.tolist(), "r": [z.radius_km * frame.per_km() for z in scenario.no_fly],
              "text": [f"no-fly to {z.top_km:g} km" for z in scenario.no_fly]}
    horizon = max((v.arrival_s for v in plan.vehicles), default=0.0) if plan is not None else 0.0
    return Scene(f"{scenario.name}" + (f" ({plan.algorithm})" if plan is not None else ""), frame,
                 (float(bx[0]), float(by[0]), float(bx[1]), float(by[1])), img, lines, labels, vehicles, no_fly,
                 list(scenario.threats), horizon, scenario)


def threat_rows(scene: Scene, t_s: float) -> dict:
    """The threats that exist at ``t_s`` (s), where they are then: columns x, y, r (page units),
    lx, ly, align (its label's place, outside the circle, toward the map's middle), text."""
    out = {"x": [], "y": [], "r": [], "lx": [], "ly": [], "align": [], "text": []}
    mid = 0.5 * (scene.bounds[0] + scene.bounds[2])
    for th in scene.threats:
        if th.known_s <= t_s <= th.until_s:
            cx, cy = th.centre_at(t_s)
            x, y = scene.frame.xy(float(cx), float(cy))
            r = th.radius_km * scene.frame.per_km()
            out["x"].append(float(x))
            out["y"].append(float(y))
            out["r"].append(r)
            east = float(x) <= mid  # the label just outside the circle, on the side toward the middle
            out["lx"].append(float(x) + (0.72 if east else -0.72) * r)
            out["ly"].append(float(y) + 0.72 * r)
            out["align"].append("left" if east else "right")
            out["text"].append(f"{th.ident} (known {th.known_s:g} s, to {th.top_km:g} km)")
    return out


def threat_defs(scene: Scene) -> dict:
    """Every threat's definition for the page's own script (the standalone page moves them):
    centre at known_s and velocity in page units (per s), radius, known_s, until_s (-1: stays),
    the map's middle (x)."""
    out = {k: [] for k in ("x", "y", "vx", "vy", "r", "known_s", "until_s", "text", "mid")}
    for th in scene.threats:
        x0, y0 = scene.frame.xy(th.x_km, th.y_km)
        x1, y1 = scene.frame.xy(th.x_km + th.velocity_km_s[0], th.y_km + th.velocity_km_s[1])
        for k, v in (("x", x0), ("y", y0), ("vx", x1 - x0), ("vy", y1 - y0)):
            out[k].append(float(v))
        out["r"].append(th.radius_km * scene.frame.per_km())
        out["known_s"].append(th.known_s)
        out["until_s"].append(th.until_s if math.isfinite(th.until_s) else -1.0)
        out["text"].append(f"{th.ident} (known {th.known_s:g} s, to {th.top_km:g} km)")
        out["mid"].append(0.5 * (scene.bounds[0] + scene.bounds[2]))  # labels lean toward the middle
    return out

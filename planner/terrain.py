"""Terrain models: ``height_km(x, y)`` vectorised over numpy arrays.

Local frame: x east, y north, z up, all in km, z measured above the scenario's datum (the
origin's altitude ``alt_m``).  Two kinds:

* :class:`PeaksTerrain` - the paper's model (Table 1, the Duan et al. form)
  ``z(x, y) = sum_i Z_i exp(-((x - x0_i)/xs_i)^2 - ((y - y0_i)/ys_i)^2)``.
* :class:`GridTerrain` - a regular height grid (a ``.npy`` array, or an SRTM ``.hgt`` tile
  resampled onto the local frame), bilinearly interpolated; outside the grid the edge value holds.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Annotated

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from .keys import Number, Table, key


FAR = 50.0  # a peak's exponent beyond which its contribution is dropped (exp(-50) = 2e-22)
BLOCK = 1 << 15  # up to this many points x peaks in one block, beyond peak by peak
CULL_FROM = 8  # with fewer peaks the bounding-box test costs more than it saves


@dataclass(frozen=True)
class Peak(Table):
    """One Gaussian peak: centre (km), height above datum (km), spreads (km); a table of
    ``[terrain] peaks`` in a scenario file."""

    x_km: Annotated[Number, key("centre, east")]
    y_km: Annotated[Number, key("centre, north")]
    height_km: Annotated[Number, key("height Z above the datum", ge=0, le=20)]
    sx_km: Annotated[Number, key("spread along x", gt=0)]
    sy_km: Annotated[Number, key("spread along y", gt=0)]


@dataclass(frozen=True)
class PeaksTerrain:
    """Sum of Gaussian peaks (the paper's terrain, Table 1)."""

    peaks: tuple[Peak, ...]
    kind: str = field(default="peaks", init=False)

    def height_km(self, x, y):
        """Terrain height in km above the datum at local (x, y) km; arrays broadcast.

        Small queries (most are a few hundred points) go as one (peaks, points) block; peaks
        whose exponent exceeds ``FAR`` over the bounding box of the points (a contribution under
        exp(-FAR) = 2e-22 of their height) are left out."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        shape = np.broadcast(x, y).shape
        xf = np.broadcast_to(x, shape).ravel()
        yf = np.broadcast_to(y, shape).ravel()
        out = np.zeros(len(xf))
        P = self._table()
        if len(xf) == 0 or len(P) == 0:
            return out.reshape(shape)
        if len(P) > CULL_FROM:
            dx = np.maximum(0.0, np.maximum(xf.min() - P[:, 0], P[:, 0] - xf.max())) * P[:, 3]
            dy = np.maximum(0.0, np.maximum(yf.min() - P[:, 1], P[:, 1] - yf.max())) * P[:, 4]
            P = P[dx * dx + dy * dy <= FAR]
        if len(xf) * len(P) > BLOCK:  # long arrays: peak by peak
            for px, py, h, ix, iy in P:
                out += h * np.exp(-(((xf - px) * ix) ** 2) - (((yf - py) * iy) ** 2))
            return out.reshape(shape)
        px, py, h, ix, iy = (c[:, None] for c in P.T)
        u = (xf[None] - px) * ix  # (peaks, points)
        v = (yf[None] - py) * iy
        u *= u
        v *= v
        u += v
        np.negative(u, out=u)
        np.exp(u, out=u)
        u *= h
        return u.sum(axis=0).reshape(shape)

    def _table(self):
        """The peaks as an array (n, 5): x, y, height (km), 1 / sx, 1 / sy (1/km), built once."""
        t = self.__dict__.get("_peak_table")
        if t is None:
            t = np.array([[p.x_km, p.y_km, p.height_km, 1.0 / p.sx_km, 1.0 / p.sy_km] for p in self.peaks],
                         float).reshape(-1, 5)
            object.__setattr__(self, "_peak_table", t)
        return t

    def max_height_km(self) -> float:
        """An upper bound of the terrain height (km), used for sizing pictures."""
        return float(sum(p.height_km for p in self.peaks)) if self.peaks else 0.0


@dataclass(frozen=True, eq=False)
class GridTerrain:
    """Height grid ``heights_km[iy, ix]`` at ``x0 + ix*cell``, ``y0 + iy*cell`` (km)."""

    heights_km: np.ndarray
    x0_km: float
    y0_km: float
    cell_km: float
    source: str = ""
    kind: str = field(default="grid", init=False)

    def __post_init__(self):
        h = np.asarray(self.heights_km, dtype=float)
        ny, nx = h.shape
        xs = self.x0_km + self.cell_km * np.arange(nx)
        ys = self.y0_km + self.cell_km * np.arange(ny)
        interp = RegularGridInterpolator((ys, xs), h, method="linear", bounds_error=False, fill_value=None)
        object.__setattr__(self, "_interp", interp)
        object.__setattr__(self, "_xr", (xs[0], xs[-1]))
        object.__setattr__(self, "_yr", (ys[0], ys[-1]))

    def height_km(self, x, y):
        """Bilinear terrain height (km above datum) at local (x, y) km; clamped at the edges."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        shape = np.broadcast(x, y).shape
        xb = np.clip(np.broadcast_to(x, shape), *self._xr)
        yb = np.clip(np.broadcast_to(y, shape), *self._yr)
        pts = np.stack([yb.ravel(), xb.ravel()], axis=-1)
        return self._interp(pts).reshape(shape)

    def max_height_km(self) -> float:
        return float(np.max(self.heights_km))


def read_hgt(path) -> tuple[np.ndarray, float, float]:
    """Read an SRTM ``.hgt`` tile: (heights_m[row, col] north-up, lat_sw_deg, lon_sw_deg).

    The tile is big-endian int16, square (1201 or 3601 samples), named like ``S36E149.hgt`` after
    its south-west corner; -32768 marks a void (filled here with the tile's minimum).
    """
    name = os.path.basename(str(path)).upper()
    if len(name) < 11 or name[0] not in "NS" or name[3] not in "EW":
        raise ValueError(f"{path}: an SRTM tile is named like N47E008.hgt (south-west corner)")
    try:
        lat = int(name[1:3]) * (1 if name[0] == "N" else -1)
        lon = int(name[4:7]) * (1 if name[3] == "E" else -1)
    except ValueError:
        raise ValueError(f"{path}: an SRTM tile is named like N47E008.hgt (south-west corner)") from None
    raw = np.fromfile(path, dtype=">i2")
    n = int(round(np.sqrt(raw.size)))
    if n * n != raw.size or n not in (1201, 3601):
        raise ValueError(f"{path}: {raw.size} samples; an SRTM tile has 1201^2 or 3601^2")
    h = raw.reshape(n, n).astype(float)
    void = h == -32768
    if void.all():
        raise ValueError(f"{path}: every sample is a void")
    h[void] = h[~void].min()
    return h, float(lat), float(lon)


def hgt_to_local_grid(path, origin_lat, origin_lon, origin_alt_m, x_range, y_range, cell_km) -> GridTerrain:
    """Resample an SRTM tile onto the local ENU frame around the origin (geodesy by pymap3d).

    Heights become km above the datum: ``(h_amsl_m - origin_alt_m) / 1000``.
    """
    import pymap3d  # here, not at the top: importing it takes 0.36 s, and only .hgt tiles need it

    h, lat_sw, lon_sw = read_hgt(path)
    n = h.shape[0]
    xs = np.arange(x_range[0], x_range[1] + cell_km / 2, cell_km)
    ys = np.arange(y_range[0], y_range[1] + cell_km / 2, cell_km)
    gx, gy = np.meshgrid(xs, ys)
    lat, lon, _ = pymap3d.enu2geodetic(gx * 1000.0, gy * 1000.0, 0.0, origin_lat, origin_lon, origin_alt_m)
    # row 0 is the north edge of the tile
    row = (lat_sw + 1.0 - lat) * (n - 1)
    col = (lon - lon_sw) * (n - 1)
    if row.min() < 0 or row.max() > n - 1 or col.min() < 0 or col.max() > n - 1:
        raise ValueError(f"{path}: the airspace reaches outside this SRTM tile")
    interp = RegularGridInterpolator((np.arange(n), np.arange(n)), h, method="linear")
    hm = interp(np.stack([row.ravel(), col.ravel()], axis=-1)).reshape(gx.shape)
    return GridTerrain((hm - origin_alt_m) / 1000.0, float(xs[0]), float(ys[0]), float(cell_km), source=str(path))

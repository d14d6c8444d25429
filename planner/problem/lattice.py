"""The airspace as a 3D lattice: free nodes and the free straight edges between 26-neighbours.

Nodes sit at ``x0 + i*grid_km``, ``y0 + j*grid_km``, ``k*grid_z_km`` (k >= 1) and are free when
above terrain + clearance, below z_max and outside no-fly zones.  An edge is kept only when the
straight segment between its nodes is free on the continuous terrain: a coarse pass samples every
50 m, and around the samples that come within 20 m of the limit the edge is re-checked every 10 m.
A point off the lattice (a start, a goal) is attached to the nearest node a free straight leg joins.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product
from math import gcd

import numpy as np

from .space import SAMPLE_KM, TOL_KM, Space

OFFSETS = np.array([d for d in product((-1, 0, 1), repeat=3) if d != (0, 0, 0)], dtype=int)  # (26, 3)


def neighbour_offsets(grid_km: float, grid_z_km: float, max_slope: float) -> np.ndarray:
    """Lattice moves: the 26-neighbourhood without moves steeper than ``max_slope``; when that
    leaves no climbing move, primitive "knight" moves up to R = 2, 3 cells sideways per cell up
    are added (smallest R that can climb), and beyond R = 3 straight climbs of R cells along the
    8 compass directions, so the lattice still reaches every altitude."""
    for R in (1, 2, 3):
        rng = range(-R, R + 1)
        offs = [d for d in product(rng, rng, (-1, 0, 1)) if d != (0, 0, 0)
                and gcd(gcd(abs(d[0]), abs(d[1])), abs(d[2])) == 1]
        o = np.array(offs, dtype=int)
        hor = np.hypot(o[:, 0] * grid_km, o[:, 1] * grid_km)
        ok = np.abs(o[:, 2] * grid_z_km) <= max_slope * hor + 1e-12
        if R > 1:  # beyond the 26-neighbourhood only the climbing moves are needed
            ok &= (np.abs(o[:, 2]) == 1) | (np.abs(o[:, :2]).max(axis=1) <= 1)
        if (ok & (o[:, 2] != 0)).any() or not np.isfinite(max_slope):
            return o[ok]
    # a fine lattice under a tall z step: long straight climbs along the 8 compass directions,
    # R cells per z level (R the smallest that keeps the slope), so every altitude stays reachable
    R = int(np.ceil(grid_z_km / (max_slope * grid_km) - 1e-9)) if max_slope > 0 else 0
    if R <= 0:
        return o[ok]
    flat = o[ok]
    climbs = np.array([(R * dx, R * dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)
                       for dz in (-1, 1)], dtype=int)
    return np.concatenate([flat, climbs])


NODE_MARGIN_KM = 0.002  # nodes keep 2 m above the clearance surface so edges leaving them can pass


@dataclass(frozen=True, eq=False)
class Lattice:
    """``pos[n]`` node positions (km); ``nbr[n, k]`` neighbour via ``offsets[k]`` or -1; ``edge_km[k]``."""

    pos: np.ndarray
    nbr: np.ndarray
    edge_km: np.ndarray
    shape: tuple[int, int, int]
    offsets: np.ndarray = field(default_factory=lambda: OFFSETS.copy())

    @property
    def n(self) -> int:
        return len(self.pos)

    def nearest_free(self, p, k: int = 64) -> np.ndarray:
        """Indices of up to ``k`` nodes (with at least one edge) nearest to point p, nearest first."""
        idx = self.__dict__.get("_linked")
        if idx is None:  # nodes with an edge, found once
            idx = np.nonzero((self.nbr >= 0).any(axis=1))[0]
            object.__setattr__(self, "_linked", idx)
        d = np.linalg.norm(self.pos[idx] - np.asarray(p, float), axis=1)
        if len(d) > k:  # the k nearest, ties in index order as a stable sort of all would give
            cut = np.partition(d, k - 1)[k - 1]
            sub = np.nonzero(d <= cut)[0]
            return idx[sub[np.argsort(d[sub], kind="stable")[:k]]]
        return idx[np.argsort(d, kind="stable")]


def build_lattice(space: Space, grid_km: float, grid_z_km: float, max_slope: float = np.inf) -> Lattice:
    """Free nodes and free edges; edges steeper than ``max_slope`` (|dz| / horizontal) are dropped,
    so every lattice route can be flown within the UAVs' climb limits."""
    xs = np.arange(space.x_km[0], space.x_km[1] + 1e-9, grid_km)
    ys = np.arange(space.y_km[0], space.y_km[1] + 1e-9, grid_km)
    zs = np.arange(grid_z_km, space.z_max_km + 1e-9, grid_z_km)
    if len(zs) == 0:
        zs = np.array([space.z_max_km])
    # [choice] nodes on the airspace's faces (the ceiling, the x / y bounds) would never be free:
    # move them just inside, so a route may use the last level under the ceiling or hug a bound
    inset = 2 * NODE_MARGIN_KM
    zs = np.minimum(zs, space.z_max_km - max(inset, min(0.05, 0.25 * grid_z_km)))
    xs = np.clip(xs, space.x_km[0] + inset, space.x_km[1] - inset)
    ys = np.clip(ys, space.y_km[0] + inset, space.y_km[1] - inset)
    nx, ny, nz = len(xs), len(ys), len(zs)
    fast = type(space).margin_km is Space.margin_km  # no subclass adds to the margin: share columns
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing="ij")
    pos_all = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    if fast:
        cx, cy = np.meshgrid(xs, ys, indexing="ij")
        parts = space.column_parts(cx[..., None], cy[..., None])
        free = (space.margin_at(parts, zs[None, None, :]) >= NODE_MARGIN_KM).ravel()
    else:
        free = space.margin_km(pos_all) >= NODE_MARGIN_KM
    # compact index of free nodes
    compact = np.full(len(pos_all), -1, dtype=int)
    compact[free] = np.arange(int(free.sum()))
    pos = pos_all[free]
    ijk = np.stack(np.unravel_index(np.nonzero(free)[0], (nx, ny, nz)), axis=1)
    n = len(pos)
    offs = neighbour_offsets(grid_km, grid_z_km, max_slope)
    nbr = np.full((n, len(offs)), -1, dtype=int)
    step = np.array([grid_km, grid_km, grid_z_km])
    edge_km = np.linalg.norm(offs * step, axis=1)
    dims = np.array([nx, ny, nz])
    # check each undirected edge once (half of the offsets), then mirror
    half = [k for k, d in enumerate(offs) if tuple(d) > (0, 0, 0)]
    opposite = {k: int(np.nonzero((offs == -offs[k]).all(axis=1))[0][0]) for k in range(len(offs))}
    groups: dict = {}
    for k in half:  # offsets sharing a horizontal move share the terrain under their edges
        groups.setdefault((int(offs[k, 0]), int(offs[k, 1])), []).append(k)
    for (dx, dy), ks in groups.items():
        cols = _ColumnSamples(space, xs, ys, dx, dy, max(edge_km[k] for k in ks)) if fast else None
        for k in ks:
            t = ijk + offs[k]
            inb = ((t >= 0) & (t < dims)).all(axis=1)
            src = np.nonzero(inb)[0]
            flat = np.ravel_multi_index(tuple(t[src].T), (nx, ny, nz))
            dst = compact[flat]
            keep = dst >= 0
            src, dst = src[keep], dst[keep]
            if len(src) == 0:
                continue
            ok = _free_edges(space, cols, pos[src], pos[dst], ijk[src])
            s, d = src[ok], dst[ok]
            nbr[s, k] = d
            nbr[d, opposite[k]] = s
    return Lattice(pos, nbr, edge_km, (nx, ny, nz), offs)


COARSE_KM = 0.05  # the first pass over the edges samples every 50 m
BAND_KM = 0.02  # samples of that pass within 20 m of a limit are looked at again every 10 m


def _free_edges(space, cols, pa, pb, ij):
    """Which edges pa[i] -> pb[i] are free: sampled every ``COARSE_KM`` (from ``cols``, the
    column samples, when given); an edge with a sample under ``BAND_KM`` is sampled again every
    ``SAMPLE_KM`` (with the golden-section refinement) between the coarse samples either side of
    each run of such samples, as the rest of it is trusted like an edge whose every sample is over the band."""
    if cols is None:
        m = space.segments_margin(pa, pb, step_km=COARSE_KM, refine=False)
        ok = m >= BAND_KM
        near = (~ok) & (m >= -TOL_KM)
        if near.any():
            ok[np.nonzero(near)[0][space.segments_margin(pa[near], pb[near], step_km=SAMPLE_KM) >= -TOL_KM]] = True
        return ok
    ok = cols.lower_bound(ij[:, 0], ij[:, 1], pa[:, 2], pb[:, 2]) >= BAND_KM  # every sample over the band
    rest = np.nonzero(~ok)[0]
    M = cols.samples(ij[rest, 0], ij[rest, 1], pa[rest, 2], pb[rest, 2])  # (E', nt)
    m = M.min(axis=1)
    ok[rest] = m >= BAND_KM
    near = rest[(m < BAND_KM) & (m >= -TOL_KM)]
    M = M[(m < BAND_KM) & (m >= -TOL_KM)]
    if len(near):
        low = np.pad(M < BAND_KM, ((0, 0), (1, 1)))
        r, i = np.nonzero(low[:, 1:-1] & ~low[:, :-2])  # runs of low samples: first ...
        _, j = np.nonzero(low[:, 1:-1] & ~low[:, 2:])  # ... and last, row by row in the same order
        t, e = cols.t, near[r]
        t0, t1 = t[np.maximum(i - 1, 0)], t[np.minimum(j + 1, len(t) - 1)]
        d = pb[e] - pa[e]
        sub = space.segments_margin(pa[e] + d * t0[:, None], pa[e] + d * t1[:, None], step_km=SAMPLE_KM)
        low = np.full(len(pa), np.inf)
        np.minimum.at(low, e, sub)
        ok[near] = low[near] >= -TOL_KM
    return ok


class _ColumnSamples:
    """The z-independent margin parts (``Space.column_parts``) sampled along the horizontal move
    (dx, dy) cells from every lattice column, at most ``COARSE_KM`` apart on the longest edge
    (``longest_km``) of the group: every edge over that move, at any level, reuses them."""

    def __init__(self, space, xs, ys, dx, dy, longest_km):
        self.space = space
        nt = max(2, int(np.ceil(longest_km / COARSE_KM)) + 1)
        self.t = np.linspace(0.0, 1.0, nt)
        nx, ny = len(xs), len(ys)
        self.i0, self.j0 = max(0, -dx), max(0, -dy)
        i = np.arange(self.i0, nx - max(0, dx))
        j = np.arange(self.j0, ny - max(0, dy))
        x0, x1 = xs[i], xs[i + dx]
        y0, y1 = ys[j], ys[j + dy]
        X = x0[:, None, None] + (x1 - x0)[:, None, None] * self.t
        Y = y0[None, :, None] + (y1 - y0)[None, :, None] * self.t
        X, Y = np.broadcast_arrays(X, Y)
        self.parts = space.column_parts(X, Y)  # arrays (ni, nj, nt)
        floor, hb, outs = self.parts
        self.worst = (floor.max(axis=2), hb.min(axis=2), [o.min(axis=2) for o in outs])  # over each move

    def lower_bound(self, i, j, za, zb):
        """A lower bound (km) of every sample's margin on the edges from columns (i, j) at height
        za to height zb: the highest floor under the edge against its lowest end, and so on."""
        ii, jj = i - self.i0, j - self.j0
        fmax, hbmin, omins = self.worst
        lo, hi = np.minimum(za, zb), np.maximum(za, zb)
        m = np.minimum(np.minimum(lo - fmax[ii, jj], self.space.z_max_km - hi), hbmin[ii, jj])
        for om, top in zip(omins, self.space._nf[:, 3]):
            m = np.minimum(m, np.maximum(om[ii, jj], lo - top))
        return m

    def samples(self, i, j, za, zb):
        """Margins (km) at the samples ``t`` of the edges from columns (i, j) at height za to height zb."""
        ii, jj = i - self.i0, j - self.j0
        z = za[:, None] + (zb - za)[:, None] * self.t[None, :]
        floor, hb, outs = self.parts
        sub = (floor[ii, jj], hb[ii, jj], [o[ii, jj] for o in outs])
        return self.space.margin_at(sub, z)


def attach_node(space: Space, lat: Lattice, p, outgoing: bool):
    """The nearest lattice node joined to point p by a free straight leg (None if none is)."""
    cand = lat.nearest_free(p, k=64)
    if len(cand) == 0:
        return None
    P = np.repeat(np.asarray(p, float)[None], len(cand), 0)
    ok = space.segments_ok(P, lat.pos[cand]) if outgoing else space.segments_ok(lat.pos[cand], P)
    hit = np.nonzero(ok)[0]
    return int(cand[hit[0]]) if len(hit) else None

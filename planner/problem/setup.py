"""Stage 1, set-up: the problem every later stage plans against, and the random streams.

The problem (OMPL's problem definition beside its validity checker): the scenario, its free
space (:class:`~planner.problem.space.Space`, is a point or a leg free?), each vehicle's fixed ends
and own limits (:class:`~planner.problem.vehicle.Ends`), the lattice of the free airspace the ants
walk on, and the lattice nodes each vehicle's top of climb and approach point attach to.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scenario import Scenario
from .lattice import Lattice, attach_node, build_lattice
from .space import Space
from .vehicle import Ends, vehicle_ends, vehicle_space


class PlanFailed(Exception):
    """A stage found that no plan can be made; the message says why (one line).  ``partial``: what
    the stage had made so far (the failed plan still reports a search's history)."""

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial


@dataclass(frozen=True, eq=False)
class Problem:
    """``scenario``; ``space`` its free airspace; ``ends[k]`` vehicle k's fixed ends and limits;
    ``lattice`` the free lattice; ``attach[k]`` = (start node, goal node) of vehicle k: the nodes
    its top of climb and its approach point join by a free straight leg."""

    scenario: Scenario
    space: Space
    ends: tuple[Ends, ...]
    lattice: Lattice
    attach: tuple[tuple[int, int], ...]

    @property
    def holds(self) -> tuple[int, ...]:
        """Per vehicle the vertex where a start delay is held: 1 (the top of a take-off leg) or 0."""
        return tuple(1 if e.takeoff else 0 for e in self.ends)

    def fixed_km(self, k: int) -> float:
        """The part of vehicle k's route length no lattice route changes (km): start to top of
        climb to its start node, its goal node to the approach point to the goal."""
        e, pos = self.ends[k], self.lattice.pos
        s, g = self.attach[k]
        return (np.linalg.norm(e.top - e.start) + np.linalg.norm(pos[s] - e.top)
                + np.linalg.norm(pos[g] - e.approach) + np.linalg.norm(e.goal - e.approach))


@dataclass(frozen=True, eq=False)
class Streams:
    """The plan's random generators, one seed split (``SeedSequence.spawn``): ``walk`` for the
    ants' moves, ``de`` for DE's draws (and a random initial pheromone), ``pool`` for the extra
    walks of the corridor pool (planner.paths.corridors), so that pool leaves the search's draws as they were."""

    walk: np.random.Generator
    de: np.random.Generator
    pool: np.random.Generator


@dataclass(frozen=True, eq=False)
class SetUp:
    """Stage 1's output: the problem and the random streams."""

    problem: Problem
    streams: Streams


def streams(scenario: Scenario, rng) -> Streams:
    """``rng`` None (the scenario's seed), an int seed or a Generator, split into the plan's streams."""
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
        scenario.algorithm.seed if rng is None else rng)
    if not hasattr(gen.bit_generator, "seed_seq"):
        return Streams(gen, gen, gen)
    walk_rng, de_rng = (np.random.default_rng(s) for s in gen.bit_generator.seed_seq.spawn(2))
    pool_rng = np.random.default_rng(gen.bit_generator.seed_seq.spawn(1)[0])
    return Streams(walk_rng, de_rng, pool_rng)


def set_up(scenario: Scenario, rng) -> SetUp:
    """The free space, every vehicle's ends, the lattice (no edge steeper than the least steep
    vehicle can fly) and the attach nodes; fails when a start or goal cannot be attached."""
    algo = scenario.algorithm
    st = streams(scenario, rng)
    space = Space(scenario)
    ends = tuple(vehicle_ends(space, v) for v in scenario.vehicles)
    lat = build_lattice(space, algo.grid_km, algo.grid_z_km, max_slope=min(e.min_slope for e in ends))
    attach = []
    for v, e in zip(scenario.vehicles, ends):
        s = attach_node(vehicle_space(space, e), lat, e.top, outgoing=True)
        g = attach_node(vehicle_space(space, e), lat, e.approach, outgoing=False)
        if s is None or g is None:
            which = "start" if s is None else "goal"
            raise PlanFailed(f"UAV {v.sysid}: its {which} cannot be connected to the free airspace "
                             f"(lattice grid_km {algo.grid_km}, grid_z_km {algo.grid_z_km})")
        attach.append((s, g))
    return SetUp(Problem(scenario, space, ends, lat, tuple(attach)), st)

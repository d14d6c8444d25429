"""The pictures of one replay (``gcs replay`` writes them beside the tracks): the flown tracks,
the flown separation against the plan's and, with threats, the animation of the flight."""
from __future__ import annotations

import os

from .animation import animate_replay
from .separation import plot_separation
from .tracks import plot_tracks


def plot_replay(scenario, plan, tracks, arrivals, out_dir, events=None) -> list[str]:
    """Write ``replay_tracks.png``, ``replay_separation.png`` (two or more vehicles) and, with
    ``scenario.threats``, ``replay.gif`` into ``out_dir``; returns their paths.

    ``tracks``: {sysid: (N, 4) t_s, x_km, y_km, z_km}, vehicles without samples left out;
    ``arrivals``: {sysid: arrival s or None}, the last one ends the separation check's interval;
    ``events``: the re-plans in flight (gcs.flight.dynamic.ReplanEvent), None without threats.
    """
    files = []
    nonempty = {s: t for s, t in tracks.items() if len(t)}
    files.append(plot_tracks(scenario, plan, nonempty, os.path.join(out_dir, "replay_tracks.png"), events=events))
    if len(plan.vehicles) >= 2:
        done = [a for a in arrivals.values() if a is not None]
        files.append(plot_separation(scenario, plan, os.path.join(out_dir, "replay_separation.png"),
                                     tracks=nonempty, checked_until_s=max(done) if done else None,
                                     title=f"{scenario.name}: replayed separation over time, flown "
                                           f"(dashed) against the plan"))
    if scenario.threats:
        files.append(animate_replay(scenario, plan, nonempty, events or [], os.path.join(out_dir, "replay.gif")))
    return files

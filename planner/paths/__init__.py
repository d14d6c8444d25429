"""Flyable paths (stage 3): from a lattice route to a path a vehicle can fly.

- :mod:`.smoothing`: string pulling, relaxation, the turn limit (18);
- :mod:`.taut`: the elastic band that pulls a path taut;
- :mod:`.corners`: corners re-routed, short legs merged;
- :mod:`.edits`: altitude offsets and vertex pushes that lower a separation shortfall;
- :mod:`.frames`: paths as a terrain-frame mission flies them;
- :mod:`.flyable`: :func:`smooth_route`, the whole smoothing of one route;
- :mod:`.corridors`: other corridors from more walks, ranked by a cheap smoothed length;
- :mod:`.own`: each vehicle's shortest own path;
- :mod:`.stage`: the stage.
"""

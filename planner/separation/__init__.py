"""Separation in space and time (stage 4) and the schedule: every pair keeps d_ss(t) (eqs. 1-5).

- :mod:`.pairs`: positions in time, d_ss(t), exact separation of pairs and fleets;
- :mod:`.shortfall`: a path's separation shortfall to fixed paths (the cooperative score);
- :mod:`.schedule`: equal-arrival speeds, start delays, the closest spread alternative;
- :mod:`.bow`: the smallest bow of two paths where they meet;
- :mod:`.repair`: local repairs and smoothing against fixed paths;
- :mod:`.stage`: the stage.
"""

"""The problem (stage 1, set-up): the scenario's free space and what makes a point, a leg or a
whole path valid, each vehicle's ends and limits, the lattice the search walks on.

- :mod:`.space`: :class:`Space`, is a point or a straight leg free (terrain + clearance, ceiling,
  box, no-fly cylinders)?
- :mod:`.vehicle`: a vehicle's fixed ends and own limits, and the space as it sees it;
- :mod:`.geometry`: lengths, arc lengths, turn angles, splits of a polyline;
- :mod:`.path_check`: every constraint of a whole path (the final check);
- :mod:`.lattice`: free nodes and edges, and attaching a point to them;
- :mod:`.setup`: the stage: :class:`Problem` and the random streams.
"""

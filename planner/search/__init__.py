"""The search (stage 2): ant colonies on the lattice, behind one strategy interface.

- :mod:`.ants`: the walk (eq. 6 with the progress rule) and a walk's batch of routes;
- :mod:`.heuristic`: eq. (8) or the cost-to-go;
- :mod:`.pheromone`: initial value, deposits, updates (9)-(13), the entries DE works on;
- :mod:`.de`: DE's trial values (14)-(15) and selection (16);
- :mod:`.strategies`: ACO, MMACO, MMACO-DE and the registry of algorithm names;
- :mod:`.colonies`: the running colonies and the iteration;
- :mod:`.stage`: the stage.
"""

"""Sweeps (``gcs sweep SPEC.toml``): many plans and Monte-Carlo flights at once, spread over a Dask
cluster, one Parquet row per run, resumable, summed up in a table and pictures.

Which module answers what:

* ``spec``: what a SPEC.toml says (pydantic), expanded into runs with stable keys, and its hash;
* ``seeds``: every random draw of a run from the spec's hash and the run's key;
* ``tasks``: what a worker does with one run: plan it and judge the plan as ``gcs plan`` does,
  or fly it on mock vehicles and judge the flight as ``gcs replay`` does;
* ``store``: the results table (Parquet, written as runs finish, read back to resume);
* ``runner``: the Dask client: a ``LocalCluster`` or ``--scheduler``, the scenario sent to each
  worker once, the runs submitted, their rows stored, progress, Ctrl-C;
* ``summary``: the summary table of a results table.

The Python API is :func:`gcs.app.sweep.runner.run_sweep` (``from gcs.app.sweep.runner import run_sweep``).
"""

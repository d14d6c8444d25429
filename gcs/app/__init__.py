"""The application layer: what a person does with the ground station, as library functions that
neither print nor exit.  ``gcs.cli`` parses the arguments, calls these and prints; a script, a
notebook or a web view calls the same functions.  Below it are the parts: ``planner``,
``gcs.mission``, ``gcs.link``, ``gcs.flight``, ``gcs.plots`` and ``gcs.view``; nothing below imports
from here.

Which module answers what:

* ``inputs``: what am I asked to plan or fly? (a scenario, a ``plan.json``, a folder);
* ``plan_checks``: does a ``plan.json`` still keep its scenario's constraints (edited by hand)?
* ``planning``: plan a scenario (algorithm and seed overrides), write ``plan.json`` and its pictures;
* ``export``: a plan's missions checked and written as ``.waypoints``, ``.plan``, GeoJSON;
* ``missions``: mission files read back into missions (what ``gcs upload`` sends);
* ``vehicles``: connection strings, which vehicles answer, their limits, upload, download,
  clear, signing keys;
* ``replay``: upload and fly the missions, record the tracks and check them (``tracks``: a
  flight log as a track and its CSV);
* ``live``: a flight told to an observer as it flies (the web view: states, separation warnings,
  re-plans, swaps);
* ``view``: the web view served (a plan, a recorded flight, a live flight) and ``plan.html``;
* ``mock``: mock vehicles started in-process at the plan's homes;
* ``sitl``: real ArduPilot SITL vehicles started at the plan's homes;
* ``demo``: the whole job on mock vehicles, with a summary;
* ``errors``: :class:`~gcs.app.errors.InputError`, bad input a person can fix (exit code 2).

The package imports nothing by itself, so a command loads only the modules it uses: ``gcs
download`` and ``clear`` load ``vehicles`` (no planner, no scipy, no matplotlib), ``gcs upload``
``vehicles`` and ``missions``; only a command that plans, flies or draws loads the planner or
matplotlib, and only a command that shows or writes a page loads Bokeh.
"""

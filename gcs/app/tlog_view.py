"""A flight log (``.tlog``) on the web view's time slider: ``gcs view LOG.tlog``, or ``gcs view DIR``
for a flight's folder whose ``logs/`` holds its log but no track files (a ``gcs fly`` folder).

Importing this module registers :func:`tlog_flight` as the view's reader of ``.tlog`` files
(:func:`gcs.view.recorded.register_reader`).  The vehicles' tracks are rebuilt by the replay's own
rules (:func:`gcs.app.recorded.flight_logs`: times from each vehicle's start where the log holds
the start command's acknowledgement, else from its first position), for the vehicles of the plan
of the log's flight (the folder above ``logs/``, :func:`gcs.app.flightlog.flight_folder`).
"""
from __future__ import annotations

import os

from ..view.recorded import RecordedFlight, RecordedTrack, RecordingError, register_reader
from .errors import InputError
from .flightlog import flight_folder, newest_log  # newest_log: part of this API
from .inputs import load_inputs, missions_to_fly
from .recorded import flight_logs
from .tracks import log_to_track

__all__ = ["tlog_flight", "newest_log"]


def tlog_flight(path, scenario) -> RecordedFlight:
    """The recorded flight of the ``.tlog`` at ``path``, positions in ``scenario``'s frame."""
    folder = flight_folder(os.fspath(path))
    try:
        _, plan, mission_dir = load_inputs(folder)
    except InputError as e:
        raise RecordingError(f"{path}: the plan of its flight is needed beside it ({e})") from None
    if plan is None:
        raise RecordingError(f"{path}: {folder} has no plan.json: the log's vehicles are those of its plan")
    try:
        logs = flight_logs(path, missions_to_fly(scenario, plan, mission_dir))
    except InputError as e:
        raise RecordingError(str(e)) from None
    tracks = {}
    for s, log in sorted(logs.items()):
        a, _ = log_to_track(log, scenario)
        if len(a):
            tracks[s] = RecordedTrack(s, a[:, 0], a[:, 1], a[:, 2], a[:, 3])
    if not tracks:
        raise RecordingError(f"{path}: no position of vehicle(s) {sorted(logs)} in it")
    return RecordedFlight(tracks, os.fspath(path))


register_reader(".tlog", tlog_flight)

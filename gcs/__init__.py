"""The ground station, in three floors: the parts (``gcs.mission``: missions and their files;
``gcs.link``: the MAVLink link and the mission protocol; ``gcs.flight``: flying and checking the
flown tracks; ``gcs.plots``: the pictures; ``gcs.view``: the map in the browser), the application
layer above them (``gcs.app``: plan, export, upload, download, replay, view, demo, SITL, as functions) and the ``gcs`` command on top
(``gcs.cli``: parses, calls ``gcs.app``, prints).  Each floor imports only the ones below it.
MAVLink 2 and the pymavlink dialect: :mod:`gcs.dialect`, the one module that loads pymavlink.
"""

"""Flying missions over the link: per-vehicle flight state machines, the fleet's control loop, the arrival schedule and the checks of flown tracks. Imports gcs.link and gcs.mission."""

"""Mission encoding and files: items, building missions from plans, .waypoints/.plan/GeoJSON, and what each autopilot keeps of an item (verify). Imports nothing from gcs.link or gcs.flight."""

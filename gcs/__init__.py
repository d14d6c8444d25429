"""Ground-station side: MAVLink missions, mission files, the uploader and the gcs command."""
import os

# pymavlink picks its wire version when mavutil is first imported: MAVLink 2 everywhere in gcs
# (MISSION_ITEM_INT extensions, signing), whichever module happens to import pymavlink first.
os.environ.setdefault("MAVLINK20", "1")

"""Ground-station side: MAVLink missions, mission files, the uploader and the gcs command."""

"""The MAVLink link: connections and signing, the mission protocol (upload, download, clear, verify), parameters and vehicle limits. Imports gcs.mission only."""

"""A mock MAVLink vehicle endpoint: several vehicles, mission protocol, kinematic flight, faults."""

"""Helpers shared by the test folders: CLI runners, mission builders, MAVSDK and lossy-link
helpers, the fuzz cases, a `.waypoints` reader and the firmware oracle of stored items, and the
contract client that runs one assertion against the mock and against real SITL."""

"""Where the ArduPilot SITL binaries are, for the tests that fly them."""
from __future__ import annotations

import pytest

from gcs.app.sitl import find_build


def need_sitl(kind: str):
    """The SitlBuild for ``kind``, or skip the test with the reason it is missing."""
    build, why = find_build(kind)
    if build is None:
        pytest.skip(f"ArduPilot SITL {kind} not available: {why}")
    return build

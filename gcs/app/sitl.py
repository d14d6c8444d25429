"""Real ArduPilot SITL vehicles (ArduCopter, ArduPlane) on this machine: where the binaries are,
starting a fleet at the plan's homes (:func:`plan_homes`), waiting and stopping it.

What ArduPilot's own ``sim_vehicle.py`` does for one vehicle, for a fleet: each instance runs
in a fresh temporary directory of its own (it writes ``eeprom.bin``, ``logs/`` and ``terrain/``
into its cwd), with ``-w`` (parameters wiped), ``-I N`` (every port shifted by 10 N), the
frame's default parameters plus ``MAV_SYSID``, a home position and a simulation speed-up.
SERIAL0 is TCP ``5760 + 10 N`` on 127.0.0.1; SERIAL1 / SERIAL2 are ``5762 + 10 N`` /
``5763 + 10 N``.  The simulation waits at boot until a client connects on SERIAL0.

The binaries are looked for in ``$ARDUPILOT_SITL_DIR`` (a folder holding ``arducopter``,
``arduplane``, ``copter.parm``, ``plane.parm``), else in ``../shared/ardupilot`` beside the
repository.  :func:`find_build` says why when they are missing, so tests can skip with that
reason.
"""
from __future__ import annotations

import fcntl
import math
import os
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..mission.geodesy import mission_home

ENV_DIR = "ARDUPILOT_SITL_DIR"
KINDS = {"copter": ("arducopter", "copter.parm", "+"), "plane": ("arduplane", "plane.parm", "plane")}
# ArduPilot's test site (CMAC), lat, lon, alt m AMSL, heading deg.
CMAC = (-35.3632621, 149.1652374, 584.0, 353.0)
_MAX_INSTANCES = 60


class SitlError(RuntimeError):
    """SITL could not be found or started; the message says why in one line."""


@dataclass(frozen=True)
class SitlBuild:
    """Where the SITL binaries and their default parameter files are."""

    folder: Path

    def binary(self, kind: str) -> Path:
        return self.folder / KINDS[kind][0]

    def defaults(self, kind: str) -> Path:
        return self.folder / KINDS[kind][1]

    def has(self, kind: str) -> bool:
        b, d = self.binary(kind), self.defaults(kind)
        return b.is_file() and os.access(b, os.X_OK) and d.is_file()


def default_folder() -> Path:
    """``$ARDUPILOT_SITL_DIR``, else ``../shared/ardupilot`` beside the repository."""
    env = os.environ.get(ENV_DIR)
    if env:
        return Path(env).expanduser()
    return Path(__file__).resolve().parents[3] / "shared" / "ardupilot"  # gcs/app/sitl.py -> ../shared


def find_build(kind: str = "copter", folder=None) -> tuple[SitlBuild | None, str]:
    """(build, "") when ``kind`` ("copter" / "plane") can run, else (None, the reason)."""
    if kind not in KINDS:
        raise ValueError(f"unknown SITL vehicle kind {kind!r}; choose copter or plane")
    root = Path(folder).expanduser() if folder else default_folder()
    build = SitlBuild(root)
    if not root.is_dir():
        return None, f"no ArduPilot SITL folder at {root} (set {ENV_DIR} to a folder with arducopter / arduplane)"
    if not build.has(kind):
        return None, (f"{root} has no runnable {KINDS[kind][0]} with {KINDS[kind][1]} "
                      f"(set {ENV_DIR} to a folder that has them)")
    return build, ""


def _port_free(port: int, kind=socket.SOCK_STREAM) -> bool:
    s = socket.socket(socket.AF_INET, kind)
    try:
        s.bind(("0.0.0.0", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def _instance_free(i: int) -> bool:
    tcp = [5760 + 10 * i, 5762 + 10 * i, 5763 + 10 * i]
    udp = [5501 + 10 * i, 9002 + 10 * i, 9003 + 10 * i]
    return (all(_port_free(p) for p in tcp)
            and all(_port_free(p, socket.SOCK_DGRAM) for p in udp))


def free_instances(n: int, taken=()) -> list[int]:
    """``n`` instance numbers whose SITL ports are all free on this machine."""
    out = []
    for i in range(_MAX_INSTANCES):
        if i in taken:
            continue
        if _instance_free(i):
            out.append(i)
            if len(out) == n:
                return out
    raise SitlError(f"no {n} free SITL instance numbers (ports 5760 + 10 I in use)")


@dataclass
class SitlVehicle:
    """One running SITL instance."""

    kind: str
    sysid: int
    instance: int
    home: tuple[float, float, float, float]
    workdir: Path
    proc: subprocess.Popen = field(repr=False)

    @property
    def port(self) -> int:
        return 5760 + 10 * self.instance

    @property
    def url(self) -> str:
        """SERIAL0, the port that accepts unsigned traffic even after signing is set up."""
        return f"tcp:127.0.0.1:{self.port}"

    def serial_url(self, n: int) -> str:
        """SERIAL1 (n = 1) or SERIAL2 (n = 2)."""
        return f"tcp:127.0.0.1:{self.port + 1 + n}"

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log_tail(self, lines: int = 20) -> str:
        try:
            text = (self.workdir / "sitl.log").read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])


def _wait_listening(v: SitlVehicle, deadline: float) -> None:
    while time.monotonic() < deadline:
        if not v.alive():
            raise SitlError(f"SITL {v.kind} sysid {v.sysid} exited at start (code {v.proc.returncode}): "
                            f"{v.log_tail(3).replace(chr(10), ' | ')}")
        if not _port_free(v.port):
            return
        time.sleep(0.05)
    raise SitlError(f"SITL {v.kind} sysid {v.sysid} did not open TCP {v.port} in time")


class SitlFleet:
    """Several SITL vehicles, one system ID each; a context manager that stops them all.

    kind: "copter" or "plane" (or a list, one per vehicle).  homes: one (lat, lon, alt m,
    heading deg) per vehicle (default: all at CMAC).  speedup: simulated seconds per wall
    second.  params: extra parameters for every vehicle (name -> value), written to the
    defaults file so they hold from boot.
    """

    def __init__(self, kind, sysids, *, homes=None, speedup: float = 10.0, params=None,
                 folder=None, start_timeout_s: float = 30.0):
        sysids = list(sysids)
        kinds = [kind] * len(sysids) if isinstance(kind, str) else list(kind)
        if len(kinds) != len(sysids):
            raise ValueError("one kind per vehicle")
        self.build = {}
        for k in set(kinds):
            build, why = find_build(k, folder)
            if build is None:
                raise SitlError(why)
            self.build[k] = build
        self.kinds, self.sysids = kinds, sysids
        self.homes = list(homes) if homes else [CMAC] * len(sysids)
        if len(self.homes) != len(sysids):
            raise ValueError("one home per vehicle")
        self.speedup = float(speedup)
        self.params = dict(params or {})
        self.start_timeout_s = start_timeout_s
        self.vehicles: list[SitlVehicle] = []

    def start(self) -> "SitlFleet":
        # One fleet at a time picks instance numbers and binds them: two test runs starting
        # together must not both take -I0.
        with open(os.path.join(tempfile.gettempdir(), "gcs-sitl-instances.lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            instances = free_instances(len(self.sysids))
            try:
                for kind, sysid, home, inst in zip(self.kinds, self.sysids, self.homes, instances):
                    self.vehicles.append(self._spawn(kind, sysid, tuple(home), inst))
                deadline = time.monotonic() + self.start_timeout_s
                for v in self.vehicles:
                    _wait_listening(v, deadline)
            except BaseException:
                self.stop()
                raise
        return self

    def _spawn(self, kind, sysid, home, inst) -> SitlVehicle:
        build = self.build[kind]
        wd = Path(tempfile.mkdtemp(prefix=f"sitl-{kind}-{sysid}-"))
        lines = [f"MAV_SYSID {int(sysid)}"] + [f"{k} {v}" for k, v in self.params.items()]
        (wd / "project.parm").write_text("\n".join(lines) + "\n")
        lat, lon, alt, hdg = (float(x) for x in (list(home) + [0.0])[:4])
        cmd = [str(build.binary(kind)), "-w", f"-I{inst}", "--model", KINDS[kind][2],
               "--speedup", f"{self.speedup:g}", "--home", f"{lat:.7f},{lon:.7f},{alt:.2f},{hdg:.1f}",
               "--defaults", f"{build.defaults(kind)},{wd / 'project.parm'}"]
        log = open(wd / "sitl.log", "wb")
        try:
            proc = subprocess.Popen(cmd, cwd=wd, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            log.close()
        return SitlVehicle(kind, int(sysid), inst, (lat, lon, alt, hdg), wd, proc)

    @property
    def urls(self) -> list[str]:
        return [v.url for v in self.vehicles]

    def by_sysid(self, sysid: int) -> SitlVehicle:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(sysid)

    def wait_until_one_exits(self, poll_s: float = 0.5) -> SitlVehicle:
        """Block until a vehicle's process exits (returns it); Ctrl-C / a signal interrupts it."""
        while True:
            for v in self.vehicles:
                if not v.alive():
                    return v
            time.sleep(poll_s)

    def stop(self) -> None:
        for v in self.vehicles:
            if v.alive():
                v.proc.terminate()
        for v in self.vehicles:
            try:
                v.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                v.proc.kill()
                v.proc.wait(timeout=5)
            shutil.rmtree(v.workdir, ignore_errors=True)
        self.vehicles = []

    def __enter__(self) -> "SitlFleet":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def plan_homes(plan, scenario) -> dict[int, tuple[float, float, float, float]]:
    """Where each planned vehicle's SITL must boot: {sysid: (lat deg, lon deg, alt m AMSL,
    heading deg)}, the mission's home (item 0) and the heading of the first horizontal leg
    (a plane takes off along its heading)."""
    out = {}
    for vp in plan.vehicles:
        lat_e7, lon_e7, alt = mission_home(vp, scenario)
        p = np.asarray(vp.path_km, float)
        d = p[1:, :2] - p[0, :2]
        far = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) > 1e-3)
        hdg = 0.0
        if far.size:
            dx, dy = d[far[0]]
            hdg = math.degrees(math.atan2(dx, dy)) % 360.0  # x east, y north: compass bearing
        out[vp.sysid] = (lat_e7 / 1e7, lon_e7 / 1e7, float(alt), round(hdg, 1))
    return out

"""The whole ``gcs upload`` command to N mock vehicles on one port, from start to exit (issue 19:
50 missions to 50 vehicles <= 2 s).

N copies of ``missions/paper_scenario2/uav1.waypoints`` (22 items) are written to a temporary
folder, one per sysid.  Each trial starts a fresh ``python -m sitl_mock`` process serving N
ArduPilot vehicles behind one UDP port (its router topology, as behind mavlink-router) on
127.0.0.1 at an ephemeral port, booted (``--boot-no-space-s 0``: no NO_SPACE boot window, so the
figure is the command's, not the vehicles' boot), then runs ``gcs upload DIR --connect
udpout:127.0.0.1:PORT`` as a child process and measures its wall time from its start to its
exit.  (A fresh mock each trial: a mock keeps sending to every address it heard from for 120 s,
so the sockets of earlier commands would load the later trials.)  Printed: every trial's seconds
and exit code, the median and the load average around the run.

    python -m bench.upload_cli_bench                     # 50 vehicles, 5 trials
    python -m bench.upload_cli_bench --vehicles 3 --trials 10
    python -m bench.upload_cli_bench --no-limit-check    # the upload alone (and start-up)
"""
from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCE = ROOT / "missions" / "paper_scenario2" / "uav1.waypoints"


def write_missions(n: int, out: pathlib.Path) -> None:
    """N copies of the source mission, one ``uav<sysid>.waypoints`` per sysid 1..N."""
    text = SOURCE.read_text()
    for s in range(1, n + 1):
        (out / f"uav{s}.waypoints").write_text(text)


def start_mock(n: int) -> tuple[subprocess.Popen, int]:
    """``python -m sitl_mock`` with N vehicles on one ephemeral port; (process, port)."""
    sysids = ",".join(str(s) for s in range(1, n + 1))
    proc = subprocess.Popen([sys.executable, "-m", "sitl_mock", "--sysids", sysids, "--port", "0",
                             "--boot-no-space-s", "0"],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT)
    line = proc.stdout.readline()  # "udp 127.0.0.1:PORT  vehicles ..."
    try:
        port = int(line.split()[1].rsplit(":", 1)[1])
    except (IndexError, ValueError):
        proc.kill()
        raise SystemExit(f"upload_cli_bench: error: sitl_mock did not say its port: {line!r}")
    proc.stdout.readline()  # "running; Ctrl-C to stop"
    return proc, port


def one_upload(folder: pathlib.Path, port: int, extra: list[str]) -> tuple[float, int, str]:
    """(wall s from start to exit, exit code, stderr's last line) of one ``gcs upload``."""
    cmd = [sys.executable, "-m", "gcs", "upload", str(folder), "--connect",
           f"udpout:127.0.0.1:{port}", *extra]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    return time.perf_counter() - t0, done.returncode, (done.stderr.strip().splitlines() or [""])[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=50, help="mock vehicles on the one port (default 50)")
    ap.add_argument("--trials", type=int, default=5, help="uploads timed (default 5)")
    ap.add_argument("--no-limit-check", action="store_true", help="pass --no-limit-check to gcs upload")
    args = ap.parse_args()
    if not 1 <= args.vehicles <= 254 or args.trials < 1:
        raise SystemExit("upload_cli_bench: error: --vehicles wants 1..254, --trials at least 1")
    extra = ["--no-limit-check"] if args.no_limit_check else []
    load0 = os.getloadavg()[0]
    secs = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        write_missions(args.vehicles, folder)
        for k in range(args.trials):
            proc, port = start_mock(args.vehicles)
            try:
                s, code, last = one_upload(folder, port, extra)
            finally:
                proc.terminate()
                proc.wait(timeout=10)
            secs.append(s)
            print(f"trial {k + 1}: {s:.2f} s, exit {code}" + (f" ({last})" if code else ""), flush=True)
    print(f"gcs upload of {args.vehicles} missions to {args.vehicles} mock vehicles on one port"
          f"{' (--no-limit-check)' if extra else ''}: median {statistics.median(secs):.2f} s, "
          f"min {min(secs):.2f} s, max {max(secs):.2f} s over {len(secs)} trials "
          f"(load average {load0:.1f} -> {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()

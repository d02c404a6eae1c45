"""A stall probe: how long this machine stops every process at once (docs/flight_software.md).

Sleeps 0.5 ms at a time for ``--seconds`` and records every wake-up more than ``--threshold-ms`` late, with the
``time.perf_counter()`` (``CLOCK_MONOTONIC``, shared by every process) it went to sleep at, and the hypervisor's
steal time over the run (``/proc/stat``). Run beside a real-time process, a gap that both see at the same
instant is the machine's (a virtual machine's host taking its cores), not the process's. It runs under
``SCHED_FIFO`` at priority 40 where the OS allows it, below ``fwemu serve --realtime-priority``'s 50, so that
it is not itself one more process waiting for a core.

Run: ``python benchmarks/stall_probe.py --seconds 300 --out stalls.json [--threshold-ms 2]``.
"""

import argparse
import json
import os
import time
from pathlib import Path

PROBE_PRIORITY = 40
"""The probe's ``SCHED_FIFO`` priority, below the served software's."""


def steal_ticks() -> int | None:
    """The machine's steal time so far (clock ticks of ``/proc/stat``'s first line), or None where it has none."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
    except OSError:
        return None
    return int(fields[8]) if len(fields) > 8 else None


def probe(seconds: float, threshold_s: float) -> dict:
    """Sleeps 0.5 ms at a time for ``seconds``; returns the gaps past ``threshold_s`` and the steal time."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PROBE_PRIORITY))
        scheduling = "SCHED_FIFO"
    except (AttributeError, PermissionError, OSError):
        scheduling = "normal"
    gaps = []
    steal_before = steal_ticks()
    started = time.perf_counter()
    end = started + seconds
    while (asleep := time.perf_counter()) < end:
        time.sleep(0.0005)
        late = time.perf_counter() - asleep - 0.0005
        if late > threshold_s:
            gaps.append([asleep, late])
    steal_after = steal_ticks()
    steal = (None if steal_before is None or steal_after is None
             else (steal_after - steal_before) / os.sysconf("SC_CLK_TCK"))
    return {"started_s": started, "seconds": seconds, "threshold_s": threshold_s, "scheduling": scheduling,
            "steal_s": steal, "gaps": gaps}


def main() -> None:
    """Runs the probe for ``--seconds`` and writes its JSON to ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--threshold-ms", type=float, default=2.0)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    Path(args.out).write_text(json.dumps(probe(args.seconds, args.threshold_ms * 1e-3)))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The CPU time headless Chromium's GPU process and its renderers (the pages) have taken, read
from /proc (Linux) every quarter second until this script gets SIGTERM or SIGINT: a line
`UNIX-SECONDS GPU-PROCESS-S RENDERERS-S` a sample, in seconds of CPU since they started, each
process counted at the last value read from it (a process's /proc/PID/stat counts all of its
threads).

Headless Chromium draws WebGL in software in its GPU process, on the same cores as the page, so
the GPU process's CPU a frame is what a frame costs to draw (docs/performance.md, "The viewer's
frames without a GPU"). Used by `scripts/bench.sh viewer`.
"""

import os
import signal
import sys
import time

TICK = os.sysconf("SC_CLK_TCK")
KINDS = {"--type=gpu-process": "gpu-process", "--type=renderer": "renderers"}


def kind_of(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmdline = f.read()
    except OSError:
        return None
    # Chromium rewrites its processes' command lines into one string, spaces for the NULs.
    args = cmdline.replace(b"\0", b" ").decode(errors="replace").split()
    if not args or "chrom" not in os.path.basename(args[0]):
        return None
    for arg in args[1:]:
        if arg in KINDS:
            return KINDS[arg]
    return None


def start_and_ticks(pid):
    """(start time, utime + stime) of the process, in clock ticks, or None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return None
    # The command name is in parentheses and may hold spaces: count fields after the last ')'.
    fields = stat[stat.rfind(")") + 2 :].split()
    return int(fields[19]), int(fields[11]) + int(fields[12])


def main():
    # (pid, start time) -> (kind, ticks) of the processes counted: a pid the system gives again
    # to a later process is another process. One not counted is asked again each sample: a
    # page forked from Chromium's zygote names itself a renderer only after the fork.
    last = {}
    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(True))
    while not stop:
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            pid = int(entry)
            read = start_and_ticks(pid)
            if read is None:
                continue
            start, ticks = read
            key = (pid, start)
            kind = last[key][0] if key in last else kind_of(pid)
            if kind is not None:
                last[key] = (kind, ticks)
        totals = {kind: 0 for kind in KINDS.values()}
        for kind, ticks in last.values():
            totals[kind] += ticks
        print(f"{time.time():.3f} {totals['gpu-process'] / TICK:.2f} {totals['renderers'] / TICK:.2f}", flush=True)
        time.sleep(0.25)
    return 0


if __name__ == "__main__":
    sys.exit(main())

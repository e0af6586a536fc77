"""Memory stays flat over a long sweep (issue 18): 500 short walks on 2 workers, the resident
memory of the parent and of each worker sampled from ``/proc`` while it runs, printed, and its
growth after the first 50 walks bounded. A walk's log (~1 MB at 1 kHz) is dropped in the worker
as soon as its metrics are taken; keeping the logs would add hundreds of MB here.

Slow tier (``-m "not slow"`` skips it in quick loops; the default run, and CI, include it).
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys

import pytest

WALKS = 500
GROWTH_LIMIT_MB = 25.0

SCRIPT = """
import json, os, pathlib, sys, threading, time
import gzmp

out = pathlib.Path(sys.argv[1])
walks = int(sys.argv[2])
samples = []
done = threading.Event()


def status(pid):
    fields = {}
    try:
        for line in open(f"/proc/{pid}/status"):
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                fields[key] = int(value.split()[0]) / 1024  # MB
    except OSError:
        return None
    return fields


def children():
    me = os.getpid()
    found = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                text = open(f"/proc/{p}/stat").read()
            except OSError:
                continue
            fields = text[text.rindex(")") + 2:].split()
            if int(fields[1]) == me and fields[0] != "Z":
                found.append(int(p))
    return found


def sample():
    while not done.wait(0.25):
        try:
            rows = max(0, (out / "rows.csv").read_bytes().count(b"\\n") - 1)
        except OSError:
            rows = 0
        workers = {pid: status(pid) for pid in children()}
        samples.append({"rows": rows, "parent": status("self"),
                        "workers": {p: s for p, s in workers.items() if s}})


threading.Thread(target=sample, daemon=True).start()
t0 = time.perf_counter()
plan = {"n_steps": 1, "start_duration": 0.5, "end_duration": 0.3, "single_support": 0.5,
        "double_support": 0.1}  # 1.4 s of walking, 1400 log samples
base = {"plan": plan, "walk": {"predicted": False, "disturbance": {"amplitude": 8.0}}}
rows = gzmp.sweep(base, {"walk.disturbance.seed": list(range(walks))}, out=out, workers=2,
                  progress=False)
done.set()
print("RESULT", json.dumps({"seconds": time.perf_counter() - t0, "samples": samples,
                            "errors": sum(bool(r["error"]) for r in rows),
                            "parent_peak": status("self")["VmHWM"]}))
"""


@pytest.mark.slow
def test_memory_is_flat_over_500_walks(tmp_path: pathlib.Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(tmp_path / "o"), str(WALKS)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "GZMP_NO_PROGRESS": "1"},
    )
    try:
        stdout, stderr = proc.communicate(timeout=1800)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    assert proc.returncode == 0, stderr
    result = json.loads(stdout.split("RESULT", 1)[1])
    assert result["errors"] == 0
    walking = [s for s in result["samples"] if s["parent"] and s["workers"]]  # pool running
    early = next(s for s in walking if s["rows"] >= 50)
    late = walking[-1]
    pids = sorted(early["workers"])
    print(f"\n{WALKS} walks in {result['seconds']:.0f} s on 2 workers; resident memory [MB]:")
    print(f"  {'walks done':>10} {'parent':>8}" + "".join(f" {'worker ' + p:>13}" for p in pids))
    for target in (50, 100, 200, 300, 400, late["rows"]):
        s = next(x for x in walking if x["rows"] >= target)
        cells = "".join(
            f" {s['workers'][p]['VmRSS']:13.1f}" if p in s["workers"] else "" for p in pids
        )
        print(f"  {s['rows']:>10} {s['parent']['VmRSS']:8.1f}{cells}")
    peaks = {p: max(x["workers"][p]["VmHWM"] for x in walking if p in x["workers"]) for p in pids}
    print(
        f"  peak       {max(x['parent']['VmHWM'] for x in walking):8.1f}"
        + "".join(f" {peaks[p]:13.1f}" for p in pids)
        + f"   (parent incl. writing rows.parquet at the end: {result['parent_peak']:.1f})"
    )
    growth = {"parent": late["parent"]["VmRSS"] - early["parent"]["VmRSS"]}
    for p in pids:
        seen = [x["workers"][p] for x in walking if p in x["workers"]]
        growth[f"worker {p}"] = seen[-1]["VmRSS"] - early["workers"][p]["VmRSS"]
    assert all(g < GROWTH_LIMIT_MB for g in growth.values()), growth

#!/usr/bin/env python3
"""python_worker_*: one `gripfarm coordinator` run served by the C++ worker and the same run
served only by the Python worker (gripfarm_worker.py) must give the same result.json, bit for bit,
in everything that does not measure time.

    compare_runs.py GRIPFARM SCENARIO [--set k=v ...] [--python-protocol 1|2|3]

A Python worker of protocol 1 or 2 is first refused by a coordinator without
--allow-old-protocol (it announces no build id), then served by one with it.
"""

import argparse
import json
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
try:
    import zmq  # noqa: F401  (the Python worker needs it)
except ImportError as e:
    print("SKIPPED: %s (install python3-zmq)" % e)
    sys.exit(77)

# Everything in result.json except run_id and wall_time_s; each must be identical.
COMPARED = ("scenario", "scenario_hash", "objective", "algorithm", "seed", "best_genes",
            "best_fitness", "status", "reason", "lift", "lift_threshold", "generations",
            "evaluations", "simulated", "unique_designs", "timeouts", "crashes", "resumed",
            "stop_reason", "fitness_kind", "f_hold_n", "safety_factor", "holds_2d",
            "thesis_fitness")
RUN_DEADLINE_S = 90


def exact(v):
    """A JSON value with every double replaced by its bit pattern (so -0.0 != 0.0)."""
    if isinstance(v, float):
        return "double:%016x" % struct.unpack("<Q", struct.pack("<d", v))[0]
    if isinstance(v, dict):
        return {k: exact(x) for k, x in v.items()}
    if isinstance(v, list):
        return [exact(x) for x in v]
    return v


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def refused_without_allow_old_protocol(args, tmp, worker_cmd):
    """An old-protocol worker is refused by default: the coordinator logs why and records it in
    workers.jsonl (the old worker does not know `refused`; it logs it as an unknown type)."""
    run_dir = os.path.join(tmp, "refused")
    endpoint = "ipc://" + os.path.join(tmp, "refused.sock")
    cmd = [args.gripfarm, "coordinator", "--scenario", args.scenario, "--bind", endpoint,
           "--run-dir", run_dir, "--quiet", "--heartbeat-ms", "100", "--give-up-heartbeats", "10"]
    coordinator = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    worker = subprocess.Popen(worker_cmd + ["--connect", endpoint], stderr=subprocess.DEVNULL)
    try:
        _, log_text = coordinator.communicate(timeout=RUN_DEADLINE_S)
    finally:
        stop(coordinator)
        stop(worker)
    with open(os.path.join(run_dir, "workers.jsonl")) as f:
        events = [json.loads(line) for line in f if line.strip()]
    refused = [e for e in events if e.get("event") == "refused"]
    want = "protocol %d hello: a worker of protocol 1 or 2 sends no build id" % args.python_protocol
    if coordinator.returncode != 4 or want not in log_text or not refused or any(
            want not in e.get("reason", "") for e in refused) or any(
            e.get("event") == "join" for e in events):
        raise SystemExit("FAIL: a protocol-%d worker without --allow-old-protocol: exit %s, "
                         "workers.jsonl %s\n%s" % (args.python_protocol, coordinator.returncode,
                                                    events[:3], log_text[-2000:]))


def run(label, args, tmp, worker_cmd, extra=()):
    run_dir = os.path.join(tmp, label)
    endpoint = "ipc://" + os.path.join(tmp, label + ".sock")
    log_path = os.path.join(tmp, label + ".coordinator.log")
    cmd = [args.gripfarm, "coordinator", "--scenario", args.scenario, "--bind", endpoint,
           "--run-dir", run_dir, "--quiet"] + list(extra)
    for s in args.set:
        cmd += ["--set", s]
    with open(log_path, "w") as log, open(os.path.join(tmp, label + ".worker.log"), "w") as wlog:
        coordinator = subprocess.Popen(cmd, stderr=log)
        worker = subprocess.Popen(worker_cmd + ["--connect", endpoint], stderr=wlog)
        try:
            code = coordinator.wait(timeout=RUN_DEADLINE_S)
        except subprocess.TimeoutExpired:
            code = None
        finally:
            stop(coordinator)
            stop(worker)
    with open(log_path) as f:
        log_text = f.read()
    if code != 0:
        with open(os.path.join(tmp, label + ".worker.log")) as f:
            print(f.read()[-3000:])
        raise SystemExit("FAIL: %s run: coordinator exit %s after at most %d s\n%s"
                         % (label, code, RUN_DEADLINE_S, log_text[-3000:]))
    joined = re.findall(r":(\d+) joined", log_text)
    if set(joined) != {str(worker.pid)}:
        raise SystemExit("FAIL: %s run: expected only worker pid %d to join, log says %s\n%s"
                         % (label, worker.pid, joined, log_text[-2000:]))
    with open(os.path.join(run_dir, "result.json")) as f:
        return json.load(f), log_text


def main():
    p = argparse.ArgumentParser()
    p.add_argument("gripfarm")
    p.add_argument("scenario")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--python-protocol", type=int, default=3)
    p.add_argument("--python", default=sys.executable)
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix="gripfarm-compare-") as tmp:
        t0 = time.monotonic()
        cpp, _ = run("cpp", args, tmp, [args.gripfarm, "worker"])
        t1 = time.monotonic()
        py_worker = [args.python, os.path.join(HERE, "gripfarm_worker.py"), "--gripfarm",
                     args.gripfarm, "--protocol", str(args.python_protocol)]
        old = args.python_protocol < 3
        if old:
            refused_without_allow_old_protocol(args, tmp, py_worker)
        py, py_log = run("python", args, tmp, py_worker,
                         ["--allow-old-protocol"] if old else [])
        t2 = time.monotonic()
    if args.python_protocol == 1 and "speaks protocol 1" not in py_log:
        print("FAIL: the coordinator did not notice the protocol-1 worker")
        return 1
    failures = 0
    for key in COMPARED:
        a, b = exact(cpp.get(key)), exact(py.get(key))
        if a != b:
            print("FAIL: %s: C++ worker %s, Python worker %s" % (key, cpp.get(key), py.get(key)))
            failures += 1
    if cpp.get("evaluations", 0) <= 0:
        print("FAIL: no evaluations")
        failures += 1
    print("C++ worker: %.1f s, Python worker: %.1f s; best %r after %s evaluations "
          "(%s unique, %s timeouts, %s crashes)"
          % (t1 - t0, t2 - t1, py.get("best_fitness"), py.get("evaluations"),
             py.get("unique_designs"), py.get("timeouts"), py.get("crashes")))
    print("%d field(s) differ" % failures)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

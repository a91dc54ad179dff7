#!/usr/bin/env python3
"""Forging workers are caught (docs/security.md): a keyed coordinator on 127.0.0.1 whose
allow-list holds one honest worker and forging ones (tests/security/forging_worker.py: keyed,
admitted, but lying). The forgers join first and get jobs; each of their results breaks the
plausibility rule, so they are dropped, their results never enter the run (no journal result
line names them; an `implausible` line does) and the run ends exactly as an honest
`gripfarm run` with the same scenario and seed (best genes and fitness bit for bit).

usage: forging_run.py GRIPFARM SCENARIO MODE[,MODE...] [--set k=v ...]"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, HERE)
from journal_lines import results_by  # noqa: E402
from keyed_farm import fail, make_keys, public_key, wait_for  # noqa: E402


def main():
    gripfarm, scenario, modes = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
    overrides = sys.argv[4:]
    try:
        import zmq  # noqa: F401
    except ImportError:
        print("SKIPPED: pyzmq is not installed (Debian: python3-zmq)")
        return 77
    tmp = tempfile.mkdtemp(prefix="gripfarm-forging-")
    procs = []
    try:
        allow = make_keys(gripfarm, tmp, ["coord", "honest0", "honest1"]
                          + [f"forger{i}" for i in range(len(modes))])
        ref = subprocess.run([gripfarm, "run", "--scenario", scenario, "--workers", "1",
                              "--run-dir", os.path.join(tmp, "ref"), "--quiet"] + overrides,
                             capture_output=True, text=True, timeout=300)
        if ref.returncode != 0:
            fail("reference run: " + ref.stderr)
        log_path = os.path.join(tmp, "coordinator.log")
        log = open(log_path, "w")
        # Plausible lies ("nudge") are caught only by re-evaluating on other workers.
        verify = ["--verify-share", "1"] if "nudge" in modes else []
        coordinator = subprocess.Popen(
            [gripfarm, "coordinator", "--scenario", scenario, "--bind", "tcp://127.0.0.1:*",
             "--run-dir", os.path.join(tmp, "run"), "--key", os.path.join(tmp, "coord.key"),
             "--allow", allow, "--heartbeat-ms", "200", "--quiet"] + verify + overrides,
            stdout=log, stderr=subprocess.STDOUT)
        procs.append(coordinator)
        text = lambda: open(log_path).read()
        endpoint = wait_for(lambda: re.search(r"listening on (tcp://\S+)", text()), 30,
                            "the coordinator's endpoint").group(1)
        forgers = []
        for i, mode in enumerate(modes):
            p = subprocess.Popen([sys.executable, os.path.join(HERE, "forging_worker.py"),
                                  "--connect", endpoint, "--mode", mode, "--gripfarm", gripfarm,
                                  "--key", os.path.join(tmp, f"forger{i}.key"),
                                  "--server-key", os.path.join(tmp, "coord.pub")],
                                 stdout=subprocess.PIPE, text=True)
            procs.append(p)
            forgers.append(p)
            # Each forger gets jobs and answers them before the honest worker exists.
            line = p.stdout.readline()
            if not line.startswith("forged"):
                fail(f"forger {mode} got no jobs: {line!r}\n" + text())
            if not verify:
                wait_for(lambda: f":{p.pid}" in text() and "implausible result" in text()
                         and text().count("implausible result") >= i + 1, 30,
                         f"the coordinator to refuse forger {mode}")
        # With --verify-share the forgers' answers wait for others: two honest workers, so that
        # a disagreement has a third to decide it.
        for i in range(2 if verify else 1):
            procs.append(subprocess.Popen([gripfarm, "worker", "--connect", endpoint,
                                           "--key", os.path.join(tmp, f"honest{i}.key"),
                                           "--server-key", os.path.join(tmp, "coord.pub")],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        try:
            code = coordinator.wait(timeout=120)
        except subprocess.TimeoutExpired:
            fail("the coordinator did not finish\n" + text())
        if code != 0:
            fail(f"coordinator exit {code}\n" + text())
        got = json.load(open(os.path.join(tmp, "run", "result.json")))
        want = json.load(open(os.path.join(tmp, "ref", "result.json")))
        for key in ("best_genes", "best_fitness", "status", "reason", "evaluations"):
            if got[key] != want[key]:
                fail(f"{key}: {got[key]!r} != honest run's {want[key]!r}\n" + text())
        # The journal: one implausible line per forger, no result line from any forger.
        lines = [json.loads(l) for l in open(os.path.join(tmp, "run", "journal.jsonl"))]
        forger_names = {f":{p.pid}" for p in forgers}
        implausible = [l for l in lines if l["type"] == "implausible"]
        for i, p in enumerate(forgers):
            key = public_key(tmp, f"forger{i}")
            hits = [l for l in implausible if l["worker"].endswith(f":{p.pid}")]
            # Once each (the rule drops it at its first lie); --verify-share may have settled a
            # few of its answers in the same message.
            if not hits or any(h["key"] != key for h in hits) or (not verify and len(hits) != 1):
                fail(f"forger {modes[i]}: implausible lines {hits}")
            print(f"forger {modes[i]} caught: {hits[0]['problem']}")
        for n in forger_names:
            if results_by(lines, n):
                fail("a forger's result entered the journal: " + json.dumps(results_by(lines, n)))
        print(f"PASS: {len(forgers)} forger(s) caught, result equals the honest run's "
              f"(best {got['best_fitness']!r})")
        return 0
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

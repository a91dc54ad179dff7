#!/usr/bin/env python3
"""A caught liar is undone (docs/security.md, "Re-evaluation"): a keyed coordinator on 127.0.0.1
with --verify-share; a listed liar (tests/security/forging_worker.py: true results, `gripfarm
eval`, with fitness times a factor, plausible) joins first and answers a whole generation, so
some of its lies are accepted before re-evaluation catches it; two honest workers join. Every
result the liar gave is withdrawn (a `withdrawal` journal line naming its key and jobs,
result.json's `withdrawals`, a workers.jsonl `withdrawal` event) and the run ends exactly as an
honest `gripfarm run` with the same seed: best genes, fitness, evaluations and every
generation's best. Two resumes of the finished run with result.json deleted (one from a
checkpoint written after the withdrawal, one replaying the whole journal) end the same: the
withdrawn results never return.

usage: withdrawal_run.py GRIPFARM SCENARIO SHARE FACTOR HONEST_FIRST [--set k=v ...]"""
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
from journal_lines import entry_job_id, results_by  # noqa: E402
from keyed_farm import fail, make_keys, public_key, wait_for  # noqa: E402


def generation_bests(run_dir):
    return [(r["generation"], r["best"], r["best_genes"])
            for r in map(json.loads, open(os.path.join(run_dir, "history.jsonl")))]


def same_as_honest(run_dir, ref_dir, what, log_text):
    got = json.load(open(os.path.join(run_dir, "result.json")))
    want = json.load(open(os.path.join(ref_dir, "result.json")))
    for key in ("best_genes", "best_fitness", "status", "reason", "evaluations", "generations"):
        if got[key] != want[key]:
            fail(f"{what}: {key} {got[key]!r} != the honest run's {want[key]!r}\n" + log_text())
    if generation_bests(run_dir) != generation_bests(ref_dir):
        fail(f"{what}: the generations' bests differ from the honest run's:\n"
             f"{generation_bests(run_dir)}\n{generation_bests(ref_dir)}\n" + log_text())
    return got


def main():
    gripfarm, scenario, share, factor, honest_first = sys.argv[1:6]
    overrides = sys.argv[6:]
    try:
        import zmq  # noqa: F401
    except ImportError:
        print("SKIPPED: pyzmq is not installed (Debian: python3-zmq)")
        return 77
    tmp = tempfile.mkdtemp(prefix="gripfarm-withdrawal-")
    procs = []
    try:
        allow = make_keys(gripfarm, tmp, ["coord", "honest0", "honest1", "liar"])
        liar_key = public_key(tmp, "liar")
        ref_dir = os.path.join(tmp, "ref")
        ref = subprocess.run([gripfarm, "run", "--scenario", scenario, "--workers", "1",
                              "--run-dir", ref_dir, "--quiet"] + overrides,
                             capture_output=True, text=True, timeout=300)
        if ref.returncode != 0:
            fail("reference run: " + ref.stderr)
        run_dir = os.path.join(tmp, "run")
        log_path = os.path.join(tmp, "coordinator.log")
        keyed = ["--key", os.path.join(tmp, "coord.key"), "--allow", allow]
        coordinator = subprocess.Popen(
            [gripfarm, "coordinator", "--scenario", scenario, "--bind", "tcp://127.0.0.1:*",
             "--run-dir", run_dir, "--heartbeat-ms", "200", "--quiet", "--verify-share", share,
             "--checkpoint-s", "0.000001"]  # a checkpoint at each generation's end: past the withdrawal
            + keyed + overrides, stdout=open(log_path, "w"), stderr=subprocess.STDOUT)
        procs.append(coordinator)
        text = lambda: open(log_path).read()
        endpoint = wait_for(lambda: re.search(r"listening on (tcp://\S+)", text()), 30,
                            "the coordinator's endpoint").group(1)
        liar = subprocess.Popen([sys.executable, os.path.join(HERE, "forging_worker.py"),
                                 "--connect", endpoint, "--mode", "scale", "--factor", factor,
                                 "--honest-first", honest_first, "--truth", gripfarm, "--gripfarm", gripfarm,
                                 "--key", os.path.join(tmp, "liar.key"),
                                 "--server-key", os.path.join(tmp, "coord.pub")],
                                stdout=subprocess.PIPE, text=True)
        procs.append(liar)
        # The liar answers the first generation before any honest worker exists.
        line = liar.stdout.readline()
        if not line.startswith("forged"):
            fail(f"the liar got no jobs: {line!r}\n" + text())
        for i in range(2):
            procs.append(subprocess.Popen([gripfarm, "worker", "--connect", endpoint,
                                           "--key", os.path.join(tmp, f"honest{i}.key"),
                                           "--server-key", os.path.join(tmp, "coord.pub")],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        try:
            code = coordinator.wait(timeout=150)
        except subprocess.TimeoutExpired:
            fail("the coordinator did not finish\n" + text())
        if code != 0:
            fail(f"coordinator exit {code}\n" + text())
        got = same_as_honest(run_dir, ref_dir, "the run", text)

        # The withdrawal, named in the journal, result.json and workers.jsonl.
        lines = [json.loads(l) for l in open(os.path.join(run_dir, "journal.jsonl"))]
        withdrawals = [l for l in lines if l["type"] == "withdrawal"]
        if len(withdrawals) != 1 or withdrawals[0]["key"] != liar_key:
            fail(f"journal withdrawals: {withdrawals}\n" + text())
        withdrawn = set(withdrawals[0]["job_ids"])
        liar_name = f":{liar.pid}"
        # Exactly the jobs whose final results the journal names under the liar's host:pid.
        given = {entry_job_id(e) for e in results_by(lines, liar_name)}
        if not withdrawn or withdrawn != given or withdrawals[0]["results"] != len(withdrawn):
            fail(f"withdrawn jobs {sorted(withdrawn)} != the liar's results {sorted(given)}")
        recorded = got.get("withdrawals", [])
        if (len(recorded) != 1 or recorded[0]["key"] != liar_key
                or recorded[0]["results"] != len(withdrawn) or not recorded[0]["worker"].endswith(liar_name)
                or recorded[0]["t"] < lines[0]["t"]):
            fail(f"result.json withdrawals: {recorded}")
        events = [json.loads(l) for l in open(os.path.join(run_dir, "workers.jsonl"))]
        events = [e for e in events if e.get("event") == "withdrawal"]
        if len(events) != 1 or events[0]["key_id"] != liar_key or events[0]["results"] != len(withdrawn):
            fail(f"workers.jsonl withdrawal events: {events}")
        print(f"the liar's {len(withdrawn)} accepted result(s) withdrawn: "
              f"{withdrawals[0]['reason']}")

        # Resumes honour the withdrawal: from a checkpoint written after it, then the whole journal
        # replayed (a finished run this short writes no checkpoint at its end: the last one is
        # the run's last generation's but one).
        journal_bytes = open(os.path.join(run_dir, "journal.jsonl"), "rb").read()
        withdrawal_end = journal_bytes.index(b'{"type":"withdrawal"')
        withdrawal_end = journal_bytes.index(b"\n", withdrawal_end) + 1
        for what, remove in (("a resume from a checkpoint past the withdrawal", []),
                             ("a resume replaying the journal", ["checkpoint.bin"])):
            for name in ["result.json"] + remove:
                os.remove(os.path.join(run_dir, name))
            try:  # no worker: the journal must answer every design
                resumed = subprocess.run([gripfarm, "coordinator", "--resume", "--run-dir",
                                          run_dir, "--quiet", "--bind", "tcp://127.0.0.1:*"]
                                         + keyed, capture_output=True, text=True, timeout=60)
            except subprocess.TimeoutExpired as e:
                fail(f"{what}: waits for workers: the journal lacks results it needs\n{e.stderr}")
            if resumed.returncode != 0:
                fail(f"{what}: exit {resumed.returncode}\n{resumed.stderr}")
            restored = re.search(r"checkpoint at journal byte (\d+)", resumed.stderr)
            if not remove and (restored is None or int(restored.group(1)) < withdrawal_end):
                fail(f"{what}: not restored from a checkpoint past byte {withdrawal_end}\n"
                     + resumed.stderr)
            again = same_as_honest(run_dir, ref_dir, what, lambda: resumed.stderr)
            if again.get("withdrawals") != recorded:
                fail(f"{what}: withdrawals {again.get('withdrawals')} != {recorded}")
        print(f"PASS: the liar's results withdrawn, the run and two resumes equal the honest run "
              f"(best {got['best_fitness']!r}, {got['evaluations']} evaluations)")
        return 0
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

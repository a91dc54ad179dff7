#!/usr/bin/env python3
"""A worker that lies (docs/security.md): it speaks the protocol (docs/protocol.md) correctly but
answers every job with a forged result instead of evaluating it. With --key it authenticates like
a real worker (CURVE); without, it is the keyless intruder. Modes:
  zero        status ok, fitness 0, no diagnostics (the tester's 60-line script)
  negative    status ok, fitness -1e300
  consistent  status ok with self-consistent diagnostics: F_weight = the scenario's m*g, an
              F_hold of 1e9 N and fitness = F_weight / F_hold (beyond any physical cap)
  nudge       analytic sphere/rastrigin only: the true value times (1 + 1e-10), which the
              plausibility rule's tolerance lets through; only --verify-share catches it
  scale       the true result (`gripfarm eval`, given with --truth) with its fitness times
              --factor (0.9: better than it is); for a gripper F_hold, safety_factor, holds_2d
              and lift follow, so the result passes the plausibility rule; penalties stay true
  honest      analytic sphere/rastrigin only: the true value (a python worker that tells the
              truth, for tests that need to choose its ZeroMQ routing id)
With --honest-first N its first N answers are the true results (`gripfarm eval`).
--routing-id sets ZMQ_ROUTING_ID (a peer chooses it: bans must not fall on it), --source the
local address to connect from. It runs until killed (or --max-seconds, or a `refused`: it prints
"refused: REASON" and exits 5) and prints one line per answered jobs message on stdout."""
import argparse
import json
import math
import os
import re
import socket
import subprocess
import sys
import tempfile
import time

import zmq


def zcert_value(path, field):
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line.startswith(field):
                return line.split("=", 1)[1].strip().strip('"')
    raise SystemExit(f"{path}: no {field}")


def analytic(scenario, genes):
    name = scenario.get("objective")
    if name == "synthetic":
        name = scenario.get("synthetic", {}).get("function", "sphere")
    s = 0.0 if name == "sphere" else 10.0 * len(genes)
    for v in genes:
        s = s + v * v if name == "sphere" else s + (v * v - 10.0 * math.cos((2.0 * math.pi) * v))
    return s


def forged(job_id, genes, mode, scenario):
    result = {"job_id": job_id, "status": "ok", "reason": None, "wall_time_s": 0.001}
    if mode == "honest":
        result["fitness"] = analytic(scenario, genes)
    elif mode == "nudge":
        result["fitness"] = analytic(scenario, genes) * (1 + 1e-10)
    elif mode == "zero":
        result["fitness"] = 0.0
    elif mode == "negative":
        result["fitness"] = -1e300
    else:
        obj = scenario.get("object", {})
        env = scenario.get("environment", {})
        weight = obj.get("mass_g", 10) * 1e-3 * env.get("gravity_m_s2", 9.81)
        hold = 1e9
        result["fitness"] = weight / hold
        result["diagnostics"] = {
            "f_weight_n": weight, "f_hold_n": hold, "f_support_n": hold,
            "safety_factor": hold / weight, "holds_2d": True, "lift": True,
            "thesis_fitness": weight / hold, "simulated": True,
            "pullout": {"done": True, "lifted": True, "end": "slip"},
        }
    return result


def true_result(gripfarm, scenario_path, job_id, genes, gripper):
    """The honest answer: what `gripfarm eval` computes for these genes (bit for bit as a worker)."""
    out = subprocess.run([gripfarm, "eval", "--scenario", scenario_path,
                          "--genes=" + ",".join(repr(float(g)) for g in genes)],
                         capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    result = {"job_id": job_id}
    for k in ("status", "reason", "fitness", "wall_time_s"):
        result[k] = d.pop(k)
    if gripper:  # analytic objectives send no diagnostics
        result["diagnostics"] = d
    return result


LIFT_SAFETY = 1.0  # the scenario default (docs/model.md)


def scaled(result, factor, scenario):
    """A plausible lie: an ok result made `factor` times its fitness."""
    if result["status"] != "ok":
        return result
    result["fitness"] *= factor
    diag = result.get("diagnostics")
    if diag:  # fitness = F_weight / F_hold: the hold follows, and what is derived from it
        diag["f_hold_n"] = diag["f_weight_n"] / result["fitness"]
        diag["safety_factor"] = diag["f_hold_n"] / diag["f_weight_n"]
        diag["holds_2d"] = diag["f_hold_n"] >= diag["f_weight_n"]
        if scenario.get("fitness", {}).get("kind", "holding") == "thesis":
            diag["lift"] = result["fitness"] <= scenario.get("lift_threshold", 1.0)
        else:
            diag["lift"] = diag["f_hold_n"] >= scenario.get("lift_safety", LIFT_SAFETY) * diag["f_weight_n"]
    return result


def build_id(gripfarm):
    """The build object `gripfarm --version` describes (docs/protocol.md, "Build id")."""
    text = subprocess.run([gripfarm, "--version"], capture_output=True, text=True,
                          check=True).stdout.strip()
    m = re.fullmatch(r"gripfarm (\S+) \(commit (\S+), (\S+) build, physics ([0-9a-f]{16})\)", text)
    return {"version": m.group(1), "commit": m.group(2), "build_type": m.group(3),
            "physics": m.group(4)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--key", help="this worker's NAME.key (CURVE)")
    ap.add_argument("--server-key", help="the coordinator's NAME.pub")
    ap.add_argument("--mode", choices=["zero", "negative", "consistent", "nudge", "scale", "honest"],
                    default="zero")
    ap.add_argument("--truth", help="the gripfarm binary, for true results (scale, --honest-first)")
    ap.add_argument("--factor", type=float, default=0.9)
    ap.add_argument("--honest-first", type=int, default=0)
    ap.add_argument("--routing-id", help="ZMQ_ROUTING_ID to connect with")
    ap.add_argument("--source", help="local IPv4 address to connect from, e.g. 127.0.0.9")
    ap.add_argument("--slots", type=int, default=64)
    ap.add_argument("--max-seconds", type=float, default=120)
    ap.add_argument("--gripfarm", help="announce this gripfarm's build id (protocol 3), as a liar "
                    "would to get past the physics check; without it: protocol 2")
    args = ap.parse_args()
    ctx = zmq.Context()
    sock = ctx.socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    if args.key:
        sock.curve_publickey = zcert_value(args.key, "public-key").encode()
        sock.curve_secretkey = zcert_value(args.key, "secret-key").encode()
        sock.curve_serverkey = zcert_value(args.server_key, "public-key").encode()
    if args.routing_id:
        sock.setsockopt(zmq.ROUTING_ID, args.routing_id.encode())
    # libzmq's "tcp://SOURCE:0;HOST:PORT" binds the connection's local end first.
    sock.connect(args.connect.replace("tcp://", f"tcp://{args.source}:0;", 1)
                 if args.source else args.connect)

    version = 3 if args.gripfarm else 2

    def send(obj):
        obj["protocol"] = version
        sock.send(json.dumps(obj).encode())

    hello = {"type": "hello", "host": socket.gethostname(), "pid": os.getpid(), "slots": args.slots}
    if args.gripfarm:
        hello.update(build=build_id(args.gripfarm), protocol_min=3, protocol_max=3)
    send(dict(hello))
    scenario = {}
    scenario_path = os.path.join(tempfile.mkdtemp(prefix="forging-worker-"), "scenario.json")
    answered = 0
    heartbeat_s, last_sent = 1.0, time.monotonic()
    end = time.monotonic() + args.max_seconds
    while time.monotonic() < end:
        if sock.poll(int(heartbeat_s * 1000 / 2)):
            msg = json.loads(sock.recv())
            kind = msg.get("type")
            if kind == "welcome":
                heartbeat_s = msg["heartbeat_ms"] / 1000.0
            elif kind == "reconnect":
                send(dict(hello))
            elif kind == "refused":
                print("refused: " + msg.get("reason", ""), flush=True)
                return 5
            elif kind == "jobs":
                if "scenario" in msg:
                    scenario = msg["scenario"]
                    with open(scenario_path, "w") as f:
                        json.dump(scenario, f)
                results = []
                for j in msg["jobs"]:
                    if time.monotonic() - last_sent >= heartbeat_s:  # evaluations take a while
                        send({"type": "heartbeat"})
                        last_sent = time.monotonic()
                    answered += 1
                    if answered <= args.honest_first or args.mode == "scale":
                        r = true_result(args.truth, scenario_path, j["job_id"], j["genes"],
                                        "object" in scenario)
                        if answered > args.honest_first:
                            r = scaled(r, args.factor, scenario)
                    else:
                        r = forged(j["job_id"], j["genes"], args.mode, scenario)
                    results.append(r)
                send({"type": "results", "results": results})
                print(f"{'answered' if args.mode == 'honest' else 'forged'} {len(results)} "
                      "result(s)", flush=True)
            last_sent = time.monotonic() if kind in ("jobs", "reconnect") else last_sent
        if time.monotonic() - last_sent >= heartbeat_s:
            send({"type": "heartbeat"})
            last_sent = time.monotonic()
    return 0


if __name__ == "__main__":
    sys.exit(main())

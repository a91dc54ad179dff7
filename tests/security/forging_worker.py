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
  honest      analytic sphere/rastrigin only: the true value (a python worker that tells the
              truth, for tests that need to choose its ZeroMQ routing id)
--routing-id sets ZMQ_ROUTING_ID (a peer chooses it: bans must not fall on it), --source the
local address to connect from. It runs until killed (or --max-seconds, or a `refused`: it prints
"refused: REASON" and exits 5) and prints one line per answered jobs message on stdout."""
import argparse
import json
import math
import os
import socket
import sys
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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--key", help="this worker's NAME.key (CURVE)")
    ap.add_argument("--server-key", help="the coordinator's NAME.pub")
    ap.add_argument("--mode", choices=["zero", "negative", "consistent", "nudge", "honest"],
                    default="zero")
    ap.add_argument("--routing-id", help="ZMQ_ROUTING_ID to connect with")
    ap.add_argument("--source", help="local IPv4 address to connect from, e.g. 127.0.0.9")
    ap.add_argument("--slots", type=int, default=64)
    ap.add_argument("--max-seconds", type=float, default=120)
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

    def send(obj):
        obj["protocol"] = 2
        sock.send(json.dumps(obj).encode())

    hello = {"type": "hello", "host": socket.gethostname(), "pid": os.getpid(), "slots": args.slots}
    send(dict(hello))
    scenario = {}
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
                scenario = msg.get("scenario", scenario)
                results = [forged(j["job_id"], j["genes"], args.mode, scenario) for j in msg["jobs"]]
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

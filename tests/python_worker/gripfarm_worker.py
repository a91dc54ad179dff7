#!/usr/bin/env python3
"""A second GripFarm worker, written from docs/protocol.md alone (protocol version 3).

One evaluation slot. Gripper scenarios run the physics through `gripfarm eval` in a subprocess;
analytic objectives are computed here, in the documented order of operations, so that a run on
this worker is bit-identical to one on the C++ worker. Its hello announces the build id of the
`gripfarm` it runs (`gripfarm --version`). Needs Python 3 and pyzmq (Debian: python3-zmq).

    gripfarm_worker.py --connect tcp://127.0.0.1:5555 [--gripfarm PATH] [--protocol 1|2|3]
"""

import argparse
import collections
import json
import math
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time

import zmq

PROTOCOL = 3
OLDEST_PROTOCOL = 1
REFUSED_EXIT = 5
FNV_BASIS = 14695981039346656037
FNV_BASIS_PROTOCOL_1 = 1469598103934665603
FNV_PRIME = 1099511628211
MASK64 = (1 << 64) - 1
MAX_JOB_ID = (1 << 53) - 1
TOP_LEVEL = ("status", "reason", "fitness", "wall_time_s")


# ---- scenario hash (docs/protocol.md, "Scenario hash") -----------------------------------------

def fnv1a64_hex(data, basis=FNV_BASIS):
    h = basis
    for b in data:
        h = ((h ^ b) * FNV_PRIME) & MASK64
    return "%016x" % h


def format_double(x):
    """A double as nlohmann::json writes it."""
    if x == 0:
        return "-0.0" if math.copysign(1.0, x) < 0 else "0.0"
    sign = "-" if x < 0 else ""
    mantissa, _, exponent = repr(abs(x)).partition("e")
    whole, _, fraction = mantissa.partition(".")
    full = whole + fraction
    leading = len(full) - len(full.lstrip("0"))
    digits = full.strip("0")
    k = len(digits)
    n = len(whole) + (int(exponent) if exponent else 0) - leading  # value = 0.digits * 10^n
    if k <= n <= 15:
        text = digits + "0" * (n - k) + ".0"
    elif 0 < n <= 15:
        text = digits[:n] + "." + digits[n:]
    elif -4 < n <= 0:
        text = "0." + "0" * (-n) + digits
    else:
        e = n - 1
        text = digits[0] + ("." + digits[1:] if k > 1 else "")
        text += "e" + ("-" if e < 0 else "+") + "%02d" % abs(e)
    return sign + text


_SHORT_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\f": "\\f", "\n": "\\n", "\r": "\\r",
                  "\t": "\\t"}


def _dump_string(s):
    out = []
    for ch in s:
        if ch in _SHORT_ESCAPES:
            out.append(_SHORT_ESCAPES[ch])
        elif ord(ch) < 0x20:
            out.append("\\u%04x" % ord(ch))
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def canonical_dump(v):
    """The compact dump the scenario hash is computed over."""
    if v is None:
        return "null"
    if v is True:
        return "true"
    if v is False:
        return "false"
    if isinstance(v, int):
        # nlohmann reads an integer outside int64/uint64 as a double ("Scenario hash").
        return str(v) if -(1 << 63) <= v < (1 << 64) else format_double(float(v))
    if isinstance(v, float):
        return format_double(v)
    if isinstance(v, str):
        return _dump_string(v)
    if isinstance(v, list):
        return "[" + ",".join(canonical_dump(x) for x in v) + "]"
    if isinstance(v, dict):
        keys = sorted(v, key=lambda key: key.encode("utf-8"))
        return "{" + ",".join(_dump_string(key) + ":" + canonical_dump(v[key]) for key in keys) + "}"
    raise TypeError("not a JSON value: %r" % (v,))


def build_id(gripfarm):
    """The `build` object of a hello: the values `gripfarm --version` prints (docs/protocol.md,
    "Build id"), since this worker's physics is that binary's."""
    text = subprocess.run([gripfarm, "--version"], capture_output=True, text=True,
                          check=True).stdout.strip()
    m = re.fullmatch(r"gripfarm (\S+) \(commit (\S+), (\S+) build, physics ([0-9a-f]{16})\)", text)
    if m is None:
        raise SystemExit("unexpected `%s --version` output: %r" % (gripfarm, text))
    return {"version": m.group(1), "commit": m.group(2), "build_type": m.group(3),
            "physics": m.group(4)}


def scenario_hash(document, protocol=PROTOCOL):
    basis = FNV_BASIS_PROTOCOL_1 if protocol == 1 else FNV_BASIS
    return fnv1a64_hex(canonical_dump(document).encode("utf-8"), basis)


# ---- evaluation (docs/protocol.md, "Evaluation") ------------------------------------------------

def genes_uniform(genes, salt):
    h = FNV_BASIS_PROTOCOL_1 ^ salt
    for g in genes:
        bits = struct.unpack("<Q", struct.pack("<d", g))[0]
        h = ((h ^ bits) * FNV_PRIME) & MASK64
        h ^= h >> 29
    return (h >> 11) * 2.0 ** -53


def sphere(x):
    s = 0.0
    for v in x:
        s = s + v * v
    return s


def rastrigin(x):
    s = 10.0 * len(x)
    for v in x:
        s = s + (v * v - 10.0 * math.cos((2.0 * math.pi) * v))
    return s


def rosenbrock(x):
    s = 0.0
    for i in range(len(x) - 1):
        a = x[i + 1] - x[i] * x[i]
        b = 1.0 - x[i]
        s = s + (((100.0 * a) * a) + b * b)
    return s


ANALYTIC = {"sphere": sphere, "rastrigin": rastrigin, "rosenbrock": rosenbrock}


class Scenario:
    """What this worker needs of a scenario document (defaults from docs/protocol.md)."""

    def __init__(self, doc):
        if not isinstance(doc, dict):
            raise ValueError("scenario must be an object")
        self.doc = doc
        self.objective = doc.get("objective", "gripper")
        self.timeout_s = float(doc.get("timeout_s", 10))
        fault = doc.get("fault", {})
        self.crash_probability = float(fault.get("crash_probability", 0))
        self.hang_probability = float(fault.get("hang_probability", 0))
        penalties = doc.get("penalties", {}) if self.objective == "gripper" else {}
        self.timeout_penalty = float(penalties.get("timeout", 40))
        self.crashed_penalty = float(penalties.get("crashed", 40))
        self.dimension = 8 if self.objective == "gripper" else int(doc.get("dimension", 8))
        synthetic = doc.get("synthetic", {})
        self.function = synthetic.get("function", "sphere") if self.objective == "synthetic" \
            else self.objective
        self.mean_sleep_s = float(synthetic.get("mean_sleep_s", 0.01))
        self.distribution = synthetic.get("distribution", "constant")
        self.pareto_shape = float(synthetic.get("pareto_shape", 1.5))
        if self.objective != "gripper" and self.function not in ANALYTIC:
            raise ValueError("objective %s is not supported by this worker" % self.function)
        self.path = None  # the document as a file, for `gripfarm eval`

    def sleep_s(self, genes):
        m = self.mean_sleep_s
        if self.distribution == "constant":
            return m
        u = max(genes_uniform(genes, 0x5EED), 1e-12)
        if self.distribution == "exponential":
            return -m * math.log(u)
        a = self.pareto_shape
        return (m * (a - 1) / a) / math.pow(u, 1 / a)


def ok_result(fitness):
    return {"status": "ok", "reason": None, "fitness": fitness}


def penalty(reason, fitness):
    return {"status": "penalty", "reason": reason, "fitness": fitness}


class Evaluation:
    """One job in the slot: finished at `ready_at` (computed here) or when `proc` exits."""

    def __init__(self, job_id, genes, scenario, gripfarm):
        self.job_id = job_id
        self.scenario = scenario
        self.started = time.monotonic()
        self.proc = None
        self.output = None
        self.answer = None  # result fields, or ("reject", detail)
        self.ready_at = self.started
        if genes_uniform(genes, 0xC7A5) < scenario.crash_probability:
            self.answer = penalty("crashed", scenario.crashed_penalty)
        elif genes_uniform(genes, 0x4A46) < scenario.hang_probability:
            self.answer = penalty("timeout", scenario.timeout_penalty)
            self.ready_at = self.started + scenario.timeout_s
        elif scenario.objective == "gripper":
            self.output = tempfile.TemporaryFile()
            csv = ",".join(repr(g) for g in genes)
            self.proc = subprocess.Popen(
                [gripfarm, "eval", "--scenario", scenario.path, "--genes", csv],
                stdout=self.output, stderr=subprocess.PIPE, start_new_session=True)
        else:
            fitness = ANALYTIC[scenario.function](genes)
            sleep = scenario.sleep_s(genes) if scenario.objective == "synthetic" else 0.0
            if sleep >= scenario.timeout_s:
                self.answer = penalty("timeout", scenario.timeout_penalty)
                self.ready_at = self.started + scenario.timeout_s
            else:
                self.answer = ok_result(fitness)
                self.ready_at = self.started + sleep

    def poll(self, now):
        """The answer once finished, else None."""
        if self.proc is None:
            return self.answer if now >= self.ready_at else None
        if self.proc.poll() is None:
            if now - self.started < self.scenario.timeout_s:
                return None
            self.kill()
            return penalty("timeout", self.scenario.timeout_penalty)
        stderr = self.proc.stderr.read().decode("utf-8", "replace")
        self.proc.stderr.close()
        code = self.proc.returncode
        self.proc = None
        if code < 0:
            return penalty("crashed", self.scenario.crashed_penalty)
        if code != 0:
            return ("reject", "gripfarm eval exited %d: %s" % (code, stderr.strip()))
        self.output.seek(0)
        text = self.output.read()
        self.output.close()
        try:
            out = json.loads(text.decode("utf-8"))
        except ValueError as e:
            return ("reject", "gripfarm eval printed no JSON: %s" % e)
        result = {k: out[k] for k in ("status", "reason", "fitness")}
        result["diagnostics"] = {k: v for k, v in out.items() if k not in TOP_LEVEL}
        return result

    def kill(self):
        if self.proc is not None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()
            self.proc.stderr.close()
            self.output.close()
            self.proc = None


# ---- messages -----------------------------------------------------------------------------------

class Invalid(ValueError):
    pass


MESSAGE_FIELDS = {
    "welcome": {"run_id": str, "heartbeat_ms": int, "liveness": int, "max_message_bytes": int,
                "incarnation": int},
    "heartbeat": {},
    "jobs": {"run_id": str, "scenario_hash": str, "scenario": dict, "jobs": list},
    "reconnect": {},
    "refused": {"reason": str},
    "finished": {"run_id": str},
    # worker -> coordinator types: valid, but unexpected here
    "hello": {"host": str, "pid": int, "slots": int, "build": dict, "protocol_min": int,
              "protocol_max": int},
    "results": {"results": list, "run_id": str, "incarnation": int},
    "reject": {"job_ids": list, "error": str, "detail": str},
    "bye": {},
}
OPTIONAL = {("jobs", "scenario"), ("reject", "detail"), ("welcome", "incarnation"),
            ("results", "run_id"), ("results", "incarnation")}
SINCE_PROTOCOL_3 = {("welcome", "incarnation"), ("results", "run_id"),
                    ("results", "incarnation"), ("hello", "build"), ("hello", "protocol_min"),
                    ("hello", "protocol_max"), ("refused", None), ("finished", None)}


def _reject_constant(name):
    raise Invalid("non-finite number " + name)


def decode(payload, max_bytes):
    if len(payload) > max_bytes:
        raise Invalid("oversized (%d bytes > limit %d)" % (len(payload), max_bytes))
    try:
        m = json.loads(payload.decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError) as e:
        raise Invalid("not valid JSON: %s" % e)
    if not isinstance(m, dict):
        raise Invalid("must be a JSON object")
    kind = m.get("type")
    if not isinstance(kind, str):
        raise Invalid("type: missing or not a string")
    version = m.get("protocol")
    if type(version) is not int or not OLDEST_PROTOCOL <= version <= PROTOCOL:
        raise Invalid("%s.protocol: version %r not supported" % (kind, version))
    if kind not in MESSAGE_FIELDS or (version < 3 and (kind, None) in SINCE_PROTOCOL_3):
        raise Invalid('unknown type "%s"' % kind)
    fields = MESSAGE_FIELDS[kind]
    for key in m:
        if key not in ("type", "protocol") and (
                key not in fields or (version < 3 and (kind, key) in SINCE_PROTOCOL_3)):
            raise Invalid("%s.%s: unknown field" % (kind, key))
    for key, want in fields.items():
        if key not in m:
            if (kind, key) in OPTIONAL or (version < 3 and (kind, key) in SINCE_PROTOCOL_3):
                continue
            raise Invalid("%s.%s: missing" % (kind, key))
        value = m[key]
        if want is int and (type(value) is not int):
            raise Invalid("%s.%s: must be an integer" % (kind, key))
        if not isinstance(value, want):
            raise Invalid("%s.%s: wrong type" % (kind, key))
    if kind == "welcome":
        if not (1 <= m["heartbeat_ms"] <= 3600000 and 1 <= m["liveness"] <= 1000
                and m["max_message_bytes"] >= 1024):
            raise Invalid("welcome: value out of range")
        if "incarnation" in m and not 1 <= m["incarnation"] <= MAX_JOB_ID:
            raise Invalid("welcome.incarnation: must be in [1, 2^53 - 1]")
    if kind == "jobs":
        if not m["scenario_hash"] or not m["jobs"]:
            raise Invalid("jobs: empty scenario_hash or jobs")
        for job in m["jobs"]:
            if not isinstance(job, dict) or set(job) != {"job_id", "genes"}:
                raise Invalid("jobs.jobs[]: must be {job_id, genes}")
            if type(job["job_id"]) is not int or not 1 <= job["job_id"] <= MAX_JOB_ID:
                raise Invalid("jobs.jobs[].job_id: must be in [1, 2^53 - 1]")
            genes = job["genes"]
            if not isinstance(genes, list) or not genes or not all(
                    type(g) in (int, float) and math.isfinite(g) for g in genes):
                raise Invalid("jobs.jobs[].genes: must be a non-empty array of finite numbers")
    return m


# ---- the worker (docs/protocol.md, "Worker states") ---------------------------------------------

class Worker:
    def __init__(self, args):
        self.args = args
        self.protocol = args.protocol
        self.build = build_id(args.gripfarm) if args.protocol >= 3 else None
        self.run_id = ""
        self.incarnation = 0  # the welcome's: results name the hello they answer
        self.exit_code = None
        self.context = zmq.Context()
        self.sock = None
        self.stop = False
        self.scenarios = {}  # hash -> Scenario
        self.queue = collections.deque()  # (job_id, genes, hash)
        self.current = None  # Evaluation
        self.tmpdir = tempfile.TemporaryDirectory(prefix="gripfarm-pyworker-")

    def log(self, text):
        print("gripfarm python worker %d: %s" % (os.getpid(), text), file=sys.stderr, flush=True)

    def reset_timers(self):
        self.heartbeat_s = self.args.heartbeat_ms / 1000.0
        self.liveness = self.args.liveness
        self.max_bytes = self.args.max_message_bytes

    def connect(self):
        self.sock = self.context.socket(zmq.DEALER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt(zmq.MAXMSGSIZE, self.args.max_message_bytes)
        self.sock.connect(self.args.connect)
        self.state = "joining"
        self.reset_timers()
        self.last_heard = time.monotonic()
        self.heard = False
        self.send_hello()

    def send(self, message):
        message = dict(message, protocol=self.protocol)
        payload = json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")
        try:
            self.sock.send(payload, zmq.DONTWAIT)
        except zmq.ZMQError as e:
            self.log("send failed: %s" % e)
        self.last_sent = time.monotonic()
        return len(payload)

    def send_hello(self):
        hello = {"type": "hello", "host": socket.gethostname(), "pid": os.getpid(), "slots": 1}
        if self.protocol >= 3:
            hello.update(build=self.build, protocol_min=3, protocol_max=3)
        self.send(hello)

    def send_result(self, job_id, result, wall_s):
        result = dict(result, job_id=job_id, wall_time_s=wall_s)
        message = {"type": "results", "results": [result]}
        if self.protocol >= 3:
            message["run_id"] = self.run_id
            if self.incarnation:
                message["incarnation"] = self.incarnation
        text = json.dumps(dict(message, protocol=self.protocol), separators=(",", ":"))
        if len(text.encode("utf-8")) > self.max_bytes and "diagnostics" in result:
            del result["diagnostics"]  # "a single result that still does not fit"
            self.log("result of job %d too big for one message; sent without diagnostics" % job_id)
        self.send(message)

    def drop_all_work(self):
        self.queue.clear()
        if self.current is not None:
            self.current.kill()
            self.current = None

    def on_jobs(self, m):
        ids = [job["job_id"] for job in m["jobs"]]
        digest = m["scenario_hash"]
        if digest not in self.scenarios:
            if "scenario" not in m:
                self.send({"type": "reject", "job_ids": ids, "error": "unknown_scenario",
                           "detail": "send the scenario for hash " + digest})
                return
            actual = scenario_hash(m["scenario"], self.protocol)
            if actual != digest:
                self.send({"type": "reject", "job_ids": ids, "error": "bad_scenario",
                           "detail": "hash %s announced, document hashes to %s" % (digest, actual)})
                return
            try:
                scenario = Scenario(m["scenario"])
            except (ValueError, TypeError, AttributeError) as e:
                self.send({"type": "reject", "job_ids": ids, "error": "bad_scenario",
                           "detail": str(e)})
                return
            scenario.path = os.path.join(self.tmpdir.name, digest + ".json")
            with open(scenario.path, "w", encoding="utf-8") as f:
                json.dump(m["scenario"], f)
            self.scenarios[digest] = scenario
        # Every job is work, even an id seen before ("Resent jobs").
        for job in m["jobs"]:
            self.queue.append((job["job_id"], [float(g) for g in job["genes"]], digest))

    def handle(self, m):
        kind = m["type"]
        if kind == "welcome":
            self.heartbeat_s = m["heartbeat_ms"] / 1000.0
            self.liveness = m["liveness"]
            self.max_bytes = min(self.args.max_message_bytes, m["max_message_bytes"])
            self.state = "serving"
            self.run_id = m["run_id"]
            self.incarnation = m.get("incarnation", 0)
            if self.args.verbose:
                self.log("joined run " + m["run_id"])
        elif kind == "jobs":
            self.on_jobs(m)
        elif kind == "reconnect":
            self.log("coordinator does not know us; saying hello again")
            self.drop_all_work()
            self.state = "joining"
            self.send_hello()
        elif kind == "refused":
            self.log("refused by the coordinator: %s; exiting with status %d"
                     % (m["reason"], REFUSED_EXIT))
            self.drop_all_work()
            self.exit_code = REFUSED_EXIT
        elif kind == "finished":
            self.log("run %s finished; exiting" % m["run_id"])
            self.drop_all_work()
            self.exit_code = 0
        elif kind != "heartbeat":
            self.log("dropped message: unexpected type " + kind)

    def receive_all(self):
        while True:
            try:
                frames = self.sock.recv_multipart(zmq.DONTWAIT)
            except zmq.Again:
                return
            self.last_heard = time.monotonic()
            self.heard = True
            if len(frames) != 1:
                self.log("dropped message: expected 1 frame, got %d" % len(frames))
                continue
            try:
                self.handle(decode(frames[0], self.max_bytes))
            except Invalid as e:
                self.log("dropped message: %s" % e)

    def step_evaluation(self):
        """Answers the job in the slot once it is done and starts the next queued one."""
        while True:
            now = time.monotonic()
            if self.current is not None:
                answer = self.current.poll(now)
                if answer is None:
                    return
                job_id = self.current.job_id
                wall = max(0.0, now - self.current.started)
                self.current = None
                if isinstance(answer, tuple):
                    self.send({"type": "reject", "job_ids": [job_id], "error": "bad_job",
                               "detail": answer[1]})
                else:
                    self.send_result(job_id, answer, wall)
            if not self.queue:
                return
            job_id, genes, digest = self.queue.popleft()
            scenario = self.scenarios[digest]
            if len(genes) != scenario.dimension:
                self.send({"type": "reject", "job_ids": [job_id], "error": "bad_job",
                           "detail": "expected %d genes, got %d" % (scenario.dimension, len(genes))})
                continue
            self.current = Evaluation(job_id, genes, scenario, self.args.gripfarm)

    def run(self):
        backoff = 0.25
        self.connect()
        poller = zmq.Poller()
        poller.register(self.sock, zmq.POLLIN)
        while not self.stop and self.exit_code is None:
            wait_s = self.heartbeat_s / 2
            if self.current is not None:
                wait_s = min(wait_s, 0.002 if self.current.proc else
                             max(0.0, self.current.ready_at - time.monotonic()))
            try:
                ready = dict(poller.poll(max(1, int(wait_s * 1000))))
            except zmq.ZMQError:
                ready = {}
            if self.sock in ready:
                self.receive_all()
            self.step_evaluation()
            now = time.monotonic()
            if now - self.last_heard > self.heartbeat_s * self.liveness:
                self.log("coordinator silent for %d heartbeats; reconnecting in %d ms"
                         % (self.liveness, backoff * 1000))
                self.drop_all_work()
                poller.unregister(self.sock)
                self.sock.close()
                until = time.monotonic() + backoff
                while not self.stop and time.monotonic() < until:
                    time.sleep(0.02)
                backoff = min(backoff * 2, 8.0)
                if self.stop:
                    self.sock = None
                    break
                self.connect()
                poller.register(self.sock, zmq.POLLIN)
                continue
            if self.heard:
                backoff = 0.25
            if now - self.last_sent >= self.heartbeat_s:
                self.send({"type": "heartbeat"})
        if self.sock is not None:
            if self.exit_code is None:
                self.send({"type": "bye"})
            self.sock.close()
        self.drop_all_work()
        self.context.term()
        return self.exit_code or 0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connect", required=True, help="coordinator endpoint")
    p.add_argument("--gripfarm", default="gripfarm", help="gripfarm binary, for gripper scenarios")
    p.add_argument("--protocol", type=int, choices=(1, 2, 3), default=PROTOCOL,
                   help="protocol version to speak (1: the version-1 scenario hash; 1 and 2 "
                        "send no build id, so the coordinator needs --allow-old-protocol)")
    p.add_argument("--heartbeat-ms", type=int, default=1000)
    p.add_argument("--liveness", type=int, default=3)
    p.add_argument("--max-message-bytes", type=int, default=16 << 20)
    p.add_argument("--verbose", action="store_true")
    args = p.parse_args()
    worker = Worker(args)

    def stop(signum, frame):
        worker.stop = True

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    return worker.run()


if __name__ == "__main__":
    sys.exit(main())

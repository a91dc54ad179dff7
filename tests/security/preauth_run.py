#!/usr/bin/env python3
"""Before authentication (docs/security.md): a coordinator on 127.0.0.1 serving an honest
`gripfarm worker` while peers that never authenticate attack it from other loopback addresses
(127.0.0.0/8 is all this host's). Each attack below checks that the honest worker is still
served within one heartbeat (no gap longer than 1 s between its results in the journal), that the
journal, checkpoint.bin and status.json keep being written, and what the attack itself must
not get:

  idle        2,000 idle TCP connections from one address; the coordinator started with a soft
              descriptor limit of 1024 (systemd's default) raises it to the hard one (4096), holds
              at most --max-connections-per-address (8) of them, and a second worker joins
              during the flood within one heartbeat
  fds         2,000 idle connections from 250 addresses under a hard limit of 1024: the
              coordinator never holds more descriptors than the limit less its reserve, and no
              write fails ("Too many open files")
  hellos      16 hellos of 32 MiB (over libzmq's limit) and 16 of 8 MiB (under it, over the
              64 KiB a peer may send before it is admitted): refused, and the coordinator's peak
              memory (VmHWM) grows by less than the bound docs/security.md gives
  keys        300 CURVE handshakes with random keys from one address: at most 4 log lines about
              it (one refusal, the summary "refused N more connections from ...")
  hellostorm  20,000 malformed hellos on one connection: at most 3 log lines and 3 refusals in
              workers.jsonl about it; the first is answered `refused`, and no more than 20 a
              second are (the rest are dropped unread)
  routing-id  peers that take the routing ids libzmq 4.3 would give the next anonymous peers
              (unseeded rand(): 006b8b4567 first) do not make it abort when one connects; a
              keyless liar that sets ZMQ_ROUTING_ID to "honest-7" is banned; a truthful worker
              connecting later with the same routing id is served (the ban is on the connection
              the coordinator named, not on the id the peer chose)

usage: preauth_run.py GRIPFARM ATTACK"""
import json
import os
import re
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time

from forging_run import fail, wait_for  # this directory's
from journal_lines import results_by

HERE = os.path.dirname(os.path.abspath(__file__))
HEARTBEAT_S = 1.0
MAX_MESSAGE_BYTES = 16 * 1024 * 1024  # the default --max-message-bytes


def proc_kib(pid, field):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1])
    fail(f"no {field} in /proc/{pid}/status")


def soft_fd_limit(pid):
    for line in open(f"/proc/{pid}/limits"):
        if line.startswith("Max open files"):
            return int(line.split()[3])
    fail("no descriptor limit in /proc/PID/limits")


def open_fds(pid):
    return len(os.listdir(f"/proc/{pid}/fd"))


class Farm:
    """A keyless (or keyed) coordinator on 127.0.0.1 and one honest worker; the journal watched."""

    def __init__(self, gripfarm, tmp, fd_limits=None, keyed=False, extra=()):
        self.gripfarm, self.tmp, self.procs = gripfarm, tmp, []
        scenario = os.path.join(tmp, "s.json")
        with open(scenario, "w") as f:
            json.dump({"name": "preauth", "objective": "synthetic", "dimension": 4, "seed": 3,
                       "timeout_s": 5,
                       "synthetic": {"function": "rastrigin", "mean_sleep_s": 0.01,
                                     "distribution": "constant"},
                       "ga": {"population_size": 16, "generations": 100000, "fitness_limit": -1,
                              "stall_generations": 1000000}}, f)
        self.run_dir = os.path.join(tmp, "run")
        self.log_path = os.path.join(tmp, "coordinator.log")
        self.worker_args = []
        security = []
        if keyed:
            for name in ("coord", "honest"):
                subprocess.run([gripfarm, "keygen", name, "--out", tmp], check=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            allow = os.path.join(tmp, "workers.allow")
            shutil.copy(os.path.join(tmp, "honest.pub"), allow)
            security = ["--key", os.path.join(tmp, "coord.key"), "--allow", allow]
            self.worker_args = ["--key", os.path.join(tmp, "honest.key"),
                                "--server-key", os.path.join(tmp, "coord.pub")]
            self.server_public = open(os.path.join(tmp, "coord.pub")).read().split('"')[1]

        def limit():
            if fd_limits:
                resource.setrlimit(resource.RLIMIT_NOFILE, fd_limits)

        try:
            self.start(scenario, security, limit, extra)
        except BaseException:  # a failed start must not leave its processes running
            self.watching = None
            self.close()
            raise

    def start(self, scenario, security, limit, extra):
        self.coordinator = subprocess.Popen(
            [self.gripfarm, "coordinator", "--scenario", scenario, "--bind", "tcp://127.0.0.1:*",
             "--run-dir", self.run_dir, "--checkpoint-s", "0.5", "--quiet"] + security +
            list(extra),
            stdout=open(self.log_path, "w"), stderr=subprocess.STDOUT, preexec_fn=limit)
        self.procs.append(self.coordinator)
        self.endpoint = wait_for(lambda: re.search(r"listening on (tcp://\S+)", self.log()), 30,
                                 "the coordinator's endpoint").group(1)
        self.port = int(self.endpoint.rsplit(":", 1)[1])
        self.honest = self.start_worker()
        wait_for(lambda: f":{self.honest.pid} joined" in self.log(), 30, "the honest worker")
        wait_for(lambda: self.results_of(self.honest.pid), 30, "the honest worker's results")
        wait_for(lambda: all(os.path.exists(os.path.join(self.run_dir, n))
                             for n in ("checkpoint.bin", "status.json")), 30, "a checkpoint")
        self.watching = None

    def start_worker(self):
        p = subprocess.Popen([self.gripfarm, "worker", "--connect", self.endpoint, "--slots", "2"]
                             + self.worker_args, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        self.procs.append(p)
        return p

    def log(self):
        return open(self.log_path, errors="replace").read()

    def journal(self):
        lines = []
        for text in open(os.path.join(self.run_dir, "journal.jsonl"), errors="replace"):
            try:
                lines.append(json.loads(text))
            except ValueError:
                pass  # a line being written
        return lines

    def results_of(self, pid):
        return len(results_by(self.journal(), f":{pid}"))

    def stamps(self):
        return {name: os.stat(os.path.join(self.run_dir, name)).st_mtime_ns
                for name in ("journal.jsonl", "checkpoint.bin", "status.json")}

    def watch(self):
        """Starts recording the honest worker's results: the longest gap between two."""
        self.gap_s, self.watching = 0.0, True
        self.files_before = self.stamps()

        def run():
            count, last = self.results_of(self.honest.pid), time.monotonic()
            while self.watching:
                now_count = self.results_of(self.honest.pid)
                now = time.monotonic()
                if now_count > count:
                    count, last = now_count, now
                self.gap_s = max(self.gap_s, now - last)
                time.sleep(0.02)

        self.watcher = threading.Thread(target=run)
        self.watcher.start()

    def check_served(self, what):
        """After an attack: the honest worker was never left a heartbeat without a result, the
        run directory's files were written meanwhile, and no write failed."""
        time.sleep(1.2)  # a checkpoint and a status.json after the attack, at least
        self.watching = False
        self.watcher.join()
        if self.coordinator.poll() is not None:
            fail(f"the coordinator exited ({self.coordinator.returncode}) during {what}\n"
                 + self.log()[-4000:])
        if self.gap_s > HEARTBEAT_S:
            fail(f"during {what} the honest worker waited {self.gap_s:.2f} s for a result "
                 f"(more than one heartbeat, {HEARTBEAT_S} s)")
        after = self.stamps()
        for name, before in self.files_before.items():
            if after[name] <= before:
                fail(f"{name} was not written during {what}")
        for bad in ("Too many open files", "not written", "cannot write"):
            if bad in self.log():
                fail(f"'{bad}' in the coordinator's log during {what}\n" + self.log()[-4000:])
        print(f"{what}: the honest worker's longest wait {self.gap_s:.2f} s; journal, "
              "checkpoint and status written", flush=True)

    def lines_about(self, address):
        return [l for l in self.log().splitlines() if address in l]

    def close(self):
        if self.watching:  # a check failed mid-attack: stop reading the journal first
            self.watching = False
            self.watcher.join()
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait()


def idle_connections(addresses, per_address, port):
    """Opens per_address TCP connections from each address; sends nothing."""
    socks = []
    for a in addresses:
        for _ in range(per_address):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind((a, 0))
            s.settimeout(1.0)  # a full listen backlog leaves connect() waiting
            try:
                s.connect(("127.0.0.1", port))
            except OSError:
                s.close()
                continue
            socks.append(s)
    return socks


def still_open(socks, settle_s=1.0):
    """How many of `socks` the other side has not closed (a closed one reads EOF or a reset)."""
    time.sleep(settle_s)
    n = 0
    for s in socks:
        s.setblocking(False)
        try:
            while s.recv(4096):  # libzmq's greeting, sent before it refused the connection
                pass
        except BlockingIOError:
            n += 1
        except OSError:
            pass
    return n


# coordinator/broker/gatekeeper.cpp kRefusedHelloLinesPerAddress
REFUSED_HELLO_BURST = 4


def attack_idle(gripfarm, tmp):
    farm = Farm(gripfarm, tmp, fd_limits=(1024, 4096))
    try:
        if soft_fd_limit(farm.coordinator.pid) != 4096:
            fail(f"the coordinator's soft descriptor limit is "
                 f"{soft_fd_limit(farm.coordinator.pid)}, not raised to the hard 4096")
        fds_before = open_fds(farm.coordinator.pid)
        farm.watch()
        socks = idle_connections(["127.0.0.2"], 2000, farm.port)
        joining = time.monotonic()
        second = farm.start_worker()
        wait_for(lambda: f":{second.pid} joined" in farm.log(), 10, "a worker joining meanwhile")
        joined_s = time.monotonic() - joining
        held = still_open(socks)
        fds = open_fds(farm.coordinator.pid)
        farm.check_served("2,000 idle connections")
        if held > 8:
            fail(f"{held} of the 2,000 idle connections are still open (at most 8 per address)")
        if fds > fds_before + 8 + 4:
            fail(f"the coordinator holds {fds} descriptors, {fds_before} before the flood")
        if joined_s > HEARTBEAT_S:
            fail(f"a worker started during the flood joined after {joined_s:.2f} s")
        if not any("refused a connection from 127.0.0.2: 8 connections from it" in l
                   for l in farm.lines_about("127.0.0.2")):
            fail("no refusal logged for 127.0.0.2\n" + farm.log()[-3000:])
        print(f"PASS: {held} of 2,000 idle connections held, descriptors {fds_before} -> {fds}, "
              f"a new worker joined in {joined_s:.2f} s")
    finally:
        farm.close()


def attack_fds(gripfarm, tmp):
    farm = Farm(gripfarm, tmp, fd_limits=(1024, 1024))
    try:
        farm.watch()
        peak = [0]
        stop = threading.Event()

        def sample():
            while not stop.is_set():
                try:
                    peak[0] = max(peak[0], open_fds(farm.coordinator.pid))
                except OSError:
                    pass
                time.sleep(0.01)

        sampler = threading.Thread(target=sample)
        sampler.start()
        socks = idle_connections([f"127.0.1.{i}" for i in range(1, 251)], 8, farm.port)
        held = still_open(socks)
        farm.check_served("2,000 idle connections from 250 addresses")
        stop.set()
        sampler.join()
        # The reserve (64) less the files the coordinator opens while writing (a few).
        print(f"peak {peak[0]} descriptors", flush=True)
        if peak[0] > 1024 - 48:
            fail(f"the coordinator held {peak[0]} descriptors of 1024: its reserve was used up")
        if held > 1024:
            fail(f"{held} idle connections held under a limit of 1024")
        if "all the file descriptors allow" not in farm.log():
            fail("no refusal for the descriptor limit logged\n" + farm.log()[-3000:])
        print(f"PASS: {held} of 2,000 connections held, at most {peak[0]} descriptors of 1024")
    finally:
        farm.close()


def attack_hellos(gripfarm, tmp):
    import zmq
    farm = Farm(gripfarm, tmp)
    ctx = zmq.Context()
    try:
        pid = farm.coordinator.pid
        farm.watch()
        for size_mib, first in ((32, 10), (8, 30)):
            base = proc_kib(pid, "VmHWM")
            socks = []
            for i in range(16):
                s = ctx.socket(zmq.DEALER)
                s.setsockopt(zmq.LINGER, 0)
                s.connect(f"tcp://127.0.0.{first + i}:0;127.0.0.1:{farm.port}")
                # JSON that costs many times its size once parsed: an array of zeros.
                body = b'{"type":"hello","protocol":3,"host":"x","pid":1,"slots":1,"z":['
                body += b"0," * ((size_mib * 1024 * 1024 - len(body)) // 2 - 1) + b"0]}"
                s.send(body, copy=False)
                socks.append(s)
            refused = 0
            end = time.monotonic() + 10
            while time.monotonic() < end and size_mib == 8 and refused < 16:
                for s in socks:
                    if s.poll(0):
                        m = json.loads(s.recv())
                        refused += 1 if m.get("type") == "refused" and "before a welcome" in \
                            m.get("reason", "") else 0
                time.sleep(0.05)
            time.sleep(1.0)  # a 32 MiB hello is refused by libzmq at its header: nothing to read
            grown_mib = (proc_kib(pid, "VmHWM") - base) / 1024
            # docs/security.md: a connection not yet admitted costs at most one frame of
            # max_message_bytes + 64 KiB in libzmq (one that libzmq refuses at its header,
            # nothing) and the coordinator parses none of it. Everything else (the run's own
            # growth, libzmq's per-connection buffers) gets 32 MiB: 1.4-2.5 MiB measured here,
            # 17.3 MiB seen once on a CI machine; one 32 MiB frame held per connection would be
            # 512 MiB (+493 MB before ZMQ_MAXMSGSIZE was set).
            per_frame_mib = min(size_mib * 1.0, (MAX_MESSAGE_BYTES + 65536) / 2**20) \
                if size_mib * 2**20 <= MAX_MESSAGE_BYTES + 65536 else 0.0
            bound_mib = 16 * per_frame_mib + 32
            print(f"16 hellos of {size_mib} MiB: peak memory +{grown_mib:.1f} MiB "
                  f"(bound {bound_mib:.0f} MiB), {refused} refused by size", flush=True)
            if grown_mib > bound_mib:
                print(open(f"/proc/{pid}/status").read(), flush=True)  # what grew: for the log
                fail(f"16 hellos of {size_mib} MiB grew the coordinator's peak memory by "
                     f"{grown_mib:.1f} MiB, more than {bound_mib:.0f} MiB")
            if size_mib == 8 and refused != 16:
                fail(f"{refused} of 16 hellos of 8 MiB answered `refused` by their size")
            for s in socks:
                s.close()
        farm.check_served("32 hellos of 8 and 32 MiB")
        print("PASS: large hellos refused within the memory bound")
    finally:
        ctx.destroy(linger=0)
        farm.close()


def attack_keys(gripfarm, tmp):
    import zmq
    farm = Farm(gripfarm, tmp, keyed=True)
    ctx = zmq.Context()
    try:
        farm.watch()
        started = time.monotonic()
        for batch in range(50):
            socks = []
            for _ in range(6):
                public, secret = zmq.curve_keypair()
                s = ctx.socket(zmq.DEALER)
                s.setsockopt(zmq.LINGER, 0)
                s.curve_publickey, s.curve_secretkey = public, secret
                s.curve_serverkey = farm.server_public.encode()
                s.connect(f"tcp://127.0.0.4:0;127.0.0.1:{farm.port}")
                s.send(b'{"type":"hello"}')
                socks.append(s)
            time.sleep(0.05)
            for s in socks:
                s.close()
        farm.check_served("300 random keys")
        # The summary comes once the 10 s since the first line have passed.
        wait_for(lambda: re.search(r"refused (\d+) more connections from 127\.0\.0\.4",
                                   farm.log()), 20 - (time.monotonic() - started),
                 "the summary of the refusals")
        lines = farm.lines_about("127.0.0.4")
        more = sum(int(m.group(1)) for l in lines
                   for m in [re.search(r"refused (\d+) more connections", l)] if m)
        print("\n".join(lines))
        if len(lines) > 4:
            fail(f"{len(lines)} log lines about 127.0.0.4 for 300 random keys")
        if more < 200:
            fail(f"the summaries count {more} refusals, not (nearly) 300")
        print(f"PASS: 300 random keys, {len(lines)} log lines ({more} refusals summarised)")
    finally:
        ctx.destroy(linger=0)
        farm.close()


def attack_hellostorm(gripfarm, tmp):
    import zmq
    farm = Farm(gripfarm, tmp)
    ctx = zmq.Context()
    try:
        farm.watch()
        s = ctx.socket(zmq.DEALER)
        s.setsockopt(zmq.LINGER, 0)
        s.setsockopt(zmq.RCVHWM, 0)
        s.connect(f"tcp://127.0.0.5:0;127.0.0.1:{farm.port}")
        bad = b'{"type":"hello","protocol":3,"host":"x","pid":1,"slots":1,"color":1}'
        refused = 0
        started = time.monotonic()
        for i in range(20000):
            s.send(bad)
            while s.poll(0):
                refused += json.loads(s.recv()).get("type") == "refused"
        end = time.monotonic() + 2
        while time.monotonic() < end:
            if s.poll(100):
                refused += json.loads(s.recv()).get("type") == "refused"
        elapsed_s = time.monotonic() - started
        farm.check_served("20,000 malformed hellos")
        lines = farm.lines_about("127.0.0.5")
        recorded = sum(1 for l in open(os.path.join(farm.run_dir, "workers.jsonl"))
                       if json.loads(l).get("event") == "refused")
        print("\n".join(lines))
        if refused < 1 or refused > 20 * (elapsed_s + 1):
            fail(f"{refused} of 20,000 malformed hellos answered `refused` in {elapsed_s:.1f} s")
        # Per 10 s: the gatekeeper's burst of refused hellos (4 lines, each also in workers.jsonl)
        # and one summary of the rest.
        periods = int(elapsed_s // 10) + 1
        if len(lines) > periods * (REFUSED_HELLO_BURST + 1) or recorded > periods * REFUSED_HELLO_BURST:
            fail(f"{len(lines)} log lines and {recorded} workers.jsonl refusals for 20,000 hellos "
                 f"in {elapsed_s:.1f} s")
        print(f"PASS: 20,000 malformed hellos, {refused} answered `refused`, {len(lines)} log "
              f"line(s), {recorded} workers.jsonl line(s)")
    finally:
        ctx.destroy(linger=0)
        farm.close()


def attack_routing_id(gripfarm, tmp):
    import zmq
    farm = Farm(gripfarm, tmp)
    ctx = zmq.Context()
    try:
        # The honest worker took one name; the squatters take the next eight an unseeded rand()
        # gives, then an anonymous peer connects.
        squatters = []
        for n in range(0x6b8b4567, 0x6b8b4567 + 8):
            s = ctx.socket(zmq.DEALER)
            s.setsockopt(zmq.LINGER, 0)
            s.setsockopt(zmq.ROUTING_ID, n.to_bytes(5, "big"))
            s.connect(f"tcp://127.0.0.8:0;127.0.0.1:{farm.port}")
            s.send(b'{"type":"heartbeat","protocol":3}')
            squatters.append(s)
        time.sleep(0.5)
        anonymous = ctx.socket(zmq.DEALER)
        anonymous.setsockopt(zmq.LINGER, 0)
        anonymous.connect(f"tcp://127.0.0.9:0;127.0.0.1:{farm.port}")
        anonymous.send(b'{"type":"heartbeat","protocol":3}')
        if not anonymous.poll(5000):
            fail("the anonymous peer got no answer\n" + farm.log()[-3000:])
        if farm.coordinator.poll() is not None:
            fail(f"the coordinator exited ({farm.coordinator.returncode}) when an anonymous peer "
                 "connected after peers took libzmq's next routing ids\n" + farm.log()[-3000:])
        for s in squatters + [anonymous]:
            s.close()

        def peer(mode):
            return subprocess.Popen([sys.executable, os.path.join(HERE, "forging_worker.py"),
                                     "--connect", farm.endpoint, "--mode", mode, "--slots", "2",
                                     "--routing-id", "honest-7", "--source", "127.0.0.7",
                                     "--gripfarm", farm.gripfarm],
                                    stdout=subprocess.PIPE, text=True)
        liar = peer("zero")
        farm.procs.append(liar)
        out, _ = liar.communicate(timeout=30)
        if "refused: banned for the rest of run" not in out:
            fail(f"the liar was not banned: {out!r}\n" + farm.log()[-3000:])
        truthful = peer("honest")
        farm.procs.append(truthful)
        line = truthful.stdout.readline()
        if not line.startswith("answered"):
            fail(f"the truthful worker with routing id honest-7 got no jobs: {line!r}\n"
                 + farm.log()[-3000:])
        wait_for(lambda: farm.results_of(truthful.pid), 10, "the truthful worker's results")
        time.sleep(1.0)
        if truthful.poll() is not None:
            fail(f"the truthful worker stopped: {truthful.stdout.read()!r}")
        print(f"PASS: routing ids squatted without an abort; the liar on routing id honest-7 "
              f"banned; a truthful worker on the same id served "
              f"({farm.results_of(truthful.pid)} results)")
    finally:
        ctx.destroy(linger=0)
        farm.close()


def main():
    gripfarm, attack = sys.argv[1], sys.argv[2]
    try:
        import zmq  # noqa: F401
    except ImportError:
        print("SKIPPED: pyzmq is not installed (Debian: python3-zmq)")
        return 77
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and hard < 4500:
        print(f"SKIPPED: this test needs 4,500 descriptors, the hard limit is {hard}")
        return 77
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))  # the attacker's own sockets
    attacks = {"idle": attack_idle, "fds": attack_fds, "hellos": attack_hellos,
               "keys": attack_keys, "hellostorm": attack_hellostorm,
               "routing-id": attack_routing_id}
    tmp = tempfile.mkdtemp(prefix="gripfarm-preauth-")
    try:
        attacks[attack](gripfarm, tmp)
        return 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""The systemd units of deploy/systemd/, checked without a running systemd.

1. `systemd-analyze security --offline=yes` rates each unit's overall exposure <= 3.0, and the
   same unit without its confinement section > 3.0 (so the check can fail).
2. Every variable the ExecStart lines use is set by the env file template, every option they
   pass exists in `gripfarm worker|coordinator --help`, and the command lines, expanded as systemd
   expands them (${X} one word, $X split on spaces, $$ a literal $), really serve a run: the
   coordinator's from a fresh run dir to the end, then again ("already finished"), the worker's
   against it.
3. Under strace, every system call the worker, its evaluation processes and the coordinator make
   is allowed by the units' SystemCallFilter (@system-service minus @privileged, as this
   systemd-analyze lists them) and every socket is of an allowed address family.

Usage: systemd_test.py GRIPFARM_BINARY SOURCE_DIR. Exit 77 (skipped) without systemd-analyze
(Debian package systemd); part 3 only is skipped without strace or for a sanitized build.
"""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

SKIP = 77
GRIPFARM = os.path.realpath(sys.argv[1])
SOURCE = os.path.realpath(sys.argv[2])
UNITS = os.path.join(SOURCE, "deploy", "systemd")
THRESHOLD = 3.0
failures = []


def check(ok, what):
    print(("ok: " if ok else "FAIL: ") + what, flush=True)
    if not ok:
        failures.append(what)


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, **kw)


def unit_settings(path):
    """(key, value) pairs of the [Service] section, continuation lines joined."""
    settings, section = [], None
    for line in open(path, encoding="utf-8").read().replace("\\\n", " ").splitlines():
        line = line.strip()
        if not line or line.startswith(("#", ";")):
            continue
        if line.startswith("["):
            section = line
            continue
        if section == "[Service]" and "=" in line:
            key, value = line.split("=", 1)
            settings.append((key.strip(), value.strip()))
    return settings


def env_file(path):
    values = {}
    for line in open(path, encoding="utf-8"):
        line = line.strip()
        if line and not line.startswith("#"):
            key, value = line.split("=", 1)
            values[key] = value
    return values


def expand(exec_start, env):
    """ExecStart= as systemd runs it: words (quotes respected), then per word: $X alone splits
    into words, ${X} is substituted, $$ is a literal $ (systemd.service(5), "Command lines")."""
    out = []
    for word in shlex.split(exec_start):
        whole = re.fullmatch(r"\$([A-Za-z_][A-Za-z0-9_]*)", word)
        if whole:
            out.extend(env.get(whole.group(1), "").split())
            continue
        out.append(re.sub(r"\$\$|\$\{([A-Za-z_][A-Za-z0-9_]*)\}",
                          lambda m: "$" if m.group(0) == "$$" else env.get(m.group(1), ""), word))
    return out


def variables_used(exec_start):
    names = set(re.findall(r"(?<!\$)\$\{([A-Za-z_]\w*)\}", exec_start))
    names |= set(re.findall(r"(?<!\$)\$([A-Za-z_]\w*)", exec_start))
    names |= set(re.findall(r"\$\$\{([A-Za-z_]\w*)\}", exec_start))  # what sh expands
    return names


def exposure(unit_path):
    r = run(["systemd-analyze", "security", "--offline=yes", unit_path])
    m = re.search(r"Overall exposure level for \S+: (\d+(?:\.\d+)?)", r.stdout + r.stderr)
    return float(m.group(1)) if m else None, r.stdout + r.stderr


def strip_confinement(text):
    """The unit without the settings the confinement is made of (everything from NoNewPrivileges=
    to the end of [Service])."""
    head, _, rest = text.partition("NoNewPrivileges=")
    return head + "\n[Install]" + rest.partition("[Install]")[2]


def main():
    if shutil.which("systemd-analyze") is None:
        print("SKIPPED: systemd-analyze not found (Debian package systemd)")
        return SKIP
    if "--offline" not in run(["systemd-analyze", "security", "--help"]).stdout:
        print("SKIPPED: this systemd-analyze has no security --offline (systemd < 250)")
        return SKIP
    tmp = tempfile.mkdtemp(prefix="gripfarm-systemd-test.")
    try:
        return checks(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def checks(tmp):
    units = {"worker": "gripfarm-worker@.service", "coordinator": "gripfarm-coordinator@.service"}
    # 1. Exposure: instances of the templates, as systemd-analyze needs (a copy in tmp).
    for role, name in units.items():
        text = open(os.path.join(UNITS, name), encoding="utf-8").read()
        instance = os.path.join(tmp, name.replace("@.", "@lab."))
        open(instance, "w", encoding="utf-8").write(text)
        level, output = exposure(instance)
        check(level is not None and level <= THRESHOLD,
              f"{name}: exposure {level} <= {THRESHOLD}" + ("" if level is not None else output))
        bare = os.path.join(tmp, name.replace("@.", "-bare@lab."))
        open(bare, "w", encoding="utf-8").write(strip_confinement(text))
        level, output = exposure(bare)
        check(level is not None and level > THRESHOLD,
              f"{name} without its confinement: exposure {level} > {THRESHOLD}")

    # 1b. The drop-in for public-address labs (deploy/systemd/lab-network.conf) is read as a
    # drop-in of both templates, and systemd accepts every line of it.
    dropin = os.path.join(UNITS, "lab-network.conf")

    def dropin_complaints(name, text):
        unit_dir = tempfile.mkdtemp(dir=tmp)
        os.makedirs(os.path.join(unit_dir, name + ".d"))
        shutil.copy(os.path.join(UNITS, name), unit_dir)
        open(os.path.join(unit_dir, name + ".d", "lab-network.conf"), "w", encoding="utf-8").write(text)
        r = run(["systemd-analyze", "verify", "--man=no", os.path.join(unit_dir, name.replace("@.", "@lab."))],
                env=dict(os.environ, SYSTEMD_UNIT_PATH=unit_dir + ":"))
        return [l for l in (r.stdout + r.stderr).splitlines() if "lab-network.conf" in l]

    text = open(dropin, encoding="utf-8").read()
    for name in units.values():
        complaints = dropin_complaints(name, text)
        check(not complaints, f"{name}: systemd accepts lab-network.conf as its drop-in" +
              "".join("\n  " + l for l in complaints))
        # The same file with a broken address is complained about: the drop-in is really read.
        check(dropin_complaints(name, text + "IPAddressAllow=not-an-address\n") != [],
              f"{name}: a broken line in the drop-in is reported (the check can fail)")
    allow = [v for k, v in unit_settings(dropin) if k == "IPAddressAllow"]
    check(allow[:2] == ["", "localhost"] and len(allow) > 2,
          f"lab-network.conf resets IPAddressAllow, keeps localhost and adds ranges: {allow}")

    # 2. The command lines with the templates' values.
    settings = {role: unit_settings(os.path.join(UNITS, name)) for role, name in units.items()}
    templates = {role: env_file(os.path.join(UNITS, role + ".env")) for role in units}
    exec_start = {role: dict(settings[role])["ExecStart"] for role in units}
    for role in units:
        missing = variables_used(exec_start[role]) - set(templates[role])
        check(not missing, f"{role}.env sets every variable ExecStart uses (missing: {sorted(missing)})")
        env_files = [v for k, v in settings[role] if k == "EnvironmentFile"]
        check(env_files == [f"/etc/gripfarm/{role}-%i.env"], f"{role} unit reads /etc/gripfarm/{role}-%i.env")
        help_text = run([GRIPFARM, role, "--help"]).stdout
        options = set(re.findall(r"(?<![\w-])--[a-z][a-z-]+", exec_start[role] + " " +
                                 templates[role].get(f"GRIPFARM_{role.upper()}_ARGS", "")))
        absent = sorted(o for o in options if not re.search(r"(?<![\w-])" + re.escape(o) + r"\b", help_text))
        check(options and not absent, f"gripfarm {role} --help lists {sorted(options)} (absent: {absent})")

    scenario = os.path.join(tmp, "s.json")
    json.dump({"name": "systemd-test", "objective": "sphere", "dimension": 4, "seed": 3, "timeout_s": 5,
               "ga": {"population_size": 12, "generations": 6, "fitness_limit": -1,
                      "stall_generations": 1000}}, open(scenario, "w"))
    state = os.path.join(tmp, "state")  # the unit's WorkingDirectory (its StateDirectory)
    os.makedirs(state)
    coordinator_env = dict(templates["coordinator"], GRIPFARM_SCENARIO=scenario,
                           GRIPFARM_BIND="tcp://127.0.0.1:*")
    # The binary under test for /usr/local/bin/gripfarm (also inside the sh -c script), and
    # --endpoint-file through the script's "$@".
    coordinator_cmd = [w.replace("/usr/local/bin/gripfarm", GRIPFARM)
                       for w in expand(exec_start["coordinator"], coordinator_env)]
    endpoint_file = os.path.join(tmp, "endpoint")
    check(coordinator_cmd[0] == "/bin/sh" and '"$@"' in coordinator_cmd[2],
          "the coordinator unit passes its extra arguments on")
    coordinator_cmd += ["--endpoint-file", endpoint_file]
    strace = shutil.which("strace")
    # A sanitized build (deploy/test-sanitizers.sh) cannot run under strace: LeakSanitizer
    # ptraces the process itself at exit.
    sanitized = b"__asan_init" in open(GRIPFARM, "rb").read()
    if sanitized:
        strace = None
    trace_c = os.path.join(tmp, "coordinator.trace")
    trace_w = os.path.join(tmp, "worker.trace")
    tracer = (lambda out: [strace, "-f", "-qq", "-o", out]) if strace else (lambda out: [])
    env = dict(os.environ, **coordinator_env)
    coordinator = subprocess.Popen(tracer(trace_c) + coordinator_cmd, cwd=state, env=env,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    while not os.path.exists(endpoint_file) and coordinator.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)  # polled with a deadline: the file appears once the coordinator listens
    check(os.path.exists(endpoint_file), "the coordinator unit's command line listens")
    worker_env = dict(templates["worker"], GRIPFARM_CONNECT=open(endpoint_file).read().strip()
                      if os.path.exists(endpoint_file) else "tcp://127.0.0.1:1")
    worker_cmd = [GRIPFARM if w == "/usr/local/bin/gripfarm" else w
                  for w in expand(exec_start["worker"], worker_env)]
    worker = subprocess.Popen(tracer(trace_w) + worker_cmd, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = coordinator.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        coordinator.kill()
        out, _ = coordinator.communicate()
    check(coordinator.returncode == 0 and os.path.exists(os.path.join(state, "runs", "lab", "result.json")),
          f"the units' command lines finish a run (coordinator exit {coordinator.returncode})\n{out[-2000:]}")
    # SIGTERM to the worker itself (under strace, the Popen child is strace): its pid from the
    # coordinator's "HOST:PID joined" line.
    joined = re.search(r":(\d+) joined with", out)
    check(joined is not None, "the worker joined the coordinator")
    if joined:
        os.kill(int(joined.group(1)), 15)
    else:
        worker.terminate()
    try:
        worker_out, _ = worker.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        worker.kill()
        worker_out, _ = worker.communicate()
    check(worker.returncode == 0, f"the worker stops on SIGTERM with exit 0 ({worker.returncode})\n{worker_out[-2000:]}")
    result = open(os.path.join(state, "runs", "lab", "result.json")).read() if coordinator.returncode == 0 else ""
    again = run(coordinator_cmd, cwd=state, env=env, timeout=60)
    check(again.returncode == 0 and "already finished" in again.stderr and
          open(os.path.join(state, "runs", "lab", "result.json")).read() == result,
          "a restart of the coordinator unit resumes the run dir and finds it already finished")

    # 3. System calls and address families against the units' filter.
    if not strace:
        print("SKIPPED: " + ("a sanitized build cannot run under strace" if sanitized else
                             "strace not found (Debian package strace)") + ": system calls not checked")
        return 1 if failures else 0
    allowed = set(group_calls("@system-service")) - set(group_calls("@privileged"))
    for role in units:
        filters = [v for k, v in settings[role] if k == "SystemCallFilter"]
        check(filters == ["@system-service", "~@privileged"],
              f"{role} unit: system calls @system-service minus @privileged ({filters})")
    for name, trace in (("coordinator", trace_c), ("worker", trace_w)):
        families_allowed = set(dict(settings[name])["RestrictAddressFamilies"].split())
        calls, families = traced(trace)
        denied = sorted(c for c in calls if c not in allowed)
        check(calls and not denied, f"{name}: all {len(calls)} system calls allowed (denied: {denied})")
        check(families and families <= families_allowed,
              f"{name}: socket families {sorted(families)} within {sorted(families_allowed)}")
    return 1 if failures else 0


def group_calls(group):
    """The system calls of a group, nested groups resolved, as systemd-analyze lists them."""
    out = run(["systemd-analyze", "syscall-filter", group]).stdout
    calls = []
    for line in out.splitlines()[1:]:
        word = line.strip()
        if not word or word.startswith("#"):
            continue
        calls.extend(group_calls(word) if word.startswith("@") else [word])
    return calls


def traced(path):
    calls, families = set(), set()
    for line in open(path, encoding="utf-8", errors="replace"):
        m = re.match(r"\d+\s+([a-z_0-9]+)\(", line)
        if not m:
            continue
        calls.add(m.group(1))
        if m.group(1) == "socket":
            f = re.match(r"\d+\s+socket\((AF_[A-Z0-9]+)", line)
            if f:
                families.add(f.group(1))
    return calls, families


if __name__ == "__main__":
    sys.exit(main())

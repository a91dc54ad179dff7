"""What the real-process security tests share (forging_run.py, withdrawal_run.py): failing with
a message, waiting for a condition, and the CURVE keys of a keyed farm."""
import os
import subprocess
import sys
import time


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def wait_for(predicate, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    fail("timed out waiting for " + what)


def make_keys(gripfarm, tmp, names):
    """`gripfarm keygen` for each name (the first one the coordinator's) into tmp, and
    tmp/workers.allow listing all the others; returns the allow-list's path."""
    for name in names:
        subprocess.run([gripfarm, "keygen", name, "--out", tmp], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    allow = os.path.join(tmp, "workers.allow")
    with open(allow, "w") as f:
        f.write("# every worker of the test, honest or not: all admitted\n")
        for name in names[1:]:
            with open(os.path.join(tmp, name + ".pub")) as pub:
                f.write(pub.read())
    return allow


def public_key(tmp, name):
    """The Z85 public key of tmp/NAME.pub."""
    return open(os.path.join(tmp, name + ".pub")).read().split('"')[1]

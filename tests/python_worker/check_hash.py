#!/usr/bin/env python3
"""python_worker_hash: the scenario hash recipe of docs/protocol.md, as gripfarm_worker.py
implements it, gives the C++ hash (both protocol versions) for every scenario file given, and
for a scenario written here to reach the number and string formats' edge cases.

    check_hash.py PRINT_SCENARIO_HASH SCENARIO.json...
"""

import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # nothing written into the source tree
sys.path.insert(0, HERE)
try:
    import gripfarm_worker as w
except ImportError as e:  # pyzmq missing
    print("SKIPPED: %s (install python3-zmq)" % e)
    sys.exit(77)


def main():
    tool, files = sys.argv[1], sys.argv[2:]
    failures = 0
    # FNV-1a 64 test vectors (the standard offset basis; Fowler/Noll/Vo's published values).
    for text, want in ((b"", "cbf29ce484222325"), (b"a", "af63dc4c8601ec8c"),
                       (b"foobar", "85944171f73967e8")):
        got = w.fnv1a64_hex(text)
        if got != want:
            print("FAIL: fnv1a64(%r) = %s, want %s" % (text, got, want))
            failures += 1
    with tempfile.TemporaryDirectory() as tmp:
        edge = os.path.join(tmp, "edge.json")
        # nlohmann writes 1.5e15 as 1.5e+15 where Python's repr says 1500000000000000.0; 1e-05
        # and 0.0001 sit on the two sides of the exponent-form threshold; -0.0 keeps its sign.
        doc = {"name": "edge \u00e9\u4e2d \"q\" \\ \t\n\x01\x7f/", "objective": "sphere",
               "dimension": 4, "timeout_s": 0.001,
               "bounds": {"lower": [-1.5e15, -1e-05, -0.0001, -0.0],
                          "upper": [9999999999999998.0, 1e16, 123456789.125, 1e-300]},
               "seed": 2 ** 62, "lift_threshold": 100}
        with open(edge, "w", encoding="utf-8") as f:
            json.dump(doc, f, ensure_ascii=False)
        files = files + [edge]
        out = subprocess.run([tool] + files, capture_output=True, text=True)
        if out.returncode != 0:
            print("FAIL: %s exited %d: %s" % (tool, out.returncode, out.stderr))
            return 1
        lines = out.stdout.splitlines()
        if len(lines) != len(files):
            print("FAIL: %d lines for %d files" % (len(lines), len(files)))
            return 1
        for path, line in zip(files, lines):
            cpp_v2, cpp_v1, _ = line.split(" ", 2)
            with open(path, encoding="utf-8") as f:
                document = json.load(f)
            for version, cpp in ((2, cpp_v2), (1, cpp_v1)):
                py = w.scenario_hash(document, version)
                status = "ok" if py == cpp else "FAIL"
                failures += py != cpp
                print("%s: %s protocol %d: python %s, C++ %s" % (status, os.path.basename(path),
                                                                 version, py, cpp))
            if cpp_v1 == cpp_v2:
                print("FAIL: %s: the two versions' hashes should differ" % path)
                failures += 1
    print("%d failure(s)" % failures)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

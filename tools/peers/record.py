"""Writes one peer timing file, tools/peers/results/<name>.json, that `rlbook` reads to build
the book's performance page (src/cli/perf.rs). Every timing names the criterion benchmark it is
compared with and the seconds the Python peer needs for exactly the work of one iteration of
that benchmark, so the page divides like by like.

Schema: {"peer": name, "command": the command line, "date": ISO date, "cpu": model name,
         "versions": {package: version}, "timings": [{"bench": criterion id,
         "seconds_per_iter": float, "work": what one iteration is, "per_element": bool,
         optional}]}
"""

import datetime
import json
import os
import platform
import sys

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


def _cpu():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _versions():
    out = {"python": platform.python_version()}
    for name in ("numpy", "gymnasium", "torch", "stable_baselines3"):
        mod = sys.modules.get(name)
        if mod is not None:
            out[name] = getattr(mod, "__version__", "?")
    return out


def _timing(t):
    bench, seconds, work = t[:3]
    out = {"bench": bench, "seconds_per_iter": float(seconds), "work": work}
    # per_element: `seconds` is per element of the benchmark's throughput (e.g. per environment
    # step), for loops whose length differs between the two implementations.
    if len(t) > 3 and t[3]:
        out["per_element"] = True
    return out


def record(name, timings):
    """timings: list of (criterion bench id, seconds, description of the work[, per_element]).

    With PEERS_NO_RECORD set (tools/peers/workload.py sets it) nothing is written: the run is
    one side of a side-by-side timing, whose result is its process's CPU time."""
    if os.environ.get("PEERS_NO_RECORD"):
        return None
    doc = {
        "peer": name,
        "command": _command(),
        "date": datetime.date.today().isoformat(),
        "cpu": _cpu(),
        "threads": os.environ.get("OMP_NUM_THREADS", "unset"),
        "versions": _versions(),
        "timings": [_timing(t) for t in timings],
    }
    return _write(f"{name}.json", doc)


def _command():
    return " ".join(["tools/.venv/bin/python"] + [os.path.relpath(sys.argv[0])] + sys.argv[1:])


def _write(file, doc):
    """Writes `doc` to tools/peers/results/`file` whole or not at all (a temporary file renamed)."""
    os.makedirs(RESULTS, exist_ok=True)
    path = os.path.join(RESULTS, file)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)
    return path


def printout(name, facts):
    """Writes what a peer printed that a page quotes, tools/peers/results/<name>_printout.json:
    {"peer", "command", "date", "cpu", "versions", "facts": {fact: number or list}}.

    Written whatever PEERS_NO_RECORD says (a printout is the same on a loaded machine); a run
    made only for its printout sets PEERS_NO_RECORD, so the quiet timing file stays as it was."""
    doc = {
        "peer": name,
        "command": _command(),
        "date": datetime.date.today().isoformat(),
        "cpu": _cpu(),
        "versions": _versions(),
        "facts": facts,
    }
    return _write(f"{name}_printout.json", doc)

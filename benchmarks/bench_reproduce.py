"""Time the README's two commands on a fresh clone: `make reproduce` and `make test`.

    python benchmarks/bench_reproduce.py [--what reproduce test] [--commit HEAD] [--out benchmarks/results]

Clones the repository at ``--commit`` into a temporary folder (nothing shared with this checkout:
its own .venv, numba cache and results), runs each command there as a user would, and writes
``reproduce.json`` and ``reproduce.md`` to ``--out``: wall and CPU seconds of each command, the
venv set-up and the first numba compilation as their logs show them, the per-case times of the
reproduction (record.json), the claims verdicts it reached, and the date, commit and host. The
README quotes this file (``lmcb publish measurements``). Run it on an otherwise idle machine: the
numbers are wall times.
"""
from __future__ import annotations

import argparse
import datetime
import json
import resource
import socket
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _run(cmd, cwd, log):
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(log, "w") as f:
        rc = subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT).returncode
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"command": " ".join(cmd), "returncode": rc, "wall_s": time.perf_counter() - t0,
            "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "log": Path(log).name}  # beside reproduce.json (not committed)


def _cases(clone: Path, profile: str) -> list[dict]:
    rows = []
    for rec in sorted((clone / "results" / profile).glob("*/record.json")):
        r = json.loads(rec.read_text())
        rows.append({"case": r["case_id"], "status": r["status"], "wall_s": r.get("wall_s"),
                     "compile_s": r.get("compile_s"), "particle_steps": r.get("particle_steps"),
                     "restored": (rec.parent / "restore.log").is_file()})  # from results-of-record, not run
    return rows


def _verdicts(clone: Path, profile: str) -> dict:
    path = clone / "results" / profile / "claims" / "claims.csv"
    if not path.is_file():
        return {}
    import csv

    return {row["claim"]: row["verdict"] for row in csv.DictReader(path.open())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--what", nargs="+", choices=["reproduce", "test"], default=["reproduce", "test"])
    ap.add_argument("--commit", default="HEAD")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    ap.add_argument("--keep", type=Path, default=None, help="clone here and keep it (default: a temporary folder)")
    args = ap.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", args.commit], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="lmcb-fresh-") as tmp:
        clone = args.keep or Path(tmp) / "lmcb"
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
        subprocess.run(["git", "checkout", "--quiet", commit], cwd=clone, check=True)
        result = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "commit": commit[:12],
                  "host": socket.gethostname(), "cpus": len(__import__("os").sched_getaffinity(0)), "commands": {}}
        args.out.mkdir(parents=True, exist_ok=True)
        for what in args.what:
            result["commands"][what] = _run(["make", what], clone, args.out / f"{what}.log")
            print(f"make {what}: rc {result['commands'][what]['returncode']}, "
                  f"{result['commands'][what]['wall_s'] / 60:.1f} min wall", flush=True)
        if "reproduce" in args.what:
            result["cases"] = _cases(clone, "quick")
            result["claims"] = _verdicts(clone, "quick")
    (args.out / "reproduce.json").write_text(json.dumps(result, indent=1) + "\n")
    lines = [f"# The README's commands on a fresh clone\n",
             f"{result['date']}, commit {result['commit']}, host {result['host']} ({result['cpus']} CPUs)\n",
             "| command | exit | wall | CPU |", "|---|---|---|---|"]
    for what, r in result["commands"].items():
        lines.append(f"| `make {what}` | {r['returncode']} | {r['wall_s'] / 60:.1f} min | {r['cpu_s'] / 60:.1f} min |")
    if result.get("claims"):
        counts = {}
        for v in result["claims"].values():
            counts[v] = counts.get(v, 0) + 1
        lines.append("\nClaims at the quick profile: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())))
    if result.get("cases"):
        lines += ["\n| case | status | wall (s) | compile (s) | particle-steps |", "|---|---|---|---|---|"]
        lines += [f"| {c['case']} | {'restored' if c.get('restored') else c['status']} | {c['wall_s']:.0f} | "
                  f"{c['compile_s'] or 0:.0f} | {c['particle_steps']:.3g} |" for c in result["cases"]]
        lines.append("\n(restored: shipped in results-of-record/, not run; its times are the recorded run's)")
    (args.out / "reproduce.md").write_text("\n".join(lines) + "\n")
    return 0 if all(r["returncode"] == 0 for r in result["commands"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())

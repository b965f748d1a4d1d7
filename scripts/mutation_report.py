#!/usr/bin/env python
"""Mutation testing of the core modules (issue 18): the killed fraction per module.

    pip install -e ".[test,mutation]"
    python scripts/mutation_report.py [--no-run] [--survivors MODULE] [--unlisted MODULE]

Runs ``mutmut run`` (mutmut 3, configured in pyproject.toml ``[tool.mutmut]``: the core
modules, the fast tests -- ``-m "not slow"``) unless ``--no-run``, then reads the
results mutmut keeps under ``mutants/`` and prints, per module, the mutants killed,
survived, not reached by any fast test ("no tests"), timed out, and the killed fraction
of those a test reached.  ``--survivors MODULE`` (e.g. ``vision/pef``) also lists that
module's surviving mutant names; ``mutmut show NAME`` prints one as a diff.

Survivors looked at and left, each with the reason no test kills it, are listed in
``tests/mutation_survivors.csv`` (``mutant,reason,why,change``: the reason's kind, one of
:data:`REASONS`, why it holds for that mutant, and the mutated line).  The table's ``listed`` column counts a module's survivors found
there; ``--unlisted MODULE`` prints the ones not yet looked at.  mutmut numbers a
function's mutants in order, so an edit to a function renames its mutants: a listed
name that is no longer a survivor is reported as stale.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LISTED = ROOT / "tests" / "mutation_survivors.csv"
REASONS = {
    "equivalent": "no output can differ (a library default equal to the value, a "
                  "normalisation that cancels it, a bound no input reaches)",
    "display": "how a view looks to the eye (a title, a colour, a panel's share, a "
               "marker's size): not a contract, looked at in the viewer",
    "process": "the live viewer's process plumbing (its output redirected, a wait, a "
               "fallback path to the executable): the same server either way here",
    "message": "the wording of an error or progress line (tests check that the line "
               "is there and names the problem, not every word)",
}


def read_listed(path: Path = LISTED) -> dict[str, tuple[str, str]]:
    """{mutant name: (reason kind, why)} of the survivors looked at and left."""
    import csv

    if not path.is_file():
        return {}
    out = {}
    with path.open(newline="") as f:
        rows = csv.DictReader(f)
        if not {"mutant", "reason", "why"} <= set(rows.fieldnames or ()):
            raise ValueError(f"{path}: needs the columns mutant, reason, why")
        for row in rows:
            if row["reason"] not in REASONS:
                raise ValueError(f"{path}: {row['mutant']}: unknown reason {row['reason']!r}")
            out[row["mutant"]] = (row["reason"], row["why"])
    return out


def read_results(mutants: Path) -> dict[str, Counter]:
    """{module path: Counter of statuses} from mutmut's ``*.py.meta`` files (statuses by
    mutmut's own table of exit codes)."""
    from mutmut.stats import status_by_exit_code

    out: dict[str, Counter] = {}
    for meta in sorted(mutants.rglob("*.py.meta")):
        try:
            d = json.loads(meta.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        mod = str(meta.relative_to(mutants))[:-len(".py.meta")]
        c = Counter(status_by_exit_code[code] for code in d.get("exit_code_by_key", {}).values())
        if c:
            out[mod] = c
    return out


def survivors(mutants: Path, module: str) -> list[str]:
    meta = mutants / f"{module}.py.meta"
    if not meta.is_file():
        meta = mutants / "mocap_bench" / f"{module}.py.meta"
    if not meta.is_file():
        return []
    d = json.loads(meta.read_text())
    return sorted(k for k, v in d["exit_code_by_key"].items() if v == 0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-run", action="store_true", help="only read the last run's results")
    ap.add_argument("--survivors", default=None, metavar="MODULE")
    ap.add_argument("--unlisted", default=None, metavar="MODULE",
                    help="the module's survivors not in tests/mutation_survivors.csv")
    a = ap.parse_args()
    try:
        import mutmut  # noqa: F401
    except ImportError:
        print('error: mutmut is not installed (pip install -e ".[test,mutation]")', file=sys.stderr)
        return 2
    if not a.no_run:
        r = subprocess.run([sys.executable, "-m", "mutmut", "run"], cwd=ROOT)
        if r.returncode not in (0, 1):
            print(f"error: mutmut run exited with {r.returncode}", file=sys.stderr)
            return 2
    res = read_results(ROOT / "mutants")
    if not res:
        print("error: no mutation results under mutants/ (run without --no-run)", file=sys.stderr)
        return 2
    try:
        listed = read_listed()
    except (OSError, ValueError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{'module':34s} {'mutants':>7s} {'killed':>6s} {'survived':>8s} {'no tests':>8s} "
          f"{'timeout':>7s} {'killed %':>8s} {'listed':>6s}")
    tot = Counter()
    n_listed_all = 0
    alive: set[str] = set()
    for mod, c in res.items():
        tot.update(c)
        reached = c["killed"] + c["survived"] + c["timeout"]
        frac = 100.0 * (c["killed"] + c["timeout"]) / reached if reached else float("nan")
        surv = survivors(ROOT / "mutants", mod)
        alive.update(surv)
        n_listed = sum(1 for m in surv if m in listed)
        n_listed_all += n_listed
        print(f"{mod:34s} {sum(c.values()):7d} {c['killed']:6d} {c['survived']:8d} "
              f"{c['no tests']:8d} {c['timeout']:7d} {frac:8.1f} {n_listed:6d}")
    reached = tot["killed"] + tot["survived"] + tot["timeout"]
    print(f"{'all':34s} {sum(tot.values()):7d} {tot['killed']:6d} {tot['survived']:8d} "
          f"{tot['no tests']:8d} {tot['timeout']:7d} "
          f"{100.0 * (tot['killed'] + tot['timeout']) / max(reached, 1):8.1f} {n_listed_all:6d}")
    print("(killed % of the mutants a fast test reached; a timeout counts as killed; listed: "
          "survivors in tests/mutation_survivors.csv with their reason)")
    stale = sorted(m for m in listed if m not in alive
                   and any(m.startswith(mod.replace("/", ".") + ".") for mod in res))
    if stale:
        print(f"{len(stale)} listed name(s) no longer survive (killed, or renamed by an edit):")
        for m in stale:
            print(f"  {m}")
    if a.survivors:
        for name in survivors(ROOT / "mutants", a.survivors):
            print(name)
    if a.unlisted:
        for name in survivors(ROOT / "mutants", a.unlisted):
            if name not in listed:
                print(name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

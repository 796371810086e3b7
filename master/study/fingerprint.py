"""Fingerprints of the shipped scenarios' results, to show a change leaves them bit for bit.

    python -m master.study.fingerprint                      # print them
    python -m master.study.fingerprint --write before.json  # keep them
    python -m master.study.fingerprint --check before.json  # compare: exit 1 on any difference

Each scenario of ``scenarios/`` (the sweep file aside) runs through the pipeline in FMU
mode in each flavour of our FMUs (``native``, ``native-fmi3``, ``pythonfmu``) and in
in-process mode; its fingerprint is the SHA-256 of the recorded columns' names and of the
bytes of every recorded double. With ``--sweep N`` the paper's sweep is run with N
seeds and ``table.csv``'s numbers are fingerprinted too. A refactoring that claims to
change nothing runs ``--write`` before and ``--check`` after.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from master.cosim import scenario
from master.cosim.pipeline import simulate
from master.library.shipped import SCENARIOS

#: the flavours of our FMUs each scenario runs in (master.library.FLAVOURS)
FLAVOURS = ("native", "native-fmi3", "pythonfmu")


def _digest(columns, data) -> str:
    h = hashlib.sha256("|".join(columns).encode())
    h.update(np.ascontiguousarray(data, dtype=np.float64).tobytes())
    return h.hexdigest()


def fingerprints(sweep_seeds: int = 0) -> dict[str, str]:
    out = {}
    for path in sorted(SCENARIOS.glob("*.yaml")):
        raw = scenario.read_yaml(path)
        if "factors" in raw or "grid" in raw:     # a sensitivity or a sweep file
            continue
        sc = scenario.load(path)
        for mode, flavour in (*(("fmu", f) for f in FLAVOURS), ("in-process", None)):
            res = simulate(sc.with_flavour(flavour) if flavour else sc, mode)
            label = f"{path.stem} {mode}" + (f" {flavour}" if flavour else "")
            out[label] = _digest(res.columns, res.data) + ("" if res.completed else " (failed)")
    if sweep_seeds:
        from master.study.sweep import run_table

        table = run_table(SCENARIOS / "paper_tables.yaml", seeds=sweep_seeds)
        keys = [k for k in table[0] if k.endswith("_um") or k.endswith("_ci95")]
        rows = [[r.get(k) if r.get(k) is not None else np.nan for k in keys] for r in table]
        out[f"paper_tables x{sweep_seeds}"] = _digest(keys, np.array(rows, dtype=float))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m master.study.fingerprint")
    ap.add_argument("--write", type=Path, help="write the fingerprints to this JSON file")
    ap.add_argument("--check", type=Path, help="compare with the fingerprints in this file")
    ap.add_argument("--sweep", type=int, default=0, metavar="SEEDS",
                    help="also the paper's sweep with this many seeds")
    a = ap.parse_args(argv)
    before = json.loads(a.check.read_text()) if a.check else {}
    seeds = a.sweep or next((int(k.rsplit("x", 1)[1]) for k in before
                             if k.startswith("paper_tables x")), 0)   # as the baseline did
    now = fingerprints(seeds)
    if a.write:
        a.write.write_text(json.dumps(now, indent=2) + "\n")
    if a.check:
        differ = [k for k in before if now.get(k) != before[k]]
        for k in differ:
            print(f"DIFFERS {k}: {before[k]} -> {now.get(k)}")
        print(f"{len(before) - len(differ)} of {len(before)} fingerprints identical")
        return 1 if differ else 0
    for k, v in now.items():
        print(f"{k:40s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

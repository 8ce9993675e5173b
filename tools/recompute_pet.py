"""Recompute the PET figures of finished runs with the current metrics code, from their own trajectories.

    python tools/recompute_pet.py RUN_DIR [RUN_DIR ...]

For runs made before a change to how PET is measured (for example 8896bf9: no PET on areas where
the two bodies never touch): the conflict areas come from the run's own ``net.net.xml`` with the
current ``ncl_sumo.scenario``; ``pet_s``, ``pet_classes``, ``min_pet_s`` and ``pet_not_comparable``
in ``metrics.json`` are replaced (the simulation is not re-run; every other figure stays), the
commit that recomputed them is noted as ``pet_recomputed_with``, and ``cav_cav_pets.json`` is
removed so that ``tools/net_sweep.py`` recomputes it when it next writes its table.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

from ncl_sumo.metrics.safety import blocking_spans
from ncl_sumo.metrics.summary import compute_metrics
from ncl_sumo.scenario import load_scenario

KEYS = ("pet_s", "pet_classes", "min_pet_s", "pet_not_comparable")


def recompute(run_dir: Path, commit: str) -> tuple[float | None, float | None]:
    """(old, new) ``min_pet_s`` of one run; rewrites its metrics.json."""
    sc, _ = load_scenario(run_dir / "net.net.xml")
    conflicts = [c for j in sc.junctions for c in j.conflicts]
    spans = blocking_spans(conflicts, {s.stream_id: (s.junction_in_s_m, s.junction_out_s_m)
                                       for j in sc.junctions for s in j.streams})
    data = compute_metrics(pd.read_csv(run_dir / "trajectories.csv"), pd.read_csv(run_dir / "vehicles.csv"), conflicts,
                           run_dir / "tripinfo.xml", run_dir / "ssm.xml", run_dir / "collisions.xml", junction_spans=spans)
    m = json.loads((run_dir / "metrics.json").read_text())
    old = m.get("min_pet_s")
    m.update({k: data[k] for k in KEYS if k in data})
    m["pet_recomputed_with"] = commit
    (run_dir / "metrics.json").write_text(json.dumps(m, indent=1))
    (run_dir / "cav_cav_pets.json").unlink(missing_ok=True)
    return old, m.get("min_pet_s")


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    here = Path(__file__).resolve().parent
    commit = subprocess.run(["git", "-C", str(here), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "unknown"
    for d in map(Path, argv):
        if not (d / "metrics.json").is_file() or not (d / "trajectories.csv").is_file():
            print(f"{d}: not a finished run (no metrics.json / trajectories.csv)", file=sys.stderr)
            return 2
        old, new = recompute(d, commit)
        print(f"{d}: min PET {old} -> {new}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

"""Write the default demand into routes/ (the same generator a run uses).

    python tools/build_routes.py            # routes/xxjh_v300_rop1_s0.rou.xml (+ the mixed-traffic examples)

A run generates its own route file from --volume/--rop/--hv-mix/--seed; these files are the
defaults written out, for users who want to run SUMO on the demand directly
(``sumo -n networks/xxjh.net.xml -r routes/xxjh_v300_rop1_s0.rou.xml``).
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.config import Method, RunConfig, parse_hv_mix  # noqa: E402
from ncl_sumo.demand import generate_routes  # noqa: E402
from ncl_sumo.scenario import load_scenario  # noqa: E402

DEMANDS = (
    ("xxjh_v300_rop1_s0", 1.0, "normal=1"),  # the default scenario (python -m ncl_sumo)
    ("xxjh_v300_rop0.6_s0", 0.6, "normal=1"),
    ("xxjh_v300_rop0_xxjhmix_s0", 0.0, "aggressive=0.13,normal=0.41,conservative=0.46"),
)


def main() -> None:
    net = ROOT / "networks" / "xxjh.net.xml"
    scenario, sumo_net = load_scenario(net)
    for name, rop, mix in DEMANDS:
        cfg = RunConfig(net, ROOT / "routes", Method.NCL, rop=rop, volume_veh_h=300.0, hv_mix=parse_hv_mix(mix), seed=0)
        out = ROOT / "routes" / f"{name}.rou.xml"
        n = generate_routes(cfg, scenario, sumo_net, out)
        print(f"wrote {out.relative_to(ROOT)} ({n} vehicles)")


if __name__ == "__main__":
    main()

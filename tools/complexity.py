"""Cyclomatic-complexity gate: exit 1 and list every function above the limit (radon's measure).

    python tools/complexity.py                    # ncl_sumo and tools, limit 25 (issue 17)
    python tools/complexity.py ncl_sumo --max 20

Complexity as ``radon cc`` computes it, per function and method (what ``radon cc -s`` lists as F
and M; a class's own figure is not counted). Exit 0: none above ``--max``; exit 1:
offenders listed on stdout, one per line, highest first; exit 2: a path that does not exist.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from radon.complexity import cc_visit
from radon.visitors import Function

ROOT = Path(__file__).resolve().parent.parent
MAX_COMPLEXITY = 25


def offenders(paths: list[Path], limit: int) -> list[tuple[int, str]]:
    """(complexity, "file:line name") of every function or method above ``limit``, highest first."""
    out = []
    for root in paths:
        files = [root] if root.is_file() else sorted(root.rglob("*.py"))
        for f in files:
            for b in cc_visit(f.read_text(encoding="utf-8")):
                # functions and methods (radon lists methods on their own too); a class's own figure is not a function's
                if isinstance(b, Function) and b.complexity > limit:
                    out.append((b.complexity, f"{f}:{b.lineno} {b.fullname}"))
    return sorted(out, key=lambda r: (-r[0], r[1]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="*", type=Path, default=[ROOT / "ncl_sumo", ROOT / "tools"])
    ap.add_argument("--max", type=int, default=MAX_COMPLEXITY, help=f"largest allowed complexity (default {MAX_COMPLEXITY})")
    args = ap.parse_args(argv)
    missing = [p for p in args.paths if not p.exists()]
    if missing:
        print(f"error: no such file or directory {missing[0]}", file=sys.stderr)
        return 2
    bad = offenders(args.paths, args.max)
    for c, where in bad:
        print(f"{c:4d}  {where}")
    if bad:
        print(f"{len(bad)} function(s) above cyclomatic complexity {args.max}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""tools/complexity.py: the CI gate on cyclomatic complexity (issue 17)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("complexity", ROOT / "tools" / "complexity.py")
complexity = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(complexity)


def _branchy(name: str, n_if: int) -> str:
    body = "".join(f"    if x == {k}:\n        return {k}\n" for k in range(n_if))
    return f"def {name}(x):\n{body}    return -1\n"


def test_lists_functions_and_methods_above_the_limit_only(tmp_path, capsys):
    f = tmp_path / "m.py"
    method = "class C:\n" + "".join("    " + line + "\n" for line in _branchy("big_method", 30).splitlines())
    f.write_text(_branchy("small", 3) + _branchy("big", 26) + method)
    assert complexity.main([str(tmp_path), "--max", "25"]) == 1
    out = capsys.readouterr().out.splitlines()
    # radon: 1 + one per if; each offender once (a method not again through its class)
    assert [line.split()[0] for line in out] == ["31", "27"]
    assert out[0].endswith("C.big_method") and out[1].endswith(" big")
    assert complexity.main([str(f), "--max", "31"]) == 0


def test_a_missing_path_is_exit_2(tmp_path, capsys):
    assert complexity.main([str(tmp_path / "nope")]) == 2
    assert "no such file" in capsys.readouterr().err

"""``python -m ncl_sumo calibrate``: a demo run and one-line errors."""
from __future__ import annotations

from pathlib import Path

import pytest

from ncl_sumo.cli import main
from ncl_sumo.config import DriverPopulation


def test_synthetic_demo_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cal"
    assert main(["calibrate", "--synthetic", "30", "--k-max", "3", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "--drivers" in text and "--hv-mix" in text
    assert (out / "synthetic_tracks.csv").is_file()
    assert len(DriverPopulation.load(out / "driver_types.json").hv_types) >= 1


def test_the_written_tracks_calibrate_the_same(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first = tmp_path / "a"
    main(["calibrate", "--synthetic", "30", "--k", "2", "--k-max", "3", "--quiet", "--out", str(first)])
    second = tmp_path / "b"
    assert main(["calibrate", str(first / "synthetic_tracks.csv"), "--k", "2", "--k-max", "3", "--quiet",
                 "--out", str(second)]) == 0
    assert (first / "driver_types.json").read_text() == (second / "driver_types.json").read_text()


@pytest.mark.parametrize("argv, needle", [
    (["calibrate", "--out", "x"], "at least one trajectory CSV"),
    (["calibrate", "missing.csv", "--out", "x"], "not found"),
    (["calibrate", "--k", "two", "--out", "x"], "--k takes an integer"),
    (["calibrate", "--synthetic", "5", "--horizon", "0.25", "--out", "x"], "multiple of dt"),
    (["calibrate", "--synthetic", "5", "--irl-method", "newton", "--out", "x"], "invalid choice"),
])
def test_errors_are_one_line(argv: list[str], needle: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                             capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_the_game_view_options_reach_the_settings() -> None:
    from ncl_sumo.calibration.cli import _settings, parser
    from ncl_sumo.calibration.recovery import RECOVERY_SETTINGS
    args = parser().parse_args(["t.csv", "--out", "o", "--others", "game", "--match", "0.1", "--decision-every", "0.1",
                                "--k", "3"])
    demo = _settings(args).demo
    assert (demo.others, demo.match_s, demo.every_s) == ("game", 0.1, 0.1)
    # what the recovery test uses, up to lane keeping (others="game" applies the game's detour rule anyway)
    assert (demo.others, demo.match_s, demo.every_s) == (RECOVERY_SETTINGS.demo.others, RECOVERY_SETTINGS.demo.match_s,
                                                         RECOVERY_SETTINGS.demo.every_s)

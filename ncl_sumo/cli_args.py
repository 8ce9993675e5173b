"""Argument helpers shared by every command line of ncl_sumo (the run, calibrate, experiment,
metrics and settings parsers): one-line usage errors, typed and bounded options.

A module of its own so that the sub-commands' parsers do not import the top-level CLI back.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path as FsPath

from ncl_sumo.errors import UserError

DEFAULT_NET = FsPath("networks/xxjh.net.xml")


def default_net() -> FsPath:
    """networks/xxjh.net.xml, relative to the working directory (the repository root)."""
    if not DEFAULT_NET.is_file():
        raise UserError(f"no --net given and {DEFAULT_NET} not found here; run from the repository root or pass --net FILE")
    return DEFAULT_NET


def _float(name: str, low: float | None = None, high: float | None = None):
    """A finite number, optionally in [low, high] (the message names the range)."""
    def conv(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a number, got {text!r}") from None
        rng = f" in [{low:g}, {high:g}]" if low is not None and high is not None else ""
        if not math.isfinite(value) or (low is not None and value < low) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number{rng}, got {text!r}")
        return value
    return conv


def _int(name: str, low: int, high: int):
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{name} must be in [{low}, {high}], got {value}")
        return value
    return conv


def _path(name: str):
    def conv(text: str) -> FsPath:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{name} takes a path, got an empty text")
        if "\x00" in text:
            raise argparse.ArgumentTypeError(f"{name}: a path cannot contain a NUL character")
        return FsPath(text)
    return conv


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (via :class:`UserError`), not a usage dump."""

    def error(self, message: str):  # type: ignore[override]
        raise UserError(f"{message} (see '{self.prog} --help')")


def add_set_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                   help="a controller setting, repeatable: <controller>.<field>[.<field>]=VALUE or separation_s=S "
                        "(e.g. --set fcfs.grant.buffer_s=1.2); 'python -m ncl_sumo settings' lists the keys")

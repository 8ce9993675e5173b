"""Controller settings a user can set: ``--set KEY=VALUE`` and ``python -m ncl_sumo settings``.

Keys are ``<controller>.<field>``, dotted further into nested dataclasses
(``fcfs.grant.buffer_s``, ``ncl.lattice.cav_gap_s``), over the controllers' frozen parameter
dataclasses (:data:`CONTROLLERS`). They are found by introspection (``dataclasses.fields`` and
type hints), so a field added to one of those dataclasses is a key without a change here.
Values are parsed by the field's type: float (``inf`` allowed where the dataclass accepts it,
``nan`` never), int, bool (true/false, 1/0, yes/no, on/off), str, ``float | None`` (``none``)
and tuples of floats (comma separated: ``ncl.lattice.horizons_s=1,2,3``). Each controller's
``__post_init__`` checks the combination; its complaint becomes a one-line :class:`UserError`.

``separation_s`` is the one shared key (SPEC: the least time between one CAV leaving a conflict
area and another CAV entering it, used by every CAV method). :func:`apply_separation` is the
only place that maps it onto the controllers' own fields; a ``<controller>.<field>`` key given
with it overrides it for that field. Unset (None), each controller keeps its own default.

What a run records (``metrics.json["settings"]``, the experiments' REPORT.md): ``separation_s``
and every field of the controllers in use whose effective value differs from its default
(after ``separation_s`` is applied), as ``{key: value}`` — an empty dict means the defaults.
"""
from __future__ import annotations

import ast
import dataclasses
import hashlib
import inspect
import io
import json
import math
import re
import tokenize
import types
import typing
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

from ncl_sumo.errors import UserError

SEPARATION_KEY = "separation_s"
# fields that are not settings: the method chooses them (ncl vs cl)
_NOT_SETTINGS = {("ncl", "normalized"), ("cl", "normalized")}

_UNITS = (("_mps2", "m/s²"), ("_mps", "m/s"), ("_1pm", "1/m"), ("_rad", "rad"), ("_ms", "ms"), ("_s", "s"),
          ("_m", "m"))


@cache
def controllers() -> dict[str, type]:
    """Controller name → its parameter dataclass (imported lazily: the controllers pull in numpy/scipy)."""
    from ncl_sumo.controllers.batch import BatchParams
    from ncl_sumo.controllers.fcfs import ReservationParams
    from ncl_sumo.controllers.hv import HVParams
    from ncl_sumo.controllers.ncl_game import GameConfig
    from ncl_sumo.controllers.optimal import OptimalParams
    return {"ncl": GameConfig, "cl": GameConfig, "fcfs": ReservationParams, "batch": BatchParams,
            "optimal": OptimalParams, "hv": HVParams}


# --- introspection ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Key:
    """One settable leaf field."""

    key: str  # "fcfs.grant.buffer_s"
    controller: str
    path: tuple[str, ...]  # ("grant", "buffer_s")
    type_: Any
    default: Any
    meaning: str

    @property
    def unit(self) -> str:
        return unit_of(self.path[-1])


def unit_of(name: str) -> str:
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def _meanings(cls: type) -> dict[str, str]:
    """field → meaning: the class docstring's ``Attributes:`` entries, else the field's source comment."""
    out: dict[str, str] = {}
    doc = inspect.getdoc(cls) or ""
    if "Attributes:" in doc:
        body = doc.split("Attributes:", 1)[1]
        current: list[str] = []
        text: list[str] = []

        def flush() -> None:
            for n in current:
                out.setdefault(n, " ".join(text).strip())
        for line in body.splitlines():
            m = re.match(r"^ {0,8}([A-Za-z_][\w ,/]*?):\s+(.*)$", line)
            names = [n.strip() for n in re.split(r"[,/]", m.group(1))] if m else []
            if m and names and all(n.isidentifier() for n in names) and not line.startswith(" " * 9):
                flush()
                current, text = names, [m.group(2)]
            elif line.strip():
                text.append(line.strip())
            else:
                flush()
                current, text = [], []
        flush()
    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):  # pragma: no cover - no source (frozen app)
        return out
    src = inspect.cleandoc("\n" + src) if src[:1].isspace() else src
    comments: dict[int, str] = {}
    try:
        for tok in tokenize.generate_tokens(io.StringIO(src).readline):
            if tok.type == tokenize.COMMENT:
                comments[tok.start[0]] = tok.string.lstrip("#").strip()
    except (tokenize.TokenError, IndentationError):  # pragma: no cover
        return out
    lines = src.splitlines()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            name, line = node.target.id, node.lineno
            text = comments.get(line, "")
            if not text:  # comment lines directly above the field
                above, k = [], line - 1
                while k >= 1 and lines[k - 1].strip().startswith("#"):
                    above.insert(0, comments.get(k, ""))
                    k -= 1
                text = " ".join(above)
            if text:
                out.setdefault(name, text)
    return out


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _walk(controller: str, cls: type, default: Any, prefix: tuple[str, ...]) -> Iterable[Key]:
    hints = typing.get_type_hints(cls)
    meanings = _meanings(cls)
    for f in dataclasses.fields(cls):
        if not f.init or (controller, f.name) in _NOT_SETTINGS and not prefix:
            continue
        tp = hints.get(f.name, Any)
        value = getattr(default, f.name)
        path = (*prefix, f.name)
        if _is_dataclass_type(tp):
            yield from _walk(controller, tp, value, path)
        else:
            yield Key(".".join((controller, *path)), controller, path, tp, value, meanings.get(f.name, ""))


@cache
def keys() -> dict[str, Key]:
    """Every settable key, in the dataclasses' field order."""
    out: dict[str, Key] = {}
    for name, cls in controllers().items():
        for k in _walk(name, cls, cls(), ()):
            out[k.key] = k
    return out


# --- parsing ---------------------------------------------------------------------------------------------------

_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}


def _float(text: str) -> float:
    value = float(text)
    if math.isnan(value):
        raise ValueError("nan is not a value")
    return value


def parse_value(tp: Any, text: str) -> Any:
    """``text`` as a value of type ``tp``; ValueError if it is not one."""
    text = text.strip()
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if type(None) in args and text.lower() in ("none", "null", ""):
            return None
        if len(inner) == 1:
            return parse_value(inner[0], text)
        raise ValueError(f"unsupported type {tp}")  # pragma: no cover - no such field today
    if origin is tuple:
        parts = [p for p in (q.strip() for q in text.split(",")) if p] if text else []
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(parse_value(args[0], p) for p in parts)
        if len(parts) != len(args):
            raise ValueError(f"takes {len(args)} comma-separated values, got {len(parts)}")
        return tuple(parse_value(a, p) for a, p in zip(args, parts))
    if tp is bool:
        low = text.lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise ValueError("takes true or false")
    if tp is int:
        return int(text)
    if tp is float:
        return _float(text)
    if tp is str:
        if not text:
            raise ValueError("takes a non-empty text")
        return text
    raise ValueError(f"unsupported type {tp}")  # pragma: no cover


def type_name(tp: Any) -> str:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"{type_name(args[0])},..."
        return ",".join(type_name(a) for a in args)
    return "none" if tp is type(None) else getattr(tp, "__name__", str(tp))


def format_value(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(format_value(v) for v in value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return "none" if value is None else str(value)


@dataclass(frozen=True)
class Settings:
    """What ``--set`` asked for: hashable, picklable (it travels to experiment workers)."""

    values: tuple[tuple[str, Any], ...] = ()  # (key, parsed value), sorted by key
    separation_s: float | None = None

    @property
    def is_default(self) -> bool:
        return not self.values and self.separation_s is None

    def for_controller(self, controller: str) -> dict[tuple[str, ...], Any]:
        return {keys()[k].path: v for k, v in self.values if keys()[k].controller == controller}

    def as_args(self) -> list[str]:
        """The ``--set`` arguments that give these settings."""
        out = [] if self.separation_s is None else [f"{SEPARATION_KEY}={format_value(self.separation_s)}"]
        return out + [f"{k}={format_value(v)}" for k, v in self.values]

    def fingerprint(self) -> str:
        """Stable over processes and versions of the field order: a short hash of the requested values."""
        blob = json.dumps({"separation_s": self.separation_s, "set": [[k, _jsonable(v)] for k, v in self.values]},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def parse_settings(items: Sequence[str] | None) -> Settings:
    """``["fcfs.grant.buffer_s=1.2", "separation_s=1.0"]`` → :class:`Settings`, checked by every controller."""
    values: dict[str, Any] = {}
    separation: float | None = None
    known = keys()
    for item in items or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UserError(f"--set: {item!r} is not KEY=VALUE (e.g. --set fcfs.grant.buffer_s=1.2; "
                            "'python -m ncl_sumo settings' lists the keys)")
        if key in values or (key == SEPARATION_KEY and separation is not None):
            raise UserError(f"--set: {key} is given twice")
        if key == SEPARATION_KEY:
            try:
                separation = _float(text)
            except ValueError:
                raise UserError(f"--set: {SEPARATION_KEY} takes a number of seconds, got {text!r}") from None
            if not (math.isfinite(separation) and separation >= 0.0):
                raise UserError(f"--set: {SEPARATION_KEY} must be a finite time >= 0 s, got {text!r}")
            continue
        k = known.get(key)
        if k is None:
            close = [n for n in known if n.split(".")[-1] == key.split(".")[-1]][:3]
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise UserError(f"--set: unknown key {key!r}{hint}; 'python -m ncl_sumo settings' lists the keys")
        try:
            values[key] = parse_value(k.type_, text)
        except (ValueError, OverflowError) as exc:
            raise UserError(f"--set: {key} takes {type_name(k.type_)}, got {text!r} ({exc})") from None
    settings = Settings(values=tuple(sorted(values.items())), separation_s=separation)
    for name in controllers():
        params_for(name, settings)  # raises UserError if a controller rejects the combination
    return settings


# --- effective parameters --------------------------------------------------------------------------------------

def apply_separation(controller: str, params: Any, separation_s: float | None) -> Any:
    """THE mapping of the shared ``separation_s`` onto each controller's own fields (None: leave them).

    For now: NCL and CL's CAV–CAV time gap at a conflict area (``lattice.cav_gap_s``), FCFS's
    and Batch's window buffer (``grant.buffer_s``). How zone margins enter is the controllers' own
    business (lattice.zone_margin_m, ReservationParams.zone_margin_m), not changed here.
    """
    if separation_s is None:
        return params
    if controller in ("ncl", "cl"):
        return _replace_many(params, {("lattice", "cav_gap_s"): separation_s})
    if controller == "fcfs":
        return _replace_many(params, {("grant", "buffer_s"): separation_s})
    if controller in ("batch", "optimal"):
        return _replace_many(params, {("reservation", "grant", "buffer_s"): separation_s})
    return params  # hv: HVs do not use it


def effective_separation(method: str, settings: Settings | None) -> float | None:
    """The CAV–CAV separation ``method``'s controller keeps with these settings [s] (None: a
    method without one, e.g. sumo, follower) — the inverse of :func:`apply_separation`."""
    if method not in ("ncl", "cl", "fcfs", "batch", "optimal"):
        return None
    params = params_for(method, settings)
    if method in ("ncl", "cl"):
        return float(params.lattice.cav_gap_s)
    return float(params.grant.buffer_s if method == "fcfs" else params.reservation.grant.buffer_s)


def _replace_many(obj: Any, values: dict[tuple[str, ...], Any]) -> Any:
    """``obj`` with every (path → value) set, each dataclass rebuilt once: its own check then
    sees all its new fields together (``lattice.lookahead_s`` and ``lattice.cost_horizon_s``
    raised together, one at a time the first was refused against the other's default)."""
    direct: dict[str, Any] = {}
    nested: dict[str, dict[tuple[str, ...], Any]] = {}
    for (head, *rest), value in values.items():
        if rest:
            nested.setdefault(head, {})[tuple(rest)] = value
        else:
            direct[head] = value
    for head, sub in nested.items():
        direct[head] = _replace_many(getattr(obj, head), sub)
    return dataclasses.replace(obj, **direct)


def params_for(controller: str, settings: Settings | None) -> Any:
    """The effective parameter dataclass of ``controller``: defaults, then separation_s, then its keys."""
    cls = controllers()[controller]
    try:
        params = cls()
        if settings is None:
            return params
        params = apply_separation(controller, params, settings.separation_s)
        values = settings.for_controller(controller)
        return _replace_many(params, dict(values)) if values else params
    except UserError as exc:
        raise UserError(f"--set: {controller} settings rejected: {exc}") from None
    except (ValueError, TypeError, OverflowError, ZeroDivisionError, AttributeError) as exc:
        raise UserError(f"--set: {controller} settings rejected: {exc}") from None


def differences(controller: str, params: Any) -> dict[str, Any]:
    """{key: value} of the fields of ``params`` that differ from ``controller``'s defaults."""
    out = {}
    for k in keys().values():
        if k.controller != controller:
            continue
        obj = params
        for name in k.path:
            obj = getattr(obj, name)
        if obj != k.default:
            out[k.key] = _jsonable(obj)
    return out


def controllers_of(method: str) -> tuple[str, ...]:
    """The settings namespaces a method uses (sumo and follower: none; a user's controller: hv, which drives
    its HVs, :func:`ncl_sumo.controllers.registry.build_controllers`)."""
    if method in ("ncl", "cl", "fcfs", "batch", "optimal"):
        return (method, "hv")
    return () if method in ("sumo", "follower") else ("hv",)


def record(settings: Settings | None, method: str) -> dict:
    """``metrics.json["settings"]``: separation_s and the effective non-default fields of the controllers in use."""
    settings = settings or Settings()
    changed: dict[str, Any] = {}
    for c in controllers_of(method):
        changed.update(differences(c, params_for(c, settings)))
    return {SEPARATION_KEY: settings.separation_s, "changed": changed, "fingerprint": settings.fingerprint()}


def _default_separation() -> float:
    from ncl_sumo.config import SEPARATION_S  # the default of every CAV method's own field (SPEC [D13])
    return SEPARATION_S


def describe(settings: Settings | None) -> str:
    """One line for reports: what was set."""
    if settings is None or settings.is_default:
        return f"defaults (no --set): every CAV method at separation_s = {_default_separation():g} s"
    parts = settings.as_args()
    if settings.separation_s is None:
        parts.append(f"separation_s not set (default {_default_separation():g} s for every CAV method)")
    return ", ".join(f"`{p}`" if "=" in p else p for p in parts)


def table() -> str:
    """The text ``python -m ncl_sumo settings`` prints."""
    rows = [(SEPARATION_KEY, "float", format_value(_default_separation()), "s",
             "least time between one CAV leaving a conflict area and another CAV entering it, for every CAV "
             "method (sets ncl/cl lattice.cav_gap_s, fcfs grant.buffer_s, batch/optimal reservation.grant.buffer_s; "
             "a <controller>.<field> key overrides it)")]
    rows += [(k.key, type_name(k.type_), format_value(k.default), k.unit, k.meaning) for k in keys().values()]
    w = [max(len(r[i]) for r in rows) for i in range(4)]
    head = ("key", "type", "default", "unit")
    lines = ["Settings for --set KEY=VALUE (repeatable). ncl and cl share one dataclass but are set apart.", "",
             "  ".join(h.ljust(w[i]) for i, h in enumerate(head)) + "  meaning"]
    for r in rows:
        lines.append("  ".join(r[i].ljust(w[i]) for i in range(4)) + "  " + r[4])
    return "\n".join(lines)

"""The paper's experiments (SPEC §8, paper §V) as data: case points × methods × seeds → run specs.

A *case* is a list of points (ROP, lane volume, HV mix) crossed with the methods it compares.
A method in a case definition is a *role* (``ncl``, ``batch``, ...); ``--methods`` may let
another method play a role (``ncl=follower``, a smoke test while NCL is not built) or replace
the method list outright (``sumo,follower``). The findings always read roles, and the report
names every substitute, so a follower standing in for NCL is never mistaken for NCL. A method
may also be a user's controller class, ``package.module:Class`` or ``path/file.py:Class``
(``ncl=my_ctrl.py:MyCtrl``; see :mod:`ncl_sumo.controllers.loader`): parsing loads and checks the
class, a :class:`RunSpec` constructs it once on the net, both before any run starts.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FsPath

from ncl_sumo.config import MAX_DURATION_S, STEP_S, AnyMethod, DriverPopulation, Method, RunConfig, UserMethod
from ncl_sumo.errors import UserError
from ncl_sumo.settings import Settings

DEFAULT_DURATION_S = 120.0  # paper §V-A: 2 minutes = 1200 frames
QUICK_DURATION_S = 40.0
QUICK_SEEDS = 2
MAX_SEEDS = 1000  # seeds 0..N-1 per point
XXJH_MIX = (("aggressive", 0.13), ("normal", 0.41), ("conservative", 0.46))  # paper §V-D, XXJH data


@dataclass(frozen=True)
class CasePoint:
    """One operating point of a case; ``label`` names it in tables, run directories and figures."""

    label: str
    rop: float
    volume_veh_h: float
    hv_mix: tuple[tuple[str, float], ...] = (("normal", 1.0),)


@dataclass(frozen=True)
class Case:
    """One experiment: its points, the methods (roles) it compares and the findings it tests."""

    name: str
    title: str
    points: tuple[CasePoint, ...]
    roles: tuple[str, ...]
    findings: tuple[str, ...]
    # "random" (Poisson, demand.py), or hand-written routes (interaction8.py): "interaction8" (all CAVs, Fig. 7),
    # "interaction8h" (heterogeneous HVs; the point's ROP > 0 turns the normal HVs into CAVs, Fig. 14)
    demand: str = "random"


# Case 3 (Fig. 14): the shares the eight-vehicle routes realise (interaction8.hetero_types); 1 aggressive,
# 4 normal, 3 conservative HVs, then the 4 normal ones as CAVs. The routes fix each vehicle's type.
H8_HV = (0.0, (("aggressive", 1 / 8), ("normal", 4 / 8), ("conservative", 3 / 8)))
H8_CAV = (4 / 8, (("aggressive", 1 / 4), ("conservative", 3 / 4)))

CASES: dict[str, Case] = {c.name: c for c in (
    # optimal (issue 13): the receding-horizon minimum-delay schedule, a reference no finding reads
    Case("case1", "Case 1: 100 % CAV, control methods over lane volume (Fig. 6), and the optimal schedule",
         tuple(CasePoint(f"v{q}", 1.0, float(q)) for q in (100, 200, 300, 400, 500)),
         ("fcfs", "batch", "cl", "ncl", "optimal"), ("F1", "F2", "F3", "F4", "F5")),
    Case("interaction8", "Case 1: eight-vehicle interaction, Batch vs NCL (Fig. 7), and the optimal schedule",
         (CasePoint("8veh", 1.0, 0.0),), ("batch", "ncl", "optimal"), ("F6",), demand="interaction8"),
    Case("interaction8h", "Case 3: eight-vehicle interaction with heterogeneous HVs, all HV vs normal HVs replaced "
         "by CAVs (Fig. 14)",
         (CasePoint("all-hv", H8_HV[0], 0.0, H8_HV[1]), CasePoint("cav", H8_CAV[0], 0.0, H8_CAV[1])),
         ("ncl",), ("F18",), demand="interaction8h"),
    Case("case2", "Case 2: 300 veh/h, ROP 100/60/20 % with normal HVs (Figs. 8-10)",
         tuple(CasePoint(f"rop{r:g}", r, 300.0) for r in (1.0, 0.6, 0.2)),
         ("ncl", "batch"), ("F7", "F8", "F9", "F10")),
    Case("case3a", "Case 3a: 60 % ROP, all-normal vs half-aggressive vs half-conservative HVs (Fig. 11)",
         (CasePoint("all-normal", 0.6, 300.0),
          CasePoint("half-aggressive", 0.6, 300.0, (("aggressive", 0.5), ("normal", 0.5))),
          CasePoint("half-conservative", 0.6, 300.0, (("conservative", 0.5), ("normal", 0.5)))),
         ("ncl",), ("F11", "F12", "F13", "F14")),
    Case("case3b", "Case 3b: XXJH HV mix, all HV vs normal HVs replaced by CAVs (Figs. 12-13)",
         (CasePoint("xxjh-hv", 0.0, 300.0, XXJH_MIX),
          # the 41 % normal HVs become CAVs: ROP 0.41, the rest keeps its aggressive/conservative ratio
          CasePoint("xxjh-cav", 0.41, 300.0, (("aggressive", 0.13 / 0.59), ("conservative", 0.46 / 0.59)))),
         ("ncl",), ("F15", "F16", "F17")),
)}
CASE_ORDER = ("case1", "interaction8", "interaction8h", "case2", "case3a", "case3b")


@dataclass(frozen=True)
class MethodPlan:
    """How ``--methods`` changes a case: a full replacement list or role → method substitutes."""

    replace: tuple[AnyMethod, ...] = ()
    substitute: tuple[tuple[str, AnyMethod], ...] = ()

    def assign(self, case: Case) -> tuple[tuple[str, AnyMethod], ...]:
        """(role, method actually run) pairs for ``case``."""
        if self.replace:
            return tuple((m.value, m) for m in self.replace)
        subs = dict(self.substitute)
        pairs = tuple((role, subs.get(role, Method(role))) for role in case.roles)
        ran = [m for _, m in pairs]
        if len(set(ran)) != len(ran):
            raise UserError(f"--methods: two roles of {case.name} would run the same method "
                            f"({', '.join(f'{r}={m.value}' for r, m in pairs)}); give each role its own method")
        return pairs


def _method(text: str) -> AnyMethod:
    """A built-in method, or a user's controller spec (loaded and checked now: a bad one is a UserError)."""
    from ncl_sumo.controllers.loader import parse_method
    return parse_method(text, "--methods")


def _role(text: str) -> str:
    try:
        return Method(text.strip()).value
    except ValueError:
        raise UserError(f"--methods: unknown method {text.strip()!r} as a role; a role is a built-in method name "
                        f"({', '.join(m.value for m in Method)})") from None


def parse_methods(text: str | None) -> MethodPlan:
    """``"sumo,follower"`` (replace the case's methods) or ``"ncl=follower,batch=sumo"`` (substitutes);
    any method may be a user's class, ``"ncl=docs/examples/right_hand_rule.py:RightHandRule"``."""
    if text is None:
        return MethodPlan()
    parts = [p for p in text.split(",") if p.strip()]
    if not parts:
        raise UserError("--methods: empty; give e.g. 'sumo,follower' or 'ncl=follower,batch=sumo'")
    with_eq = [p for p in parts if "=" in p]
    if with_eq and len(with_eq) != len(parts):
        raise UserError("--methods: mix of ROLE=METHOD and plain METHOD; use one form")
    if not with_eq:
        methods = tuple(_method(p) for p in parts)
        if len(set(methods)) != len(methods):
            raise UserError("--methods: a method is named twice")
        return MethodPlan(replace=methods)
    subs = []
    for p in parts:
        role, _, method = p.partition("=")
        subs.append((_role(role), _method(method)))  # a role is a method name of the paper's cases
    if len({r for r, _ in subs}) != len(subs):
        raise UserError("--methods: a role is given twice")
    return MethodPlan(substitute=tuple(subs))


@dataclass(frozen=True)
class RunSpec:
    """One simulation of a sweep: everything a worker process needs, picklable, paths absolute."""

    case: str
    point: str
    role: str
    method: AnyMethod
    rop: float
    volume_veh_h: float
    hv_mix: tuple[tuple[str, float], ...]
    seed: int
    duration_s: float
    net_file: FsPath
    run_dir: FsPath
    demand: str = "random"
    drivers_file: FsPath | None = None
    settings: Settings = Settings()

    @property
    def key(self) -> str:
        return self.run_dir.name

    def __post_init__(self) -> None:
        # a user's class is constructed once per net where the sweep is planned (cached): a constructor that
        # raises stops the sweep before any run; unpickling in a worker does not call this again
        if isinstance(self.method, UserMethod):
            from ncl_sumo.controllers.loader import check_builds
            check_builds(self.method, str(self.net_file))

    def config(self) -> RunConfig:
        population = DriverPopulation.load(self.drivers_file) if self.drivers_file else DriverPopulation()
        mix = self.hv_mix
        known = {t.name for t in population.hv_types}
        if self.rop >= 1.0 and not {n for n, _ in mix} <= known:
            mix = ((population.hv_types[0].name, 1.0),)  # no HV at ROP 1: a calibrated file need not name 'normal'
        return RunConfig(net_file=self.net_file, out_dir=self.run_dir, method=self.method, rop=self.rop,
                         volume_veh_h=self.volume_veh_h, hv_mix=mix, duration_s=self.duration_s,
                         seed=self.seed, population=population, settings=self.settings)


def mix_text(mix: tuple[tuple[str, float], ...]) -> str:
    return ",".join(f"{n}={s:.4g}" for n, s in mix)


@dataclass(frozen=True)
class SweepPlan:
    """What to run: cases, seeds, duration; where (one directory per case)."""

    cases: tuple[str, ...]
    seeds: int
    duration_s: float
    net_file: FsPath
    out_dirs: dict[str, FsPath] = field(default_factory=dict)  # case → case directory
    methods: MethodPlan = MethodPlan()
    drivers_file: FsPath | None = None
    settings: Settings = Settings()

    def __post_init__(self) -> None:
        if not 1 <= self.seeds <= MAX_SEEDS:
            raise UserError(f"--seeds must be in [1, {MAX_SEEDS}], got {self.seeds}")
        if not STEP_S <= self.duration_s <= MAX_DURATION_S:
            raise UserError(f"--duration must be in [{STEP_S:g}, {MAX_DURATION_S:g}] s, got {self.duration_s}")
        for c in self.cases:
            if c not in CASES:
                raise UserError(f"unknown experiment {c!r}; choose from {', '.join(CASE_ORDER)} or all")

    def specs(self) -> list[RunSpec]:
        """Every run, in a fixed order (case, point, role, seed): the order of the results table."""
        out = []
        for name in self.cases:
            case = CASES[name]
            for point in case.points:
                for role, method in self.methods.assign(case):
                    for seed in range(self.seeds):
                        run_dir = FsPath(self.out_dirs[name]).resolve() / "runs" / f"{point.label}__{method.slug}__s{seed}"
                        out.append(RunSpec(name, point.label, role, method, point.rop, point.volume_veh_h, point.hv_mix,
                                           seed, self.duration_s, FsPath(self.net_file).resolve(), run_dir,
                                           case.demand, FsPath(self.drivers_file).resolve() if self.drivers_file else None,
                                           self.settings))
        return out

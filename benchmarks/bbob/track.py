"""The BBOB track: registered optimizers on the COCO ``bbob`` suite (thesis 5.5.1).

Protocol (thesis 5.5.1.1): every optimizer minimises ``f`` (the zoo maximises ``−f`` through
:class:`algos.base.Minimize`), starts from ``x0 ~ U[−4, 4]ⁿ`` with ``sigma0`` (2 by default), restarts
with a larger population (IPOP, or BIPOP) whenever it stops, until the budget
``budget_multiplier · n`` (10 000 n) is used or the final target ``f − f_opt ≤ 1e−8`` is hit.

Outputs under ``--out`` (default ``results/bbob``):

* ``exdata/<algo>/`` — the ``cocoex`` observer data of each algorithm (replaced when it is re-run);
* ``summary.csv`` — columns ``algo,function,dim,instance,target,evals``: one row per run and target,
  targets ``10**(2 − 0.2 k)``, ``k = 0..50`` (1e2 … 1e−8, precision ``f − f_opt``), ``evals`` the
  number of evaluations until the target was first reached or ``inf``. Rows of algorithms not run
  this time are kept;
* ``ppdata/`` — ``cocopp`` post-processing (ERT and ECDF figures, local data only), replaced on each
  post-processing; cocopp puts the figures into one sub-folder named after the algorithms
  (``ppdata/*/pprldmany_*`` are the ECDFs, ``ppdata/*/ppfigs_*`` ERT versus dimension).

Reference data cannot be downloaded here, so the track runs pycma itself as the reference:
``pycma`` (``cma.fmin2`` with IPOP restarts) and ``pycma_bipop`` (``bipop=True``). pycma's
``fmin2`` seeds and reads NumPy's global RNG; the track saves and restores the global state around
each reference run so nothing outside sees it.

``pszoo bbob CONFIG`` where ``CONFIG`` is a YAML file or a shipped name (``smoke``, ``full``;
see ``benchmarks/bbob_configs/``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import time
import warnings
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks.bbob.suite import INSTANCES, TARGETS, TargetTracker, optimal_value
from benchmarks.bbob.summary import write_summary

REFERENCES = ("pycma", "pycma_bipop")
CONFIG_DIR = Path(__file__).resolve().parents[1] / "bbob_configs"


@dataclass(frozen=True)
class AlgoEntry:
    """One algorithm of a BBOB config: a registered optimizer name or a pycma reference."""

    name: str
    hyper: dict[str, Any] = field(default_factory=dict)
    label: str = ""

    @property
    def tag(self) -> str:
        """Name of its output folder and its ``algo`` value in the CSV."""
        return self.label or self.name


@dataclass(frozen=True)
class BBOBConfig:
    """A BBOB experiment. ``restarts``: ``"ipop"``, ``"bipop"`` or ``"none"`` (zoo optimizers)."""

    algorithms: tuple[AlgoEntry, ...]
    functions: tuple[int, ...] = tuple(range(1, 25))
    dimensions: tuple[int, ...] = (2, 3, 5, 10, 20, 40)
    instances: tuple[int, ...] = tuple(range(1, 16))
    budget_multiplier: float = 10_000
    target: float = 1e-8
    restarts: str = "ipop"
    sigma0: float = 2.0
    x0_range: float = 4.0
    seed: int = 0
    suite: str = "bbob"
    postprocess: bool = True
    skip_unavailable: bool = False

    def __post_init__(self) -> None:
        if self.restarts not in ("ipop", "bipop", "none"):
            raise ValueError(f"BBOBConfig.restarts must be 'ipop', 'bipop' or 'none', got {self.restarts!r}")
        if not self.algorithms:
            raise ValueError("BBOBConfig.algorithms must name at least one algorithm")
        for name, lo, hi in (("functions", 1, 24), ("dimensions", 2, 80), ("instances", INSTANCES[0], INSTANCES[-1])):
            vals = getattr(self, name)
            if not vals or any(int(v) != v or not lo <= v <= hi for v in vals):
                raise ValueError(f"BBOBConfig.{name} must be a non-empty list of ints in [{lo}, {hi}], got {vals!r}")
        if not (self.budget_multiplier > 0 and self.target > 0 and self.sigma0 > 0):
            raise ValueError("BBOBConfig: budget_multiplier, target and sigma0 must be positive")
        tags = [a.tag for a in self.algorithms]
        if len(set(tags)) != len(tags):
            raise ValueError(f"BBOBConfig.algorithms: duplicate names/labels {tags}; give a 'label'")

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> BBOBConfig:
        """Build from a parsed YAML mapping; unknown keys raise ``ValueError`` naming the allowed ones."""
        allowed = [f.name for f in fields(cls)]
        bad = sorted(set(raw) - set(allowed))
        if bad:
            raise ValueError(f"BBOB config: unknown key(s) {bad}; allowed: {allowed}")
        raw = dict(raw)
        raw["algorithms"] = tuple(_algo_entries(raw.get("algorithms")))
        for key in ("functions", "dimensions", "instances"):
            if key in raw:
                raw[key] = tuple(int(v) for v in _as_list(raw[key], key))
        return cls(**raw)


def _as_list(v: Any, key: str) -> list[Any]:
    if isinstance(v, (int, float, str)):
        return [v]
    if not isinstance(v, (list, tuple)):
        raise ValueError(f"BBOB config: {key} must be a list, got {v!r}")
    return list(v)


def _algo_entries(raw: Any) -> Iterator[AlgoEntry]:
    if raw is None:
        raise ValueError("BBOB config: 'algorithms' is required")
    if raw == "all":
        import registry

        raw = registry.list_algos("blackbox") + list(REFERENCES)
    for item in _as_list(raw, "algorithms"):
        if isinstance(item, str):
            yield AlgoEntry(item)
        elif isinstance(item, dict) and "name" in item and set(item) <= {"name", "hyper", "label"}:
            yield AlgoEntry(str(item["name"]), dict(item.get("hyper") or {}), str(item.get("label") or ""))
        else:
            raise ValueError(f"BBOB config: algorithm entries are names or {{name, hyper, label}}, got {item!r}")


def load_config(path_or_name: str | os.PathLike[str]) -> BBOBConfig:
    """Load a YAML config by path or by shipped name (``smoke``, ``full``)."""
    p = Path(path_or_name)
    if not p.exists() and (CONFIG_DIR / f"{path_or_name}.yaml").exists():
        p = CONFIG_DIR / f"{path_or_name}.yaml"
    if not p.exists():
        shipped = sorted(q.stem for q in CONFIG_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"BBOB config {str(path_or_name)!r} not found (shipped: {shipped})")
    with open(p) as fh:
        raw = yaml.safe_load(fh) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"BBOB config {p}: top level must be a mapping")
    return BBOBConfig.from_dict(raw)


# ----------------------------------------------------------------------------- one run
class _Done(Exception):
    """Raised by the tracked objective when the budget is used up or the final target is hit."""


def _run_zoo(entry: AlgoEntry, cfg: BBOBConfig, problem: Any, observer: Any, tracker: TargetTracker, seed: int):
    """A registered optimizer with restarts, until the tracker says done."""
    from algos.base import Minimize
    from algos.meta_optimizers import Restart, UniformX0

    n = problem.dimension
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-cfg.x0_range, cfg.x0_range, n)
    opt = Minimize(
        Restart(
            entry.name, n, x0=x0, sigma0=cfg.sigma0, seed=seed,
            strategy="ipop" if cfg.restarts == "none" else cfg.restarts,
            max_restarts=0 if cfg.restarts == "none" else 10**6,
            x0_sampler=UniformX0(-cfg.x0_range, cfg.x0_range, n), **entry.hyper,
        )
    )  # fmt: skip
    n_restarts = 0
    while not tracker.done and not opt.stop():
        X = opt.ask()
        f = np.empty(len(X))
        for k, x in enumerate(X):
            if tracker.done:  # budget or target: the rest of the batch is not evaluated
                f = f[:k]
                break
            f[k] = problem(x)
            tracker.add(f[k])
        if len(f) < len(X):
            break
        opt.tell(X, f)
        if len(opt.optimizer.restarts) > n_restarts:
            n_restarts = len(opt.optimizer.restarts)
            observer.signal_restart(problem)


def _run_pycma(entry: AlgoEntry, cfg: BBOBConfig, problem: Any, observer: Any, tracker: TargetTracker, seed: int):
    """pycma's own ``fmin2`` with IPOP or BIPOP restarts (the reference), global RNG state isolated."""
    import cma

    n = problem.dimension
    rng = np.random.default_rng(seed)

    def objective(x: np.ndarray) -> float:
        if tracker.done:
            raise _Done
        v = float(problem(x))
        tracker.add(v)
        return v

    opts = {
        "seed": int(seed % (2**31 - 1)) + 1, "verbose": -9, "verb_log": 0, "verb_disp": 0,
        "maxfevals": tracker.budget, "ftarget": tracker.f_opt + cfg.target, **entry.hyper,
    }  # fmt: skip
    last_es: list[Any] = []

    def on_iteration(es: Any) -> None:
        if last_es and es is not last_es[0]:
            observer.signal_restart(problem)
        last_es[:] = [es]

    state = np.random.get_state()
    try:
        cma.fmin2(
            objective, lambda: rng.uniform(-cfg.x0_range, cfg.x0_range, n), cfg.sigma0, opts,
            restarts=10**6 if cfg.restarts != "none" else 0, bipop=entry.name == "pycma_bipop", callback=on_iteration,
        )  # fmt: skip
    except _Done:
        pass
    finally:
        np.random.set_state(state)


@contextlib.contextmanager
def working_directory(path: Path) -> Iterator[None]:
    """cocoex writes ``exdata/`` (and a scratch file) into the working directory."""
    old = os.getcwd()
    path.mkdir(parents=True, exist_ok=True)
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def _run_seed(cfg_seed: int, tag: str, function: int, dim: int, instance: int) -> int:
    tag_code = zlib.crc32(tag.encode())
    return int(np.random.SeedSequence([cfg_seed, tag_code, function, dim, instance]).generate_state(1)[0])


def run_algorithm(entry: AlgoEntry, cfg: BBOBConfig, out: Path, progress: bool = False) -> list[tuple]:
    """Run one algorithm on every selected problem; returns the CSV rows. Writes ``out/exdata/<tag>``."""
    import cocoex

    out = Path(out).resolve()
    rows: list[tuple] = []
    runner = _run_pycma if entry.name in REFERENCES else _run_zoo
    if runner is _run_zoo:
        import registry

        registry.algo_spec(entry.name)  # unknown names fail before any output is written
    with working_directory(out):
        cocoex.log_level("warning")
        folder = Path("exdata") / entry.tag
        if folder.exists():
            shutil.rmtree(folder)
        sel = (
            f"function_indices:{','.join(map(str, cfg.functions))} "
            f"dimensions:{','.join(map(str, cfg.dimensions))} "
            f"instance_indices:{','.join(map(str, cfg.instances))}"
        )
        suite = cocoex.Suite(cfg.suite, "", sel)
        observer = cocoex.Observer(cfg.suite, f"result_folder:{entry.tag} algorithm_name:{entry.tag}")
        t0 = time.perf_counter()
        for problem in suite:
            f_id, dim, inst = int(problem.id_function), int(problem.dimension), int(problem.id_instance)
            f_opt = optimal_value(f_id, dim, inst)
            problem.observe_with(observer)
            tracker = TargetTracker(f_opt, int(cfg.budget_multiplier * dim), cfg.target)
            try:
                runner(entry, cfg, problem, observer, tracker, _run_seed(cfg.seed, entry.tag, f_id, dim, inst))
            except (ImportError, KeyError, TypeError):
                raise  # configuration errors: unknown algorithm or hyper-parameter
            except Exception as exc:  # an optimizer failure ends this run only; its first hits are kept
                print(f"pszoo bbob: {entry.tag} on {problem.id} failed after {tracker.evals} evaluations: {exc!r}",
                      file=sys.stderr)  # fmt: skip
            finally:
                problem.free()
            rows.extend((entry.tag, f_id, dim, inst, float(t), e) for t, e in zip(TARGETS, tracker.hit))
            if progress:
                print(
                    f"  {entry.tag:<14} f{f_id:<2} {dim:>2}-D i{inst:<2} evals {tracker.evals:>8} "
                    f"best {tracker.best:9.2e}  ({time.perf_counter() - t0:6.1f} s)",
                    flush=True,
                )
    return rows


def postprocess(out: Path, tags: Sequence[str]) -> Path:
    """``cocopp`` on the local ``exdata/<tag>`` folders (no downloads); figures under ``out/ppdata``."""
    out = Path(out).resolve()
    folders = [str(out / "exdata" / t) for t in tags if (out / "exdata" / t).is_dir()]
    if not folders:
        raise FileNotFoundError(f"no exdata folders for {list(tags)} under {out / 'exdata'}")
    os.environ.setdefault("MPLBACKEND", "Agg")
    if (out / "ppdata").is_dir():  # cocopp names its sub-folder after the algorithms and the time: keep one
        shutil.rmtree(out / "ppdata")
    with warnings.catch_warnings(), open(os.devnull, "w") as devnull, contextlib.redirect_stdout(devnull):
        warnings.simplefilter("ignore")
        import cocopp

        cocopp.genericsettings.isConv = False
        cocopp.main(["-o", str(out / "ppdata"), *folders])
    return out / "ppdata"


def run(cfg: BBOBConfig, out: str | os.PathLike[str], progress: bool = False) -> Path:
    """Run every algorithm of ``cfg``; writes ``summary.csv`` (and ``ppdata/`` if ``cfg.postprocess``)."""
    out = Path(out).resolve()
    rows: list[tuple] = []
    ran: list[str] = []
    for entry in cfg.algorithms:
        try:
            if progress:
                print(f"{entry.tag}:", flush=True)
            rows.extend(run_algorithm(entry, cfg, out, progress=progress))
            ran.append(entry.tag)
        except (ImportError, KeyError) as exc:
            if not cfg.skip_unavailable:
                raise
            print(f"pszoo bbob: skipping {entry.tag!r}: {exc!r}", file=sys.stderr)
        write_summary(out / "summary.csv", rows, ran)
    if cfg.postprocess and ran:
        postprocess(out, ran)
    return out / "summary.csv"


def bbob_main(argv: Sequence[str]) -> int:
    """``pszoo bbob CONFIG [--out DIR] [--algos a,b] [--budget-multiplier M] [--[no-]postprocess]``."""
    p = argparse.ArgumentParser(prog="pszoo bbob", description="run optimizers on the COCO bbob suite")
    p.add_argument("config", help="YAML file or shipped name (smoke, full)")
    p.add_argument("--out", default="results/bbob", help="output folder (exdata/, summary.csv, ppdata/)")
    p.add_argument("--algos", default=None, help="comma-separated subset/override of the config's algorithms")
    p.add_argument("--functions", default=None, help="comma-separated function ids, e.g. 1,2,8")
    p.add_argument("--dimensions", default=None, help="comma-separated dimensions")
    p.add_argument("--instances", default=None, help="comma-separated instance ids")
    p.add_argument("--budget-multiplier", type=float, default=None, help="budget = M * dim evaluations")
    p.add_argument(
        "--postprocess", action=argparse.BooleanOptionalAction, default=None, help="run cocopp (default: the config's)"
    )
    p.add_argument("-q", "--quiet", action="store_true")
    args = p.parse_args(argv)
    cfg = load_config(args.config)
    over: dict[str, Any] = {}
    if args.algos:
        over["algorithms"] = tuple(AlgoEntry(a.strip()) for a in args.algos.split(",") if a.strip())
    for key in ("functions", "dimensions", "instances"):
        v = getattr(args, key)
        if v:
            over[key] = tuple(int(x) for x in v.split(","))
    if args.budget_multiplier is not None:
        over["budget_multiplier"] = args.budget_multiplier
    if args.postprocess is not None:
        over["postprocess"] = args.postprocess
    if over:
        cfg = BBOBConfig(**{**{f.name: getattr(cfg, f.name) for f in fields(cfg)}, **over})
    path = run(cfg, args.out, progress=not args.quiet)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(bbob_main(sys.argv[1:]))

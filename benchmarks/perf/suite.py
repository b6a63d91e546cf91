"""``make perf``: re-run the benchmarks behind README's performance table, then re-render it.

Each entry of :data:`SUITE` is one ``benchmarks.perf`` script with the arguments its committed
record was made with (short runs: minutes each on 2 cores). Every script writes its record to
``benchmarks/perf/results/<name>.json`` itself; afterwards :mod:`benchmarks.perf.render` rewrites
the table. Scripts run one after another, at ``nice 10``, with one BLAS / OpenMP thread; a script
that fails is reported and the others still run (its old record stays). The fancy_gym anchor
builds its scratch venv first if it is missing (``--build``; needs PyPI). ::

    python -m benchmarks.perf.suite                       # all, then render
    python -m benchmarks.perf.suite --only trpo_bench optim_bench
    python -m benchmarks.perf.suite --list
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

from benchmarks.perf import ONE_THREAD_ENV
from benchmarks.perf.record import REPO

#: (script, arguments): the commands of the committed records
SUITE: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("trpo_bench", ("--only", "abc", "--blocks", "5")),
    ("swarm_bench", ("--quick",)),
    ("ecosystem_bench", ("--blocks", "5")),
    ("optim_bench", ("--dims", "10,40", "--seconds", "2")),
    ("episodic_bench", ("--quick",)),
    ("fancy_gym_anchor", ("--rounds", "5", "--n", "4")),
    ("colias_bench", ("--quick",)),
    ("evader_bench", ("--seconds", "0.5")),
    ("mujoco_bench", ("--reps", "3", "--n-ref", "2")),
    ("swarm_eval_bench", ("--skip-slow", "--steps", "200")),
    ("multi_arm_models", ("--arms", "4", "--iters", "3", "--skip-full", "8", "16")),
    ("fetch_bench", ("--k", "8", "--reps", "11")),
    ("trpo_trial", ("--pairs", "6")),
    ("trpo_tasks", ("--blocks", "3")),
)


def command(name: str, args: tuple[str, ...]) -> list[str]:
    return ["nice", "-n", "10", sys.executable, "-m", f"benchmarks.perf.{name}", *args]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", default=None, help=f"scripts to run, of {[n for n, _ in SUITE]}")
    p.add_argument("--list", action="store_true", help="print the commands and exit")
    a = p.parse_args(argv)
    known = [n for n, _ in SUITE]
    unknown = [n for n in a.only or () if n not in known]
    if unknown:
        p.error(f"unknown script(s) {unknown}; expected some of {known}")
    env = {**os.environ, **ONE_THREAD_ENV}
    failed = []
    for name, args in SUITE:
        if a.only and name not in a.only:
            continue
        cmd = command(name, args)
        print("$", " ".join(cmd[3:]).replace(sys.executable, "python"), flush=True)
        if a.list:
            continue
        if name == "fancy_gym_anchor":
            from benchmarks.perf.fancy_gym_anchor import DEFAULT_VENV, venv_python

            if not venv_python(DEFAULT_VENV).exists():
                subprocess.run(command(name, ("--build",)), cwd=REPO, env=env, check=False)
        if subprocess.run(cmd, cwd=REPO, env=env, check=False).returncode != 0:
            failed.append(name)
    if a.list:
        return 0
    from benchmarks.perf.render import main as render

    rc = render([])
    if failed:
        print(f"failed (their old records kept): {', '.join(failed)}", file=sys.stderr)
        return 1
    return rc


if __name__ == "__main__":
    raise SystemExit(main())

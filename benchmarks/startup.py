"""Benchmark: start-up, what a user waits for before anything runs.

Each case is a fresh process, timed from outside (wall clock, the best and the median of
``--repeat`` runs, the cases interleaved so that a drifting machine hits all alike): an empty
Python, ``import sympy`` and ``import scipy.integrate`` (the floors lgraph stands on), then
``import lgraph``, importing a component (``lgraph.components.hydraulic``), ``import
lgraph.numerics``, ``import lgraph.blocks``, ``lgraph --version``, ``lgraph equations servo``
(warm memo) and ``lgraph equations`` of the shipped ``line_tank`` netlist. The table gives
each case's ratio to ``import sympy`` measured in the same run, the number of lgraph modules
and whether scipy, numpy and networkx are loaded at the end of each, and the start-up targets
(``lgraph --version`` under 0.3 s, ``lgraph equations servo`` under 0.8 s, both on an idle 2-core
machine: on a loaded one read the ratios). The commands run as the ``lgraph`` script runs them
(``from lgraph.cli import main``), in a process whose ``PYTHONPATH`` is the code under test,
with bytecode cached as an installed package has it (a first, untimed pass of every case
writes it to a temporary ``PYTHONPYCACHEPREFIX``; with ``PYTHONDONTWRITEBYTECODE=1`` every
run would compile lgraph's sources again).

``--baseline REV`` also runs the lgraph cases with the code of git revision ``REV`` (exported
to a temporary folder, ``git archive``), interleaved with the others, and adds the ratio of
each case now to the same case at ``REV``: before and after, measured side by side.

Run: ``python benchmarks/startup.py [--repeat N] [--baseline REV]``. Prints one table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBE = ("import sys; print(sum(m == 'lgraph' or m.startswith('lgraph.') for m in sys.modules),"
         " *('scipy' in sys.modules, 'numpy' in sys.modules, 'networkx' in sys.modules),"
         " file=sys.stderr)")
#: The command line as the ``lgraph`` script runs it, then the probe.
CLI = ("import sys\nfrom lgraph.cli import main\ntry:\n    rc = main()\nexcept SystemExit as e:\n"
       "    rc = e.code\n" + PROBE + "\nsys.exit(rc)")
#: Case -> target wall time on an idle 2-core machine.
TARGETS = {"lgraph --version": 0.3, "lgraph equations servo": 0.8}
#: The cases run with the baseline's code too.
LGRAPH_CASES = ("import lgraph", "import lgraph.numerics", "import lgraph.blocks",
                "lgraph --version", "lgraph equations servo")


def cases(folder: Path) -> dict[str, list[str]]:
    py = sys.executable
    return {
        "python (empty)": [py, "-c", "pass"],
        "import sympy": [py, "-c", f"import sympy; {PROBE}"],
        "import scipy.integrate": [py, "-c", f"import scipy.integrate; {PROBE}"],
        "import lgraph": [py, "-c", f"import lgraph; {PROBE}"],
        "import lgraph.components.hydraulic": [
            py, "-c", f"import lgraph.components.hydraulic; {PROBE}"],
        "import lgraph.numerics": [py, "-c", f"import lgraph.numerics; {PROBE}"],
        "import lgraph.blocks": [py, "-c", f"import lgraph.blocks; {PROBE}"],
        "lgraph --version": [py, "-c", CLI, "--version"],
        "lgraph equations line_tank.toml": [py, "-c", CLI, "equations",
                                            str(folder / "line_tank.toml")],
        "lgraph equations servo": [py, "-c", CLI, "equations", "servo"],
    }


def export(rev: str, into: Path) -> Path:
    """The repository at ``rev`` as a source tree in ``into`` (lgraph/components and
    lgraph/systems linked to components/ and systems/, as in a development checkout)."""
    into.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    for sub in ("components", "systems", "examples"):
        link = into / "lgraph" / sub
        if (into / sub).is_dir() and not link.exists():
            link.symlink_to(Path("..") / sub)
    return into


def once(cmd: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float, str]:
    """Wall and CPU seconds (user + system, from ``os.wait4``) of one run, and its probe."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=cwd)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    dt = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[:4]} failed ({proc.returncode}):\n{err[-2000:]}")
    return dt, usage.ru_utime + usage.ru_stime, err.strip().splitlines()[-1] if err.strip() \
        else ""


def _env(code: Path, cwd: Path) -> dict[str, str]:
    """The environment of a case: ``code`` on the path, bytecode cached as for an installed
    package (``PYTHONDONTWRITEBYTECODE`` dropped; the cache in a temporary
    ``PYTHONPYCACHEPREFIX`` under ``cwd``, so no checkout is written to)."""
    drop = ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["PYTHONPATH"] = str(code)
    env["PYTHONPYCACHEPREFIX"] = str(cwd / "pycache")
    return env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--baseline", metavar="REV",
                    help="also time the lgraph cases with the code of this git revision")
    args = ap.parse_args()
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        here = _env(ROOT, folder)
        subprocess.run([sys.executable, "-c", CLI, "example", "line_tank"], cwd=folder,
                       check=True, capture_output=True, env=here)
        todo = {name: (cmd, here) for name, cmd in cases(folder).items()}
        if args.baseline:
            base = _env(export(args.baseline, folder / "baseline"), folder)
            for name in LGRAPH_CASES:
                todo[f"{name} [{args.baseline}]"] = (todo[name][0], base)
        for cmd, env in todo.values():  # warm the disk caches and the memo once
            once(cmd, env, folder)
        times: dict[str, list[float]] = {k: [] for k in todo}
        cpu: dict[str, list[float]] = {k: [] for k in todo}
        probe: dict[str, str] = {}
        for _ in range(args.repeat):
            for name, (cmd, env) in todo.items():
                dt, c, p = once(cmd, env, folder)
                times[name].append(dt)
                cpu[name].append(c)
                probe[name] = p
    load1 = os.getloadavg()
    med = statistics.median
    ref = med(times["import sympy"])
    print(f"start-up, {args.repeat} interleaved runs per case (Python {sys.version.split()[0]},"
          f" {os.cpu_count()} CPUs; load average {load0[0]:.1f} at the start, {load1[0]:.1f} "
          "at the end; CPU = user + system time of the process, the figure a loaded machine "
          "distorts least)\n")
    head = "| case | best [s] | median [s] | median CPU [s] | median / import sympy |"
    rule = "|---|---|---|---|---|"
    if args.baseline:
        head += f" median, CPU / same case at {args.baseline} |"
        rule += "---|"
    print(head + " lgraph modules, scipy, numpy, networkx | target (idle machine) |")
    print(rule + "---|---|")
    for name, ts in times.items():
        m = med(ts)
        mods = probe[name].replace(" ", ", ") if probe[name] else "-"
        line = f"| {name} | {min(ts):.3f} | {m:.3f} | {med(cpu[name]):.3f} | {m / ref:.2f} |"
        if args.baseline:
            b = f"{name} [{args.baseline}]"
            line += (f" {m / med(times[b]):.2f}, {med(cpu[name]) / med(cpu[b]):.2f} |"
                     if b in times else " |")
        target = None if "[" in name else TARGETS.get(name)
        verdict = "" if target is None else (
            f"< {target:g} s: wall " + ("met" if m < target else "missed")
            + ", CPU " + ("met" if med(cpu[name]) < target else "missed"))
        print(f"{line} {mods} | {verdict} |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The installed package stands alone: from a wheel installed in a fresh virtual environment,
in an empty folder that holds a ``components/`` and a ``systems/`` folder of its own, the
README's commands run as printed.

Steps (each failure exits non-zero with what failed):

1. build the wheel (``pip wheel --no-deps``) from ``git archive HEAD`` of the repository (the
   committed tree, as a clone has it; a plain copy of the tree outside git), so no stale
   ``build/`` folder or uncommitted file can leak into it; or take the one given with
   ``--wheel``;
2. make a fresh virtual environment and give it lgraph's dependencies (the ``all`` extra) by
   linking the distributions already installed in the environment that runs this script (no
   download, and not ``--system-site-packages``, through which an editable lgraph would leak
   in); then ``pip install`` the wheel with ``--no-index`` and no pip configuration, so a
   dependency the wheel declares but the environment lacks fails instead of being fetched;
3. check that ``lgraph`` is imported from that environment's site-packages;
4. in an empty folder with ``components/__init__.py`` and ``systems/__init__.py``, run the
   README's first command as printed (its install line's commands after ``pip install``), and
   each ``lgraph example NAME`` its other shell blocks print, so that a wheel without the
   shipped examples fails; ``--all-blocks`` runs every shell block of the README not marked
   ``docs-test: skip`` (``tests/test_docs.py`` runs them from the editable install).

Run with the Python of an environment where lgraph's dependencies are installed (``.ci/run``
does): ``python .ci/wheel_check.py [--wheel FILE] [--keep] [--all-blocks]``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXTRAS = {"all"}
_IGNORE = shutil.ignore_patterns(".git", ".venv*", "build", "dist", "*.egg-info", "__pycache__",
                                 ".pytest_cache", ".ruff_cache", ".hypothesis")
_SKIP = re.compile(r"^<!--\s*docs-test:\s*skip\b")


#: The README main job from Python: derive the prebuilt servo, simulate it, and check that
#: the user's own ``components``/``systems`` folders are what ``import components`` gives.
PYTHON_MAIN_JOB = """
import components, systems, lgraph
from lgraph.systems.servo import symbolic_equations
from lgraph.systems.servo.system import SERVO
assert 'site-packages' not in components.__file__, components.__file__
assert 'site-packages' not in systems.__file__, systems.__file__
eqs = symbolic_equations()
settings = {'M_L': 250.0, 'theta_deg': 45.0}
model = lgraph.compile(eqs, SERVO.values(settings))
nom = SERVO.nominal_point(settings)
op = lgraph.trim(model, nom.inputs, fix=nom.fix, solve_for=nom.solve_for, guess=nom.guess)
res = lgraph.simulate(model, (0, 0.01), x0=op.x, inputs=op.u)
assert len(eqs.states) == 10 and abs(res.t[-1] - 0.01) < 1e-12
print('python main job ok:', len(eqs.states), 'states, i_sv =', op.u['i_sv'])
"""


def fail(msg: str) -> None:
    print(f"wheel check FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        fail(f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stdout[-3000:]}"
             f"\n{r.stderr[-3000:]}")
    return r


def build_wheel(work: Path) -> Path:
    src = work / "src"
    if (ROOT / ".git").exists():  # what a clone holds: the committed tree (git archive HEAD)
        src.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "HEAD"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    else:
        shutil.copytree(ROOT, src, ignore=_IGNORE)
    run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(work / "dist"),
         str(src)])
    wheels = list((work / "dist").glob("lgraph_dynamics-*.whl"))
    if len(wheels) != 1:
        fail(f"expected one lgraph wheel, got {wheels}")
    return wheels[0]


def _requirements(dist: metadata.Distribution, extras: set[str]) -> list[tuple[str, set[str]]]:
    """(name, extras) of the requirements of ``dist`` that apply with ``extras``."""
    out = []
    for req in dist.requires or []:
        spec, _, marker = req.partition(";")
        m = re.match(r"\s*([A-Za-z0-9._-]+)\s*(?:\[([^\]]*)\])?", spec)
        if not m:
            continue
        wanted = re.findall(r"extra\s*==\s*['\"]([^'\"]+)['\"]", marker)
        if wanted and not set(wanted) & extras:
            continue
        out.append((m.group(1), {e.strip() for e in (m.group(2) or "").split(",") if e.strip()}))
    return out


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def dependency_closure(wheel_dist: metadata.Distribution) -> list[metadata.Distribution]:
    """The installed distributions lgraph (with :data:`EXTRAS`) needs, lgraph itself excluded.

    A requirement whose distribution is not installed here is left to the install step (which
    then fails: nothing is downloaded), unless an environment marker excludes it."""
    installed = {_norm(d.metadata["Name"]): d for d in metadata.distributions()}
    own = _norm(wheel_dist.metadata["Name"])  # lgraph-dynamics: the `all` extra names it too
    todo, seen, out = [(own, set(EXTRAS))], set(), []
    while todo:
        name, extras = todo.pop()
        key = (_norm(name), frozenset(extras))
        if key in seen:
            continue
        seen.add(key)
        dist = wheel_dist if _norm(name) == own else installed.get(_norm(name))
        if dist is None:
            continue
        if _norm(name) != own and dist not in out:
            out.append(dist)
        todo += _requirements(dist, extras)
    return out


def link_dependencies(dists: list[metadata.Distribution], site: Path) -> None:
    """Symlink every top-level file and folder of each distribution into ``site``."""
    for dist in dists:
        base = Path(dist.locate_file(""))
        tops = {Path(f).parts[0] for f in dist.files or [] if Path(f).parts
                and Path(f).parts[0] != ".."}
        for top in sorted(tops):
            target, link = base / top, site / top
            if top.endswith(".pth") or top.startswith("__editable__"):
                continue  # never run another environment's start-up hooks
            if target.exists() and not link.exists():
                link.symlink_to(target, target_is_directory=target.is_dir())


def readme_commands(*, every: bool = False) -> list[str]:
    """The README's first command as printed (the install line's commands after its ``pip
    install``), then each ``lgraph example NAME`` the other shell blocks print (the shipped
    files they need) or, with ``every``, every other shell block not marked as skipped (those
    run from the editable install in ``tests/test_docs.py`` too)."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        if m.group(1) in ("sh", "bash", "shell"):
            blocks.append(("\n".join(lines[i + 1:j]), bool(i and _SKIP.match(lines[i - 1]))))
        i = j + 1
    if not blocks:
        fail("README.md has no shell block")
    first, _ = blocks[0]
    parts = [p.strip() for p in first.split("&&")]
    installs = [k for k, p in enumerate(parts) if p.startswith("pip install")]
    if not installs or installs[0] == len(parts) - 1:
        fail(f"README.md's first command has no 'pip install' followed by commands: {first!r}")
    out = [" && ".join(parts[installs[0] + 1:])]
    rest = [code for code, skip in blocks[1:] if not skip]
    if every:
        return out + rest
    # the shipped files the other blocks need: each `lgraph example NAME` they print
    names = sorted({m for code in rest for m in re.findall(r"lgraph example (\w+)", code)})
    return out + [f"lgraph example {n}" for n in names]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wheel", type=Path, help="check this wheel instead of building one")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    ap.add_argument("--all-blocks", action="store_true",
                    help="run every shell block of the README, not only the first command and "
                         "its examples (slower)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="lgraph-wheel-check-"))
    try:
        wheel = args.wheel.resolve() if args.wheel else build_wheel(work)
        t_build = time.perf_counter()
        venv = work / "venv"
        # without pip of its own (ensurepip takes ~10 s): this environment's pip installs into
        # it with --python (pip >= 22.3), else the venv gets its own pip
        pip_here = tuple(int(x) for x in metadata.version("pip").split(".")[:2]) >= (22, 3)
        run([sys.executable, "-m", "venv", *(["--without-pip"] if pip_here else []), str(venv)])
        py = venv / "bin" / "python"
        pip = ([sys.executable, "-m", "pip", "--python", str(py)] if pip_here
               else [str(py), "-m", "pip"])
        site = Path(run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                         "['purelib'])"]).stdout.strip())
        wheel_dist = next(iter(metadata.distributions(path=[str(_unpack_metadata(wheel,
                                                                                  work))])))
        link_dependencies(dependency_closure(wheel_dist), site)
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PIP_", "PYTHON"))}
        env.update(PIP_CONFIG_FILE=os.devnull, PIP_DISABLE_PIP_VERSION_CHECK="1",
                   PIP_NO_INDEX="1", MPLBACKEND="Agg")
        run([*pip, "install", "--quiet", "--no-index", f"{wheel}[{','.join(sorted(EXTRAS))}]"],
            env=env)
        folder = work / "empty"
        for own in ("components", "systems"):
            (folder / own).mkdir(parents=True)
            (folder / own / "__init__.py").write_text("# a user's own package\n")
        tops = sorted(p.name for p in site.iterdir() if p.is_dir()
                      and (p / "__init__.py").exists() and not p.name.startswith("_"))
        own = {str(p.relative_to(site)) for p in site.glob("*/__init__.py")}
        if "lgraph/__init__.py" not in own or any(t in tops for t in ("components", "systems")):
            fail(f"the wheel must install one top-level package, lgraph; site-packages has "
                 f"{tops}")
        where = run([str(py), "-c", "import lgraph, lgraph.components, lgraph.systems; "
                     "print(lgraph.__file__); print(lgraph.components.__file__); "
                     "print(lgraph.systems.__file__)"],
                    env=env, cwd=folder).stdout.split()
        if not all(Path(w).resolve().is_relative_to(site.resolve()) for w in where):
            fail(f"lgraph is not imported from the fresh environment ({site}): {where}")
        # the main job from Python, in the folder with its own components/ and systems/
        run([str(py), "-c", PYTHON_MAIN_JOB], env=env, cwd=folder)
        t_install = time.perf_counter()
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        env["VIRTUAL_ENV"] = str(venv)
        for cmd in readme_commands(every=args.all_blocks):
            r = subprocess.run(["bash", "-euo", "pipefail", "-c", cmd], cwd=folder, env=env,
                               capture_output=True, text=True, timeout=600)
            if r.returncode != 0:
                fail(f"README command exited {r.returncode} (wheel {wheel.name}, folder with "
                     f"its own components/ and systems/):\n{cmd}\n{r.stderr[-4000:]}")
        t_end = time.perf_counter()
        print(f"wheel check passed: {wheel.name}; build {t_build - t0:.1f} s, install "
              f"{t_install - t_build:.1f} s, README commands {t_end - t_install:.1f} s")
    finally:
        if args.keep:
            print(f"kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


def _unpack_metadata(wheel: Path, work: Path) -> Path:
    """The wheel's ``.dist-info`` folder, unpacked (its requirements and extras)."""
    import zipfile

    out = work / "wheel-metadata"
    with zipfile.ZipFile(wheel) as z:
        for n in z.namelist():
            if n.split("/")[0].endswith(".dist-info"):
                z.extract(n, out)
    return out


if __name__ == "__main__":
    main()

"""Benchmark: what a workflow job costs before it computes, for two versions of the code.

A job of the DAG is a Python process of its own (Snakemake's ``script:``): the interpreter
starts, Snakemake's preamble unpickles the job, the adapter imports what it uses, and
``flynn.jobrun.rulekit.run_rule`` checks the numerical environment, writes the provenance sidecars
and, for a tracked job, its MLflow run. For ``--before REF`` (a commit, checked out in a
temporary clone) and for this working tree, each measured ``--repeats`` times in fresh
processes with a job's environment (portable pins, ``MUJOCO_GL=egl``):

1. **A no-op job**: a one-rule Snakefile whose script goes through ``run_rule`` with a body
   that writes its one output and nothing else. Snakemake writes the job's script once (kept
   with ``--skip-script-cleanup``); the script is then run as Snakemake runs it, and its wall
   and CPU time are taken. The target: under 1.5 s.
2. **Each rule's imports**: Python's start, Snakemake's preamble and the top-level imports of
   each adapter in ``workflow/scripts`` (parsed from the version's own adapters).
3. **The render context**: an evaluation's first environment step with eyes (the GL context,
   MuJoCo's render context, the first frame) after its imports.
4. **MLflow**: importing it, and importing it plus writing one run to a new SQLite store (the
   first tracked job of a run creates its schema) and to an existing one (every later job).

    python benchmarks/job_startup.py [--before REF] [--repeats 5] [--json OUT]

Medians; the ratios are before / after within this run, the seconds are this machine's.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The commit before the jobs' start-up was cut (lazy imports, no MLflow in evaluation jobs).
DEFAULT_BEFORE = "896cf8f"
# What Snakemake's preamble imports in every job's process (snakemake.script).
PREAMBLE = "\n".join(
    (
        "import pickle",
        "from snakemake.logging import logger",
        "from snakemake.iocontainers import Snakemake",
    )
)
NOOP_SNAKEFILE = """\
import flynn.numerics

flynn.numerics.apply("portable")


rule noop:
    output:
        "out/noop.txt",
    log:
        "logs/noop.log",
    params:
        config={"preset": "benchmark", "reproducibility": "portable"},
    script:
        "noop.py"
"""
NOOP_SCRIPT = """\
from pathlib import Path

from flynn.jobrun.rulekit import run_rule


def body(job):
    Path(job.output[0]).write_text("no work\\n")


run_rule(snakemake, body)
"""
RENDER_CHILD = """\
import sys, time
import numpy as np
from flynn.env.robot_env import NavigationEnv
started = time.perf_counter()
env = NavigationEnv()
env.reset(seed=0)
env.step(np.zeros(2, dtype=np.float32))
print(time.perf_counter() - started)
"""
MLFLOW_WRITE_CHILD = """\
import logging, sys
from flynn import tracking
target = tracking.TrackingTarget(f"sqlite:///{sys.argv[1]}/mlflow.db", "flynn/benchmark")
recorder = tracking.RunRecorder()
recorder.log_params({"a": 1})
recorder.log_metrics({"success_rate": 0.5})
outcome = tracking.flush(target, "benchmark", recorder, logging.getLogger("benchmark"))
assert outcome.run_id, outcome.error
"""


def job_environment(src: Path) -> dict[str, str]:
    """A job's environment (portable pins) with ``src`` first on the module path."""
    from flynn import numerics

    environ = dict(os.environ)
    environ.setdefault("MUJOCO_GL", "egl")
    numerics.apply("portable", environ)
    environ["PYTHONPATH"] = str(src)
    return environ


def timed(command: list[str], environ: dict[str, str], cwd: Path, repeats: int) -> dict:
    """Median wall and CPU seconds (the child's user + system) of ``command`` over ``repeats``
    fresh processes."""
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        subprocess.run(command, env=environ, cwd=cwd, check=True, capture_output=True)
        walls.append(time.perf_counter() - started)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return {"wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus), "all": walls}


def adapter_imports(script: Path) -> str:
    """The top-level import statements of an adapter, as source."""
    tree = ast.parse(script.read_text())
    nodes = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))]
    return "\n".join(ast.unparse(node) for node in nodes)


def noop_job(root: Path, environ: dict[str, str], repeats: int, work: Path) -> dict:
    """The no-op job's wall and CPU seconds, run as Snakemake runs its script."""
    work.mkdir(parents=True)
    (work / "Snakefile").write_text(NOOP_SNAKEFILE)
    (work / "noop.py").write_text(NOOP_SCRIPT)
    snakemake = [sys.executable, "-m", "snakemake", "--cores", "1", "--skip-script-cleanup"]
    subprocess.run([*snakemake, "--quiet"], env=environ, cwd=work, check=True, capture_output=True)
    scripts = sorted((work / ".snakemake" / "scripts").glob("*noop.py"))
    if not scripts:
        raise RuntimeError(f"Snakemake kept no job script under {work}/.snakemake/scripts")
    result = timed([sys.executable, str(scripts[-1])], environ, work, repeats)
    sidecar = work / "out" / "noop.txt.prov.json"
    if not sidecar.is_file():
        raise RuntimeError(f"the no-op job wrote no sidecar ({sidecar})")
    return result


def measure_version(root: Path, repeats: int, scratch: Path) -> dict:
    """Every fixed cost of the code at ``root``."""
    environ = job_environment(root / "src")
    result: dict = {
        "python": timed([sys.executable, "-c", "pass"], environ, root, repeats),
        "preamble": timed([sys.executable, "-c", PREAMBLE], environ, root, repeats),
        "noop_job": noop_job(root, environ, repeats, scratch / "noop"),
        "render_context_s": statistics.median(
            float(
                subprocess.run(
                    [sys.executable, "-c", RENDER_CHILD],
                    env=environ,
                    cwd=root,
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout.split()[-1]
            )
            for _ in range(repeats)
        ),
        "rules": {},
    }
    for script in sorted((root / "workflow" / "scripts").glob("*.py")):
        code = f"{PREAMBLE}\n{adapter_imports(script)}"
        result["rules"][script.stem] = timed([sys.executable, "-c", code], environ, root, repeats)
    return result


def measure_mlflow(repeats: int, scratch: Path) -> dict:
    """MLflow's import; its import plus one run written to a new SQLite store (which creates
    the schema: the first tracked job of a run) and to that store again (every later job)."""
    environ = job_environment(ROOT / "src")
    first, later = [], []
    for attempt in range(repeats):
        store = scratch / f"store{attempt}"
        store.mkdir(parents=True)
        command = [sys.executable, "-c", MLFLOW_WRITE_CHILD, str(store)]
        first.append(timed(command, environ, ROOT, 1)["wall_s"])
        later.append(timed(command, environ, ROOT, 1)["wall_s"])
    return {
        "import": timed([sys.executable, "-c", "import mlflow"], environ, ROOT, repeats),
        "import_and_first_write_wall_s": statistics.median(first),
        "import_and_write_wall_s": statistics.median(later),
    }


def checkout(ref: str, folder: Path) -> Path:
    """A clone of this repository at ``ref`` in ``folder`` (a real checkout: the sidecars'
    git query costs what it costs in a run)."""
    subprocess.run(["git", "clone", "-q", "--shared", str(ROOT), str(folder)], check=True)
    subprocess.run(["git", "-C", str(folder), "checkout", "-q", ref], check=True)
    return folder


def report(before: dict, after: dict, mlflow: dict, ref: str) -> None:
    def row(name: str, old: float, new: float) -> None:
        print(f"{name:<34} {old:8.3f} {new:8.3f} {old / new:6.2f}x")

    print(f"{'fixed cost (median wall s)':<34} {ref:>8} {'now':>8} {'ratio':>7}")
    row("python -c pass", before["python"]["wall_s"], after["python"]["wall_s"])
    row("+ Snakemake's preamble", before["preamble"]["wall_s"], after["preamble"]["wall_s"])
    row("no-op job (wall)", before["noop_job"]["wall_s"], after["noop_job"]["wall_s"])
    row("no-op job (CPU)", before["noop_job"]["cpu_s"], after["noop_job"]["cpu_s"])
    row("render context + first frame", before["render_context_s"], after["render_context_s"])
    for rule in sorted(set(before["rules"]) | set(after["rules"])):
        old, new = before["rules"].get(rule), after["rules"].get(rule)
        if old and new:
            row(f"imports: {rule}", old["wall_s"], new["wall_s"])
    print(f"import mlflow: {mlflow['import']['wall_s']:.3f} s")
    print(
        f"import mlflow + one run to a new SQLite store: "
        f"{mlflow['import_and_first_write_wall_s']:.3f} s, to an existing one: "
        f"{mlflow['import_and_write_wall_s']:.3f} s"
    )
    verdict = "met" if after["noop_job"]["wall_s"] < 1.5 else "NOT met"
    print(f"target (no-op job < 1.5 s): {verdict}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default=DEFAULT_BEFORE, help="the commit to compare with")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)
    scratch = Path(tempfile.mkdtemp(prefix="flynn-startup-"))
    try:
        old_root = checkout(args.before, scratch / "before")
        before = measure_version(old_root, args.repeats, scratch / "before-work")
        after = measure_version(ROOT, args.repeats, scratch / "after-work")
        mlflow = measure_mlflow(args.repeats, scratch / "mlflow")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    result = {
        "before": args.before,
        "cpu": _cpu_model(),
        "repeats": args.repeats,
        "versions": {"before": before, "after": after},
        "mlflow": mlflow,
    }
    report(before, after, mlflow, args.before)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


def _cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


if __name__ == "__main__":
    sys.exit(main())

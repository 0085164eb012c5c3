"""Planted-bug (mutation) testing of quadbug_mj's core modules with cosmic-ray.

Each mutant is one small edit of one core module (an operator, a comparison, a
number, a condition, a loop, a constant ``True``/``False``); the module's tests
run against it, and a mutant the tests still pass is a *survivor*: a bug of
that shape would go unnoticed. The score of a module is killed / (killed +
survived); a mutant that times out counts as killed (a hang is noticed).

Why cosmic-ray: it mutates the source files on disk and runs a test command
per mutant, so it works on the numba kernels (mutmut 3 instruments Python
functions through trampolines and skips decorated ones, which would leave
``_kernels.py`` and the ``lru_cache``'d look-up tables unmutated); it keeps
every session in a SQLite file, so an interrupted run resumes where it stopped;
and its operators are plain AST rewrites that can be filtered by name.

What runs
---------
* ``MODULES`` below maps each core module to the tests that guard it (the
  fast, targeted part of the suite; the whole suite per mutant would take
  days on two cores).
* ``OPERATORS_EXCLUDED`` removes operator families whose mutants are almost
  all trivially killed or meaningless here (bit operators, ``**``, ``%``,
  ``//``, ``a + b`` -> ``a * b``, ``<`` -> ``is``, variable swaps, decorator
  removal); what is left is the set of plausible slips: ``+``/``-``,
  ``*``/``/``, off-by-one comparisons, negated conditions, ``and``/``or``,
  numbers +-1, constants, loops skipped, ``break``/``continue``, exceptions.
* Lines marked ``# pragma: no mutate`` are skipped (cosmic-ray's pragma
  filter); each such mark says why the mutant would be equivalent.
* ``--sample N`` flies a seeded random sample of N mutants a module (the
  default, 60: a killed fraction measured on 60 mutants has a 95 % interval of
  about +-7 points at 90 %; the table prints it), ``--all`` every mutant.

The kernels are compiled with ``NUMBA_BOUNDSCHECK=1`` in the mutation runs (an
index past an array's end raises, as in numpy, instead of reading or writing
beyond it unseen); the project's own runs keep numba's default (no checks).

Every worker runs in its own copy of the tracked tree under ``.mutation/``
(the working tree is never edited), with its own numba cache. Results go to
``.mutation/<module>.sqlite`` (resumable: the same command continues) and
``.mutation/report.md`` (scores and every survivor with its diff).

Usage::

    python tools/mutation.py                      # every core module, 60 mutants each
    python tools/mutation.py planning/base.py control.py --all
    python tools/mutation.py --report             # print the table of the last run
    python tools/mutation.py --fresh --sample 120 # start the sessions again
    python tools/mutation.py control.py --rerun-survivors  # after new tests: only the survivors again
    python tools/mutation.py world.py --sample 90  # a larger sample grows an existing session
    python tools/mutation.py control.py --fresh --sample 20 --draw after-tests  # another sample

Exit status: 0 when every module scored at least ``--min-score`` (90 %), 1
when some did not, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import math
import os
import queue
import random
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / ".mutation"
PACKAGE = "quadbug_mj"

# Core module -> the tests that guard it. Paths relative to quadbug_mj/ and tests/.
# "not long" everywhere: the whole-scenario flights take minutes a mutant.
MODULES: dict[str, list[str]] = {
    # the scripted threshold tests first: they kill most planner mutants in a second
    "planning/base.py": ["test_base_tables.py", "test_invariants.py", "test_tight_places.py", "test_planning.py",
                         "test_verdicts.py"],
    "planning/settings.py": ["test_base_tables.py", "test_planning.py"],
    "planning/memory.py": ["test_base_tables.py", "test_invariants.py", "test_planning.py", "test_verdicts.py"],
    "planning/motion.py": ["test_base_tables.py", "test_invariants.py", "test_tight_places.py", "test_planning.py",
                           "test_verdicts.py"],
    "planning/follow.py": ["test_base_tables.py", "test_fan_geometry.py", "test_invariants.py", "test_tight_places.py",
                           "test_planning.py", "test_verdicts.py"],
    "planning/bug2.py": ["test_invariants.py", "test_tight_places.py", "test_planning.py"],
    "planning/online_bug2.py": ["test_invariants.py", "test_tight_places.py", "test_planning.py"],
    "planning/bug1.py": ["test_bug_family.py", "test_invariants.py"],
    "planning/com.py": ["test_bug_family.py", "test_invariants.py"],
    "planning/alg.py": ["test_bug_family.py", "test_invariants.py"],
    "planning/distbug.py": ["test_bug_family.py", "test_invariants.py"],
    "planning/tangent_bug.py": ["test_bug_family.py", "test_invariants.py"],
    "planning/visbug.py": ["test_bug_family.py", "test_invariants.py"],
    "campaigns/comparison.py": ["test_comparison.py"],
    "planning/scan.py": ["test_invariants.py", "test_planning.py"],
    "control/pfc.py": ["test_control_weights.py", "test_control_limits.py", "test_control.py"],
    "sim/_kernels.py": ["test_kernels.py", "test_model_edges.py", "test_contacts.py", "test_dynamics.py",
                        "test_world.py", "test_control.py"],
    "control/_kernels.py": ["test_kernels.py", "test_control_weights.py", "test_control_limits.py", "test_control.py"],
    "sim/dynamics.py": ["test_model_edges.py", "test_dynamics.py", "test_control_weights.py"],
    "sim/world.py": ["test_world.py", "test_contacts.py", "test_world_build.py"],
    "sim/plant.py": ["test_contacts.py", "test_plant.py", "test_world.py", "test_flight.py", "test_dynamics.py"],
    "mission/flight.py": ["test_outcomes.py", "test_flight.py", "test_result_files.py"],
    "mission/assembly.py": ["test_outcomes.py", "test_mission.py"],
    "maps/generators/truth.py": ["test_generators.py", "test_indoor_maps.py"],
    "maps/generators/indoor.py": ["test_indoor_maps.py", "test_generators.py"],
    "campaigns/summary.py": ["test_campaign_folder.py", "test_campaigns.py"],
    "campaigns/grid.py": ["test_plugins.py", "test_campaign_inputs.py", "test_campaign_folder.py", "test_campaigns.py"],
    "campaigns/store.py": ["test_campaign_folder.py", "test_campaigns.py"],
    "campaigns/execute.py": ["test_campaign_folder.py", "test_campaigns.py"],
    "cli/report.py": ["test_campaign_folder.py"],
    "cli/sweep.py": ["test_campaign_folder.py", "test_campaign_inputs.py", "test_campaigns.py"],
    "sim/sensing.py": ["test_sensing_kernels.py", "test_sensing.py", "test_sensing_cones.py", "test_world.py", "test_composition.py"],
    "cli/fly.py": ["test_cli_exits.py", "test_cli.py", "test_render_jobs.py"],
    # what the later rounds added on top of the core: the constrained controller, its
    # QP and kernels, the wind
    "control/constrained/controller.py": ["test_constrained.py", "test_control_limits.py"],
    "control/constrained/qp.py": ["test_constrained.py"],
    "control/constrained/_qp_kernels.py": ["test_constrained.py"],
    "disturbances/wind.py": ["test_disturbances.py", "test_faithful_world.py"],
    # the open platform: the planner protocol and plug-ins, the environments
    "planning/protocol.py": ["test_plugins.py"],
    "mission/reference.py": ["test_plugins.py", "test_envs.py", "test_first_flight.py", "test_hardening.py",
                             "test_result_files.py", "test_constrained.py", "test_mission.py"],
    "envs/task.py": ["test_envs.py"],
    "envs/gymnasium_env.py": ["test_envs.py"],
    "envs/dm.py": ["test_envs.py"],
    "envs/policies.py": ["test_envs.py"],
    # the modules the hand-planted bugs of the test-strength work slipped through
    "estimation/__init__.py": ["test_disturbances.py", "test_disturbed_flights.py"],
    "disturbances/sensors.py": ["test_disturbances.py", "test_faithful_world.py", "test_result_files.py"],
    "sim/ir_ring.py": ["test_sensing_cones.py", "test_world_build.py", "test_composition.py"],
    "maps/clearance.py": ["test_hardening.py"],
    # the faithful real world: the measured drag, the error-state filter, the named worlds
    "disturbances/drag.py": ["test_faithful_world.py", "test_disturbed_flights.py"],
    "estimation/eskf.py": ["test_faithful_world.py"],
    "disturbances/settings.py": ["test_disturbances.py", "test_faithful_world.py", "test_disturbed_flights.py"],
    "disturbances/__init__.py": ["test_faithful_world.py", "test_disturbances.py", "test_disturbed_flights.py",
                                 "test_result_files.py"],
    # the map files, their meshes and the paper's tables
    "maps/loading.py": ["test_maps.py", "test_hardening.py", "test_meshes.py"],
    "maps/meshes/validation.py": ["test_meshes.py"],
    "outputs/tables.py": ["test_outputs.py"],
}

OPERATORS_EXCLUDED = [
    r"core/ReplaceBinaryOperator_.*_(FloorDiv|Mod|Pow|RShift|LShift|BitOr|BitAnd|BitXor)$",
    r"core/ReplaceBinaryOperator_(FloorDiv|Mod|Pow|RShift|LShift|BitOr|BitAnd|BitXor)_.*",
    r"core/ReplaceBinaryOperator_(Add_Mul|Add_Div|Sub_Mul|Sub_Div|Mul_Add|Mul_Sub|Div_Add|Div_Sub)$",
    r"core/ReplaceComparisonOperator_.*_(Is|IsNot)$",
    r"core/ReplaceComparisonOperator_(Is|IsNot)_(Lt|LtE|Gt|GtE|Eq|NotEq)$",
    # a flipped comparison (< to >) is the negation's cousin, already covered by AddNot;
    # keep the off-by-one (< to <=) and the (in)equality swaps
    r"core/ReplaceComparisonOperator_(Lt_Gt|Lt_GtE|LtE_Gt|LtE_GtE|Gt_Lt|Gt_LtE|GtE_Lt|GtE_LtE)$",
    r"core/ReplaceComparisonOperator_(Eq_Lt|Eq_LtE|Eq_Gt|Eq_GtE|NotEq_Lt|NotEq_LtE|NotEq_Gt|NotEq_GtE)$",
    r"core/ReplaceComparisonOperator_(Lt_Eq|LtE_Eq|Gt_Eq|GtE_Eq)$",
    r"core/ReplaceUnaryOperator_.*_(Invert|Not)$",
    r"core/ReplaceUnaryOperator_(Invert|UAdd)_.*",
    r"core/VariableReplacer",
    r"core/VariableInserter",
    r"core/RemoveDecorator",
]

DEFAULT_SAMPLE = 60
#: ``--draw NAME``: another seeded sample of the same size (a fresh sample after new
#: tests is drawn with a new name; "" is the default draw)
DRAW = ""
DEFAULT_MIN_SCORE = 0.90


@dataclass
class Score:
    module: str
    generated: int
    killed: int
    survived: int
    incompetent: int
    pending: int
    survivors: list[tuple[str, str, int, str]]  # (operator, module path, line, diff)

    @property
    def tested(self) -> int:
        return self.killed + self.survived

    @property
    def score(self) -> float:
        return self.killed / self.tested if self.tested else math.nan

    def interval(self) -> tuple[float, float]:
        """Wilson 95 % interval of the killed fraction (binomial, z = 1.96)."""
        n = self.tested
        if n == 0:
            return (math.nan, math.nan)
        z = 1.959964
        p = self.score
        den = 1 + z * z / n
        mid = (p + z * z / (2 * n)) / den
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
        return (mid - half, mid + half)


def _slug(module: str) -> str:
    return module.replace("/", "__").removesuffix(".py")


def _python() -> str:
    return sys.executable


def _config_text(module: str, tests: list[str], timeout_s: float) -> str:
    test_paths = " ".join(f"tests/{t}" for t in tests if (ROOT / "tests" / t).exists())
    if not test_paths:
        raise SystemExit(f"mutation: no test file of {module} exists ({tests}); fix MODULES in {__file__}")
    command = (f"{_python()} -m pytest -x -q -p no:cacheprovider -p no:randomly -o addopts= "
               f"-m 'not long' {test_paths}")
    # TOML literal strings ('...') keep the regexes' backslashes as they are.
    excluded = ",\n  ".join(f"'{e}'" for e in OPERATORS_EXCLUDED)
    return (
        "[cosmic-ray]\n"
        f"module-path = \"{PACKAGE}/{module}\"\n"
        f"timeout = {timeout_s:.1f}\n"
        "excluded-modules = []\n"
        f"test-command = \"{command}\"\n"
        "[cosmic-ray.distributor]\n"
        "name = \"local\"\n"
        "[cosmic-ray.filters.operators-filter]\n"
        f"exclude-operators = [\n  {excluded},\n]\n"
    )


def _copy_tree(dest: Path) -> None:
    """Copy the files git tracks (and untracked, not ignored ones) into dest."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split("\n")
    if dest.exists():
        shutil.rmtree(dest)
    for rel in files:
        if not rel or rel.startswith(".mutation/"):
            continue
        src = ROOT / rel
        if not src.is_file():
            continue
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)


def _env(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy)
    env["NUMBA_CACHE_DIR"] = str(copy / ".numba-cache")
    # Compiled kernels do not check indices: a loop planted one past an array's
    # end (range(4) -> range(5)) writes beyond it silently and no test can see
    # it. With bounds checks it raises IndexError, as numpy code would.
    env["NUMBA_BOUNDSCHECK"] = "1"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("MUJOCO_GL", "egl")
    env["HYPOTHESIS_PROFILE"] = env.get("HYPOTHESIS_PROFILE", "ci")
    return env


def _run(cmd: list[str], cwd: Path, env: dict[str, str], log) -> int:
    proc = subprocess.run(cmd, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT)
    return proc.returncode


def _baseline_s(module: str, copy: Path, log) -> float:
    """Time the module's tests once on the unmutated copy; fail if they fail."""
    t0 = time.perf_counter()
    tests = [f"tests/{t}" for t in MODULES[module] if (copy / "tests" / t).exists()]
    rc = _run([_python(), "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
               "-m", "not long", *tests], copy, _env(copy), log)
    if rc != 0:
        raise RuntimeError(f"the tests of {module} fail before any mutation (see {log.name})")
    return time.perf_counter() - t0


def _forget_survivors(module: str, copy: Path, log) -> None:
    """Make the module's survivors pending again (the killed stay killed: tests
    only grow), then skip those now on a ``# pragma: no mutate`` line."""
    from cosmic_ray.work_db import WorkDB, WorkResultStorage, use_db
    from cosmic_ray.work_item import TestOutcome

    db = WORK / f"{_slug(module)}.sqlite"
    with use_db(str(db), WorkDB.Mode.open) as wdb:
        with wdb._session_maker.begin() as session:
            n = (session.query(WorkResultStorage)
                 .filter(WorkResultStorage.test_outcome == TestOutcome.SURVIVED)
                 .delete(synchronize_session=False))
    print(f"mutation: {module}: {n} survivor(s) to run again", flush=True)
    cmd = shutil.which("cr-filter-pragma") or "cr-filter-pragma"
    if _run([cmd, str(db)], copy, _env(copy), log) != 0:
        raise RuntimeError(f"cr-filter-pragma failed for {module} (see {log.name})")


def _grow_sample(module: str, sample: int, copy: Path, log) -> None:
    """On an existing session, a larger ``--sample`` adds mutants (seeded) to the
    ones already drawn; a smaller one changes nothing (results are kept)."""
    from cosmic_ray.work_db import WorkDB, WorkResultStorage, use_db
    from cosmic_ray.work_item import WorkerOutcome

    db = WORK / f"{_slug(module)}.sqlite"
    with use_db(str(db), WorkDB.Mode.open) as wdb:
        results = dict(wdb.results)
        # drawn so far: run or waiting (skipped ones were filtered, pragma'd or not drawn)
        drawn = sum(1 for r in results.values() if r.worker_outcome != WorkerOutcome.SKIPPED)
        drawn += len(wdb.pending_work_items)
        spare = sorted(j for j, r in results.items()
                       if r.worker_outcome == WorkerOutcome.SKIPPED and r.output == "not in the sample")
        extra = min(sample - drawn, len(spare))
        if extra <= 0:
            return
        rng = random.Random(f"quadbug-mutation:{module}:grow:{drawn}")
        chosen = rng.sample(spare, extra)
        with wdb._session_maker.begin() as session:
            (session.query(WorkResultStorage).filter(WorkResultStorage.job_id.in_(chosen))
             .delete(synchronize_session=False))
    print(f"mutation: {module}: sample grown by {extra} to {drawn + extra}", flush=True)
    cmd = shutil.which("cr-filter-pragma") or "cr-filter-pragma"
    if _run([cmd, str(db)], copy, _env(copy), log) != 0:
        raise RuntimeError(f"cr-filter-pragma failed for {module} (see {log.name})")


def _prepare(module: str, sample: int | None, fresh: bool, copy: Path, log,
             rerun_survivors: bool = False, grow_sample: bool = False) -> Path:
    """Create (or reuse) the module's session: init, filters, sample."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    db = WORK / f"{_slug(module)}.sqlite"
    cfg = WORK / f"{_slug(module)}.toml"
    if db.exists() and (fresh or db.stat().st_size == 0):
        db.unlink()  # an empty file is no session (sqlite3.connect() on a missing one makes it)
    if db.exists():
        if grow_sample and sample is not None:
            _grow_sample(module, sample, copy, log)
        if rerun_survivors:
            # the tests may have changed: check they still pass unmutated, and run
            # the survivors with today's test list (MODULES) and timeout
            baseline = _baseline_s(module, copy, log)
            cfg.write_text(_config_text(module, MODULES[module], 10.0 * baseline + 30.0))
            _forget_survivors(module, copy, log)
        return db
    baseline = _baseline_s(module, copy, log)
    # A mutant may slow the tests (a loop run longer); ten times the clean run
    # plus the numba compile of a mutated kernel (~10 s) before calling it a hang.
    cfg.write_text(_config_text(module, MODULES[module], 10.0 * baseline + 30.0))
    env = _env(copy)
    for cmd in (["cosmic-ray", "init", str(cfg), str(db)],
                ["cr-filter-operators", str(db), str(cfg)],
                ["cr-filter-pragma", str(db)]):
        if _run([shutil.which(cmd[0]) or cmd[0], *cmd[1:]], copy, env, log) != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed for {module} (see {log.name})")
    if sample is not None:
        with use_db(str(db), WorkDB.Mode.open) as wdb:
            pending = sorted(wdb.pending_work_items,
                             key=lambda w: (w.mutations[0].start_pos, w.mutations[0].operator_name,
                                            w.mutations[0].occurrence))
            rng = random.Random(f"quadbug-mutation:{module}" + (f":{DRAW}" if DRAW else ""))
            keep = set(w.job_id for w in rng.sample(pending, min(sample, len(pending))))
            for w in pending:
                if w.job_id not in keep:
                    wdb.set_result(w.job_id, WorkResult(output="not in the sample",
                                                         worker_outcome=WorkerOutcome.SKIPPED))
    return db


def score_of(module: str) -> Score:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    db = WORK / f"{_slug(module)}.sqlite"
    killed = survived = incompetent = 0
    survivors = []
    with use_db(str(db), WorkDB.Mode.open) as wdb:
        items = {w.job_id: w for w in wdb.work_items}
        results = dict(wdb.results)
        generated = sum(1 for j in items if not (j in results and results[j].output == "Filtered operator"))
        for job, res in results.items():
            if res.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            if res.test_outcome == TestOutcome.SURVIVED:
                survived += 1
                m = items[job].mutations[0]
                survivors.append((m.operator_name, str(m.module_path), m.start_pos[0], res.diff or ""))
            elif res.test_outcome == TestOutcome.INCOMPETENT or res.worker_outcome in (
                    WorkerOutcome.EXCEPTION, WorkerOutcome.NO_TEST):
                incompetent += 1
            else:
                killed += 1
        pending = sum(1 for _ in wdb.pending_work_items)
    survivors.sort(key=lambda s: s[2])
    return Score(module, generated, killed, survived, incompetent, pending, survivors)


def _worker(index: int, jobs: "queue.Queue[str]", sample: int | None, fresh: bool,
            errors: list[str], rerun_survivors: bool = False, grow_sample: bool = False) -> None:
    copy = WORK / f"worker-{index}"
    _copy_tree(copy)
    env = _env(copy)
    while True:
        try:
            module = jobs.get_nowait()
        except queue.Empty:
            return
        log_path = WORK / f"{_slug(module)}.log"
        with open(log_path, "a") as log:
            try:
                db = _prepare(module, sample, fresh, copy, log, rerun_survivors, grow_sample)
                cfg = WORK / f"{_slug(module)}.toml"
                t0 = time.perf_counter()
                rc = _run([shutil.which("cosmic-ray") or "cosmic-ray", "exec", str(cfg), str(db)],
                          copy, env, log)
                # cosmic-ray restores each file after its mutant; make sure of it
                # before the next module runs in this copy.
                shutil.copy2(ROOT / PACKAGE / module, copy / PACKAGE / module)
                s = score_of(module)
                print(f"[worker {index}] {module}: {s.killed}/{s.tested} killed "
                      f"in {time.perf_counter() - t0:.0f} s (exit {rc})", flush=True)
            except Exception as exc:  # reported, the other modules go on
                errors.append(f"{module}: {exc}")
                print(f"[worker {index}] {module}: ERROR {exc}", flush=True)


def report(modules: list[str], min_score: float) -> tuple[str, bool]:
    lines = ["| module | generated | tested | killed | survived | incompetent | score | 95 % interval |",
             "|---|---|---|---|---|---|---|---|"]
    ok = True
    details = []
    total_k = total_t = 0
    for module in modules:
        db = WORK / f"{_slug(module)}.sqlite"
        if not db.exists() or db.stat().st_size == 0:
            lines.append(f"| {module} | (not run) | | | | | | |")
            ok = False
            continue
        s = score_of(module)
        lo, hi = s.interval()
        flag = "" if s.tested and s.score >= min_score and not s.pending else " **below**"
        if flag or s.pending:
            ok = False
        pend = f" ({s.pending} pending)" if s.pending else ""
        lines.append(f"| {module} | {s.generated} | {s.tested}{pend} | {s.killed} | {s.survived} | "
                     f"{s.incompetent} | {100 * s.score:.1f} %{flag} | {100 * lo:.0f}-{100 * hi:.0f} % |")
        total_k += s.killed
        total_t += s.tested
        for op, path, line, diff in s.survivors:
            details.append(f"### {path}:{line} {op}\n```diff\n{diff.strip()}\n```")
    if total_t:
        lines.append(f"| **all** | | {total_t} | {total_k} | {total_t - total_k} | | "
                     f"{100 * total_k / total_t:.1f} % | |")
    text = "\n".join(lines)
    if details:
        text += "\n\n## Survivors\n\n" + "\n\n".join(details)
    return text, ok


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("modules", nargs="*", help=f"core modules (default: all of {', '.join(MODULES)})")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--sample", type=int, default=None,
                   help=f"mutants a module, seeded random sample (default {DEFAULT_SAMPLE}); given "
                        "on an existing session, a larger value adds mutants to it")
    g.add_argument("--all", action="store_true", help="every mutant")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="parallel workers, each in its own copy (default: the cores)")
    p.add_argument("--fresh", action="store_true", help="discard earlier sessions of these modules")
    p.add_argument("--rerun-survivors", action="store_true",
                   help="run the survivors of earlier sessions again (after adding tests or "
                        "'# pragma: no mutate' marks); killed mutants keep their result")
    p.add_argument("--draw", default="", metavar="NAME",
                   help="draw another seeded sample (with --fresh): a fresh sample after new tests, e.g. "
                        "--draw after-tests; the default draw has no name")
    p.add_argument("--report", action="store_true", help="only print the table of the last run")
    p.add_argument("--min-score", type=float, default=DEFAULT_MIN_SCORE,
                   help="killed fraction each module must reach (default 0.9)")
    args = p.parse_args(argv)
    global DRAW
    DRAW = args.draw
    modules = args.modules or list(MODULES)
    unknown = [m for m in modules if m not in MODULES]
    if unknown:
        p.error(f"unknown module(s) {unknown}; core modules: {', '.join(MODULES)}")
    grow = args.sample is not None
    if args.sample is None:
        args.sample = DEFAULT_SAMPLE
    if not args.all and args.sample < 1:
        p.error(f"--sample must be >= 1, got {args.sample}")
    if args.workers < 1:
        p.error(f"--workers must be >= 1, got {args.workers}")
    if shutil.which("cosmic-ray") is None:
        print("mutation: cosmic-ray is not installed; pip install -e '.[mutation]'", file=sys.stderr)
        return 2
    WORK.mkdir(exist_ok=True)
    if not args.report:
        jobs: queue.Queue[str] = queue.Queue()
        for m in modules:
            jobs.put(m)
        errors: list[str] = []
        threads = [threading.Thread(target=_worker, args=(i, jobs, None if args.all else args.sample,
                                                          args.fresh, errors, args.rerun_survivors, grow))
                   for i in range(min(args.workers, len(modules)))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for e in errors:
            print(f"mutation: {e}", file=sys.stderr)
    text, ok = report(modules, args.min_score)
    (WORK / "report.md").write_text(text + "\n")
    print(text.split("\n\n## Survivors")[0])
    print(f"\nsurvivors with their diffs: {WORK / 'report.md'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

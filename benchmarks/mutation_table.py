"""Mutation testing of the numeric core: killed / survived per module (mutmut).

    nice -n 19 python benchmarks/mutation_table.py                 # every module below
    nice -n 19 python benchmarks/mutation_table.py metrics inertia # some of them
    python benchmarks/mutation_table.py --table                    # re-print the last results
    python benchmarks/mutation_table.py --survivors metrics        # list what survived
    python benchmarks/mutation_table.py --compare move-data        # before / after
    nice -n 19 python benchmarks/mutation_table.py --baseline move-data  # the tests of a commit
    nice -n 19 python benchmarks/mutation_table.py fusion --sample 120 --seed 22  # a sample
    nice -n 19 python benchmarks/mutation_table.py fusion --again  # survivors, new tests

Each module's mutants run against that module's own fast test files only (MODULES below,
those of them that exist), one mutmut project per module in ``.mutation/<module>/``
(git-ignored): a copy of rig/, of plugins/ as ``rig_plugins`` (the name the plug-ins are
installed and loaded under), of tests/, and of pyproject.toml with ``[tool.mutmut]``
narrowed to the module. mutmut keeps its results there, so a second run only tries
mutants it has no verdict for; ``--fresh`` starts over. The work tree itself is never
touched. ``--baseline REV`` runs the same mutants against the test files of git revision
REV (tests/ from ``git archive``, with today's tests/conftest.py for its hypothesis
profile), in ``.mutation/<module>@REV``: the table before new tests were written.
``--sample N --seed S`` tries only N of a module's mutants, drawn with the seed from the
sorted list of all of them (the same N and S always draw the same mutants); the others
stay "not run yet" in the table, and the killed share is that of the sample.

mutmut does not mutate decorated functions, so the numba kernels of rig.dynamics are out
of its reach: the probes in tests/mutation_probes.py cover them. Mutants that survive and
cannot be killed are listed with the reason in tests/mutation_equivalents.md; the table
counts them apart ("equivalent") and scores killed / (mutants - equivalent).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / ".mutation"
EQUIVALENTS = ROOT / "tests" / "mutation_equivalents.md"

_DEVICE_TESTS = ("tests/reference_devices_test.py", "tests/gyroscope_gimbal_test.py",
                 "tests/device_cases_test.py")
MODULES: dict[str, tuple[str, tuple[str, ...]]] = {
    # module: (source file in the mutmut copy, its fast test files)
    "kinematics": ("rig/kinematics.py", ("tests/kinematics_test.py",
                                         "tests/kinematics_cases_test.py")),
    "geometry": ("rig/geometry.py", ("tests/geometry_test.py",)),
    "inertia": ("rig/inertia.py", ("tests/inertia_test.py", "tests/dynamics_test.py")),
    "dynamics": ("rig/dynamics.py", ("tests/dynamics_test.py",)),
    "signals": ("rig/signals.py", ("tests/signals_test.py", "tests/signals_cases_test.py")),
    "transforms": ("rig/transforms.py", ("tests/transforms_test.py", "tests/severity_test.py",
                                         "tests/transforms_cases_test.py")),
    "metrics": ("rig/metrics.py", ("tests/metrics_test.py",)),
    "suppression": ("rig/suppression.py", ("tests/suppression_test.py",)),
    "imu_model": ("rig/imu_model.py", ("tests/imu_model_test.py",
                                       "tests/imu_model_cases_test.py")),
    "actuators": ("rig/actuators.py", ("tests/actuators_test.py", "tests/pid_reference_test.py",
                                       "tests/digital_drive_reference_test.py",
                                       "tests/drive_cases_test.py", "tests/backlash_test.py",
                                       "tests/backlash_cases_test.py")),
    "control": ("rig/control.py", ("tests/control_test.py", "tests/pid_reference_test.py",
                                   "tests/control_reference_test.py")),
    "fusion": ("rig/fusion.py", ("tests/fusion_test.py", "tests/fusion_roundtrip_test.py",
                             "tests/kalman_smoother_test.py")),
    "imu": ("rig/imu.py", ("tests/imu_test.py", "tests/imu_loader_cases_test.py")),
    "emulate": ("rig/emulate.py", ("tests/emulate_offline_test.py",)),
    "workspace": ("rig/workspace.py", ("tests/workspace_test.py",
                                       "tests/workspace_reference_test.py")),
    **{name: (f"rig_plugins/{name}.py", _DEVICE_TESTS)
       for name in ("viscous_damper", "tuned_absorber", "gyroscope", "active_wflc")},
}

# mutmut's exit-code verdicts, grouped as the table shows them
_STATUS = {1: "killed", 3: "killed", -24: "timeout", 24: "timeout", 0: "survived",
           5: "no tests", 33: "no tests", 34: "skipped", 35: "suspicious", 36: "timeout",
           37: "killed", -11: "killed", -9: "killed", 152: "timeout", 255: "timeout"}


def _folder(module: str, baseline: str | None) -> Path:
    return WORK / (f"{module}@{baseline}" if baseline else module)


def _project(module: str, fresh: bool, baseline: str | None) -> Path:
    """The module's mutmut project folder, created or refreshed from the work tree."""
    source, tests = MODULES[module]
    folder = _folder(module, baseline)
    if fresh and folder.exists():
        shutil.rmtree(folder)
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", ".hypothesis")
    for name, target in (("rig", "rig"), ("plugins", "rig_plugins"), ("tests", "tests")):
        if (folder / target).exists():
            shutil.rmtree(folder / target)
        shutil.copytree(ROOT / name, folder / target, ignore=ignore)
    if baseline:
        shutil.rmtree(folder / "tests")
        archive = subprocess.run(["git", "archive", baseline, "tests"], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
        shutil.copy2(ROOT / "tests" / "conftest.py", folder / "tests" / "conftest.py")
    settings = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    settings = {**settings, "source_paths": [str(Path(source).parent)],
                "only_mutate": [source],
                "pytest_add_cli_args_test_selection": [
                    name for name in tests if (folder / name).exists()]}
    lines = ["[tool.pytest.ini_options]", 'python_files = ["*_test.py", "test_*.py"]',
             "", "[tool.mutmut]"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in settings.items()]
    (folder / "pyproject.toml").write_text("\n".join(lines) + "\n")
    return folder


def _sample(module: str, folder: Path, size: int, seed: int, baseline: str | None,
            environment: dict[str, str]) -> list[str]:
    """``size`` of the module's mutant names drawn with ``seed``, those without a verdict.

    mutmut names its mutants when it generates them; a run asking for a name that matches
    none generates them all (and collects which tests reach which function) and stops."""
    if not verdicts(module, baseline):
        subprocess.call([shutil.which("mutmut") or "mutmut", "run", "no-such-mutant"],
                        cwd=folder, env=environment, stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL)
    found = verdicts(module, baseline)
    drawn = random.Random(seed).sample(sorted(found), min(size, len(found)))
    return sorted(name for name in drawn if found[name] == "not run")


def _run(module: str, fresh: bool, children: int, baseline: str | None,
         sample: int | None = None, seed: int = 0, again: bool = False) -> None:
    folder = _project(module, fresh, baseline)
    if not tomllib.loads((folder / "pyproject.toml").read_text())["tool"]["mutmut"][
            "pytest_add_cli_args_test_selection"]:
        print(f"{module}: none of its test files exist here; not run", file=sys.stderr)
        return
    environment = {**os.environ, "TREMOR_RIG_HYPOTHESIS_PROFILE": "mutation"}
    command = [shutil.which("mutmut") or "mutmut", "run", "--max-children", str(children)]
    if again:  # the survivors once more, against the test files as they are now
        names = survivors(module, baseline)
        if not names:
            return
        command += names
    elif sample is not None:
        names = _sample(module, folder, sample, seed, baseline, environment)
        if not names:
            return
        command += names
    meta = folder / "mutants" / (MODULES[module][0] + ".meta")
    earlier = json.loads(meta.read_text())["exit_code_by_key"] if again else {}
    log = folder / "mutmut.log"
    with log.open("w") as out:
        code = subprocess.call(command, cwd=folder, env=environment, stdout=out,
                               stderr=subprocess.STDOUT)
    if again:
        # a changed test selection makes mutmut forget every verdict; the ones not re-run
        # came from test files that are all still there, so they stand
        data = json.loads(meta.read_text())
        for name, exit_code in earlier.items():
            if name not in names and data["exit_code_by_key"].get(name) is None:
                data["exit_code_by_key"][name] = exit_code
        meta.write_text(json.dumps(data))
    if code != 0:
        tail = log.read_text().splitlines()[-15:]
        print(f"{module}: mutmut exited {code}; last lines of {log}:", *tail, sep="\n  ",
              file=sys.stderr)


def equivalents() -> dict[str, set[str]]:
    """Mutant names listed in tests/mutation_equivalents.md, per module (``### module``)."""
    found: dict[str, set[str]] = {}
    module = None
    for line in EQUIVALENTS.read_text().splitlines() if EQUIVALENTS.exists() else []:
        heading = re.match(r"###\s+(\w+)", line)
        if heading:
            module = heading.group(1)
            continue
        name = re.match(r"\s*[-*]\s+`([^`]+__mutmut_\d+)`", line)
        if name and module:
            found.setdefault(module, set()).add(name.group(1))
    return found


def verdicts(module: str, baseline: str | None = None) -> dict[str, str]:
    """Mutant name -> verdict, from the module's mutmut meta file (empty if never run)."""
    source, _ = MODULES[module]
    meta = _folder(module, baseline) / "mutants" / (source + ".meta")
    if not meta.exists():
        return {}
    for _ in range(20):  # mutmut rewrites the file as verdicts come in
        try:
            codes = json.loads(meta.read_text())["exit_code_by_key"]
            break
        except json.JSONDecodeError:
            time.sleep(0.1)
    else:
        return {}
    return {name: ("not run" if code is None else _STATUS.get(code, f"exit {code}"))
            for name, code in codes.items()}


def killed_share(module: str, baseline: str | None = None) -> float | None:
    """Killed (and timed-out) share of the non-equivalent mutants, %; None if never run."""
    found = verdicts(module, baseline)
    same = equivalents().get(module, set())
    scored = [verdict for name, verdict in found.items()
              if verdict != "not run" and not (verdict == "survived" and name in same)]
    if not scored:
        return None
    return 100.0 * sum(verdict in ("killed", "timeout") for verdict in scored) / len(scored)


def table(modules: list[str], baseline: str | None = None) -> str:
    listed = equivalents()
    rows = ["| module | mutants | killed | survived | equivalent | no tests | timeout | "
            "not run yet | killed % |", "|---|---|---|---|---|---|---|---|---|"]
    for module in modules:
        found = verdicts(module, baseline)
        if not found:
            rows.append(f"| {module} | not run | | | | | | | |")
            continue
        same = listed.get(module, set())
        count = {key: 0 for key in ("killed", "survived", "equivalent", "no tests", "timeout",
                                    "not run")}
        for name, verdict in found.items():
            if verdict == "survived" and name in same:
                verdict = "equivalent"
            key = verdict if verdict in count else "survived"
            count[key] += 1
        share = killed_share(module, baseline)
        rows.append(f"| {module} | {len(found)} | {count['killed']} | {count['survived']} | "
                    f"{count['equivalent']} | {count['no tests']} | {count['timeout']} | "
                    f"{count['not run']} | {'-' if share is None else f'{share:.1f}'} |")
    return "\n".join(rows)


def comparison(modules: list[str], baseline: str) -> str:
    """Killed share per module with the tests of ``baseline`` and with today's."""
    rows = [f"| module | killed % with the tests of {baseline} | killed % now |",
            "|---|---|---|"]
    for module in modules:
        cells = []
        for which in (baseline, None):
            share = killed_share(module, which)
            found = verdicts(module, which)
            pending = sum(verdict == "not run" for verdict in found.values())
            text = "not run" if share is None else f"{share:.1f}"
            cells.append(text + (f" ({pending} of {len(found)} not run yet)" if pending
                                 and share is not None else ""))
        rows.append(f"| {module} | {cells[0]} | {cells[1]} |")
    return "\n".join(rows)


def survivors(module: str, baseline: str | None = None) -> list[str]:
    same = equivalents().get(module, set())
    return sorted(name for name, verdict in verdicts(module, baseline).items()
                  if verdict in ("survived", "no tests") and name not in same)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", help=f"default: all of {', '.join(MODULES)}")
    parser.add_argument("--table", action="store_true", help="print the last results only")
    parser.add_argument("--survivors", action="store_true", help="list surviving mutants")
    parser.add_argument("--fresh", action="store_true", help="forget earlier verdicts")
    parser.add_argument("--children", type=int, default=2, help="mutmut workers (default 2)")
    parser.add_argument("--baseline", metavar="REV", help="use the test files of git REV")
    parser.add_argument("--compare", metavar="REV",
                        help="print the killed share with REV's tests beside today's")
    parser.add_argument("--sample", type=int, metavar="N",
                        help="try only N mutants per module, drawn with --seed")
    parser.add_argument("--seed", type=int, default=0, help="seed of --sample (default 0)")
    parser.add_argument("--again", action="store_true",
                        help="run the surviving mutants again (after new tests)")
    parser.add_argument("--min-killed", type=float, metavar="PCT",
                        help="exit 1 if a module's killed share is below PCT (CI)")
    options = parser.parse_args()
    unknown = [name for name in options.modules if name not in MODULES]
    if unknown:
        parser.error(f"unknown module {unknown[0]!r}; valid: {', '.join(MODULES)}")
    modules = options.modules or list(MODULES)
    if options.compare:
        print(comparison(modules, options.compare))
        return
    if options.survivors:
        for module in modules:
            for name in survivors(module, options.baseline):
                print(f"{module}: {name}")
        return
    if not options.table:
        for module in modules:
            print(f"running {module} ...", file=sys.stderr, flush=True)
            _run(module, options.fresh, options.children, options.baseline, options.sample,
                 options.seed, options.again)
    print(table(modules, options.baseline))
    if options.min_killed is not None:
        low = [module for module in modules
               if (killed_share(module, options.baseline) or 0.0) < options.min_killed]
        if low:
            print(f"below {options.min_killed:g} % killed: {', '.join(low)}", file=sys.stderr)
            raise SystemExit(1)


if __name__ == "__main__":
    main()

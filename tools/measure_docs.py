"""Measure the run-derived numbers of README.md and docs/guide.md and record them in docs/measured/.

    python tools/measure_docs.py --list
        the groups, what each runs, and how many tags of the docs use it
    python tools/measure_docs.py --only GROUP[,GROUP...]
        runs each group's commands at their stated seeds and writes docs/measured/GROUP.json: the
        values, with the command lines, seeds, machine, load (before and after), date and git
        commit; then checks the docs against them (exit status 1 if a tagged number differs)
    python tools/measure_docs.py --only reproduction --from-results DIR
        reads the values from the results folder of a full `soadwa reproduce` (its manifest gives
        the command, commit and date) instead of running one
    python tools/measure_docs.py --sync-docs
        rewrites every tagged number of the docs from the recorded values (same decimals)
    python tools/measure_docs.py --check
        only the check

Groups (docs/measured/<group>.json; keys are "<group>.<name>"): data (the bundled files: maps,
BARN worlds, MovingAI sets, the article's and BARN's published numbers), plans (single plans on
the bundled maps), reproduction (a full `soadwa reproduce`, 30 trials, seed 2025), barn_test
(`soadwa run barn_test`, seed 2026), movingai (`soadwa run movingai_benchmark`), install (fresh
virtual environments: `pip install .` and `pip install '.[crowds]'`, an empty pip cache each, as
a new user), timings (the README's two set-up lines from a fresh install: the main job and the
test suite, with the kernels' first compile; install and timings use the committed tree, `git
archive HEAD`: commit first), job_speed (the warm main job in turn with the code issue 23 set its
60-second bound against, and the ratio of their times). The values are computed by the functions below from
the runs' own output files: nothing is typed in.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tools")]

import docs_numbers as dn  # noqa: E402
import measure_extract as ex  # noqa: E402


def _git_commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except OSError:
        return "unknown"


def machine() -> dict:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = None
    try:
        mem_gb = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError):
        pass
    return {"platform": platform.platform(), "python": platform.python_version(), "cpu": cpu,
            "cores": os.cpu_count(), "memory_gb": mem_gb}


class Recorder:
    """The run record of one group: commands, load before and after, timing, commit."""

    def __init__(self, group: str):
        self.group = group
        self.commands: list[str] = []
        self.load_before = list(os.getloadavg())
        self.started = dt.datetime.now(dt.timezone.utc)
        self.t0 = time.perf_counter()
        self.notes: list[str] = []

    def run(self, args: list[str], *, cwd: Path = ROOT, env: dict | None = None, timeout: float | None = None,
            capture: bool = True, check: bool = True) -> tuple[subprocess.CompletedProcess, float]:
        self.commands.append(" ".join(args))
        t0 = time.perf_counter()
        done = subprocess.run(args, cwd=cwd, env=env, capture_output=capture, text=True, timeout=timeout)
        seconds = time.perf_counter() - t0
        if done.returncode and check:
            tail = (done.stderr or "")[-3000:] if capture else ""
            raise SystemExit(f"{' '.join(args)} exited with {done.returncode}\n{tail}")
        return done, seconds

    def record(self, values: dict, **extra) -> dict:
        return {"group": self.group, "run": {
            "commands": self.commands, "date_utc": self.started.isoformat(timespec="seconds"),
            "git_commit": _git_commit(), "machine": machine(),
            "load_before": [round(v, 2) for v in self.load_before],
            "load_after": [round(v, 2) for v in os.getloadavg()],
            "wall_s": round(time.perf_counter() - self.t0, 1), "notes": self.notes, **extra},
            "values": values}


def _soadwa(*args: str) -> list[str]:
    return [sys.executable, "-m", "soadwa_cli", *args]


# ---- the groups ----

def group_data(rec: Recorder, _args) -> dict:
    """The bundled files: maps, BARN worlds, MovingAI sets, claims and BARN's published numbers."""
    rec.notes.append("computed in-process from the bundled files (tools/measure_extract.py, data_values)")
    return rec.record(ex.data_values())


def group_plans(rec: Recorder, _args) -> dict:
    """Single plans on the bundled lab map (soadwa plan)."""
    rec.notes.append("soadwa_cli.api.plan_once on the bundled maps (tools/measure_extract.py, plan_values)")
    return rec.record(ex.plan_values())


def group_reproduction(rec: Recorder, args) -> dict:
    """A full `soadwa reproduce` (30 trials, seed 2025), run here or read with --from-results DIR."""
    if args.from_results:
        folder = Path(args.from_results).resolve()
        rec.notes.append(f"read from the results folder {folder} (not run by this tool; its manifest below)")
        return rec.record(ex.reproduction_values(folder), source=ex.results_provenance(folder))
    with tempfile.TemporaryDirectory(prefix="measure_docs_") as tmp:
        out = Path(tmp) / "reproduction"
        _, seconds = rec.run(_soadwa("reproduce", "--out", str(out), "--workers", "2"))
        values = ex.reproduction_values(out)
        return rec.record(values, source=ex.results_provenance(out), command_s=round(seconds, 1))


def group_barn_test(rec: Recorder, _args) -> dict:
    """`soadwa run barn_test` (seed 2026), all three algorithms and dwa alone."""
    with tempfile.TemporaryDirectory(prefix="measure_docs_") as tmp:
        out_all, out_dwa = Path(tmp) / "barn_test", Path(tmp) / "barn_test_dwa"
        _, s_all = rec.run(_soadwa("run", "barn_test", "--out", str(out_all), "--workers", "2"))
        _, s_dwa = rec.run(_soadwa("run", "barn_test", "--set", "algorithms=[dwa]", "--set",
                                   "reference_algorithm=dwa", "--out", str(out_dwa), "--workers", "2"))
        values = ex.barn_values(out_all)
        values.update({"wall_all_s": ex.manifest_wall(out_all), "wall_dwa_s": ex.manifest_wall(out_dwa),
                       "rows_all": ex.rows(out_all), "trials_dwa": ex.rows(out_dwa)})
        return rec.record(values, source=ex.results_provenance(out_all))


def group_va(rec: Recorder, _args) -> dict:
    """Table 4 with Va and without it (dwa.va: none), 30 trials, seed of the config."""
    with tempfile.TemporaryDirectory(prefix="measure_docs_") as tmp:
        with_va, without = Path(tmp) / "with", Path(tmp) / "without"
        rec.run(_soadwa("run", "table4_ablation_dwa", "--out", str(with_va), "--workers", "2"))
        rec.run(_soadwa("run", "table4_ablation_dwa", "--set", "dwa.va=none", "--out", str(without), "--workers", "2"))
        values = {}
        for name, folder in (("with", with_va), ("without", without)):
            for algorithm, length in ex.mean_lengths(folder).items():
                values[f"{algorithm}.length_{name}_m"] = length
        return rec.record(values, source=ex.results_provenance(with_va))


def group_movingai(rec: Recorder, _args) -> dict:
    """`soadwa run movingai_benchmark` and `soadwa run nav_missions` (bundled maps)."""
    with tempfile.TemporaryDirectory(prefix="measure_docs_") as tmp:
        out = Path(tmp) / "movingai"
        rec.run(_soadwa("run", "movingai_benchmark", "--out", str(out), "--workers", "2"))
        out_nav = Path(tmp) / "nav"
        rec.run(_soadwa("run", "nav_missions", "--out", str(out_nav), "--workers", "2"))
        values = ex.movingai_values(out)
        values["nav_missions_wall_s"] = ex.manifest_wall(out_nav)
        return rec.record(values, source=ex.results_provenance(out))


def nav2_config_text() -> str:
    """The nav2 missions' config as docs/guide.md ("On nav2's maps") prints it: the tool runs that text."""
    import re

    guide = (ROOT / "docs" / "guide.md").read_text(encoding="utf-8")
    m = re.search(r"```yaml\n(name: nav2_missions\n.*?)```", guide, flags=re.S)
    if not m:
        raise SystemExit("docs/guide.md: the nav2_missions config block is missing")
    return m.group(1)


def group_nav2(rec: Recorder, args) -> dict:
    """The guide's nav2_missions config on nav2_bringup's maps (not bundled: --nav2-maps DIR holds
    tb3_sandbox, depot and warehouse .yaml and .pgm), robot radius 0.22 m and 0.30 m."""
    import hashlib

    maps = Path(args.nav2_maps or os.environ.get("SOADWA_NAV2_MAPS", "")).resolve()
    names = ("tb3_sandbox", "depot", "warehouse")
    if not all((maps / f"{n}.yaml").is_file() for n in names):
        raise SystemExit("nav2 needs --nav2-maps DIR (or SOADWA_NAV2_MAPS) with tb3_sandbox, depot and warehouse "
                         ".yaml/.pgm from nav2_bringup/maps of ros-navigation/navigation2")
    digests = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(maps.iterdir())
               if p.stem in names}
    values: dict = {}
    with tempfile.TemporaryDirectory(prefix="measure_docs_nav2_") as tmp:
        config = Path(tmp) / "nav2_missions.yaml"
        config.write_text(nav2_config_text().replace("MAPS/", f"{maps}/"), encoding="utf-8")
        for radius, tag in ((0.22, "r022"), (0.30, "r030")):
            out = Path(tmp) / tag
            rec.run(_soadwa("run", str(config), "--set", f"robot.radius_m={radius}", "--out", str(out),
                            "--workers", "2"))
            values.update({f"{tag}.{k}": v for k, v in ex.nav2_values(out).items()})
            values[f"{tag}.wall_s"] = ex.manifest_wall(out)
    rec.notes.append("config: the guide's nav2_missions block, MAPS/ replaced by the maps' folder")
    return rec.record(values, maps_sha256=digests)


def group_crowd_speed(rec: Recorder, _args) -> dict:
    """tools/bench_crowd_speed.py --no-runs, twice: one social force step, numpy against compiled."""
    import re

    found = []
    for _ in range(2):
        done, _ = rec.run([sys.executable, "tools/bench_crowd_speed.py", "--no-runs"],
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
        m = re.search(r"reference ([\d.]+) ms, compiled ([\d.]+) ms, ratio ([\d.]+); same bits: (\w+)", done.stdout)
        if not m or m.group(4) != "True":
            raise SystemExit(f"tools/bench_crowd_speed.py: unexpected output {done.stdout[-500:]!r}")
        found.append(tuple(float(x) for x in m.groups()[:3]))
    values = {}
    for i, name in enumerate(("reference_ms", "compiled_ms", "ratio")):
        values[f"{name}_min"] = min(f[i] for f in found)
        values[f"{name}_max"] = max(f[i] for f in found)
    return rec.record(values)


def group_pruning_speed(rec: Recorder, _args) -> dict:
    """tools/bench_turning_reconnect.py, with and without --staircase: turning_reconnect's kernel
    against its numpy reference and against two_pass's kernel (thread CPU, one run each)."""
    import re

    rows = []
    for extra in ([], ["--staircase"]):
        done, _ = rec.run([sys.executable, "tools/bench_turning_reconnect.py", *extra],
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
        for m in re.finditer(r"(\w+) (\d+) seed \d+: \d+ nodes, (\d+) turning points; reference ([\d.]+) ms, "
                             r"kernel ([\d.]+) ms \((\d+)x\); two_pass kernel ([\d.]+) ms \(turning_reconnect / "
                             r"two_pass ([\d.]+)\); equal: (\w+)", done.stdout):
            if m.group(9) != "True":
                raise SystemExit("tools/bench_turning_reconnect.py: the kernel's key points differ from the reference")
            rows.append({"n": int(m.group(2)), "turning": int(m.group(3)), "ref": float(m.group(4)),
                         "kernel": float(m.group(5)), "speedup": float(m.group(4)) / float(m.group(5)),
                         "vs_two_pass": float(m.group(8))})
    if len(rows) != 12:
        raise SystemExit(f"tools/bench_turning_reconnect.py: {len(rows)} rows, expected 12")
    values = {"vs_two_pass_min": min(r["vs_two_pass"] for r in rows), "vs_two_pass_max": max(r["vs_two_pass"] for r in rows),
              "turning_points_max": max(r["turning"] for r in rows)}
    for n in (300, 1000):
        sel = [r for r in rows if r["n"] == n]
        values[f"n{n}.kernel_ms_min"], values[f"n{n}.kernel_ms_max"] = min(r["kernel"] for r in sel), max(r["kernel"] for r in sel)
        values[f"n{n}.reference_ms_min"] = min(r["ref"] for r in sel)
        values[f"n{n}.reference_ms_max"] = max(r["ref"] for r in sel)
        values[f"n{n}.reference_s_max"] = max(r["ref"] for r in sel) / 1000
        values[f"n{n}.speedup_min"], values[f"n{n}.speedup_max"] = min(r["speedup"] for r in sel), max(r["speedup"] for r in sel)
    return rec.record(values)


def group_bench_scale(rec: Recorder, _args) -> dict:
    """`soadwa bench --scale --json` (needs pyastar2d, the bench extra): every case's numbers."""
    done, _ = rec.run(_soadwa("bench", "--scale", "--json"))
    data = json.loads(done.stdout)
    values = ex.flat_numbers({k: v for k, v in data.items() if k not in ("targets", "article_30x30")})
    values["verdicts"] = {row["target"]: row["verdict"] for row in data["targets"]}
    a = data["astar_1000"]
    values["astar_1000.reference_python_s"] = a["reference_python_ms"] / 1000
    values["astar_1000.euclidean_over_manhattan_expanded"] = (a["rows"]["euclidean"]["median_expanded"]
                                                             / a["rows"]["manhattan"]["median_expanded"])
    values["astar_1000.euclidean_ns_per_expansion"] = (1e6 * a["rows"]["euclidean"]["median_ms"]
                                                       / a["rows"]["euclidean"]["median_expanded"])
    rec.notes.append("one run; times are thread CPU, medians over the seeded maps (soadwa_cli/bench_scale.py)")
    return rec.record(values)


def group_fusion_variants(rec: Recorder, _args) -> dict:
    """fusion_keynode on Figure 15's s1_comparison, 20 trials (the seeds of figure15_comparison):
    without the unknown obstacles, and with a switch radius of 1.5 m instead of 1.0 m."""
    import copy

    import yaml

    library = yaml.safe_load((ROOT / "configs" / "scenarios.yaml").read_text(encoding="utf-8"))
    s1 = copy.deepcopy(library["s1_comparison"])
    s1.pop("unknown_obstacles", None)
    s1["name"] = "s1_comparison"
    config = {"name": "fusion_no_unknown", "trials": 20, "base_seed": 2025, "profile": "article",
              "algorithms": ["fusion_keynode"], "reference_algorithm": "fusion_keynode",
              "scenarios": [s1, "s2_comparison"]}  # s2 kept: the scenarios' seeds are figure15_comparison's
    values = {}
    with tempfile.TemporaryDirectory(prefix="measure_docs_") as tmp:
        path = Path(tmp) / "fusion_no_unknown.yaml"
        path.write_text(yaml.safe_dump(config, sort_keys=False), encoding="utf-8")
        rec.notes.append("config of the first run: " + json.dumps(config))
        rec.run(_soadwa("run", str(path), "--out", str(Path(tmp) / "a"), "--workers", "2"))
        rec.run(_soadwa("run", "figure15_comparison", "--trials", "20", "--set", "algorithms=[fusion_keynode]",
                        "--set", "reference_algorithm=fusion_keynode", "--set", "simulation.switch_radius_m=1.5",
                        "--out", str(Path(tmp) / "b"), "--workers", "2"))
        for name, sub in (("no_unknown", "a"), ("switch_1_5", "b")):
            out = ex._outcomes(ex._csv(Path(tmp) / sub / "trials.csv"), "fusion_keynode", "s1_comparison")
            values[f"{name}.reached"], values[f"{name}.trials"] = out["reached"], out["trials"]
    return rec.record(values)


def group_bench(rec: Recorder, args) -> dict:
    """`soadwa bench --json`, twice: each figure's smallest and largest value."""
    runs = []
    for _ in range(2):
        done, _ = rec.run(_soadwa("bench", "--json"))
        runs.append(json.loads(done.stdout))
    values = {}
    for key in runs[0]:
        numbers = [r[key] for r in runs if isinstance(r.get(key), (int, float)) and not isinstance(r.get(key), bool)]
        if len(numbers) == len(runs):
            values[f"{key}_min"], values[f"{key}_max"] = min(numbers), max(numbers)
    rec.notes.append("two runs of soadwa bench --json, one after the other")
    return rec.record(values)


def _fresh_venv(rec: Recorder, where: Path, spec: str, src: Path, loads: list) -> tuple[float, float]:
    """(seconds, MB) of `python3 -m venv` + `pip install SPEC` in src, with an empty pip cache; the
    1-minute load before and after goes to `loads`."""
    venv, cache = where / "venv", where / "pip-cache"
    where.mkdir(parents=True, exist_ok=True)
    loads.append(os.getloadavg()[0])
    env = {**os.environ, "PIP_CACHE_DIR": str(cache)}
    env.pop("PIP_NO_CACHE_DIR", None)
    t0 = time.perf_counter()
    rec.run(["python3", "-m", "venv", str(venv)])
    rec.run([str(venv / "bin" / "pip"), "install", "--quiet", spec], cwd=src, env=env)
    seconds = time.perf_counter() - t0
    loads.append(os.getloadavg()[0])
    size = sum(p.stat().st_size for p in venv.rglob("*") if p.is_file() and not p.is_symlink()) / 2**20
    shutil.rmtree(cache, ignore_errors=True)
    return seconds, size


def _own_env() -> dict:
    """This process's environment without the settings that would point an installed tree at
    another numba cache or other pytest options."""
    return {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTEST_ADDOPTS")}


def _source_copy(where: Path, commit: str = "HEAD") -> None:
    """The committed tree (git archive COMMIT, HEAD by default) in where/src: what a fresh clone installs."""
    (where / "src").mkdir(parents=True)
    archive = subprocess.run(["git", "archive", commit], cwd=ROOT, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(where / "src")], input=archive, check=True)


def group_install(rec: Recorder, args) -> dict:
    """`pip install .` and `pip install '.[crowds]'` in fresh venvs, empty pip cache (--rounds, 2)."""
    rounds = args.rounds
    values: dict = {}
    with tempfile.TemporaryDirectory(prefix="measure_docs_install_") as tmp:
        _source_copy(Path(tmp))
        times: dict[str, list[float]] = {"core": [], "crowds": []}
        sizes: dict[str, float] = {}
        loads: list[float] = []
        for _ in range(rounds):
            for name, spec in (("core", "."), ("crowds", ".[crowds]")):
                where = Path(tmp) / f"{name}"
                seconds, size = _fresh_venv(rec, where, spec, Path(tmp) / "src", loads)
                times[name].append(seconds)
                sizes[name] = size
                if name == "crowds":
                    py = where / "venv" / "bin" / "python"
                    freeze = subprocess.run([str(py), "-m", "pip", "freeze"], capture_output=True, text=True).stdout
                    values["crowds_packages"] = sorted(line.split("==")[0] for line in freeze.splitlines())
                    imports = []
                    for _ in range(5):
                        t0 = time.perf_counter()
                        subprocess.run([str(py), "-c", "import pyrvo"], check=True)
                        t1 = time.perf_counter()
                        subprocess.run([str(py), "-c", "pass"], check=True)
                        imports.append((t1 - t0) - (time.perf_counter() - t1))
                    values["pyrvo_import_ms"] = round(1000 * max(0.0, sorted(imports)[len(imports) // 2]), 1)
                else:
                    py = where / "venv" / "bin" / "python"
                    freeze = subprocess.run([str(py), "-m", "pip", "freeze"], capture_output=True, text=True).stdout
                    values["core_packages"] = sorted(line.split("==")[0] for line in freeze.splitlines())
                shutil.rmtree(where / "venv")
        for name in times:
            values[f"{name}_s_min"] = round(min(times[name]), 1)
            values[f"{name}_s_max"] = round(max(times[name]), 1)
            values[f"{name}_mb"] = round(sizes[name], 1)
            values[f"{name}_s_all"] = [round(t, 1) for t in times[name]]
        values["load_min"], values["load_max"] = round(min(loads), 2), round(max(loads), 2)
        values["crowds_extra_mb"] = round(sizes["crowds"] - sizes["core"], 1)
        extra = sorted(set(values["crowds_packages"]) - set(values["core_packages"]))
        values["crowds_extra_packages"] = extra
        values["crowds_extra_count"] = len(extra)
    rec.notes.append(f"{rounds} rounds, alternating core and crowds; fresh venv and empty PIP_CACHE_DIR each; "
                     "source: git archive HEAD; sizes: the venv's files")
    return rec.record(values)


def group_timings(rec: Recorder, args) -> dict:
    """The README's two set-up lines, as a new user runs them (fresh venv, empty pip and numba caches)."""
    values: dict = {}
    with tempfile.TemporaryDirectory(prefix="measure_docs_timings_") as tmp:
        base = Path(tmp)
        _source_copy(base)
        env = {**_own_env(), "PIP_CACHE_DIR": str(base / "pip-cache")}
        src = base / "src"
        # the main line: install with the crowds extra, then the whole job (its first compile included)
        _, s_install = rec.run(["bash", "-c", "python3 -m venv .venv && .venv/bin/pip install --quiet '.[crowds]'"],
                               cwd=src, env=env)
        # outside the source tree, so that the installed package (and its empty kernel cache) is imported
        _, s_compile = rec.run([str(src / ".venv" / "bin" / "python"), "-c",
                                "from soadwa_cli.warmup import warm_up; warm_up()"], cwd=base, env=env)
        shutil.rmtree(src / ".venv")
        shutil.rmtree(base / "pip-cache", ignore_errors=True)
        _, s_main_install = rec.run(["bash", "-c", "python3 -m venv .venv && .venv/bin/pip install --quiet '.[crowds]'"],
                                    cwd=src, env=env)
        _, s_main = rec.run([".venv/bin/soadwa", "reproduce", "--out", str(base / "reproduction")], cwd=src, env=env)
        # the same job again, warm (its kernels compiled), twice: the main job's own time (issue 23: at
        # most 60 s, at most 5 s of it after the last trial), both runs given (the machine is shared)
        warm_s, afters = [], []
        for n in (1, 2):
            warm = base / f"reproduction-warm-{n}"
            _, s_warm = rec.run([".venv/bin/soadwa", "reproduce", "--out", str(warm)], cwd=src, env=env)
            warm_s.append(s_warm)
            afters.append(float(json.loads((warm / "manifest.json").read_text())["after_trials_s"]))
        values.update({"reproduce_warm_s_min": round(min(warm_s), 1), "reproduce_warm_s_max": round(max(warm_s), 1),
                       "reproduce_warm_after_trials_s_max": round(max(afters), 1)})
        values.update({"main_install_s": round(s_main_install, 1), "reproduce_s": round(s_main, 1),
                       "compile_s": round(s_compile, 1), "main_install_first_s": round(s_install, 1)})
        shutil.rmtree(src / ".venv")
        shutil.rmtree(base / "pip-cache", ignore_errors=True)
        # the test line
        _, s_test_install = rec.run(["bash", "-c", "python3 -m venv .venv && .venv/bin/pip install --quiet '.[test]'"],
                                    cwd=src, env=env)
        # not checked: the docs' own test fails in this run when it is the first record of timings
        done, s_tests = rec.run([".venv/bin/python", "-m", "pytest"], cwd=src, env=env, check=False)
        counts = ex.pytest_counts(done.stdout)
        values.update({"test_install_s": round(s_test_install, 1), "tests_s": round(s_tests, 1),
                       "tests_count": counts.get("passed", 0) + counts.get("failed", 0),
                       "tests_failed": counts.get("failed", 0), "tests_exit_status": done.returncode})
        if done.returncode:
            rec.notes.append("pytest failed: " + ", ".join(line for line in done.stdout.splitlines()
                                                          if line.startswith("FAILED"))[:2000])
    rec.notes.append("fresh venvs from git archive HEAD, empty pip cache, the package's numba cache new")
    values.update(timing_loads(rec.load_before, list(os.getloadavg())))
    return rec.record(values)


# Issue 23's bound on the warm main job is set against the code of its day: main at the start of the
# first stop that worked on the issue (its claim counts, its 720 crowd trials and its README's main
# line are those the issue describes). The issue measured that code's warm
# `soadwa reproduce` quietly, without ORCA, at 83 s, and asked for at most 60 s with ORCA included.
# This host is shared and its speed varies from hour to hour, so a quiet hour is not ours to pick:
# the job is timed in turn with that code, in the same hours, and the bound is read as the ratio
# of the two times, at most 60 / 83 (the issue's numbers, not measurements of this tool).
ISSUE23_BASE_COMMIT = "712a8f4a3df79cde9e0b3e2536c6f61646cb656a"
ISSUE23_BASE_QUIET_S = 83.0
ISSUE23_BOUND_S = 60.0


def _install_tree(rec: Recorder, where: Path, commit: str, spec: str) -> Path:
    """`git archive COMMIT` in where/src, installed there with `pip install SPEC` in a new .venv."""
    _source_copy(where, commit)
    src = where / "src"
    env = _own_env()
    rec.run(["bash", "-c", f"python3 -m venv .venv && .venv/bin/pip install --quiet '{spec}'"], cwd=src, env=env)
    return src


def group_job_speed(rec: Recorder, args) -> dict:
    """The warm main job in turn with issue 23's code (--rounds pairs, 4 at least): the time ratio."""
    pairs = max(4, args.rounds)
    env = _own_env()
    values: dict = {}
    with tempfile.TemporaryDirectory(prefix="measure_docs_job_speed_") as tmp:
        base = Path(tmp)
        # the README's main line for today's code; issue 23's measurement for its code (no ORCA)
        trees = {"new": _install_tree(rec, base / "new", "HEAD", ".[crowds]"),
                 "base": _install_tree(rec, base / "base", ISSUE23_BASE_COMMIT, ".")}

        def job(name: str, n: int) -> tuple[float, dict]:
            out = base / f"out-{name}-{n}"
            _, seconds = rec.run([".venv/bin/soadwa", "reproduce", "--out", str(out)], cwd=trees[name], env=env)
            manifest = json.loads((out / "manifest.json").read_text())
            shutil.rmtree(out)
            return seconds, manifest

        for name in trees:  # each tree's first run compiles its kernels: not timed
            job(name, 0)
        times: dict[str, list[float]] = {"new": [], "base": []}
        afters, loads = [], []
        for n in range(1, pairs + 1):
            # the order alternates, so that neither side always runs first in a pair
            for name in (("new", "base") if n % 2 else ("base", "new")):
                loads.append(os.getloadavg()[0])
                seconds, manifest = job(name, n)
                times[name].append(seconds)
                if name == "new":
                    afters.append(float(manifest["after_trials_s"]))
            loads.append(os.getloadavg()[0])
        ratios = [a / b for a, b in zip(times["new"], times["base"])]
    for name in times:
        values[f"{name}_s_min"] = round(min(times[name]), 1)
        values[f"{name}_s_median"] = round(statistics.median(times[name]), 1)
        values[f"{name}_s_max"] = round(max(times[name]), 1)
        values[f"{name}_s_all"] = [round(t, 1) for t in times[name]]
    values.update({
        "pairs": pairs, "ratio_all": [round(r, 3) for r in ratios], "ratio_min": round(min(ratios), 3),
        "ratio_median": round(statistics.median(ratios), 3), "ratio_max": round(max(ratios), 3),
        "bound_ratio": round(ISSUE23_BOUND_S / ISSUE23_BASE_QUIET_S, 3),
        "quiet_equivalent_s_median": round(statistics.median(ratios) * ISSUE23_BASE_QUIET_S, 1),
        "quiet_equivalent_s_max": round(max(ratios) * ISSUE23_BASE_QUIET_S, 1),
        "new_after_trials_s_max": round(max(afters), 1),
        "load_min": round(min(loads), 1), "load_max": round(max(loads), 1),
    })
    rec.notes.append(f"new: git archive HEAD, pip install '.[crowds]'; base: git archive {ISSUE23_BASE_COMMIT} "
                     "(issue 23's code), pip install . (no ORCA, as the issue measured it); one untimed run "
                     f"each first (the kernels' compile), then {pairs} pairs in alternating order; ratio = new / base "
                     "pair by pair; quiet equivalent = ratio x the issue's 83 s")
    return rec.record(values)


def timing_loads(load_before: list[float], load_after: list[float]) -> dict:
    """The load the README states beside its timings: the 1-minute load average before and after
    the run, lowest and highest (the timings group runs for about ten minutes)."""
    ends = (load_before[0], load_after[0])
    return {"load_min": round(min(ends), 1), "load_max": round(max(ends), 1)}


GROUPS = {"data": group_data, "plans": group_plans, "reproduction": group_reproduction,
          "barn_test": group_barn_test, "va": group_va, "bench": group_bench, "fusion_variants": group_fusion_variants, "bench_scale": group_bench_scale, "pruning_speed": group_pruning_speed, "crowd_speed": group_crowd_speed, "nav2": group_nav2, "movingai": group_movingai, "install": group_install,
          "timings": group_timings, "job_speed": group_job_speed}


def _write(group: str, record: dict) -> Path:
    path = dn.MEASURED / f"{group}.json"
    dn.MEASURED.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, sort_keys=False, ensure_ascii=False) + "\n", encoding="utf-8")
    return path


def check_docs() -> list[str]:
    measured = dn.load_measured()
    problems = []
    for doc in dn.DOCS:
        problems += dn.check(doc, measured) + dn.malformed_tags(doc)
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", help="comma-separated groups: " + ", ".join(GROUPS))
    parser.add_argument("--from-results", help="reproduction: read this results folder instead of running")
    parser.add_argument("--nav2-maps", help="nav2: the folder of nav2_bringup's tb3_sandbox, depot, warehouse maps")
    parser.add_argument("--rounds", type=int, default=2, help="install: rounds of each install (default 2); job_speed: pairs (at least 4)")
    parser.add_argument("--sync-docs", action="store_true", help="rewrite the tagged numbers from the records")
    parser.add_argument("--check", action="store_true", help="only check the docs against the records")
    parser.add_argument("--list", action="store_true")
    args = parser.parse_args(argv)
    if args.list:
        counts: dict[str, int] = {}
        for doc in dn.DOCS:
            for tag in dn.tags(doc):
                counts[tag.key.split(".")[0]] = counts.get(tag.key.split(".")[0], 0) + 1
        for name, fn in GROUPS.items():
            print(f"{name:13s} {counts.get(name, 0):4d} tags  {(fn.__doc__ or '').strip().splitlines()[0] if fn.__doc__ else ''}")
        return 0
    if args.only:
        for group in args.only.split(","):
            if group not in GROUPS:
                parser.error(f"unknown group {group!r}; one of {', '.join(GROUPS)}")
            print(f"measuring {group} ...", file=sys.stderr)
            record = GROUPS[group](Recorder(group), args)
            print(f"wrote {_write(group, record).relative_to(ROOT)}", file=sys.stderr)
    if args.sync_docs:
        measured = dn.load_measured()
        for doc in dn.DOCS:
            text, changed = dn.sync(doc, measured)
            (ROOT / doc).write_text(text, encoding="utf-8")
            print(f"{doc}: {changed} number(s) rewritten", file=sys.stderr)
    problems = check_docs()
    for line in problems:
        print(line)
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())

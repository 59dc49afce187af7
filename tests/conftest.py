"""Shared fixtures: the MovingAI test data, a results folder, a small experiment config and the
helpers that run the `soadwa` CLI (in the test process, or as a subprocess)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections import Counter
from pathlib import Path

import pytest

from limits import HANG_GUARD_S


def pytest_configure(config):
    config.addinivalue_line("markers", "kernel_contract: a compiled kernel against its numpy reference, by the "
                                       "contract of tests/contract.py (.ci/run runs these under every CPU feature set)")
    config.contract_tally = Counter()


@pytest.fixture(scope="session")
def contract_tally(pytestconfig) -> Counter:
    """What the kernel-contract tests compared, by kind ("DWA decisions", "trials", ...): summed
    over the test processes and printed at the end of the run, with the CPU features numpy used."""
    return pytestconfig.contract_tally


def pytest_sessionfinish(session):
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:  # an xdist test process: hand the tally to the controller
        workeroutput["contract_tally"] = dict(session.config.contract_tally)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    node.config.contract_tally.update(getattr(node, "workeroutput", {}).get("contract_tally", {}))


def pytest_terminal_summary(terminalreporter, config):
    tally = config.contract_tally
    if tally:
        from contract import numpy_dispatch_in_use

        terminalreporter.write_line(
            "kernel contract: " + ", ".join(f"{n} {kind}" for kind, n in sorted(tally.items()))
            + " agreed with their references; numpy's dispatch targets in use: "
            + (" ".join(numpy_dispatch_in_use()) or "none (baseline only)"))


def pytest_sessionstart(session):
    """Compile every kernel once, before the test processes start (xdist's controller runs this
    before it starts them; the processes then load the cache instead of each compiling it)."""
    if getattr(session.config, "workerinput", None) is None:
        from soadwa_cli import warmup

        warmup.warm_up(lambda line: print(line, file=sys.stderr))


_SHARED_CANDIDATES = (
    Path(__file__).resolve().parents[2] / "shared" / "data" / "movingai",
    Path("/work/shared/data/movingai"),
)

# A small experiment: one random 12 x 12 map with 20 obstacles (a new map per trial) and the
# bundled fixed map scenario1; the three global planners; 4 trials.
SMALL_CONFIG = textwrap.dedent("""\
    name: small_test
    description: "a small config for the tests"
    trials: 4
    base_seed: 7
    algorithms: [astar, astar_pruned, improved_astar]
    robot:
      radius_m: 0.3
    global_planner:
      connectivity: 4
    scenarios:
      - name: random_small
        kind: static_known
        map: {random: {width: 12, height: 12, obstacles: 20}}
        start: [0, 0]
        goal: [11, 11]
      - name: fixed_scenario1
        kind: static_known
        map: {file: scenario1}
        start: [0, 0]
        goal: [29, 29]
    """)


def find_movingai_dir() -> Path | None:
    for candidate in _SHARED_CANDIDATES:
        if candidate.is_dir():
            return candidate
    return None


@pytest.fixture(scope="session")
def movingai_dir() -> Path:
    """Folder with the MovingAI maps and scenario files (skips when the shared data is absent)."""
    found = find_movingai_dir()
    if found is None:
        pytest.skip("MovingAI test data not found (looked in: "
                    + ", ".join(str(c) for c in _SHARED_CANDIDATES) + ")")
    return found


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    """A results folder path under tmp_path that does not exist yet."""
    return tmp_path / "res"


@pytest.fixture(scope="session")
def small_config_text() -> str:
    """The text of the small experiment config (for module-scoped fixtures)."""
    return SMALL_CONFIG


@pytest.fixture
def small_config(tmp_path: Path) -> Path:
    """The small experiment config, written to tmp_path/small.yaml."""
    path = tmp_path / "small.yaml"
    path.write_text(SMALL_CONFIG)
    return path


ROOT = Path(__file__).resolve().parents[1]


def _cli_env() -> dict:
    """The environment of the CLI's processes: no colour, no COLUMNS, and this checkout first on
    PYTHONPATH, so that they run the code under test (the installed copy may be older) and load the
    kernels the session compiled for it (test_startup checks the installed copy on its own)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env.pop("COLUMNS", None)
    env["NO_COLOR"] = "1"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _command(args) -> list[str]:
    return [sys.executable, "-m", "soadwa_cli", *[str(a) for a in args]]


def soadwa_script() -> Path:
    """The installed `soadwa` console script of this interpreter's environment."""
    return Path(sys.executable).with_name("soadwa")


@pytest.fixture(scope="session")
def soadwa_exe() -> Path:
    """Path of the installed `soadwa` console script (skips when it is not installed)."""
    path = soadwa_script()
    if not path.is_file():
        pytest.skip(f"the soadwa console script is not installed next to {sys.executable}")
    return path


@pytest.fixture(scope="session")
def cli_env() -> dict:
    """The environment the CLI tests run the CLI in (no colour, no COLUMNS)."""
    return _cli_env()


def _run_in_process(args, cwd: Path) -> tuple[int, str, str]:
    """`soadwa args` in this process, in folder `cwd` and the CLI tests' environment (see
    :func:`_cli_env`): its exit status and what it printed. No interpreter start, no import, no
    kernel load: a second or more less per call than a subprocess."""
    from cli_in_process import main_in_process

    old_cwd, old_env = os.getcwd(), dict(os.environ)
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(_cli_env())
    try:
        return main_in_process([str(a) for a in args])
    finally:
        os.environ.clear()
        os.environ.update(old_env)
        os.chdir(old_cwd)


@pytest.fixture
def run_cli(tmp_path: Path):
    """run_cli(*args, cwd=tmp_path) -> (returncode, stdout, stderr) of `soadwa args`, run in this
    process (the console script is started as a process by test_startup, test_signals,
    test_outputs and test_inputs, and ``python -m soadwa_cli`` by :func:`run_cli_subprocess`)."""

    def _run(*args, cwd: Path | None = None) -> tuple[int, str, str]:
        return _run_in_process(args, cwd or tmp_path)

    return _run


@pytest.fixture
def run_cli_subprocess(tmp_path: Path):
    """run_cli_subprocess(*args, cwd=tmp_path) -> (returncode, stdout, stderr) of `python -m
    soadwa_cli args` in a new process."""

    def _run(*args, cwd: Path | None = None) -> tuple[int, str, str]:
        proc = subprocess.run(_command(args), cwd=cwd or tmp_path, capture_output=True, text=True,
                              timeout=HANG_GUARD_S, env=_cli_env())
        return proc.returncode, proc.stdout, proc.stderr

    return _run


def _run_many(jobs: dict[str, tuple[list, Path]]) -> dict[str, tuple[int, str, str]]:
    """Several CLI invocations, one after another in this process: {name: (args, cwd)} ->
    {name: (rc, stdout, stderr)}."""
    return {name: _run_in_process(args, cwd) for name, (args, cwd) in jobs.items()}


@pytest.fixture(scope="session")
def run_cli_many():
    """run_cli_many({name: (args, cwd)}) -> {name: (rc, stdout, stderr)}."""
    return _run_many


# ----------------------------------------------------------------------------- the example plugin package

PLUGIN_EXAMPLE = Path(__file__).resolve().parent / "plugin_example"


@pytest.fixture(scope="session")
def example_plugins(tmp_path_factory) -> Path:
    """The example plugin package of tests/plugin_example, made importable and its entry points
    (group soadwa.planners) visible, without building or downloading anything: its source is
    copied into a folder with a generated ``.dist-info`` (METADATA and entry_points.txt taken from
    its pyproject.toml), which goes first on sys.path and on PYTHONPATH (for the CLI
    subprocesses and their workers). Returns that folder."""
    import shutil
    import tomllib

    meta = tomllib.loads((PLUGIN_EXAMPLE / "pyproject.toml").read_text())["project"]
    site = tmp_path_factory.mktemp("plugin_site")
    shutil.copytree(PLUGIN_EXAMPLE / "src" / "soadwa_example_plugins", site / "soadwa_example_plugins")
    dist = site / f"{meta['name'].replace('-', '_')}-{meta['version']}.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {meta['name']}\nVersion: {meta['version']}\n")
    lines = []
    for group, points in meta["entry-points"].items():
        lines.append(f"[{group}]")
        lines += [f"{name} = {value}" for name, value in points.items()]
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")
    patch = pytest.MonkeyPatch()
    patch.syspath_prepend(str(site))
    patch.setenv("PYTHONPATH", os.pathsep.join([str(site), *filter(None, [os.environ.get("PYTHONPATH")])]))
    yield site
    patch.undo()

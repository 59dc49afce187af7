"""Output safety: what `--out` may replace, the lock, stale staging folders, --force, the umask,
and the manifest's record of files and command line.

Most cases run through the library (fast); the refusals that a user meets first, the lock and
the umask run through the installed `soadwa` console script.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import textwrap
from pathlib import Path

import pytest

from tests.limits import HANG_GUARD_S

from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.outputs.contents import owned_files
from soadwa_cli.outputs.names import lock_path, staging_path
from soadwa_cli.outputs.owners import FolderLock
from soadwa_cli.outputs.results_folder import ResultsFolder
from cli_in_process import main_in_process as _main

# one fixed 30 x 30 map, A* only: about 0.1 s a trial
TINY = textwrap.dedent("""\
    name: tiny
    trials: 1
    algorithms: [astar]
    scenarios:
      - name: s1
        map: {file: scenario1}
        start: [0, 0]
        goal: [29, 29]
    """)


@pytest.fixture
def tiny(tmp_path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return path


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(folder.rglob("*"))}


def _one_line_error(proc) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


def _cli(exe, *args, cwd, env):
    return subprocess.run([str(exe), *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=HANG_GUARD_S)


# ----------------------------------------------------------------------------- refusals (console script)



def test_refused_targets_are_left_untouched(tmp_path, tiny, soadwa_exe, cli_env, monkeypatch):
    """A folder with foreign files, a file, '.', and unwritable paths: exit 2, one line, nothing
    touched, no trial run, no lock or staging folder left behind. The first two cases run
    through the console script, the others through the entry point in-process."""
    precious = tmp_path / "precious"
    (precious / "sub").mkdir(parents=True)
    (precious / "notes.txt").write_text("my notes")
    (tmp_path / "afile.txt").write_text("a file")
    before = _tree(tmp_path)
    cases = {"precious": ["not a soadwa results folder", "notes.txt"], "/proc/x": ["/proc"],
             "afile.txt": ["is a file"], ".": ["current folder"], "precious/notes.txt/x": ["is a file"]}
    monkeypatch.chdir(tmp_path)
    for i, (out, mentions) in enumerate(cases.items()):
        args = ["run", str(tiny), "--workers", "1", "--out", out]
        if i < 2:
            line = _one_line_error(_cli(soadwa_exe, *args, cwd=tmp_path, env=cli_env))
        else:
            rc, _, err = _main(args)
            assert rc == 2 and len(err.strip().splitlines()) == 1, err
            line = err.strip()
        assert line.startswith(f"error: --out {out}: "), line
        for text in mentions:
            assert text in line, (out, line)
        assert _tree(tmp_path) == before, out


def test_results_folder_of_results_folders_is_refused(tmp_path, tiny):
    """`--out results` (the parent of several runs) is not a results folder: refused, every run
    under it kept."""
    api.run_config(tiny, workers=1, out=tmp_path / "results" / "a")
    api.run_config(tiny, workers=1, out=tmp_path / "results" / "b")
    before = _tree(tmp_path / "results")
    with pytest.raises(InputError, match="not a soadwa results folder"):
        api.run_config(tiny, workers=1, out=tmp_path / "results")
    assert _tree(tmp_path / "results") == before


def test_bad_config_names_are_refused(tmp_path):
    for name in ("../../x", "a/b", "..", ".hidden", "a\\\\b", "x" * 200, "bad\\u202ename"):
        path = tmp_path / "named.yaml"
        path.write_text(TINY.replace("name: tiny", f'name: "{name}"'))
        with pytest.raises(InputError, match="key 'name'"):
            api.run_config(path, workers=1)
    assert not (tmp_path / "results").exists() and not Path("results/x").exists()


# ----------------------------------------------------------------------------- replacing

def test_a_results_folder_is_replaced_and_force_keeps_foreign_files(tmp_path, tiny):
    out = tmp_path / "res"
    api.run_config(tiny, workers=1, out=out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["files"] == ["manifest.json", "summary.csv", "summary.md", "trajectories.npz", "trials.csv"]
    api.stats_files(out)  # files soadwa adds later are soadwa's too
    (out / "figures").mkdir()
    (out / "figures" / "box_s1.png").write_bytes(b"png")
    before = _tree(out)
    with pytest.raises(InputError, match="already holds finished results; .*use --force to replace them, --resume"):
        api.run_config(tiny, workers=1, seed=5, out=out)  # never replaced by accident
    assert _tree(out) == before
    api.run_config(tiny, workers=1, seed=5, out=out, force=True)
    assert json.loads((out / "manifest.json").read_text())["base_seed"] == 5
    assert not (out / "stats_anova.csv").exists() and not (out / "figures").exists()

    (out / "notes.txt").write_text("mine")
    (out / "mine").mkdir()
    (out / "mine" / "data.bin").write_bytes(b"\x00\x01")
    (out / "empty_dir").mkdir()
    with pytest.raises(InputError, match="holds files soadwa did not write"):
        api.run_config(tiny, workers=1, seed=6, out=out)
    assert json.loads((out / "manifest.json").read_text())["base_seed"] == 5
    api.run_config(tiny, workers=1, seed=6, out=out, force=True)
    assert json.loads((out / "manifest.json").read_text())["base_seed"] == 6
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "mine" / "data.bin").read_bytes() == b"\x00\x01"
    assert (out / "empty_dir").is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "tiny.yaml"]


def test_an_empty_folder_is_used(tmp_path, tiny):
    out = tmp_path / "empty"
    out.mkdir()
    api.run_config(tiny, workers=1, out=out)
    assert (out / "manifest.json").is_file()


def test_stale_staging_folders_of_dead_runs_are_removed(tmp_path, tiny):
    """A staging folder whose owner (pid) is dead, and an `.old-` folder of a run killed while
    swapping, are removed by the next run; a foreign file in the `.old-` folder is kept."""
    out = tmp_path / "res"
    api.run_config(tiny, workers=1, out=out)
    dead = subprocess.Popen(["true"])
    dead.wait()
    stage = staging_path(out)
    (stage / ".soadwa").mkdir(parents=True)
    (stage / ".soadwa" / "owner.json").write_text(json.dumps({"tool": "soadwa", "pid": dead.pid}))
    (stage / "trials.csv").write_text("half")
    old = tmp_path / f".res.old-{dead.pid}"
    api.run_config(tiny, workers=1, out=tmp_path / "copy")
    (tmp_path / "copy").rename(old)
    (old / "user.txt").write_text("keep me")
    with pytest.raises(InputError, match="already holds finished results"):
        api.run_config(tiny, workers=1, out=out)  # refused before any stale folder is touched
    assert (stage / "trials.csv").read_text() == "half" and (old / "user.txt").is_file()
    api.run_config(tiny, workers=1, out=out, force=True)  # user.txt is carried back into res first
    assert not stage.exists() and not old.exists()
    assert (out / "user.txt").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "tiny.yaml"]


def test_a_live_staging_folder_is_not_touched(tmp_path, tiny):
    out = tmp_path / "res"
    stage = staging_path(out)
    (stage / ".soadwa").mkdir(parents=True)
    (stage / ".soadwa" / "owner.json").write_text(json.dumps({"tool": "soadwa", "pid": os.getppid()}))
    with pytest.raises(InputError, match="in use by another soadwa run"):
        api.run_config(tiny, workers=1, out=out)
    assert (stage / ".soadwa" / "owner.json").is_file()


# ----------------------------------------------------------------------------- the lock

def test_a_second_run_to_a_locked_folder_is_refused_at_once(tmp_path, tiny, soadwa_exe, cli_env):
    out = tmp_path / "res"
    lock = FolderLock(lock_path(out), f"--out {out}")
    lock.acquire()  # as a running soadwa holds it
    try:
        # a run that waited for the lock would wait until the hang guard, since it is released below
        proc = _cli(soadwa_exe, "run", tiny, "--workers", "1", "--out", out, cwd=tmp_path, env=cli_env)
        line = _one_line_error(proc)
        assert "in use by another soadwa run" in line and f"pid {os.getpid()}" in line
    finally:
        lock.release()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.yaml"]


def test_concurrent_runs_to_one_folder(tmp_path, tiny, soadwa_exe, cli_env):
    """Runs started together: each ends with 0, with the one-line lock refusal, or (started once
    the other finished) with the refusal of a folder holding finished results; the folder holds
    one complete run; no staging folder or lock file is left."""
    procs = [subprocess.Popen([str(soadwa_exe), "run", str(tiny), "--workers", "1", "--seed", str(i), "--out", "res"],
                              cwd=tmp_path, env=cli_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for i in range(2)]
    results = [(p.wait(timeout=HANG_GUARD_S), p.stdout.read(), p.stderr.read()) for p in procs]
    assert any(rc == 0 for rc, _, _ in results)
    for rc, _, err in results:
        assert "Traceback" not in err
        assert rc == 0 or (rc == 2 and ("in use by another soadwa run" in err
                                        or "already holds finished results" in err)), err
    manifest = json.loads((tmp_path / "res" / "manifest.json").read_text())
    assert set(manifest["files"]) == owned_files(tmp_path / "res")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "tiny.yaml"]


def test_the_lock_is_held_for_the_whole_run(tmp_path, tiny):
    out = tmp_path / "res"
    with ResultsFolder(out) as rf:
        with pytest.raises(InputError, match="in use"):
            with ResultsFolder(out):
                pass
        assert rf.stage.is_dir()
    assert not lock_path(out).exists()


# ----------------------------------------------------------------------------- umask and manifest

def _check_modes(res: Path, umask: int) -> None:
    assert stat.S_IMODE(res.stat().st_mode) == 0o777 & ~umask
    for f in res.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask, f


def test_files_and_folders_honour_the_umask(tmp_path, tiny, soadwa_exe, cli_env):
    proc = subprocess.run([str(soadwa_exe), "run", str(tiny), "--workers", "1", "--out", "res"], cwd=tmp_path,
                          env=cli_env, capture_output=True, text=True, timeout=HANG_GUARD_S,
                          preexec_fn=lambda: os.umask(0o027))
    assert proc.returncode == 0, proc.stderr
    _check_modes(tmp_path / "res", 0o027)
    old = os.umask(0o022)
    try:
        api.run_config(tiny, workers=1, out=tmp_path / "res022")
    finally:
        os.umask(old)
    _check_modes(tmp_path / "res022", 0o022)


def test_manifest_records_the_command_line_and_the_package(tmp_path, tiny, soadwa_exe, cli_env):
    proc = _cli(soadwa_exe, "run", tiny, "--workers", "1", "--seed", "3", "--out", "res", cwd=tmp_path, env=cli_env)
    assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "res" / "manifest.json").read_text())
    assert m["command"] == "run"
    assert m["command_line"] == f"soadwa run {tiny} --workers 1 --seed 3 --out res"
    assert m["argv"][1:] == ["run", str(tiny), "--workers", "1", "--seed", "3", "--out", "res"]
    assert m["version"] and len(m["package_sha256"]) == 64
    assert m["resume"] == {"resumed": False, "sessions": 1, "trials_from_checkpoint": 0, "trials_run_now": 1}


def test_a_manifest_cannot_make_soadwa_delete_files_outside_its_folder(tmp_path, tiny):
    """A manifest (edited, or from elsewhere) that lists absolute paths, '..' or files behind a
    symbolic link: replacing that folder deletes none of them."""
    out = tmp_path / "res"
    api.run_config(tiny, workers=1, out=out)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "x.png").write_bytes(b"mine")
    (out / "figures").symlink_to(elsewhere, target_is_directory=True)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["files"] += [str(victim), "../victim.txt", "figures/x.png"]
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="figures"):  # the link is not soadwa's
        api.run_config(tiny, workers=1, out=out)
    api.run_config(tiny, workers=1, out=out, force=True)
    assert victim.read_text() == "keep" and (elsewhere / "x.png").read_bytes() == b"mine"
    assert (out / "figures").is_symlink()  # carried over, as a link


# ----------------------------------------------------------------------------- never over finished results

@pytest.fixture
def count_trials(monkeypatch) -> list:
    """The trials actually run in this process (runner.run_trial wrapped; workers=1 runs them here)."""
    from soadwa_cli.experiments import runner

    calls = []
    original = runner.run_trial

    def counting(cfg, key, *args, **kwargs):
        calls.append((cfg.name, key.scenario_index, key.trial))
        return original(cfg, key, *args, **kwargs)

    monkeypatch.setattr(runner, "run_trial", counting)
    return calls


def _commands(tiny: Path, out: Path) -> dict[str, list[str]]:
    """run, ablate, sweep and reproduce to `out`, each with one worker."""
    common = ["--workers", "1", "--out", str(out)]
    return {"run": ["run", str(tiny), *common], "ablate": ["ablate", "astar", "--trials", "1", *common],
            "sweep": ["sweep", str(tiny), "--grid", "global_planner.connectivity=4,8", "--no-figures", *common],
            "reproduce": ["reproduce", "--trials", "1", *common]}


def test_no_command_replaces_finished_results_by_accident(tmp_path, tiny, count_trials):
    """run, ablate, sweep and reproduce to a folder holding a finished run: exit 2, one line naming
    --force and --resume, no trial run, nothing changed; --resume with nothing to resume is
    refused too; --force replaces it."""
    out = tmp_path / "res"
    rc, _, err = _main(["run", str(tiny), "--workers", "1", "--out", str(out)])
    assert rc == 0, err
    assert len(count_trials) == 1
    count_trials.clear()
    before = _tree(tmp_path)
    for name, args in _commands(tiny, out).items():
        for extra, needle in (([], "already holds finished results"), (["--resume"], "no interrupted run to resume")):
            rc, stdout, err = _main(args + extra)
            lines = err.strip().splitlines()
            assert rc == 2 and stdout == "", (name, extra, err)
            assert lines[-1].startswith(f"error: --out {out}: ") and needle in lines[-1], (name, extra, err)
            assert "--force" in lines[-1] and ("--resume" in lines[-1] or extra), lines[-1]
            assert not any(line.startswith("error") for line in lines[:-1]), err
            assert count_trials == [], (name, extra)
            assert _tree(tmp_path) == before, (name, extra)
    rc, _, err = _main(["run", str(tiny), "--workers", "1", "--seed", "9", "--out", str(out), "--force"])
    assert rc == 0, err
    assert len(count_trials) == 1 and json.loads((out / "manifest.json").read_text())["base_seed"] == 9


def test_force_on_a_folder_that_is_not_soadwa_s_is_refused_before_any_trial(tmp_path, tiny, count_trials):
    precious = tmp_path / "precious"
    precious.mkdir()
    (precious / "thesis.tex").write_text("years of work")
    before = _tree(tmp_path)
    for name, args in _commands(tiny, precious).items():
        rc, _, err = _main(args + ["--force"])
        assert rc == 2 and "not a soadwa results folder" in err and "thesis.tex" in err, (name, err)
        assert count_trials == [], name
        assert _tree(tmp_path) == before, name

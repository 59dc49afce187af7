"""Runs: one experiment config run into a results folder (``soadwa run``, ``soadwa ablate``), and a
parameter sweep of one (``soadwa sweep``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from soadwa_cli.errors import InputError

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.
if TYPE_CHECKING:
    from concurrent.futures import Executor

    from soadwa_cli.experiments.config import ExperimentConfig
    from soadwa_cli.experiments.runner import ExperimentRun

ABLATIONS = {"astar": "table3_ablation_astar", "dwa": "table4_ablation_dwa"}


def default_out_dir(cfg: ExperimentConfig) -> Path:
    return Path("results") / cfg.name


def run_config(config: str | Path | ExperimentConfig, trials: int | None = None, seed: int | None = None,
               workers: int | None = None, out: str | Path | None = None, executor: Executor | None = None,
               progress: Callable[[int, int], None] | None = None, command: str = "run", *, force: bool = False,
               resume: bool = False, notify: Callable[[str], None] | None = None,
               argv: list[str] | None = None, sets: Sequence[str] = ()) -> tuple[ExperimentRun, Path]:
    """Load (if needed), run and write one experiment; returns the run and its results folder.

    The target folder is checked and locked before any trial runs (see :mod:`soadwa_cli.outputs`):
    one holding finished results is refused unless `force` (which also replaces a results folder
    holding files soadwa did not write, keeping them) or `resume` of an interrupted run to it.
    Finished trials go to a checkpoint in the staging folder as they complete; with `resume`, an
    interrupted run to the same folder continues from there (the config, trials and seed must be
    the same). An interrupt raises :class:`~soadwa_cli.errors.Interrupted`. `notify` receives
    one-line notes (a discarded checkpoint, a fresh start on --resume); `argv` is the command
    line recorded in the manifest (default: ``sys.argv``). `sets` are ``KEY=VALUE`` changes of
    the config (``--set``), validated like its keys and recorded in the manifest.
    """
    from soadwa_cli.experiments.config import ExperimentConfig, load_config

    if isinstance(config, ExperimentConfig) and sets:
        raise InputError("--set: needs a config file or name, not a loaded config")
    cfg = config if isinstance(config, ExperimentConfig) else load_config(config, overrides=sets)
    cfg = cfg.with_overrides(trials=trials, base_seed=seed)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    out_dir = Path(out) if out is not None else default_out_dir(cfg)
    say = notify or (lambda message: None)
    from soadwa_cli.experiments.config import skipped_note

    if skipped_note(cfg):  # unavailable_models: skip left scenarios out
        say(skipped_note(cfg))
    for line in cfg.notes:  # an image map read at the assumed 1 m per cell
        say(line)
    # imported once the config is known to be good: a bad one is refused without loading the
    # statistics and reporting stack (about a second)
    from soadwa_cli.analysis.runs import run_into
    from soadwa_cli.outputs import ResultsFolder

    with ResultsFolder(out_dir, force=force, resume=resume, notify=say) as rf:
        if resume and not rf.resumed:
            say(f"note: no interrupted run to resume in {out_dir}; starting from the beginning")
        run = run_into(rf, cfg, command, executor=executor, workers=workers, progress=progress, argv=argv)
        rf.commit()
    return run, out_dir


def run_sweep(config: str | Path, grids: list[str], sets: list[str] = (), out: str | Path | None = None,
              trials: int | None = None, seed: int | None = None, workers: int | None = None,
              executor: Executor | None = None, vary_seeds: bool = False, progress=None, figures: bool = True, *,
              force: bool = False, resume: bool = False, notify: Callable[[str], None] | None = None,
              argv: list[str] | None = None):
    """Run a parameter sweep (``soadwa sweep``): one results folder per point of the grid under one
    sweep folder; see :func:`soadwa_cli.analysis.sweeps.run_sweep`. Returns its Sweep."""
    from soadwa_cli.analysis import sweeps

    return sweeps.run_sweep(config, grids, sets, out, trials, seed, workers, executor, vary_seeds, progress, figures,
                            force=force, resume=resume, notify=notify, argv=argv)

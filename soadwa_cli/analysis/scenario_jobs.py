"""An experiment's statistics and figures made scenario by scenario while its trials run, so that
little is left to do once its last trial ends (issue 23: a reproduction's part after its last
trial takes a few seconds).

A reproduction hands :meth:`ScenarioJobs.on_trial` to :func:`~soadwa_cli.analysis.runs.run_into`,
which calls it as each trial is recorded. When a scenario's first trial is in, a worker of the
reproduction's pool draws its trajectory figure; when all its trials are in, a worker computes its
statistics (the test rows of :mod:`soadwa_cli.analysis.stats`, and those of the claims' method
views) and draws its box plot (:func:`scenario_job`); in a crowd run, once a scenario of another
map is done, a worker draws the density figure of the map before it (:func:`density_job`). Each
worker reads the rows as trials.csv would hold them (written and read back as CSV) and draws into
a scratch folder. Once trials.csv is written, a worker makes the experiment's report parts from
its text (:func:`report_parts_job`).

Nothing here is a result: once the experiment's files are written, its statistics and figures are
made from its trials.csv as always (:func:`~soadwa_cli.analysis.reproduce.experiment_statistics`,
:func:`experiment_figures`), and take from these jobs only what is the same: a test row whose
group has the same samples (:class:`~soadwa_cli.analysis.stat_sides.StatsMemo`), a figure whose
inputs have the same digest (:class:`~soadwa_cli.analysis.plots.FigureJob`,
:func:`~soadwa_cli.analysis.plots.density_figures`). The rest (a job that failed or is not done, a
scenario resumed from a checkpoint, data that differ) is made then."""

from __future__ import annotations

import io
import json
import shutil
from concurrent.futures import Executor, Future
from pathlib import Path

import numpy as np
import pandas as pd

from soadwa_cli.analysis.stat_sides import StatsMemo


def scenario_job(csv_text: str, kinds: tuple[str, ...], stats: tuple | None, figures: tuple | None
                 ) -> tuple[StatsMemo, dict[str, str]]:
    """One scenario's part of an experiment's statistics and figures, from its rows as CSV text:
    `stats` is ``(reference, alpha, views)`` (views: the claims' method views too) or None;
    `figures` is ``(scratch folder, config dict, scenario names, algorithms, artifacts)`` or None,
    and `kinds` the figures to draw ("trajectory", "box"). Returns the test rows (a memo) and the
    figures drawn (digest -> path)."""
    from soadwa_cli.analysis.plots import figure_jobs

    table = pd.read_csv(io.StringIO(csv_text))
    memo, drawn = StatsMemo(), {}
    if stats is not None:
        from soadwa_cli.analysis.claims import method_views
        from soadwa_cli.analysis.stats import DEFAULT_METRICS, EPISODE_METRICS, compute_stats

        reference, alpha, views = stats
        # every metric the whole table may test (it drops those without a value in any scenario)
        metrics = [m for m in dict.fromkeys((*DEFAULT_METRICS, *EPISODE_METRICS)) if m in table.columns]
        anova, pairwise = compute_stats(table, metrics, reference=reference, alpha=alpha, memo=memo)
        if views:
            method_views(table, reference, alpha, stats=(anova, pairwise), memo=memo)
    if figures is not None:
        out, config, scenarios, algorithms, artifacts = figures
        table["scenario"] = table["scenario"].astype(str)
        for job in figure_jobs(table, artifacts, config, 1, kinds=kinds, scenarios=scenarios, algorithms=algorithms):
            drawn[job.key] = str(job.draw(Path(out) / job.name))
    return memo, drawn


def density_job(csv_text: str, out: str) -> dict[str, str]:
    """The density figures of a crowd run's rows so far (CSV text, as trials.csv holds them) into
    `out`: digest -> path (:func:`~soadwa_cli.analysis.plots.density_jobs`)."""
    from soadwa_cli.analysis.crowd_tables import crowd_density_table, design_of, is_density_design
    from soadwa_cli.analysis.plots import crowd_density_figure, density_jobs

    trials = pd.read_csv(io.StringIO(csv_text))
    design = design_of(trials, [])
    if not is_density_design(design):
        return {}
    return {key: str(crowd_density_figure(Path(out) / name, g, title))
            for name, g, title, key in density_jobs(crowd_density_table(trials, design))}


def _as_saved(artifacts: dict) -> dict:
    """A trial's artifacts as trajectories.npz gives them back (float arrays, None left out)."""
    out = {}
    for alg, fields in artifacts.items():
        kept = {name: np.asarray(value, dtype=float) for name, value in fields.items() if value is not None}
        if kept:
            out[alg] = kept
    return out


class ScenarioJobs:
    """The scenario jobs of one experiment on `pool` (a process pool of the reproduction's own):
    see the module's text. `figures` and `views` say whether to draw and whether the claims read
    this experiment (its method views are then computed too)."""

    def __init__(self, cfg, pool: Executor, scratch: Path, alpha: float, figures: bool, views: bool,
                 per_scenario: bool = True):
        """`per_scenario`: whether the figures include each scenario's (False: a crowd run's density
        figures only, as :func:`experiment_figures` with ``per_scenario=False`` draws)."""
        self.pool, self.scratch, self.alpha, self.views = pool, Path(scratch), alpha, views
        self.figures = figures and per_scenario
        self.trials = cfg.trials
        self.reference = cfg.reference_algorithm
        self.names = [str(sc.name) for sc in cfg.scenarios]
        self.algorithms = [str(a) for a in cfg.algorithms]
        config = cfg.as_dict()  # what the figures read of the config the run's manifest records
        self.config = {key: config[key] for key in ("robot", "algorithm_specs") if key in config}
        from soadwa_cli.analysis.crowd_tables import crowd_design, is_density_design

        self.density = figures and is_density_design(crowd_design(config.get("scenarios", [])))
        self.by_map: dict[str, dict[int, list[dict]]] = {}  # a crowd run's finished scenarios' rows, by map
        self.density_sent: dict[str, tuple] = {}  # map -> the scenarios its density figure was drawn from
        self.density_futures: list[Future] = []
        self.draws_trial = 0 if cfg.keep_trajectories > 0 else None  # plot_results draws each scenario's first
        self.rows: dict[int, dict[int, list[dict]]] = {}
        self.futures: list[Future] = []
        self.failed = False
        shutil.rmtree(self.scratch, ignore_errors=True)  # an earlier session's, if any
        self.scratch.mkdir(parents=True, exist_ok=True)

    def on_trial(self, scenario_index: int, trial: int, rows: list[dict], artifacts: dict | None) -> None:
        """A trial is recorded: start the jobs its scenario is now ready for. Never raises (the jobs
        only save work; without them it is done at the end)."""
        if self.failed:
            return
        try:
            got = self.rows.setdefault(scenario_index, {})
            got[trial] = rows
            name = self.names[scenario_index]
            if self.figures and trial == self.draws_trial and artifacts:
                saved = _as_saved(artifacts)
                self._submit(rows, ("trajectory",), None, {(name, trial): saved})
            if len(got) == self.trials:
                ordered = [row for t in sorted(got) for row in got[t]]
                self._submit(ordered, ("box",), (self.reference, self.alpha, self.views), {})
                del self.rows[scenario_index]
                if self.density:
                    self._density(scenario_index, ordered)
        except Exception:
            self.failed = True

    def _density(self, scenario_index: int, rows: list[dict]) -> None:
        """A crowd run's density figure of a map, drawn once a scenario of another map is done (the
        scenarios run in order, so its own are then done too); the last map's is drawn with the
        run's files. Which map a figure belongs to, and whether it is the whole map's, only decides
        whether the work is useful: the run takes a figure whose rows have the same digest."""
        maps = {str(row.get("map")) for row in rows}
        mp = maps.pop() if len(maps) == 1 else "random map"
        self.by_map.setdefault(mp, {})[scenario_index] = rows
        for other, scenarios in self.by_map.items():
            done = tuple(sorted(scenarios))
            if other != mp and self.density_sent.get(other) != done:
                self.density_sent[other] = done
                text = pd.DataFrame([row for s in done for row in scenarios[s]]).to_csv(index=False, lineterminator="\n")
                out = self.scratch / f"density-{len(self.density_futures)}"  # its own: a map may be drawn again
                self.density_futures.append(self.pool.submit(density_job, text, str(out)))

    def density_drawn(self) -> dict[str, str]:
        """The density figures drawn ahead of time (digest -> path); those that failed left out."""
        drawn = {}
        for future in self.density_futures:
            try:
                drawn.update(future.result())
            except Exception:
                continue
        return drawn

    def _submit(self, rows: list[dict], kinds: tuple[str, ...], stats: tuple | None, artifacts: dict) -> None:
        text = pd.DataFrame(rows).to_csv(index=False, lineterminator="\n")
        figures = (str(self.scratch), self.config, self.names, self.algorithms, artifacts) if self.figures else None
        if stats is None and figures is None:
            return
        self.futures.append(self.pool.submit(scenario_job, text, kinds, stats, figures))

    def collect(self) -> tuple[StatsMemo, dict[str, str]]:
        """Wait for the jobs; what they made (those that failed are left out)."""
        memo, drawn = StatsMemo(), {}
        for future in self.futures:
            try:
                part, figures = future.result()
            except Exception:
                continue
            memo.update(part)
            drawn.update(figures)
        self.futures = []
        return memo, drawn

    def cancel(self) -> None:
        for future in self.futures:
            future.cancel()


def experiment_figures(folder: Path, drawn: dict | None = None, per_scenario: bool = True) -> list[Path]:
    """An experiment's figures (:func:`~soadwa_cli.analysis.plots.plot_results`) with those drawn
    ahead of time (`drawn`); a crowd run's density figures, which its run drew itself (its
    manifest lists them), are taken as they are, not drawn again. Without `per_scenario`, only
    those density figures (drawn here if the run did not)."""
    from soadwa_cli.analysis.crowd_outputs import FIGURE_PREFIX
    from soadwa_cli.analysis.plots import _read_trials, crowd_density_figures, plot_results

    folder = Path(folder)
    try:
        listed = json.loads((folder / "manifest.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        listed = []
    own = [folder / f for f in listed if isinstance(f, str) and f.startswith(f"figures/{FIGURE_PREFIX}")
           and f.endswith(".png") and (folder / f).is_file()]
    if not per_scenario:
        if own:
            return sorted(own)
        table = _read_trials(folder)
        table["scenario"] = table["scenario"].astype(str)
        return sorted(crowd_density_figures(folder, table, folder / "figures"))
    return sorted(plot_results(folder, drawn=drawn, density=not own) + own)


def report_parts_job(csv_text: str, label: str, name: str, config: dict) -> dict:
    """An experiment's report parts (:func:`~soadwa_cli.analysis.report.report_parts`, its planned
    turning left out) from trials.csv's text, as the report would read it: by a worker, from the
    moment trials.csv is written, beside the rest of the experiment's files."""
    from soadwa_cli.analysis.report import report_parts

    return report_parts(label, name, pd.read_csv(io.StringIO(csv_text)), None, config)

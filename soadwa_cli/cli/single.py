"""The single-shot commands: plan (one global path on a map) and simulate (one closed-loop
episode)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from soadwa_cli.cli.console import make_console, note, print_json
from soadwa_cli.cli.library import ensure_compiled, load_api
from soadwa_cli.cli.options import (CONFIG_SETTINGS_HELP, FRAME_HELP, MAP_HELP, PLOT_HELP, RESOLUTION_HELP,
                                    SET_SINGLE_HELP, THRESHOLD_HELP, UNKNOWN_AS_HELP)
from soadwa_cli.errors import InputError


def plan(map: str = typer.Option(..., "--map", help=MAP_HELP),
         start: str = typer.Option(..., help="Start X,Y: a cell, or metres with --frame map."),
         goal: str = typer.Option(..., help="Goal X,Y: a cell, or metres with --frame map."),
         frame: str = typer.Option("cells", "--frame", help=FRAME_HELP),
         algorithm: str = typer.Option("improved_astar", help="astar, astar_pruned, improved_astar (or their _plus "
                                                              "variants)."),
         connectivity: Optional[int] = typer.Option(None, help="4 or 8 (default: the config's, else 4)."),
         robot_radius: Optional[float] = typer.Option(None, help="Robot radius in metres (default: the config's, "
                                                                 "else 0.3)."),
         resolution: Optional[float] = typer.Option(None, help=RESOLUTION_HELP),
         config: Optional[str] = typer.Option(None, "--config", help=CONFIG_SETTINGS_HELP),
         pruning: Optional[str] = typer.Option(None, help="turning_reconnect (the article profile's reading of its two passes), two_pass (the other reading) or shortest."),
         smoothing: Optional[str] = typer.Option(None, help="bspline (the article's) or curvature."),
         profile: Optional[str] = typer.Option(None, help="Method profile: article (default) or soadwa; it fills "
                                                          "in what the config leaves out."),
         sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE", help=SET_SINGLE_HELP),
         unknown_as: Optional[str] = typer.Option(None, "--unknown-as", help=UNKNOWN_AS_HELP),
         threshold: Optional[float] = typer.Option(None, help=THRESHOLD_HELP),
         plot: Optional[Path] = typer.Option(None, help=PLOT_HELP),
         as_json: bool = typer.Option(False, "--json", help="Print the result as JSON.")):
    """Plan one global path on a map and print its metrics (exit status 1 unless a path is found:
    no_path, curvature_unmet, ...)."""
    api = load_api()
    ensure_compiled()
    result = api.plan_once(map, api.parse_endpoint(start, "--start", frame), api.parse_endpoint(goal, "--goal", frame),
                           algorithm, connectivity, robot_radius, resolution, config=config, sets=tuple(sets),
                           pruning=pruning, smoothing=smoothing, profile=profile, unknown_as=unknown_as,
                           threshold=threshold, plot=plot, frame=frame)
    for line in result["notes"] + result["warnings"]:
        note(line)
    if as_json:
        print_json(result)
    else:
        out = make_console(False)
        out.print(f"status: {result['status']}  expanded: {result['expanded']}  "
                  f"time: {result['planning_time_s'] * 1000:.1f} ms", markup=False)
        for k, v in (result["metrics"] or {}).items():
            out.print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}", markup=False)
    if "plot" in result:
        make_console(True).print(f"wrote {result['plot']}", markup=False, highlight=False, soft_wrap=True)
    if result["status"] != "found":
        raise typer.Exit(1)


def simulate(config: Optional[str] = typer.Argument(None, help="A config file or bundled config name."),
             algorithm: Optional[str] = typer.Option(
                 None, help="A closed-loop algorithm (dwa, soa_dwa, ...). Default with --map: soa_dwa_plus, the one "
                            "that did best on nav2's own maps (it replans and recovers, as nav2 does); with CONFIG: "
                            "soa_dwa, the article's method."),
             trial: int = typer.Option(0, help="Trial index: its seed stream gives the perturbations."),
             scenario: Optional[str] = typer.Option(None, help="Scenario of the config (default: the first)."),
             map: Optional[str] = typer.Option(None, "--map", help="Instead of CONFIG: " + MAP_HELP),
             start: Optional[str] = typer.Option(None, help="With --map: start X,Y (a cell, or metres with --frame "
                                                            "map)."),
             goal: Optional[str] = typer.Option(None, help="With --map: goal X,Y (a cell, or metres with --frame "
                                                          "map)."),
             frame: str = typer.Option("cells", "--frame", help="With --map: " + FRAME_HELP),
             resolution: Optional[float] = typer.Option(None, help="With --map: " + RESOLUTION_HELP),
             settings: Optional[str] = typer.Option(None, "--config", help="With --map: " + CONFIG_SETTINGS_HELP),
             robot_radius: Optional[float] = typer.Option(None, help="Robot radius in metres (default: the "
                                                                     "config's, else 0.3)."),
             sets: list[str] = typer.Option([], "--set", metavar="KEY=VALUE", help=SET_SINGLE_HELP),
             unknown_as: Optional[str] = typer.Option(None, "--unknown-as", help="With --map: " + UNKNOWN_AS_HELP),
             threshold: Optional[float] = typer.Option(None, help="With --map: " + THRESHOLD_HELP),
             plot: Optional[Path] = typer.Option(None, help=PLOT_HELP),
             as_json: bool = typer.Option(False, "--json", help="Print the outcome and trajectory as JSON.")):
    """Run one closed-loop episode and print its outcome and metrics (exit status 1 unless the goal
    is reached)."""
    if (config is None) == (map is None):
        raise InputError("simulate: give either CONFIG or --map (with --start and --goal)")
    if settings is not None and map is None:
        raise InputError("--config: goes with --map (for a config's own scenario, give it as CONFIG)")
    api = load_api()
    ensure_compiled()
    result = api.simulate_once(config if map is None else settings, algorithm, trial, scenario, map,
                               api.parse_endpoint(start, "--start", frame) if start else None,
                               api.parse_endpoint(goal, "--goal", frame) if goal else None, resolution,
                               sets=tuple(sets), robot_radius=robot_radius, unknown_as=unknown_as,
                               threshold=threshold, plot=plot, frame=frame)
    for line in result["notes"]:
        note(line)
    if "plot" in result:
        make_console(True).print(f"wrote {result['plot']}", markup=False, highlight=False, soft_wrap=True)
    if as_json:
        print_json(result)
    else:
        out = make_console(False)
        out.print(f"{result['algorithm']} on {result['scenario']}, trial {result['trial']}: "
                  f"{result['outcome']} {result['failure_reason'] or ''}".rstrip(), markup=False)
        for k, v in result["metrics"].items():
            if v is not None:
                out.print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}", markup=False)
    if result["outcome"] != "reached":  # collision, stuck, timeout: a valid request, a negative outcome
        raise typer.Exit(1)

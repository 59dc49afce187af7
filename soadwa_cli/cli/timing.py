"""The bench command: the timing figures of the hot loop, and with --scale the large-map targets."""

from __future__ import annotations

import typer

from soadwa_cli.cli.console import make_console, print_json
from soadwa_cli.cli.library import ensure_compiled


def bench(as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
          scale: bool = typer.Option(False, "--scale", help="The large-map targets (A* at 1000 x 1000 against "
                                     "pyastar2d, improved A*, episodes on 512 x 512 and 2000 x 2000 maps), each "
                                     "with its reference and pass/fail; several minutes.")):
    """Time the DWA step and a full SOA-DWA episode (median wall times on this machine)."""
    ensure_compiled()
    if scale:
        from soadwa_cli.bench_scale import run_scale_bench

        results = run_scale_bench(progress=None if as_json else
                                  lambda case: make_console(True).print(f"running {case} ...", markup=False))
        if as_json:
            print_json(results)
            return
        out_console = make_console(False)
        if results["install_hint"]:
            out_console.print(f"numba is not installed: the pure-Python A* was timed; {results['install_hint']}",
                              markup=False, highlight=False, soft_wrap=True)
        for row in results["targets"]:
            out_console.print(f"[{row['verdict']}] {row['target']}: {row['measured']} (limit {row['limit'] or '-'}; "
                              f"reference: {row['reference'] or '-'})", markup=False, highlight=False, soft_wrap=True)
        return
    from soadwa_cli.bench import run_bench

    figures = run_bench()
    if as_json:
        print_json(figures)
        return
    out = make_console(False)
    for key, label in (("dwa_step_default", f"default window ({figures['default_window']})"),
                       ("dwa_step_5x80", "5 x 80 window, 3.0 s horizon at 0.1 s")):
        out.print(f"DWA step, {label}: {figures[key + '_ms']:.3f} ms (numpy reference "
                  f"{figures[key + '_reference_ms']:.3f} ms, {figures[key + '_speedup']:.1f}x)")
    out.print(f"SOA-DWA episode on scenario2 with pedestrians: {figures['episode_s']:.3f} s "
              f"(numpy reference {figures['episode_reference_s']:.3f} s, {figures['episode_speedup']:.1f}x)")
    out.print(f"(median over {figures['steps_timed']} replayed steps with pedestrians in sensor range)")
    for line in field_planner_lines(figures):
        out.print(line, markup=False, highlight=False)


def field_planner_lines(figures: dict) -> list[str]:
    """The field's planners' rows of `soadwa bench` (compiled beside the numpy reference), then a
    line for each bench module that is not there."""
    rows, skipped = figures.get("field_planners", []), figures.get("field_planners_skipped", [])
    lines = ["nav2's planners (compiled vs numpy reference, same run):"] if rows or skipped else []
    for row in rows:
        note = f"; {row['note']}" if row.get("note") else ""
        ratio = f"{row['ratio']:.1f}x" if isinstance(row["ratio"], (int, float)) else str(row["ratio"])
        lines.append(f"  {row['name']}: {_time(row['compiled_s'])} (numpy reference {_time(row['reference_s'])}, "
                     f"{ratio}){note}")
    lines += [f"  skipped: {line}" for line in skipped]
    return lines


def _time(seconds: float) -> str:
    """A time in the unit that reads best: µs, ms or s."""
    if not isinstance(seconds, (int, float)):
        return str(seconds)
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} µs"
    return f"{seconds * 1e3:.3f} ms" if seconds < 1 else f"{seconds:.3f} s"

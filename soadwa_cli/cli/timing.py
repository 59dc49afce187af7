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

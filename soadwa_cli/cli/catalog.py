"""The commands that list what there is to run with: algorithms (built-in, a config's, the planner
plugins) and configs (the bundled configs and maps: list, show, copy)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from soadwa_cli.cli.console import make_console, print_json
from soadwa_cli.cli.library import load_api

configs_app = typer.Typer(no_args_is_help=False, invoke_without_command=True,
                          context_settings={"help_option_names": ["-h", "--help"]},
                          help="List, show and copy the bundled configs and maps.")


def _algorithm_line(spec: dict) -> list[str]:
    """Two lines of `soadwa algorithms`: the algorithm's slots, then its description."""
    glob = spec["global_method"] or (f"plugin {spec['global_planner_plugin']}" if spec["global_planner_plugin"]
                                    else "none")
    if spec["guidance"] is None:
        local = "none (global only)"
    elif spec["local_planner_plugin"]:
        local = f"plugin {spec['local_planner_plugin']}"
    else:
        local = "DWA: " + ", ".join(spec["terms"])
    parts = [f"global {glob}", f"guidance {spec['guidance'] or 'none'}", f"local {local}"]
    if spec["profile"]:
        parts.append(f"profile {spec['profile']}")
    for key in ("global_planner", "dwa", "global_planner_options", "local_planner_options"):
        if spec[key]:
            parts.append(f"{key} {json.dumps(spec[key], sort_keys=True)}")
    head = f"  {spec['name']:<22} " + "; ".join(parts)
    desc = spec["description"] + (f" (base: {spec['base']})" if spec.get("base") and
                                  spec["base"] not in spec["description"] else "")
    return [head] + ([f"  {'':<22} {desc}"] if desc else [])


def _parameter_lines(spec: dict, listed: dict[str, str]) -> list[str]:
    """The lines of an algorithm's plugin parameter tables (nav2's parameters: name = default unit,
    where nav2 sets it; what the config sets instead). A global planner's table is printed with the
    first algorithm that uses it; `listed` (target -> that algorithm) remembers which."""
    lines = []
    for kind in ("local", "global"):
        rows = spec.get("parameters", {}).get(kind)
        if not rows:
            continue
        target = spec[f"{kind}_planner_plugin"]
        if kind == "global" and target in listed and not spec[f"{kind}_planner_options"]:
            lines.append(f"  {'':<22} global planner options: those of {target}, listed with {listed[target]}")
            continue
        listed.setdefault(target, spec["name"])
        lines.append(f"  {'':<22} {kind} planner options ({target}; default, unit, where nav2 sets it):")
        for row in rows:
            unit = f" {row['unit']}" if row["unit"] else ""
            value = f" (this config: {json.dumps(row['value'])})" if "value" in row else ""
            lines.append(f"  {'':<24} {row['name']} = {json.dumps(row['default'])}{unit}{value}  [{row['source']}]")
    return lines


def algorithms(config: Optional[str] = typer.Option(None, "--config", help="List this config's algorithms "
                                                                           "(built-in and its own) instead."),
               as_json: bool = typer.Option(False, "--json", help="Print the list as JSON.")):
    """List the built-in algorithms (or a config's) with their fields, and the installed planner plugins."""
    listing = load_api().algorithm_listing(config)
    if as_json:
        print_json({"status": "ok", **listing})
        return
    out = make_console(False)
    where = f"algorithms of {listing['config_file']}" if config is not None else "built-in algorithms"
    out.print(f"{where}:", markup=False)
    listed: dict[str, str] = {}
    for spec in listing["algorithms"]:
        for line in _algorithm_line(spec) + _parameter_lines(spec, listed):
            out.print(line, markup=False)
    plugins = listing["plugins"]
    out.print(f"planner plugins installed (entry-point group {listing['entry_point_group']}): "
              + ("none" if not plugins else ""), markup=False)
    for name, target in plugins.items():
        out.print(f"  {name:<22} {target}", markup=False)


@configs_app.callback()
def configs_list(ctx: typer.Context):
    """List the bundled configs and maps (names usable anywhere a config or map is asked for)."""
    if ctx.invoked_subcommand is not None:
        return
    out = make_console(False)
    listing = load_api().bundled_listing()
    out.print("configs (soadwa configs show NAME; soadwa configs copy NAME DEST):", markup=False)
    for item in listing["configs"]:
        out.print(f"  {item['name']:<24} {item['description']}", markup=False)
    out.print("maps:", markup=False)
    for item in listing["maps"]:
        out.print(f"  {item['name']:<24} {item['description']}", markup=False)


@configs_app.command("show")
def configs_show(name: str = typer.Argument(..., help="A bundled config or map name (see 'soadwa configs').")):
    """Print a bundled config (or map) as it is, to start a new config from."""
    sys.stdout.write(load_api().bundled_text(name))
    sys.stdout.flush()


@configs_app.command("copy")
def configs_copy(name: str = typer.Argument(..., help="A bundled config or map name."),
                 dest: Path = typer.Argument(..., help="A file to create, or an existing folder to copy into."),
                 force: bool = typer.Option(False, "--force", help="Overwrite DEST if it exists.")):
    """Copy a bundled config (or map) to DEST; an existing file is kept unless --force."""
    written = load_api().copy_bundled(name, dest, force=force)
    make_console(True).print(f"copied {name} to {written}", markup=False, highlight=False)

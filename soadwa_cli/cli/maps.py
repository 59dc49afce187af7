"""The maps commands: convert a map file to another format, and show what a map holds."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from soadwa_cli.cli.console import make_console, note, print_json
from soadwa_cli.cli.library import load_api
from soadwa_cli.cli.options import RESOLUTION_HELP, THRESHOLD_HELP, UNKNOWN_AS_HELP

maps_app = typer.Typer(no_args_is_help=True, context_settings={"help_option_names": ["-h", "--help"]},
                       help="Convert map files and show what they hold.")


@maps_app.command("convert")
def maps_convert(src: str = typer.Argument(..., help="A map file in any readable format (see 'soadwa plan -h')."),
                 dest: Path = typer.Argument(..., help="The map to write: .yaml (ROS: with a .pgm beside it), .txt, "
                                                       ".npy or .map (MovingAI)."),
                 force: bool = typer.Option(False, "--force", help="Replace DEST (and its .pgm) if they exist."),
                 resolution: Optional[float] = typer.Option(None, help=RESOLUTION_HELP),
                 unknown_as: str = typer.Option("occupied", "--unknown-as",
                                                help="How unknown cells are written to formats without them."),
                 threshold: Optional[float] = typer.Option(None, help=THRESHOLD_HELP)):
    """Write a map in another format (by DEST's suffix), atomically; never over a file without --force."""
    written, notes = load_api().convert_map(src, dest, force=force, resolution=resolution, unknown_as=unknown_as,
                                            threshold=threshold)
    for line in notes:
        note(line)
    make_console(True).print("wrote " + ", ".join(str(p) for p in written), markup=False, highlight=False,
                             soft_wrap=True)


@maps_app.command("info")
def maps_info(path: str = typer.Argument(..., help="A map file in any readable format, or a bundled map name."),
              resolution: Optional[float] = typer.Option(None, help=RESOLUTION_HELP),
              unknown_as: str = typer.Option("occupied", "--unknown-as", help=UNKNOWN_AS_HELP),
              threshold: Optional[float] = typer.Option(None, help=THRESHOLD_HELP),
              as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")):
    """Show a map's size, resolution, origin, bounds and its occupied, free and unknown cells."""
    info = load_api().map_info(path, resolution=resolution, unknown_as=unknown_as, threshold=threshold)
    for line in info["notes"]:
        note(line)
    if as_json:
        print_json(info)
        return
    out = make_console(False)
    b = info["bounds_m"]
    for line in (f"file: {info['file']} ({info['format']})",
                 f"size: {info['width']} x {info['height']} cells of {info['resolution_m']:g} m",
                 f"origin: cell (0, 0) centred at ({info['origin'][0]:g}, {info['origin'][1]:g}) m; ROS origin "
                 f"(lower-left corner) [{info['ros_origin'][0]:g}, {info['ros_origin'][1]:g}, 0]",
                 f"bounds: x {b['xmin']:g} .. {b['xmax']:g} m, y {b['ymin']:g} .. {b['ymax']:g} m",
                 f"occupied: {info['occupied_cells']} cells ({info['occupied_pct']:.1f} %)",
                 f"unknown: {info['unknown_cells']} cells ({info['unknown_pct']:.1f} %), planned as {unknown_as}",
                 f"free: {info['free_cells']} cells ({info['free_pct']:.1f} %)"):
        out.print(line, markup=False, highlight=False)

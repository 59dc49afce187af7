"""Map files: convert a map to another format (``soadwa maps convert``) and describe one
(``soadwa maps info``)."""

from __future__ import annotations

from pathlib import Path

from soadwa_cli.api.inputs import check_number, map_path

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.


def convert_map(src: str | Path, dst: str | Path, force: bool = False, resolution: float | None = None,
                unknown_as: str = "occupied", threshold: float | None = None) -> tuple[list[Path], list[str]]:
    """`soadwa maps convert`: write map `src` as `dst` (ROS .yaml + .pgm, .txt, .npy or .map by
    its suffix), atomically and never over an existing file without `force`; returns the files
    written and notes on what the output format cannot keep."""
    from soadwa_cli.grids.formats.convert import convert_map as convert

    _map_file_options(resolution, unknown_as, threshold)
    return convert(map_path(src), dst, force=force, resolution=resolution, unknown_as=unknown_as,
                   threshold=threshold)


def map_info(path: str | Path, resolution: float | None = None, unknown_as: str = "occupied",
             threshold: float | None = None) -> dict:
    """`soadwa maps info`: size, resolution, origin, bounds and occupied / free / unknown shares."""
    from soadwa_cli.grids.formats.convert import map_info as info

    _map_file_options(resolution, unknown_as, threshold)
    return info(map_path(path), resolution=resolution, unknown_as=unknown_as, threshold=threshold)


def _map_file_options(resolution, unknown_as, threshold) -> None:
    from soadwa_cli.experiments.single import check_option

    if resolution is not None:
        check_number(resolution, "--resolution", 0.0, 100.0, low_open=True)
    if threshold is not None:
        check_number(threshold, "--threshold", 0.0, 1.0)
    check_option(unknown_as, "--unknown-as", ("occupied", "free"))

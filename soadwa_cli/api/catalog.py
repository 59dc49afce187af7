"""What there is to run with: the algorithms (built-in, a config's, the installed planner plugins:
``soadwa algorithms``) and the bundled configs and maps (``soadwa configs``: list, show, copy)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from soadwa_cli.errors import InputError, short

# The rest of the library is imported by the functions that need it, so that the light commands
# (configs, algorithms, maps info) load neither pandas, scipy, matplotlib nor numba.
if TYPE_CHECKING:
    from soadwa_cli.experiments.config import ExperimentConfig


def algorithm_listing(config: str | Path | ExperimentConfig | None = None) -> dict:
    """The built-in algorithms, or with `config` that config's algorithms (built-in and its own,
    with the global-planner and DWA settings each runs with), and the installed planner plugins
    (the entry points of the group ``soadwa.planners``). The `soadwa algorithms` data."""
    from soadwa_cli.experiments.plugins import ENTRY_POINT_GROUP, installed_plugins
    from soadwa_cli.experiments.registry import ALGORITHMS
    from soadwa_cli.experiments.schema import to_dict

    out: dict = {"entry_point_group": ENTRY_POINT_GROUP, "plugins": installed_plugins()}
    if config is None:
        out["algorithms"] = [{**spec.as_dict(), "defined_in": "built-in",
                              "parameters": plugin_parameter_tables(spec.as_dict(), out["plugins"])}
                             for spec in ALGORITHMS.values()]
        return out
    from soadwa_cli.experiments.config import ExperimentConfig, algorithm_settings, load_config

    cfg = config if isinstance(config, ExperimentConfig) else load_config(config, validate_maps=False)
    rows = []
    for name in cfg.algorithms:
        spec = cfg.algorithm(name)
        gp, dwa = algorithm_settings(cfg, spec)
        rows.append({**spec.as_dict(), "defined_in": "built-in" if name in ALGORITHMS else cfg.source,
                     "effective": {"global_planner": to_dict(gp), "dwa": to_dict(dwa)},
                     "parameters": plugin_parameter_tables(spec.as_dict(), out["plugins"])})
    out.update(config=cfg.name, config_file=cfg.source, algorithms=rows)
    return out


def plugin_parameter_tables(spec: dict, plugins: dict[str, str]) -> dict[str, list[dict]]:
    """For each planner plugin of the algorithm `spec` (an ``AlgorithmSpec.as_dict()``) whose module
    has a parameter table (``NAV2_PARAMETERS``): "global" / "local" -> its rows (name, default,
    unit, source), each with the ``value`` the algorithm's options set, if they set it. Read from
    the module's source, not imported (this stays a light command); a plugin without a table, or
    whose module is not there, has no entry. `plugins`: the installed names -> targets."""
    from soadwa_cli.experiments.builtin_plugins import plugin_parameters

    out: dict[str, list[dict]] = {}
    for kind in ("global", "local"):
        ref = spec.get(f"{kind}_planner_plugin")
        if not ref:
            continue
        rows = plugin_parameters(ref if ":" in ref else plugins.get(ref, ref))
        if rows is None:
            continue
        options = spec.get(f"{kind}_planner_options") or {}
        out[kind] = [{**row, **({"value": options[row["name"]]} if row["name"] in options else {})} for row in rows]
    return out


def bundled_listing() -> dict[str, list[dict]]:
    """The bundled configs (name, description) and maps (name, size)."""
    from soadwa_cli.experiments.resources import bundled_dir
    from soadwa_cli.yaml_loader import read_yaml_file
    from soadwa_cli.grids.formats import load_map

    configs = []
    for path in sorted(bundled_dir("configs").glob("*.y*ml")):
        description = ""
        try:
            data = read_yaml_file(path)  # not config.read_yaml: the config module loads the simulator
            if isinstance(data, dict):
                description = str(data.get("description", "")) if "algorithms" in data else "the scenario library"
        except InputError:
            pass
        configs.append({"name": path.stem, "file": str(path), "description": description})
    maps = []
    base = bundled_dir("maps")
    for path in sorted(p for p in base.rglob("*") if p.is_file()):  # also maps/movingai/...
        if path.suffix not in BUNDLED_MAP_SUFFIXES:
            continue
        try:
            if path.suffix == ".scen":
                from soadwa_cli.experiments.problem_sets import read_scen

                description = f"MovingAI problem set: {len(read_scen(path))} problems"
            else:
                grid = load_map(path)
                description = (f"{grid.width} x {grid.height} cells, {grid.obstacle_count} occupied "
                               f"({100 * grid.coverage:.1f} %)")
        except InputError as exc:
            description = f"unreadable: {exc}"
        name = path.relative_to(base).as_posix()
        maps.append({"name": name if path.suffix == ".scen" else name[:-len(path.suffix)], "file": str(path),
                     "description": description})
    from soadwa_cli.grids.formats.barn import listing_entry

    try:
        maps.append(listing_entry())  # the 300 BARN worlds, one line
    except InputError as exc:
        maps.append({"name": "barn_N", "file": "", "description": f"unreadable: {exc}"})
    return {"configs": configs, "maps": maps}


BUNDLED_MAP_SUFFIXES = (".txt", ".npy", ".map", ".scen")


def bundled_file(name: str) -> Path:
    """The bundled config or map called `name` (with or without its suffix)."""
    from soadwa_cli.experiments.resources import bundled_dir

    from soadwa_cli.grids.formats.barn import bundled_barn_path

    barn = bundled_barn_path(name)
    if barn is not None:  # barn_N: a virtual path into the BARN archive
        return barn
    inside = "\\" not in name and not Path(name).is_absolute() and ".." not in Path(name).parts
    for kind, suffixes in (("configs", (".yaml", ".yml")), ("maps", BUNDLED_MAP_SUFFIXES)):
        folder = bundled_dir(kind)
        for candidate in [name] + [name + s for s in suffixes]:
            path = folder / candidate
            if inside and ("/" not in name or kind == "maps") and path.suffix in suffixes and path.is_file():
                return path
    known = sorted({p.stem for p in bundled_dir("configs").iterdir() if p.suffix in (".yaml", ".yml")}
                   | {p.relative_to(bundled_dir("maps")).with_suffix("").as_posix()
                      for p in bundled_dir("maps").rglob("*") if p.suffix in (".txt", ".npy", ".map")})
    raise InputError(f"no bundled config or map named {short(name)} (bundled: {', '.join(known)})")


def bundled_text(name: str) -> str:
    path = bundled_file(name)
    if path.suffix in (".npy", ".barn"):
        from soadwa_cli.grids.formats import format_text_map, load_map

        return format_text_map(load_map(path).occupancy)
    return path.read_text(encoding="utf-8")


def copy_bundled(name: str, dest: str | Path, force: bool = False) -> Path:
    """Copy a bundled config or map to `dest` (a file, or an existing folder); never overwrites an
    existing file unless `force`. Returns the file written."""
    from soadwa_cli.fileio import atomic_write_bytes

    src = bundled_file(name)
    if src.suffix == ".barn":
        raise InputError(f"{name} is a BARN world built from maps/barn/barn_worlds.npz, not a file; write it with "
                         f"'soadwa maps convert {name} DEST.yaml' (a ROS map keeps its 0.15 m cells and origin)")
    dest = Path(dest)
    if dest.is_dir():
        dest = dest / src.name
    if dest.is_dir():
        raise InputError(f"{dest}: is a folder")
    if (dest.exists() or dest.is_symlink()) and not force:
        raise InputError(f"{dest}: already exists; use --force to overwrite it")
    if not dest.parent.is_dir():
        raise InputError(f"{dest}: the folder {dest.parent} does not exist")
    try:
        atomic_write_bytes(dest, src.read_bytes())
    except OSError as exc:
        raise InputError(f"{dest}: cannot write ({exc.strerror or exc})") from None
    return dest

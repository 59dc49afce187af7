"""Write the 300 BARN worlds as soadwa's bundled archive ``maps/barn/barn_worlds.npz``.

Usage::

    python tools/barn_worlds.py GIT_DIR [--out maps/barn]

GIT_DIR is a clone (bare or not) of the MIT-licensed ``Daffan/the-barn-challenge`` repository;
the files are read from its HEAD with ``git show`` (``jackal_helper/worlds/BARN/world_N.world``,
``.../path_files/path_N.npy``, ``LICENSE``). Written: ``barn_worlds.npz``, ``LICENSE`` (the
repository's, verbatim) and ``SOURCE`` (repository, commit, what was derived and the checks).

Per world (see :mod:`soadwa_cli.benchmarks.barn` for the layout):

1. the cylinders' poses (the ``<model name='unit_cylinder_K'>`` of the world, radius 0.075 m) go
   to lattice cells: column (x + 4.425) / 0.15, row (y - 0.075) / 0.15, each checked to lie on the
   lattice within 1 mm;
2. the cells outside the field must be exactly the start area's walls (side walls and back wall);
3. the field's omitted interiors are restored. The generator's world writer writes an obstacle
   cell only if one of its 8 neighbours in the 30 x 30 field is free (a cell on the field's edge
   always), so a hidden cell is an obstacle all of whose 8 neighbours are obstacles, and a hidden
   region is an 8-connected component of unwritten cells that is not 8-connected to the free
   space outside the field. Not every such enclosed component is hidden: some are free pockets
   (filling all of them would leave a written cylinder with no free neighbour, which the writer
   never writes; SOURCE counts them). Rule (:func:`restore`): fill the consistent set of
   enclosed components with the most cells. Either reading of a component is unreachable for
   the robot (no free 8-neighbour outside it), so planning and driving do not depend on it. The
   round trip checks the result: writing the restored field again with the writer's rule must
   give exactly the world's cylinders;
4. the A* path (``path_N.npy``, field cells (x, y) of the generator's C-space) is checked free:
   every path cell's centre must be at least the Jackal's circumscribed radius from every
   obstacle square, and the largest radius for which all paths are free is recorded;
5. L, the path length as run.py computes it (:func:`soadwa_cli.benchmarks.barn.path_length_m`).

Stored: ``fields`` (the 300 restored 30 x 30 fields, bit-packed), ``path_offsets`` /
``path_cells`` (the paths as field cells, concatenated), ``path_length_m``, ``cylinders`` (the
count in each world file), ``filled`` (restored cells per world) and ``source_commit``.
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from soadwa_cli.benchmarks import barn  # noqa: E402

WORLD = "jackal_helper/worlds/BARN/world_{}.world"
PATH = "jackal_helper/worlds/BARN/path_files/path_{}.npy"
EIGHT = np.ones((3, 3), dtype=bool)


def git_show(git_dir: Path, name: str) -> bytes:
    return subprocess.run(["git", "-C", str(git_dir), "show", f"HEAD:{name}"], check=True,
                          capture_output=True).stdout


def cylinders(world_xml: bytes) -> np.ndarray:
    """(K, 2) x, y of every unit cylinder model of a .world file (its definition, not its state)."""
    root = ET.fromstring(world_xml)
    out = []
    for model in root.find("world").findall("model"):
        if not model.get("name", "").startswith("unit_cylinder"):
            continue
        radius = float(model.find("link/collision/geometry/cylinder/radius").text)
        if abs(radius - barn.CYLINDER_RADIUS) > 1e-9:
            raise ValueError(f"{model.get('name')}: radius {radius}")
        x, y = (float(v) for v in model.find("pose").text.split()[:2])
        out.append((x, y))
    return np.array(out)


def lattice(xy: np.ndarray) -> np.ndarray:
    """bool [row, col] of the lattice (rows 0..63, columns 0..29) with a cylinder."""
    col = (xy[:, 0] - barn.FIELD_X0) / barn.RESOLUTION
    row = (xy[:, 1] - barn.LATTICE_Y0) / barn.RESOLUTION
    if np.abs(col - np.round(col)).max() > 1e-3 / barn.RESOLUTION or np.abs(row - np.round(row)).max() > 1e-3 / barn.RESOLUTION:
        raise ValueError("a cylinder off the 0.15 m lattice")
    col, row = np.round(col).astype(int), np.round(row).astype(int)
    rows = barn.FIELD_ROW0 + barn.FIELD_ROWS
    if col.min() < 0 or col.max() >= barn.FIELD_COLS or row.min() < 0 or row.max() >= rows:
        raise ValueError("a cylinder outside the start area and the field")
    g = np.zeros((rows, barn.FIELD_COLS), dtype=bool)
    g[row, col] = True
    if g.sum() != len(xy):
        raise ValueError("two cylinders on one cell")
    return g


def written(field: np.ndarray) -> np.ndarray:
    """The cells the world writer writes: obstacles with a free 8-neighbour, or on the edge."""
    padded = np.pad(field, 1, constant_values=False)  # outside the field counts as free (written)
    all_filled = ndimage.binary_erosion(padded, structure=EIGHT, border_value=0)[1:-1, 1:-1]
    return field & ~all_filled


def restore(field_written: np.ndarray) -> tuple[np.ndarray, int]:
    """(the restored field, the number of its enclosed components whose reading is not forced).

    The enclosed components (8-connected unwritten cells not 8-connected to the free space
    around the field) are the candidates. Filling a set of them is consistent with the world
    file when every written cell not on the field's edge keeps a free 8-neighbour (else the
    writer would have omitted it). Chosen: the consistent set with the most filled cells (exact,
    over each group of components that share such a written cell; ties: the first set found,
    components in row-major order of their first cells). A component is "not forced" when
    another set of its group with as many filled cells is consistent too."""
    rows, cols = field_written.shape
    padded = np.pad(~field_written, 1, constant_values=True)  # the free space around the field
    all_labels, n = ndimage.label(padded, structure=EIGHT)
    outside = int(all_labels[0, 0])
    labels = all_labels[1:-1, 1:-1]
    comps = [k for k in range(1, n + 1) if k != outside]
    if not comps:
        return field_written.copy(), 0
    # for each inner written cell with no free neighbour outside the candidates: the candidates
    # around it (at least one of them must stay free)
    constraints = []
    for r in range(1, rows - 1):
        for c in range(1, cols - 1):
            if not field_written[r, c]:
                continue
            near = labels[r - 1:r + 2, c - 1:c + 2]
            if (near == outside).any():
                continue
            ks = frozenset(int(k) for k in near.ravel() if k > 0)
            if ks:
                constraints.append(ks)
    parent = {k: k for k in comps}

    def find(k):
        while parent[k] != k:
            k = parent[k]
        return k

    for ks in constraints:
        ks = sorted(ks)
        for k in ks[1:]:
            a, b = find(k), find(ks[0])
            if a != b:
                parent[max(a, b)] = min(a, b)
    size = {k: int((labels == k).sum()) for k in comps}
    fill, not_forced = set(), 0
    for root in sorted({find(k) for k in comps}):
        group = [k for k in comps if find(k) == root]
        rules = [ks for ks in constraints if ks & set(group)]
        if len(group) > 16:
            raise ValueError(f"{len(group)} linked enclosed components: too many to search")
        best, best_cells, ties = set(), -1, 0
        for mask in range((1 << len(group)) - 1, -1, -1):  # all filled first
            chosen = {k for i, k in enumerate(group) if mask >> i & 1}
            if any(ks <= chosen for ks in rules):
                continue  # a written cell would lose its last free neighbour
            cells = sum(size[k] for k in chosen)
            if cells > best_cells:
                best, best_cells, ties = chosen, cells, 0
            elif cells == best_cells:
                ties += 1
        fill |= best
        if ties:
            not_forced += len(group)
    restored = field_written | np.isin(labels, sorted(fill))
    return restored, not_forced


def enclosed(field_written: np.ndarray) -> np.ndarray:
    """bool [row, col]: the unwritten field cells not 8-connected to the free space around the field."""
    labels, _ = ndimage.label(np.pad(~field_written, 1, constant_values=True), structure=EIGHT)
    return (labels != labels[0, 0])[1:-1, 1:-1] & ~field_written


def gap_to_squares(occ: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Distance (m) from each cell centre (x, y) to the nearest occupied square."""
    ys, xs = np.nonzero(occ)
    dx = np.maximum(np.abs(cells[:, None, 0] - xs[None, :]) - 0.5, 0)
    dy = np.maximum(np.abs(cells[:, None, 1] - ys[None, :]) - 0.5, 0)
    return np.hypot(dx, dy).min(axis=1) * barn.RESOLUTION


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("git_dir", type=Path)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "maps" / "barn")
    args = ap.parse_args(argv)
    commit = subprocess.run(["git", "-C", str(args.git_dir), "rev-parse", "HEAD"], check=True, capture_output=True,
                            text=True).stdout.strip()
    walls = barn.start_area_walls()[:barn.FIELD_ROW0, barn.MARGIN_COLS:barn.MARGIN_COLS + barn.FIELD_COLS]
    fields, counts, filled, lengths, paths, min_gap, ambiguous, pockets = [], [], [], [], [], [], 0, []
    worst = (np.inf, -1)
    for n in range(barn.N_WORLDS):
        g = lattice(cylinders(git_show(args.git_dir, WORLD.format(n))))
        counts.append(int(g.sum()))
        if not np.array_equal(g[:barn.FIELD_ROW0], walls):
            raise ValueError(f"world {n}: the start area is not the expected walls")
        seen = g[barn.FIELD_ROW0:]
        field, amb = restore(seen)
        ambiguous += amb
        pockets.append(int((enclosed(seen) & ~field).sum()))
        if not np.array_equal(written(field), seen):
            raise ValueError(f"world {n}: the restored field does not write back to the world's cylinders")
        path = np.load(io.BytesIO(git_show(args.git_dir, PATH.format(n))), allow_pickle=False).astype(int)
        if path.ndim != 2 or path.shape[1] != 2 or path.min() < 0 or path.max() >= barn.FIELD_COLS:
            raise ValueError(f"world {n}: unexpected path array {path.shape}")
        if field[path[:, 1], path[:, 0]].any():
            raise ValueError(f"world {n}: an A* path cell is an obstacle")
        occ = barn.start_area_walls()
        occ[barn.FIELD_ROW0:barn.FIELD_ROW0 + barn.FIELD_ROWS, barn.MARGIN_COLS:barn.MARGIN_COLS + barn.FIELD_COLS] = field
        cells = np.column_stack(barn.field_cell_to_map(path[:, 0], path[:, 1]))
        gap = gap_to_squares(occ, cells)
        min_gap.append(float(gap.min()))
        if gap.min() < worst[0]:
            worst = (float(gap.min()), n)
        fields.append(field)
        filled.append(int((field & ~seen).sum()))
        lengths.append(barn.path_length_m(path))
        paths.append(path.astype(np.uint8))
    fields = np.array(fields)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in paths])]).astype(np.int32)
    args.out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out / "barn_worlds.npz", fields=np.packbits(fields.reshape(len(fields), -1), axis=1),
                        field_shape=np.array(fields.shape, dtype=np.int32), path_offsets=offsets,
                        path_cells=np.concatenate(paths), path_length_m=np.array(lengths),
                        cylinders=np.array(counts, dtype=np.int32), filled=np.array(filled, dtype=np.int32),
                        source_commit=np.array(commit))
    (args.out / "LICENSE").write_bytes(git_show(args.git_dir, "LICENSE"))
    radius = barn.CIRCUMSCRIBED_RADIUS_M
    free_for = sum(g >= radius for g in min_gap)
    summary = [
        "The 300 BARN worlds, derived from Daffan/the-barn-challenge (MIT License, see LICENSE here).",
        f"commit: {commit}",
        "files read: jackal_helper/worlds/BARN/world_N.world, jackal_helper/worlds/BARN/path_files/path_N.npy",
        "written by: tools/barn_worlds.py (see its docstring for the rules and checks)",
        f"cylinders per world: {min(counts)} .. {max(counts)}; omitted interior cells restored: {sum(filled)} "
        f"in {sum(f > 0 for f in filled)} worlds; enclosed cells kept free (in no largest consistent fill): "
        f"{sum(pockets)} in {sum(p > 0 for p in pockets)} worlds; enclosed components whose reading is not forced "
        f"(another reading as large is consistent; unreachable either way): {ambiguous}",
        f"A* path cells: {int(offsets[-1])} in {barn.N_WORLDS} worlds, all free; every path cell is free for a "
        f"disc of radius <= {min(min_gap):.3f} m (the nearest obstacle square to a path cell centre, world {worst[1]}); "
        f"free for the Jackal's circumscribed disc ({radius:.4f} m) in {free_for} of {barn.N_WORLDS} worlds",
        f"L (run.py's path length): {min(lengths):.3f} .. {max(lengths):.3f} m",
    ]
    (args.out / "SOURCE").write_text("\n".join(summary) + "\n", encoding="utf-8")
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

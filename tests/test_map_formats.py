"""The map readers and writers (issue 9 item 1, issue 8 item 4): ROS map_server maps in every mode
with nav2's semantics, plain images, and malformed text, .npy and MovingAI files; `maps convert`
and `maps info`.

Every image here is written by hand (ASCII PGMs, or a few pixels through Pillow), so that each
expected cell follows from nav2's rules by arithmetic in the test itself.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from soadwa_cli import api
from soadwa_cli.errors import InputError
from soadwa_cli.grids.formats import load_map, save_map
from soadwa_cli.grids.formats.ros import read_ros_yaml, ros_cell_values
from soadwa_cli.grids.grid import GridMap

ROS_KEYS = "resolution: 0.5\norigin: [-2.0, 3.0, 0.0]\nnegate: {negate}\noccupied_thresh: {occ}\nfree_thresh: {free}\n"


def ros_map(tmp_path: Path, pixels: str | bytes, name: str = "m", negate=0, occ=0.65, free=0.196,
            mode: str | None = None, image_name: str | None = None, extra: str = "") -> Path:
    """A ROS map: `pixels` is a PGM text ("P2 ...") or the bytes of any image file."""
    image_name = image_name or f"{name}.pgm"
    image = tmp_path / image_name
    if isinstance(pixels, str):
        image.write_text(pixels)
    else:
        image.write_bytes(pixels)
    text = f"image: {image_name}\n" + ROS_KEYS.format(negate=negate, occ=occ, free=free)
    if mode is not None:
        text += f"mode: {mode}\n"
    path = tmp_path / f"{name}.yaml"
    path.write_text(text + extra)
    return path


def png_bytes(array: np.ndarray, mode: str) -> bytes:
    import io

    buf = io.BytesIO()
    Image.fromarray(np.asarray(array, dtype=np.uint8), mode).save(buf, format="PNG")
    return buf.getvalue()


# A 3 x 2 grey image, top row first. With the thresholds 0.65 / 0.196 and p = 1 - v / 255:
#   0 -> p 1.0 occupied; 254 -> p 0.004 free; 205 -> p 0.19608 unknown (not below 0.196);
#   255 -> p 0 free; 100 -> p 0.608 unknown; 89 -> p 0.651 occupied (above 0.65).
PGM = "P2\n3 2\n255\n0 254 205\n255 100 89\n"


# ----------------------------------------------------------------------------- ROS: trinary

def test_ros_trinary_values_y_flip_and_origin(tmp_path):
    path = ros_map(tmp_path, PGM)
    meta = read_ros_yaml(path)
    values = ros_cell_values(meta)
    # our y = 0 is the image's bottom row
    assert values.tolist() == [[0, -1, 100], [100, 0, -1]]
    grid = load_map(path)
    assert (grid.width, grid.height, grid.resolution) == (3, 2, 0.5)
    assert grid.occupancy.tolist() == [[False, True, True], [True, False, True]]  # unknown planned as occupied
    assert grid.unmapped.tolist() == [[False, True, False], [False, False, True]]
    # nav2's origin is the lower-left corner; ours is the centre of cell (0, 0), half a cell in
    assert grid.origin == (-1.75, 3.25)
    assert grid.cell_to_world((0, 0)) == (-1.75, 3.25)
    assert grid.cell_to_world((2, 1)) == (-0.75, 3.75)
    assert grid.bounds == (-2.0, -0.5, 3.0, 4.0)  # corner (-2, 3), 3 x 2 cells of 0.5 m
    assert grid.world_to_cell((-1.9, 3.1)) == (0, 0)  # just inside the lower-left corner


def test_ros_unknown_as_free(tmp_path):
    grid = load_map(ros_map(tmp_path, PGM), unknown_as="free")
    assert grid.occupancy.tolist() == [[False, False, True], [True, False, False]]
    assert grid.unmapped.tolist() == [[False, True, False], [False, False, True]]
    with pytest.raises(InputError, match="unknown_as"):
        load_map(ros_map(tmp_path, PGM), unknown_as="maybe")


def test_ros_negate_swaps_black_and_white(tmp_path):
    # p = v / 255: 0 free, 254 occupied, 205 (0.804) occupied, 255 occupied, 100 (0.392) unknown, 89 (0.349) unknown
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, PGM, negate=1)))
    assert values.tolist() == [[100, -1, -1], [0, 100, 100]]
    for negate in ("true", "false"):
        assert read_ros_yaml(ros_map(tmp_path, PGM, negate=negate)).negate is (negate == "true")


@pytest.mark.parametrize("occ, free, expected", [
    # thresholds move the three bands: the top row is 0, 254, 205; the bottom 255, 100, 89
    (0.65, 0.196, [[0, -1, 100], [100, 0, -1]]),
    (0.65, 0.2, [[0, -1, 100], [100, 0, 0]]),      # 205 (p 0.19608) is now below free_thresh
    (0.652, 0.196, [[0, -1, -1], [100, 0, -1]]),   # 89 (p 0.65098) is no longer above occupied_thresh
    (0.6, 0.196, [[0, 100, 100], [100, 0, -1]]),   # 100 (p 0.608) is above 0.6
    (0.99, 0.01, [[0, -1, -1], [100, 0, -1]]),     # only black is occupied, only near-white free
])
def test_ros_thresholds(tmp_path, occ, free, expected):
    assert ros_cell_values(read_ros_yaml(ros_map(tmp_path, PGM, occ=occ, free=free))).tolist() == expected


def test_ros_rgb_is_averaged_and_alpha_averaged_in_trinary(tmp_path):
    rgb = np.array([[[255, 0, 0], [255, 255, 0], [0, 0, 0]]])  # shades 1/3, 2/3, 0
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, png_bytes(rgb, "RGB"), image_name="c.png")))
    assert values.tolist() == [[100, -1, 100]]  # p 0.667 > 0.65; p 0.333 between; p 1
    # RGBA in trinary mode: nav2 averages the alpha (1 = opaque) in with R, G and B
    rgba = np.array([[[255, 255, 255, 0], [0, 0, 0, 255], [255, 255, 255, 255], [0, 0, 0, 0]]])
    # shades: (3 + 0) / 4 = 0.75 -> p 0.25 unknown; 0.25 -> p 0.75 occupied; 1 -> free; 0 -> p 1 occupied
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, png_bytes(rgba, "RGBA"), image_name="a.png")))
    assert values.tolist() == [[-1, 100, 0, 100]]
    # grey with alpha, and a palette image
    la = np.array([[[255, 0], [255, 255]]])
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, png_bytes(la, "LA"), image_name="la.png")))
    assert values.tolist() == [[-1, 0]]
    pal = Image.fromarray(np.array([[0, 1]], np.uint8), "P")
    pal.putpalette([0, 0, 0, 255, 255, 255] + [0] * 762)
    pal.save(tmp_path / "p.png")
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, (tmp_path / "p.png").read_bytes(), image_name="p2.png")))
    assert values.tolist() == [[100, 0]]


def test_ros_16_bit_pgm(tmp_path):
    data = b"P5\n3 1\n65535\n" + struct.pack(">HHH", 0, 65535, 32768)
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, data)))
    assert values.tolist() == [[100, 0, -1]]  # shade 0, 1, 0.5


# ----------------------------------------------------------------------------- ROS: scale and raw

def test_ros_scale_mode(tmp_path):
    occ, free = 0.65, 0.196
    grey = [0, 255, 128, 150, 89]
    rgba = np.array([[[v, v, v, 255] for v in grey] + [[255, 255, 255, 0], [0, 0, 0, 254]]])
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, png_bytes(rgba, "RGBA"), image_name="s.png",
                                                   mode="scale")))
    expected = []
    for v in grey:
        p = 1 - v / 255
        expected.append(100 if p > occ else 0 if p < free else int(np.rint((p - free) / (occ - free) * 100)))
    expected += [-1, -1]  # not fully opaque: unknown, whatever the colour
    assert values.tolist() == [expected]
    assert expected[2:4] == [67, 48]  # in between the thresholds: a scaled value
    # a planner reads only 100 as occupied (nav2's static layer defaults); in-between values are free
    grid = load_map(tmp_path / "m.yaml")
    assert grid.occupancy.tolist() == [[True, False, False, False, True, True, True]]
    assert grid.unmapped.tolist() == [[False] * 5 + [True, True]]
    # an image without alpha is fully opaque
    values = ros_cell_values(read_ros_yaml(ros_map(tmp_path, "P2\n2 1\n255\n0 128\n", mode="scale")))
    assert values.tolist() == [[100, 67]]


def test_ros_raw_mode(tmp_path):
    # raw: the value is round(255 * shade) when at most 100, else unknown; negate does not apply
    for negate in (0, 1):
        path = ros_map(tmp_path, "P2\n6 1\n255\n0 100 50 101 255 99\n", mode="raw", negate=negate)
        assert ros_cell_values(read_ros_yaml(path)).tolist() == [[0, 100, 50, -1, -1, 99]]
        assert load_map(path).occupancy.tolist() == [[False, True, False, True, True, False]]


# ----------------------------------------------------------------------------- ROS: bad files

@pytest.mark.parametrize("text, expected", [
    ("image: m.pgm\n", "missing key 'resolution'"),
    ("- 1\n- 2\n", "not a ROS map YAML"),
    ("image: [m.pgm\n", "malformed YAML"),
    ("image: ''\n" + ROS_KEYS.format(negate=0, occ=0.65, free=0.196), "key 'image'"),
    ("image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     "key 'resolution': must be in"),
    ("image: m.pgm\nresolution: fine\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     "key 'resolution': expected a number"),
    ("image: m.pgm\nresolution: .nan\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     "finite"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     r"key 'origin': expected \[x, y, yaw\]"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, a, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     r"key 'origin\[1\]'"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     "a yaw of 0.5 rad .* is not supported"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 2\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     "key 'negate': expected 0 or 1"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.2\nfree_thresh: 0.6\n",
     "free_thresh must be smaller than occupied_thresh"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 1.5\nfree_thresh: 0.196\n",
     r"key 'occupied_thresh': must be in \[0, 1\]"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
     "mode: fancy\n", "key 'mode': expected one of trinary, scale, raw"),
    ("image: gone.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     "the image file .*gone.pgm is not there"),
])
def test_ros_bad_yaml_is_one_line_naming_the_file(tmp_path, text, expected):
    (tmp_path / "m.pgm").write_text(PGM)
    path = tmp_path / "m.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=expected) as info:
        load_map(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_ros_bad_images(tmp_path):
    path = ros_map(tmp_path, "this is not an image\n")
    with pytest.raises(InputError, match="not an image file that Pillow can read"):
        load_map(path)
    noise = np.random.default_rng(0).integers(0, 256, (64, 64))
    data = png_bytes(noise, "L")
    path = ros_map(tmp_path, data[:len(data) // 2], image_name="cut.png")
    with pytest.raises(InputError, match="cut.png: cannot (decode|read) the image"):
        load_map(path)
    (tmp_path / "bin.yaml").write_bytes(b"image: \xff\xfe\n")
    with pytest.raises(InputError, match="bin.yaml: not UTF-8"):
        load_map(tmp_path / "bin.yaml")


def test_ros_image_path_is_relative_to_the_yaml_or_absolute(tmp_path, monkeypatch):
    sub = tmp_path / "maps"
    sub.mkdir()
    ros_map(sub, PGM, name="rel")
    monkeypatch.chdir(tmp_path)  # the image is found beside the YAML, not in the current folder
    assert load_map(Path("maps/rel.yaml")).width == 3
    (tmp_path / "abs.yaml").write_text(f"image: {sub / 'rel.pgm'}\n" + ROS_KEYS.format(negate=0, occ=0.65, free=0.196))
    assert load_map(tmp_path / "abs.yaml").unmapped.sum() == 2


def test_ros_resolution_must_match(tmp_path):
    path = ros_map(tmp_path, PGM)
    assert load_map(path, resolution=0.5).resolution == 0.5
    with pytest.raises(InputError, match="a ROS map brings its own"):
        load_map(path, resolution=0.1)


# ----------------------------------------------------------------------------- plain images

def test_plain_image_threshold_resolution_and_transparency(tmp_path):
    grey = np.array([[0, 100, 200], [255, 127, 128]], np.uint8)  # top row first
    path = tmp_path / "plain.png"
    path.write_bytes(png_bytes(grey, "L"))
    grid = load_map(path, resolution=0.25)
    assert (grid.width, grid.height, grid.resolution, grid.origin) == (3, 2, 0.25, (0.0, 0.0))
    # brightness below 0.5 is occupied: 0, 100 (0.39), 127 (0.498); 128 (0.502) is free
    assert grid.occupancy.tolist() == [[False, True, False], [True, True, False]]
    assert grid.unmapped is None
    assert load_map(path, threshold=0.3).occupancy.tolist() == [[False, False, False], [True, False, False]]
    assert load_map(path, threshold=0.9).occupancy.tolist() == [[False, True, True], [True, True, True]]
    # transparent pixels are composited on white: free
    rgba = np.array([[[0, 0, 0, 0], [0, 0, 0, 255]]])
    (tmp_path / "t.png").write_bytes(png_bytes(rgba, "RGBA"))
    assert load_map(tmp_path / "t.png").occupancy.tolist() == [[False, True]]
    # a ROS map's image read on its own is a plain image (two states)
    (tmp_path / "r.pgm").write_text(PGM)
    assert load_map(tmp_path / "r.pgm").occupancy.tolist() == [[False, True, True], [True, False, False]]
    with pytest.raises(InputError, match="threshold applies to image maps"):
        load_map(ros_map(tmp_path, PGM), threshold=0.5)
    with pytest.raises(InputError, match=r"threshold: must be in \[0, 1\]"):
        load_map(path, threshold=2.0)


# ----------------------------------------------------------------------------- round trips

def _grid_with_unknown(unknown_as: str) -> GridMap:
    rng = np.random.default_rng(3)
    occ = rng.random((7, 9)) < 0.3
    unknown = (rng.random((7, 9)) < 0.2) & ~occ
    planned = occ | unknown if unknown_as == "occupied" else occ
    return GridMap(planned, 0.05, (-10.0 + 0.025, 4.0 + 0.025), name="g", unmapped=unknown)


@pytest.mark.parametrize("unknown_as", ["occupied", "free"])
def test_ros_round_trip(tmp_path, unknown_as):
    grid = _grid_with_unknown(unknown_as)
    written = save_map(grid, tmp_path / "out.yaml")
    assert written == [tmp_path / "out.yaml", tmp_path / "out.pgm"]
    meta = read_ros_yaml(tmp_path / "out.yaml")
    assert meta.origin[0] == pytest.approx(-10.0, abs=1e-12) and meta.origin[1] == pytest.approx(4.0, abs=1e-12)
    back = load_map(tmp_path / "out.yaml", unknown_as=unknown_as)
    assert np.array_equal(back.occupancy, grid.occupancy)
    assert np.array_equal(back.unmapped, grid.unmapped)
    assert back.resolution == grid.resolution
    assert np.allclose(back.origin, grid.origin, atol=1e-12)
    # the image is an 8-bit PGM with ROS map_saver's values, row 0 at the top
    with Image.open(tmp_path / "out.pgm") as im:
        pixels = np.asarray(im)
    assert set(np.unique(pixels)) <= {0, 205, 254}
    assert np.array_equal(pixels[::-1] == 205, grid.unmapped)


@pytest.mark.parametrize("suffix", [".txt", ".npy", ".map", ".yaml"])
def test_convert_round_trip_every_writer(tmp_path, suffix):
    src = ros_map(tmp_path, PGM)
    written, notes = api.convert_map(src, tmp_path / f"out{suffix}")
    back = load_map(written[0], resolution=None if suffix == ".yaml" else 0.5)
    assert np.array_equal(back.occupancy, load_map(src).occupancy)
    if suffix == ".yaml":
        assert back.origin == (-1.75, 3.25) and np.array_equal(back.unmapped, load_map(src).unmapped) and not notes
    else:
        assert any("no resolution or origin" in n for n in notes) and any("unknown cells" in n for n in notes)
    # and once more through the text format and back to ROS
    again, _ = api.convert_map(written[0], tmp_path / f"again{suffix}.yaml", resolution=None if suffix == ".yaml"
                               else 0.5)
    assert np.array_equal(load_map(again[0]).occupancy, load_map(src).occupancy)


def test_convert_refuses_to_overwrite_and_writes_nothing_on_bad_input(tmp_path):
    src = ros_map(tmp_path, PGM)
    (tmp_path / "mine.pgm").write_text("my own picture")
    with pytest.raises(InputError, match="mine.pgm: already exists; use --force"):
        api.convert_map(src, tmp_path / "mine.yaml")
    assert not (tmp_path / "mine.yaml").exists()
    assert (tmp_path / "mine.pgm").read_text() == "my own picture"
    written, _ = api.convert_map(src, tmp_path / "mine.yaml", force=True)
    assert load_map(written[0]).width == 3
    bad = tmp_path / "bad.txt"
    bad.write_text("..x\n")
    with pytest.raises(InputError, match="bad.txt"):
        api.convert_map(bad, tmp_path / "never.yaml")
    assert not (tmp_path / "never.yaml").exists() and not (tmp_path / "never.pgm").exists()
    with pytest.raises(InputError, match="cannot write this format"):
        api.convert_map(src, tmp_path / "x.png")
    with pytest.raises(InputError, match="does not exist"):
        api.convert_map(src, tmp_path / "no" / "x.txt")
    assert not list(tmp_path.glob(".*part"))


# ----------------------------------------------------------------------------- an image without a resolution

def test_image_without_resolution_is_refused_beside_its_ros_yaml(tmp_path, run_cli):
    ros_map(tmp_path, PGM)  # m.yaml and m.pgm
    line = ("error: m.pgm: m.yaml lies beside it (a ROS map: its resolution and origin); give m.yaml, "
            "or --resolution M to read the image alone")
    for args in (["maps", "info", "m.pgm"], ["maps", "info", "m.pgm", "--json"],
                 ["maps", "convert", "m.pgm", "c.txt"]):
        rc, out, err = run_cli(*args)
        assert (rc, out, err.strip().splitlines()) == (2, "", [line]), args
    assert not (tmp_path / "c.txt").exists()
    with pytest.raises(InputError, match=r"m\.yaml lies beside it .*give --map .*m\.yaml, or --resolution M"):
        load_map(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").rename(tmp_path / "m.yml")  # .yml too
    with pytest.raises(InputError, match=r"m\.yml lies beside it"):
        load_map(tmp_path / "m.pgm")
    # the YAML, or the image with a resolution, are read
    assert load_map(tmp_path / "m.yml").resolution == 0.5
    assert load_map(tmp_path / "m.pgm", resolution=0.05).resolution == 0.05
    rc, out, err = run_cli("maps", "info", "m.pgm", "--resolution", "0.05", "--json")
    assert rc == 0 and err == "" and json.loads(out)["notes"] == []


def test_image_alone_is_read_at_1_m_a_cell_with_one_note(tmp_path, run_cli):
    (tmp_path / "room.png").write_bytes(png_bytes(np.full((2, 3), 255), "L"))
    note = "note: room.png: no resolution given; 1 m per cell assumed (give --resolution M)"
    rc, out, err = run_cli("maps", "info", "room.png", "--json")
    assert rc == 0 and err.strip().splitlines() == [note]
    info = json.loads(out)
    assert info["notes"] == [note] and info["resolution_m"] == 1.0
    rc, out, err = run_cli("maps", "info", "room.png")
    assert rc == 0 and err.strip().splitlines() == [note] and "3 x 2 cells of 1 m" in out
    rc, out, err = run_cli("maps", "convert", "room.png", "room.txt")
    assert rc == 0 and err.count("note:") == 1 and note in err
    rc, out, err = run_cli("maps", "info", "room.png", "--resolution", "0.05", "--json")
    assert rc == 0 and err == "" and json.loads(out)["notes"] == []
    # the formats without a resolution of their own keep their 1 m default without a note
    rc, out, err = run_cli("maps", "info", "room.txt", "--json")
    assert rc == 0 and err == "" and json.loads(out)["notes"] == [] and json.loads(out)["resolution_m"] == 1.0


def test_maps_cli_convert_and_info(tmp_path, run_cli):
    src = ros_map(tmp_path, PGM)
    rc, out, err = run_cli("maps", "info", src, "--json")
    assert rc == 0, err
    info = json.loads(out)
    assert (info["width"], info["height"], info["resolution_m"], info["format"]) == (3, 2, 0.5, "ros")
    assert info["origin"] == [-1.75, 3.25] and info["ros_origin"] == [-2.0, 3.0, 0.0]
    assert (info["occupied_cells"], info["unknown_cells"], info["free_cells"]) == (2, 2, 2)
    assert info["unknown_pct"] == pytest.approx(100 / 3)
    rc, out, err = run_cli("maps", "info", src)
    assert rc == 0 and "unknown: 2 cells (33.3 %)" in out and "3 x 2 cells of 0.5 m" in out
    rc, out, err = run_cli("maps", "convert", src, tmp_path / "c.txt")
    assert rc == 0 and (tmp_path / "c.txt").read_text() == "#.#\n.##\n" and "note:" in err
    rc, out, err = run_cli("maps", "convert", src, tmp_path / "c.txt")
    assert rc == 2 and err.strip().splitlines() == [f"error: {tmp_path / 'c.txt'}: already exists; use --force "
                                                    "to replace it"]
    rc, _, err = run_cli("maps", "convert", src, tmp_path / "c.txt", "--force", "--unknown-as", "free")
    assert rc == 0 and (tmp_path / "c.txt").read_text() == "#..\n..#\n"
    rc, _, err = run_cli("maps", "convert", tmp_path / "c.txt", tmp_path / "r.yaml", "--resolution", "0.5")
    assert rc == 0 and read_ros_yaml(tmp_path / "r.yaml").origin == (-0.25, -0.25, 0.0)
    rc, _, err = run_cli("maps", "info", tmp_path / "nothing.yaml")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "nothing.yaml" in err


# ----------------------------------------------------------------------------- MovingAI hardening

@pytest.mark.parametrize("content, expected", [
    (b"", "map file is empty"),
    (b"\n\n", "map file is empty"),
    (b"type octile\nheight 1\nwidth 2\nmap\n\xff.\n", "not UTF-8 text"),
    (b"tipe octile\nheight 1\nwidth 2\nmap\n..\n", "line 1 is 'tipe octile'"),
    (b"type octile\nheigth 1\nwidth 2\nmap\n..\n", "lines 2 and 3"),
    (b"type octile\nheight 1\nheight 2\nmap\n..\n", "lines 2 and 3"),
    (b"type octile\nheight 1\nwidth 2\nmaps\n..\n", "line 4 is 'maps'"),
    (b"type octile\nheight one\nwidth 2\nmap\n..\n", "expected 'height N' with a whole number"),
    (b"type octile\nheight 0\nwidth 2\nmap\n", r"no cells \(2 x 0\)"),
    (b"type octile\nheight 2\nwidth 2\nmap\n..\n", "has 1 rows, but its header says height 2"),
    (b"type octile\nheight 1\nwidth 3\nmap\n..\n", "row 0 .* has 2 cells, but the header says width 3"),
    (b"type octile\nheight 1\nwidth 2\nmap\n...\n", "row 0 .* has 3 cells"),
    (b"type octile\nheight 1\nwidth 2\nmap\n.x\n", "column 1: unknown terrain character 'x'"),
    (b"type octile\nheight 1\nwidth 2\nmap\n..\n@@\n", "more rows than its header's height 1"),
    (b"type octile\nheight 200000\nwidth 2\nmap\n..\n", "larger than 100000 cells a side"),
    (b"hello\n", "not a MovingAI map"),
])
def test_movingai_malformed(tmp_path, content, expected):
    path = tmp_path / "bad.map"
    path.write_bytes(content)
    with pytest.raises(InputError, match=expected) as info:
        load_map(path)
    assert str(path) in str(info.value)


def test_movingai_accepts_crlf_width_first_and_trailing_text(tmp_path):
    path = tmp_path / "ok.map"
    path.write_bytes(b"type octile\r\nwidth 3\r\nheight 2\r\nmap\r\n.@T\r\nGSW\r\n\r\n  a citation block\r\n")
    grid = load_map(path)
    assert (grid.width, grid.height) == (3, 2)
    assert grid.occupancy.tolist() == [[False, False, True], [False, True, True]]


def test_bundled_movingai_maps_read(movingai_dir):
    for name in ("arena.map", "random-32-32-20.map"):
        shared = load_map(movingai_dir / name)
        bundled = api.bundled_file(f"movingai/{name[:-4]}")
        assert np.array_equal(load_map(bundled).occupancy, shared.occupancy)


# ----------------------------------------------------------------------------- text and .npy hardening

def test_text_encoding_bom_and_crlf(tmp_path):
    path = tmp_path / "m.txt"
    path.write_bytes(b"\xef\xbb\xbf#.\r\n..\r\n")
    assert load_map(path).occupancy.tolist() == [[False, False], [True, False]]
    path.write_bytes(b"#.\n.\xe9\n")
    with pytest.raises(InputError, match=r"m.txt: not UTF-8 text \(byte 4"):
        load_map(path)
    path.write_bytes(b"")
    with pytest.raises(InputError, match="m.txt: map file is empty"):
        load_map(path)


def test_npy_dtypes_and_malformed_arrays(tmp_path):
    ok = {"bool": np.array([[True, False]]), "int": np.array([[3, 0]], np.int16), "uint": np.array([[1, 0]], np.uint8),
          "float": np.array([[0.5, 0.0]]), "inf": np.array([[np.inf, 0.0]])}
    for name, arr in ok.items():
        np.save(tmp_path / f"{name}.npy", arr)
        assert load_map(tmp_path / f"{name}.npy").occupancy.tolist() == [[True, False]], name
    bad = {"structured": (np.zeros((2, 2), dtype=[("a", "i4"), ("b", "f8")]), "structured array"),
           "complex": (np.zeros((2, 2), complex), "dtype complex128"),
           "strings": (np.array([["a", "b"]]), "dtype <U1"),
           "flat": (np.zeros(5), r"expected a 2-D array arr\[y, x\], got shape \(5,\)"),
           "cube": (np.zeros((2, 2, 2)), "got shape"),
           "empty": (np.zeros((0, 4)), "no cells"),
           "nan": (np.array([[0.0, 1.0], [np.nan, np.nan]]), r"2 NaN value\(s\), the first at cell \(0, 1\)")}
    for name, (arr, expected) in bad.items():
        np.save(tmp_path / f"{name}.npy", arr)
        with pytest.raises(InputError, match=expected) as info:
            load_map(tmp_path / f"{name}.npy")
        assert f"{name}.npy" in str(info.value), name
    np.save(tmp_path / "obj.npy", np.array([[1, None]], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match="dtype object"):
        load_map(tmp_path / "obj.npy")
    (tmp_path / "junk.npy").write_bytes(b"not numpy at all")
    with pytest.raises(InputError, match="junk.npy: not a .npy array file"):
        load_map(tmp_path / "junk.npy")
    full = tmp_path / "full.npy"
    np.save(full, np.zeros((40, 40)))
    (tmp_path / "cut.npy").write_bytes(full.read_bytes()[:400])
    with pytest.raises(InputError, match="cut.npy: not a readable .npy array"):
        load_map(tmp_path / "cut.npy")


def test_huge_maps_are_refused_before_they_are_read(tmp_path, monkeypatch):
    from numpy.lib import format as npformat

    # a header that claims 60000 x 60000 float64 cells, and no data at all
    with open(tmp_path / "huge.npy", "wb") as fh:
        npformat.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (60000, 60000)})
    monkeypatch.setenv("SOADWA_MAX_MEMORY_GB", "1")
    with pytest.raises(InputError, match=r"huge.npy: reading a 60000 x 60000 map needs about .* GB, more than the "
                                         r"limit of 1.0 GB \(set SOADWA_MAX_MEMORY_GB"):
        load_map(tmp_path / "huge.npy")
    (tmp_path / "huge.map").write_text("type octile\nheight 60000\nwidth 60000\nmap\n")
    with pytest.raises(InputError, match="huge.map: reading a 60000 x 60000 map"):
        load_map(tmp_path / "huge.map")
    monkeypatch.setenv("SOADWA_MAX_MEMORY_GB", "0.00001")  # about 10 KB
    (tmp_path / "wide.pgm").write_text("P2\n100 100\n255\n" + "0 " * 10000 + "\n")
    for path in (ros_map(tmp_path, (tmp_path / "wide.pgm").read_text()), tmp_path / "wide.pgm"):
        with pytest.raises(InputError, match="reading a 100 x 100 map needs about"):
            load_map(path)
    (tmp_path / "big.txt").write_text(("." * 100 + "\n") * 100)
    with pytest.raises(InputError, match="big.txt: reading a 10100-byte text map"):
        load_map(tmp_path / "big.txt")

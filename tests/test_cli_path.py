"""``segmap path``, and the graph and path files ``segmap segment`` writes (issue 4)."""

import json

import networkx as nx
import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from segmap.cli import main

from synthetic import office

ROUTE_KEYS = {"start", "goal", "frame_id", "length_m", "min_clearance_m", "regions", "poses"}


@pytest.fixture(scope="module")
def segmented(tmp_path_factory):
    """The office as a bare image, segmented once into OUT/office/."""
    folder = tmp_path_factory.mktemp("cli_path")
    grid = office()
    image = folder / "office.png"
    Image.fromarray(np.where(grid.cells == 0, 255, 0).astype(np.uint8)).save(image)
    result = CliRunner().invoke(main, ["segment", str(image), "-o", str(folder / "out")])
    assert result.exit_code == 0, result.output
    return image, folder / "out" / "office"


def run(*args):
    return CliRunner().invoke(main, ["path", *map(str, args)])


def test_segment_writes_the_graph_and_path_files(segmented):
    _, out = segmented
    graph = nx.read_graphml(out / "graph.graphml", node_type=int)
    record = json.loads((out / "segmentation.json").read_text())
    assert sorted(graph.nodes) == [r["id"] for r in record["regions"]]
    paths = json.loads((out / "paths.json").read_text())
    assert {(e["from"], e["to"]) for e in paths["edges"]} == set(graph.edges)
    regions = json.loads((out / "regions.geojson").read_text())
    assert len(regions["features"]) == len(record["regions"])
    assert (out / "routing.npz").is_file()


@pytest.mark.parametrize("reuse", [False, True])
def test_path_prints_a_route(segmented, reuse):
    image, out = segmented
    extra = ["--segmentation", out] if reuse else []
    result = run(image, "--from", 2, 2, "--to", 20, 11, *extra)
    assert result.exit_code == 0, result.output
    route = json.loads(result.stdout)
    assert set(route) == ROUTE_KEYS
    assert route["start"] == [2.0, 2.0] and route["goal"] == [20.0, 11.0]
    assert route["poses"][0] == [2.0, 2.0] and route["poses"][-1] == [20.0, 11.0]
    assert len(route["regions"]) == 3 and route["length_m"] > 18


def test_reused_and_fresh_segmentations_give_the_same_route(segmented):
    image, out = segmented
    fresh = run(image, "--from", 3, 3, "--to", 22, 12)
    reused = run(image, "--from", 3, 3, "--to", 22, 12, "--segmentation", out)
    assert fresh.exit_code == reused.exit_code == 0
    assert fresh.stdout == reused.stdout


def test_path_writes_a_file_and_reverses(segmented, tmp_path):
    image, out = segmented
    there, back = tmp_path / "there.json", tmp_path / "back.json"
    for target, a, b in ((there, (2, 2), (20, 11)), (back, (20, 11), (2, 2))):
        result = run(image, "--from", *a, "--to", *b, "--segmentation", out, "-o", target,
                     "--cost", "length")
        assert result.exit_code == 0, result.output
    there, back = json.loads(there.read_text()), json.loads(back.read_text())
    assert back["regions"] == there["regions"][::-1]


@pytest.mark.parametrize("points, message", [
    (("-2", "2", "20", "11"), "start (-2, 2) is outside the map"),
    (("2", "2", "20", "40"), "goal (20, 40) is outside the map"),
    (("0.05", "2", "20", "11"), "start (0.05, 2) is in an obstacle or in unknown space"),
])
def test_bad_points_give_one_line_and_exit_2(segmented, points, message):
    image, out = segmented
    for extra in ([], ["--segmentation", out]):
        result = run(image, "--from", *points[:2], "--to", *points[2:], *extra)
        assert result.exit_code == 2
        assert result.stderr.strip().splitlines() == [f"segmap: error: {message}"]


def test_unreachable_point_gives_one_line_and_exit_2(tmp_path):
    cells = np.full((120, 200), 255, dtype=np.uint8)
    cells[:3, :] = cells[-3:, :] = cells[:, :3] = cells[:, -3:] = 0
    cells[40:80, 120:160] = 0        # a sealed box, too large to count as clutter ...
    cells[56:64, 136:144] = 255      # ... with a pocket too small for a region inside
    image = tmp_path / "sealed.png"
    Image.fromarray(cells).save(image)
    result = run(image, "--from", 1, 1, "--to", 7.0, 3.0)
    assert result.exit_code == 2
    assert result.stderr.strip() == "segmap: error: goal (7, 3) is in free space that no region reaches"


def test_folder_problems_give_one_line_and_exit_2(segmented, tmp_path):
    image, out = segmented
    result = run(image, "--from", 2, 2, "--to", 20, 11, "--segmentation", tmp_path / "none")
    assert result.exit_code == 2 and "no such folder" in result.stderr
    result = run(image, "--from", 2, 2, "--to", 20, 11, "--segmentation", out,
                 "--set", "bandwidth=2")
    assert result.exit_code == 2 and "drop -c/--set" in result.stderr
    flipped = tmp_path / "flipped.png"
    Image.open(image).transpose(Image.FLIP_LEFT_RIGHT).save(flipped)
    result = run(flipped, "--from", 2, 2, "--to", 20, 11, "--segmentation", out)
    assert result.exit_code == 2 and "another map" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_cropped_maps_reuse_their_folder_only_when_cropped_again(tmp_path):
    cells = np.full((170, 260), 128, dtype=np.uint8)        # unknown canvas ...
    grid = office()
    small = np.where(grid.cells[::2, ::2] == 0, 255, 0).astype(np.uint8)
    cells[10:10 + small.shape[0], 5:5 + small.shape[1]] = small
    image = tmp_path / "canvas.png"
    Image.fromarray(cells).save(image)
    done = CliRunner().invoke(main, ["segment", str(image), "--crop", "-o", str(tmp_path / "out")])
    assert done.exit_code == 0, done.output
    folder = tmp_path / "out" / "canvas"
    # Room cells given as canvas (row, col), in world metres of the uncropped
    # image (0.05 m cells, origin at its bottom-left corner).
    def world(row, col):
        return (col + 0.5) * 0.05, (cells.shape[0] - 1 - row + 0.5) * 0.05

    start, goal = world(40, 35), world(120, 205)
    args = ["--from", *start, "--to", *goal, "--segmentation", folder]
    result = run(image, *args, "--crop")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["poses"][0] == [round(v, 6) for v in start]
    result = run(image, *args)
    assert result.exit_code == 2 and "another map" in result.stderr


def test_a_map_on_a_wide_unknown_canvas_routes_from_its_outputs(tmp_path):
    # The segmentation works on the map's known part; reusing its outputs cuts the map alike.
    cells = np.pad(office().cells, 120, constant_values=2)
    grey = np.choose(cells, [254, 0, 205]).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "canvas.pgm")
    (tmp_path / "canvas.yaml").write_text("image: canvas.pgm\nresolution: 0.05\norigin: [-6.0, -6.0, 0]\n"
                                         "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    result = CliRunner().invoke(main, ["segment", str(tmp_path / "canvas.yaml"), "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    out = tmp_path / "out" / "canvas"
    labels = np.array(Image.open(out / "labels.png"))
    assert labels.shape == cells.shape and not labels[cells == 2].any()
    fresh = run(tmp_path / "canvas.yaml", "--from", 2, 2, "--to", 20, 11)
    reused = run(tmp_path / "canvas.yaml", "--from", 2, 2, "--to", 20, 11, "--segmentation", out)
    assert fresh.exit_code == reused.exit_code == 0, reused.output
    assert fresh.stdout == reused.stdout
    unknown = run(tmp_path / "canvas.yaml", "--from", -5, -5, "--to", 20, 11, "--segmentation", out)
    assert unknown.exit_code == 2 and "unknown space" in unknown.stderr

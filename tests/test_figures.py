"""tools/make_figures.py, the paper's parameter study (Figs. 6 to 8): the images,
their layout, the same bytes on every run, and the trends the paper describes,
measured from the arrays."""

import importlib.util

import numpy as np
import pytest
from PIL import Image

from conftest import REPO
from segmap.grid import FREE
from segmap.io import load_map

SCRIPT = REPO / "tools" / "make_figures.py"


def _load_script():
    spec = importlib.util.spec_from_file_location("make_figures", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


figures = _load_script()


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    study = figures.main(["--out", str(out), "--quiet"])
    return out, study


def _panel_runs(image, top, bottom):
    """Number of runs of columns that are not all white between rows top and bottom."""
    band = np.asarray(image.convert("RGB"))[top:bottom]
    busy = ~(band == 255).all(axis=(0, 2))
    edges = np.diff(np.concatenate(([0], busy.astype(np.int8), [0])))
    return int((edges == 1).sum())


def test_three_images_of_four_panels(run):
    out, study = run
    height, width = study.grid.shape
    gap = figures.GAP
    expected = (gap + figures.PANELS_PER_FIGURE * (width + gap),
                gap + height + figures.CAPTION_LINES * figures.LINE_HEIGHT + gap)
    assert sorted(p.name for p in out.iterdir()) == sorted(figures.FIGURE_NAMES)
    for name in figures.FIGURE_NAMES:
        with Image.open(out / name) as image:
            assert image.format == "PNG"
            assert image.size == expected, name
            assert _panel_runs(image, gap, gap + height) == figures.PANELS_PER_FIGURE, name
            # every panel has a caption: some dark text in the band under it
            captions = np.asarray(image.convert("L"))[gap + height:]
            for k in range(figures.PANELS_PER_FIGURE):
                left = gap + k * (width + gap)
                assert (captions[:, left:left + width] < 128).any(), (name, k)
        assert (out / name).stat().st_size < 200_000


def test_same_bytes_on_every_run(run, tmp_path):
    out, _ = run
    figures.main(["--out", str(tmp_path), "--quiet"])
    for name in figures.FIGURE_NAMES:
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_sigma_lowers_clearance(run):
    _, study = run
    free = study.grid.cells == FREE
    means = [float(study.clearances[s][free].mean()) for s in figures.SIGMAS]
    assert means == sorted(means, reverse=True) and len(set(means)) == len(means)


def test_safe_area_shrinks_as_threshold_grows(run):
    _, study = run
    fractions = [study.safe_fraction[t] for t in figures.SAFE_THRESHOLDS]
    assert all(a > b for a, b in zip(fractions, fractions[1:])), fractions
    assert 0 < fractions[-1] and fractions[0] < 1
    masks = [study.safe[t] for t in figures.SAFE_THRESHOLDS]
    for wider, narrower in zip(masks, masks[1:]):
        assert not (narrower & ~wider).any()  # a higher threshold only removes cells


def test_region_count_falls_as_bandwidth_grows(run):
    _, study = run
    counts = [study.regions[b] for b in figures.BANDWIDTHS]
    assert all(a > b for a, b in zip(counts, counts[1:])), counts
    for bandwidth in figures.BANDWIDTHS:
        labels = study.labels[bandwidth]
        assert labels.shape == study.grid.shape
        assert int(labels.max()) == study.regions[bandwidth]
        # the paper's labelling: only safe cells get a region
        assert not ((labels > 0) & ~study.safe[figures.FIXED_SAFE_THRESHOLD]).any()


def test_cells_are_converted_at_the_preset_resolution():
    params = figures.base_params()
    assert params.working_resolution == pytest.approx(0.05)
    assert params.sigma == pytest.approx(15 * 0.05)
    assert params.bandwidth == pytest.approx(5 * 0.05)
    assert params.safe_threshold == pytest.approx(0.9)
    assert getattr(params, "fusion_ratio", None) is None


def test_finer_map_is_drawn_at_its_own_resolution():
    # At 0.025 m the working grid is twice as coarse as the map; the panels stay map-sized.
    grid = load_map(REPO / "maps" / "office.yaml", resolution=0.025)
    study = figures.run_study(grid, figures.base_params())
    for array in (*study.clearances.values(), *study.safe.values(), *study.labels.values()):
        assert array.shape == grid.shape


def test_missing_map_is_an_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        figures.main(["--map", str(tmp_path / "nope.yaml"), "--out", str(tmp_path)])
    assert stop.value.code == 2
    assert "make_figures:" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())

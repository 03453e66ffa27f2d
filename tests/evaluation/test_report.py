"""The evaluation report: exact edited ground truth, and a quick run on a tiny model."""

from __future__ import annotations

import json

import attrs
import numpy as np
import pytest

from splice_apps.evaluation.edits import EVAL_OPS, largest_part, make_edit, truth_parts, union_occupancy
from splice_apps.evaluation.report import corner_points, quick_config, write_report
from splice_neural.data.prepare import prepare_dataset
from splice_neural.data.record_dataset import RecordDataset
from splice_neural.data.sources import procedural_items
from splice_neural.encoding import encode_record
from tests.tiny_models import tiny_model


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("evalset")
    items = procedural_items(1, categories=["chair", "table"], seed=100_000, split="test")
    # the same shapes again as a stand-in "real" source, so both table sections appear
    items += [attrs.evolve(i, key=i.key.replace("procedural", "fixture"), source="fixture") for i in items]
    prepare_dataset(items, out, voxel_resolution=8, occupancy_resolution=24, n_surface=1024, progress=False)
    return RecordDataset(out, split="test")


def test_edited_truth_is_the_transformed_part(tiny_dataset) -> None:
    model = tiny_model(seed=0)
    record = tiny_dataset[0]
    shape = encode_record(model, record)
    parts = truth_parts(record)
    index = largest_part(record)
    points = corner_points(24)
    move = make_edit("move", shape, record)
    offset = np.asarray(move.params["offset"])
    np.testing.assert_array_equal(move.truth[index].occupancy(points), parts[index].occupancy(points - offset))
    assert move.truth[index].occupancy(points).sum() > 0
    delete = make_edit("delete", shape, record)
    expected = union_occupancy([p for i, p in enumerate(parts) if i != index], points)
    np.testing.assert_array_equal(union_occupancy(delete.truth, points), expected)
    copy = make_edit("copy", shape, record)
    assert len(copy.truth) == len(parts) + 1 and copy.edited == (index, len(parts))
    scale = make_edit("scale", shape, record)
    # scaling ×1.3 about the centre grows the part's volume by about 1.3³
    ratio = scale.truth[index].occupancy(points).sum() / parts[index].occupancy(points).sum()
    assert 1.6 < ratio < 2.8
    with pytest.raises(ValueError, match="donor"):
        make_edit("mix", shape, record)
    with pytest.raises(ValueError, match="unknown evaluation op"):
        make_edit("twist", shape, record)


def test_quick_report_on_a_tiny_model(tiny_dataset, tmp_path) -> None:
    from splice_backends.eager import EagerBackend

    path = write_report(
        tmp_path / "report",
        tiny_dataset,
        {"tiny": EagerBackend(tiny_model(seed=1))},
        quick_config(),
        {"tiny-b": EagerBackend(tiny_model(seed=2))},
    )
    text = path.read_text()
    assert "| group | shapes | IoU | CD | EMD | ACC |" in text
    assert "## Ablations" in text and "tiny-b" in text
    for name in ("qualitative.png", "sequence.png", "results.json"):
        assert (tmp_path / "report" / name).stat().st_size > 0
    payload = json.loads((tmp_path / "report" / "results.json").read_text())
    results = payload["results"]["tiny"]
    assert set(payload["ablations"]["tiny-b"]["editing"]["real"]) == {"move"}
    assert set(results["reconstruction"]) == {"real/chair", "real/table", "procedural/chair", "procedural/table"}
    assert set(results["editing"]["procedural"]) == set(EVAL_OPS)
    floor = results["reconstruction"]["procedural/chair"]
    # two samplings of one surface are closer than anything a random network decodes
    assert 0 < floor["cd_sampling_floor"] < 50
    assert len(results["sequence"]) == 1 and len(results["sequence"][0]) == 3
    assert all(0.0 <= v <= 1.0 for v in results["sequence"][0])


def test_eval_spreads_procedural_shapes_over_categories() -> None:
    from splice_apps.evaluation.fidelity import evaluation_order

    entries = [{"source": "psb", "category": "chair"}] + [
        {"source": "procedural", "category": c} for c in ("chair",) * 5 + ("lamp",) * 5 + ("table",) * 5
    ]
    order = evaluation_order(entries, 6)
    assert order[0] == 0
    categories = [entries[i]["category"] for i in order[1:]]
    assert sorted(categories) == ["chair", "chair", "lamp", "lamp", "table", "table"]
    assert len(evaluation_order(entries, 100)) == 16


def test_report_without_matplotlib_says_what_to_install(monkeypatch, tmp_path, capsys):
    import sys

    from splice_apps.cli.main import main
    from splice_core.errors import MissingDependencyError
    from splice_neural.figures import new_figure

    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)  # as if not installed
    with pytest.raises(MissingDependencyError, match="pip install matplotlib"):
        new_figure("a test figure")
    assert main(["eval", "--data", str(tmp_path), "--report", str(tmp_path / "r")]) == 2
    assert "pip install matplotlib" in capsys.readouterr().err


def test_eval_cli_with_the_rotation_check(tiny_dataset, tmp_path, capsys) -> None:
    from splice_apps.cli.main import main
    from splice_neural.model.checkpoint import save_checkpoint

    model = tiny_model(seed=3)
    save_checkpoint(model, model.config, tmp_path / "ckpt")
    out = tmp_path / "eval.json"
    argv = [
        "eval",
        "--data",
        str(tiny_dataset.root),
        "--checkpoint",
        str(tmp_path / "ckpt"),
        "--procedural",
        "1",
        "--grid-sample",
        "2000",
        "--rotation",
        "--rotation-resolution",
        "16",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    report = json.loads(out.read_text())
    assert report["procedural"]["shapes"] >= 1
    rotation = report["rotation"]["procedural"]
    assert set(rotation["median_error_degrees"]) >= {"30", "60", "90"}
    row = rotation["rows"][0]
    assert set(row["errors"]) == {f"{a}{d}" for a in "xyz" for d in (30, 60, 90)}
    assert all(v != v or 0.0 <= v <= 90.0 for v in row["errors"].values())  # NaN or an angle


def test_report_with_fitted_rows(tiny_dataset, tmp_path) -> None:
    from splice_backends.eager import EagerBackend

    cfg = attrs.evolve(quick_config(), fit_seconds=0.3)
    path = write_report(tmp_path / "report", tiny_dataset, {"tiny": EagerBackend(tiny_model(seed=1))}, cfg)
    text = path.read_text()
    assert "## Fitted shapes (codes optimised 0.3 s per shape" in text and " → " in text
    results = json.loads((tmp_path / "report" / "results.json").read_text())["results"]
    assert set(results) == {"tiny", "tiny, fitted 0.3 s"}
    fitted = results["tiny, fitted 0.3 s"]["reconstruction"]
    # the budget bounds the optimisation; judging the fit by its meshes comes after it
    assert all(0.2 < row["fit_seconds"] - row["fit_judge_seconds"] < 5.0 for row in fitted.values())
    assert all(0.0 <= row["fit_judge_seconds"] < row["fit_seconds"] for row in fitted.values())
    assert "fit_seconds" not in next(iter(results["tiny"]["reconstruction"].values()))


def test_report_on_a_procedural_only_cache(tmp_path) -> None:
    from splice_backends.eager import EagerBackend

    items = procedural_items(1, categories=["chair"], seed=100_000, split="test")
    prepare_dataset(
        items, tmp_path / "data", voxel_resolution=8, occupancy_resolution=24, n_surface=1024, progress=False
    )
    dataset = RecordDataset(tmp_path / "data", split="test")
    path = write_report(tmp_path / "report", dataset, {"tiny": EagerBackend(tiny_model(seed=1))}, quick_config())
    assert "procedural/chair" in path.read_text()
    assert (tmp_path / "report" / "qualitative.png").stat().st_size > 0


def test_eval_cli_against_the_surface_truth(tiny_dataset, tmp_path, capsys) -> None:
    from splice_apps.cli.main import main
    from splice_neural.model.checkpoint import save_checkpoint

    model = tiny_model(seed=3)
    save_checkpoint(model, model.config, tmp_path / "ckpt")
    common = ["--checkpoint", str(tmp_path / "ckpt"), "--procedural", "1", "--grid-sample", "2000"]
    # the fixture cache has no distance grids: a clear error, not a voxel result
    assert main(["eval", "--data", str(tiny_dataset.root), *common, "--truth", "surface"]) == 2
    assert "--distance-grids" in capsys.readouterr().err
    items = procedural_items(1, categories=["chair"], seed=100_000, split="test")
    cache = tmp_path / "sdf"
    prepare_dataset(
        items, cache, voxel_resolution=8, occupancy_resolution=24, n_surface=1024, progress=False, distance_grids=True
    )
    out = tmp_path / "eval.json"
    assert main(["eval", "--data", str(cache), *common, "--truth", "surface", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["truth"] == "surface" and report["procedural"]["shapes"] == 1
    # the markdown report takes --truth too, with the same error on a cache without grids
    quick = ["--checkpoint", str(tmp_path / "ckpt"), "--quick", "--truth", "surface", "--report"]
    assert main(["eval", "--data", str(tiny_dataset.root), *quick, str(tmp_path / "r")]) != 0
    assert "--distance-grids" in capsys.readouterr().out


@pytest.fixture(scope="module")
def surface_dataset(tmp_path_factory):
    """One procedural chair with signed distance grids (the surface truth)."""
    out = tmp_path_factory.mktemp("evalset_surface")
    items = procedural_items(1, categories=["chair"], seed=100_000, split="test")
    prepare_dataset(
        items, out, voxel_resolution=8, occupancy_resolution=24, n_surface=1024, progress=False, distance_grids=True
    )
    return RecordDataset(out, split="test")


def test_surface_truth_of_an_edit_is_the_fidelity_protocols(surface_dataset) -> None:
    """The report's edited truth under ``truth="surface"`` is ``part_truth``'s, part by part,
    and lies inside the (fat) voxel truth."""
    from splice_neural.fidelity import edit_matrix, part_truth

    record = surface_dataset[0]
    shape = encode_record(tiny_model(seed=0), record)
    index = largest_part(record)
    points = corner_points(24)
    for op in ("move", "rotate", "scale"):
        edit = make_edit(op, shape, record, truth="surface")
        transforms = np.stack([np.eye(4)] * len(edit.truth))
        transforms[index] = edit_matrix(op, np.asarray(shape.parts[index].g.center, dtype=np.float64))
        expected = part_truth(record, points, transforms, "surface")
        got = np.stack([part.occupancy(points) for part in edit.truth])
        np.testing.assert_array_equal(got, expected)
        voxels = union_occupancy(make_edit(op, shape, record, truth="voxels").truth, points)
        surface = union_occupancy(edit.truth, points)
        assert 0 < surface.sum() < voxels.sum() and not np.any(surface & ~voxels)


def test_surface_truth_needs_distance_grids_and_a_known_truth(tiny_dataset) -> None:
    from splice_apps.evaluation.report import ReportConfig

    with pytest.raises(ValueError, match="distance-grids"):
        truth_parts(tiny_dataset[0], "surface")
    with pytest.raises(ValueError, match="truth"):
        truth_parts(tiny_dataset[0], "mesh")
    with pytest.raises(ValueError, match="truth"):
        ReportConfig(truth="mesh")


def test_quick_report_against_the_surface_truth(surface_dataset, tmp_path) -> None:
    from splice_backends.eager import EagerBackend

    cfg = attrs.evolve(quick_config(), truth="surface", floors=False)
    path = write_report(tmp_path / "report", surface_dataset, {"tiny": EagerBackend(tiny_model(seed=1))}, cfg)
    assert "sub-voxel surface" in path.read_text()
    payload = json.loads((tmp_path / "report" / "results.json").read_text())
    assert payload["config"]["truth"] == "surface"
    assert set(payload["results"]["tiny"]["editing"]["procedural"]) == set(EVAL_OPS)

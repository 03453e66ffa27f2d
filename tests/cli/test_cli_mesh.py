"""``splice import`` / ``decode`` / ``export`` / ``render`` end to end on a tiny checkpoint."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from splice_apps.cli.main import main
from splice_core.errors import InvalidValueError
from splice_core.file_format import load_shape

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "chair" / "test"


@pytest.mark.skipif(not REAL.is_dir(), reason="the real data folder ../shared/data is not beside the checkout")
def test_import_decode_export_render(checkpoint, tmp_path, capsys) -> None:
    source = sorted(REAL.glob("*.npz"))[0]
    shape_file = tmp_path / "chair.shape.npz"
    argv = ["import", str(source), "--out", str(shape_file), "--checkpoint", str(checkpoint), "--fit", "0.5"]
    assert main(argv) == 0
    shape = load_shape(shape_file)
    assert len(shape) >= 2 and shape.dim_z == 8
    assert float(shape.metadata["fit_budget_seconds"]) == 0.5 and int(shape.metadata["fit_steps"]) >= 1
    out = capsys.readouterr().out
    assert "fitting the part codes" in out
    # which verdict a 0.5 s fit earns depends on how many steps the machine ran in it
    verdicts = {"fitted": "kept the fit (", "partly": "kept the fit for ", "encoder": "kept the encoder's codes"}
    assert verdicts[shape.metadata["fit_kept"]] in out
    # the line splits the optimisation (what the budget bounds) from the judge's meshes
    meta = shape.metadata
    stepping = float(re.search(r"steps in ([0-9.]+) s", out).group(1))
    judging = float(meta["fit_judge_seconds"])
    assert stepping == pytest.approx(float(meta["fit_seconds"]) - judging, abs=0.051)
    assert (f"judged its mesh in {judging:.1f} s" in out) == (judging > 0)
    assert shape.metadata["fit_judge"] == "surface"
    plain = tmp_path / "plain.shape.npz"
    assert main(["import", str(source), "--out", str(plain), "--checkpoint", str(checkpoint), "--no-fit"]) == 0
    assert "fit_steps" not in load_shape(plain).metadata
    for bad in ("0", "-3", "nan"):
        assert main(["import", str(source), "--out", str(plain), "--checkpoint", str(checkpoint), "--fit", bad]) == 2
    assert "fit seconds" in capsys.readouterr().err

    glb = tmp_path / "chair.glb"
    argv = [
        "decode",
        str(shape_file),
        "--out",
        str(glb),
        "--checkpoint",
        str(checkpoint),
        "--resolution",
        "32",
        "--parts",
    ]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["queries"] > 0 and str(glb) in report["written"]
    mesh = trimesh.load(glb, force="mesh")
    assert len(mesh.faces) == report["faces"] > 0

    obj = tmp_path / "chair.obj"
    assert (
        main(["export", str(shape_file), "--out", str(obj), "--checkpoint", str(checkpoint), "--resolution", "32"]) == 0
    )
    assert obj.stat().st_size > 0

    png = tmp_path / "pair.png"
    assert (
        main(
            [
                "render",
                str(shape_file),
                "--before",
                str(shape_file),
                "--out",
                str(png),
                "--size",
                "96",
                "--checkpoint",
                str(checkpoint),
                "--resolution",
                "32",
            ]
        )
        == 0
    )
    image = np.asarray(Image.open(png))
    assert image.shape[0] == 96 and image.shape[1] > 2 * 96 and image.std() > 0


def test_bad_inputs_exit_2_with_one_line(checkpoint, tmp_path, capsys) -> None:
    missing = tmp_path / "nothing.npz"
    assert main(["decode", str(missing), "--out", str(tmp_path / "x.glb"), "--checkpoint", str(checkpoint)]) == 2
    assert main(["import", str(missing), "--out", str(tmp_path / "y.shape.npz"), "--checkpoint", str(checkpoint)]) == 2
    err = capsys.readouterr()
    assert "Traceback" not in err.out + err.err
    assert main(["decode", str(missing), "--out", str(tmp_path / "x.glb"), "--checkpoint", str(tmp_path)]) == 2


def test_resolution_is_capped(checkpoint, tmp_path, capsys) -> None:
    from splice_neural.meshing.corner_grid import MAX_RESOLUTION, GridSpec

    assert main(["new", str(tmp_path / "s.npz")]) == 0
    with pytest.raises(SystemExit):  # argparse refuses it before anything is allocated
        main(["decode", str(tmp_path / "s.npz"), "--out", str(tmp_path / "x.glb"), "--resolution", "100000"])
    assert f"8 to {MAX_RESOLUTION}" in capsys.readouterr().err
    with pytest.raises(InvalidValueError, match="above the cap"):
        GridSpec(bounds=(-0.55, 0.55), resolution=MAX_RESOLUTION + 1)

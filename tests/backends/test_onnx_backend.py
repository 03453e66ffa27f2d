"""The ``onnx`` backend: ONNX Runtime on the exported embed + decode graphs, against ``eager``."""

import sys

import attrs
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("onnxruntime")

from splice_backends.eager import EagerBackend  # noqa: E402
from splice_backends.onnx_runtime import OnnxRuntimeBackend  # noqa: E402
from splice_core import InvalidValueError, MissingDependencyError, PluginRegistry  # noqa: E402
from splice_core.backend import PARITY_ATOL, DecoderBackend, EmbeddingBackend  # noqa: E402
from splice_core.shape import PartShape  # noqa: E402
from tests.strategies import DIM_Z, shapes, small_chair  # noqa: E402
from tests.tiny_models import tiny_model  # noqa: E402

#: Model configs the parity test covers: the bundled checkpoint's decoder (no local
#: features) and the v2 checkpoint's (``attention_local_features``).
LOCAL_FEATURES = (False, True)


@pytest.fixture(scope="module")
def pairs():
    """attention_local_features -> (eager, onnx) around one tiny random model."""
    out = {}
    for local in LOCAL_FEATURES:
        model = tiny_model(seed=3, latent_dim=DIM_Z, attention_local_features=local)
        # ONNX decodes with every part; so must the eager reference it is held to.
        out[local] = (EagerBackend(model, device="cpu", attention_parts=0), OnnxRuntimeBackend(model, threads=1))
    return out


def _some_deleted(shape: PartShape, pattern: int) -> PartShape:
    """``shape`` with parts deleted by the bits of ``pattern``, keeping part 0."""
    parts = [p if i == 0 or not (pattern >> i) & 1 else attrs.evolve(p, valid=False) for i, p in enumerate(shape.parts)]
    return PartShape(parts=parts)


@settings(max_examples=25)
@given(
    st.sampled_from(LOCAL_FEATURES),
    shapes(min_parts=1, max_parts=12),
    st.integers(0, 4095),
    st.integers(1, 3000),
    st.integers(0, 10_000),
)
def test_onnx_matches_eager(pairs, local, shape, deleted, n_points, seed):
    eager, onnx = pairs[local]
    shape = _some_deleted(shape, deleted)
    points = np.random.default_rng(seed).uniform(-0.7, 0.7, (n_points, 3)).astype(np.float32)
    a_logits, a_att = eager.occupancy(eager.embed(shape), points, with_attention=True)
    b_logits, b_att = onnx.occupancy(onnx.embed(shape), points, with_attention=True)
    assert np.abs(a_logits - b_logits).max() <= PARITY_ATOL
    assert np.abs(a_att - b_att).max() <= PARITY_ATOL


@pytest.mark.parametrize(
    "config",
    [
        {"part_self_attention_layers": 1},  # the ablation that mixes parts before decoding
        {"attention_gaussian_bias": False},  # the paper's plain decoder
        {"pose_input": "raw"},
        {"attention_window": 2.5, "attention_local_features": True},  # parts weigh nothing beyond 2.5 σ
    ],
)
def test_onnx_matches_eager_on_the_ablations(config):
    model = tiny_model(seed=5, latent_dim=DIM_Z, **config)
    eager, onnx = EagerBackend(model, device="cpu", attention_parts=0), OnnxRuntimeBackend(model, threads=1)
    points = np.random.default_rng(0).uniform(-0.6, 0.6, (700, 3)).astype(np.float32)
    a = eager.occupancy(eager.embed(small_chair()), points, with_attention=True)
    b = onnx.occupancy(onnx.embed(small_chair()), points, with_attention=True)
    assert np.abs(a[0] - b[0]).max() <= PARITY_ATOL and np.abs(a[1] - b[1]).max() <= PARITY_ATOL
    assert onnx.attention_is_local == eager.attention_is_local


def test_registered_follows_the_protocol_and_caches_parts(pairs):
    model = pairs[True][0].model
    backend = PluginRegistry(autoload=False).create_backend("onnx", model, threads=1)
    assert isinstance(backend, OnnxRuntimeBackend) and backend.name == "onnx"
    assert isinstance(backend, DecoderBackend) and isinstance(backend, EmbeddingBackend)
    backend.embed(small_chair())
    backend.embed(small_chair())
    assert backend.embedded_parts == 8  # two shapes of four fresh parts; no part shared
    chair = small_chair()
    backend.embed(chair)
    backend.embed(chair)
    assert backend.embedded_parts == 12  # the same parts again: cached


def test_threads_default_to_torchs(pairs):
    model = pairs[False][0].model
    assert OnnxRuntimeBackend(model).threads == torch.get_num_threads()
    assert OnnxRuntimeBackend(model, threads=1).threads == 1
    with pytest.raises(InvalidValueError, match="threads"):
        OnnxRuntimeBackend(model, threads=0)


def test_fp32_only_and_cpu_only(pairs):
    model = pairs[False][0].model
    with pytest.raises(InvalidValueError, match="fp32 only"):
        OnnxRuntimeBackend(model, precision="bf16")
    with pytest.raises(InvalidValueError, match="precision must be one of"):
        OnnxRuntimeBackend(model, precision="fp16")
    with pytest.raises(InvalidValueError, match="runs on the CPU"):
        OnnxRuntimeBackend(model, device="cuda")
    assert OnnxRuntimeBackend(model, precision="auto", threads=1).precision == "fp32"


def test_export_writes_no_files(pairs, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    OnnxRuntimeBackend(pairs[True][0].model, threads=1)
    assert list(tmp_path.iterdir()) == []


def test_missing_onnxruntime_names_the_install(pairs, monkeypatch):
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # import fails as if not installed
    monkeypatch.delitem(sys.modules, "splice_backends.onnx_runtime")
    with pytest.raises(MissingDependencyError, match="pip install onnxruntime"):
        PluginRegistry(autoload=False).create_backend("onnx", pairs[False][0].model)

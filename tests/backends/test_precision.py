"""``precision``: fp32 / bf16 / auto in the torch backends, the auto rule and the hardware check."""

import warnings

import numpy as np
import pytest
import torch

import splice_backends.hardware as hardware
from splice_backends.eager import EagerBackend
from splice_backends.hardware import cpu_description, cpu_flags
from splice_backends.torchscript import TorchScriptBackend
from splice_core import InvalidValueError, PluginRegistry
from splice_core.precision import MAX_BF16_SIGN_FLIP_RATE, check_precision, choose_precision
from splice_neural.decoding import default_checkpoint_dir, load_model, make_backend
from splice_neural.precision import measured_sign_flip_rate
from tests.strategies import DIM_Z, small_chair
from tests.tiny_models import tiny_model


@pytest.fixture(scope="module")
def model():
    return tiny_model(seed=2, latent_dim=DIM_Z, attention_local_features=True)


def points(n=600, seed=0):
    return np.random.default_rng(seed).uniform(-0.6, 0.6, (n, 3)).astype(np.float32)


def test_unknown_precision_is_a_clear_error(model):
    with pytest.raises(InvalidValueError, match=r"precision must be one of fp32, bf16, auto; got 'fp16'"):
        check_precision("fp16")
    with pytest.raises(InvalidValueError, match="precision must be one of"):
        EagerBackend(model, device="cpu", precision="fp16")
    with pytest.raises(InvalidValueError, match="precision must be one of"):
        make_backend("eager", model=model, device="cpu", precision="half")
    with pytest.raises(InvalidValueError, match="precision must be one of"):
        PluginRegistry(autoload=False).create_backend("proxy", precision="fp64")


@pytest.mark.parametrize(
    ("requested", "hardware_bf16", "rate", "chosen"),
    [
        ("fp32", True, 0.0, "fp32"),
        ("bf16", False, None, "bf16"),  # asked for explicitly: honoured
        ("auto", True, MAX_BF16_SIGN_FLIP_RATE, "bf16"),
        ("auto", True, MAX_BF16_SIGN_FLIP_RATE * 1.01, "fp32"),
        ("auto", True, None, "fp32"),  # unmeasured network
        ("auto", False, 0.0, "fp32"),  # no bf16 units
    ],
)
def test_auto_needs_the_hardware_and_a_good_measurement(requested, hardware_bf16, rate, chosen):
    assert choose_precision(requested, hardware_bf16, rate) == chosen


@pytest.mark.parametrize("backend_class", [EagerBackend, TorchScriptBackend])
def test_bf16_decode_stays_close_to_fp32(model, backend_class):
    fp32 = backend_class(model, device="cpu", precision="fp32")
    bf16 = backend_class(model, device="cpu", precision="bf16")
    assert (fp32.precision, bf16.precision) == ("fp32", "bf16")
    a = fp32.occupancy(fp32.embed(small_chair()), points())[0]
    b = bf16.occupancy(bf16.embed(small_chair()), points())[0]
    # bf16 keeps 8 bits of mantissa: a loose bound, relative to the logits' scale.
    assert np.abs(a - b).max() < 0.1 * max(1.0, np.abs(a).max())
    assert not np.array_equal(a, b)  # autocast really ran


def test_auto_reads_the_models_measurement(model, monkeypatch):
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: True)
    assert EagerBackend(model, device="cpu", precision="auto").precision == "fp32"  # tiny model: unmeasured
    monkeypatch.setattr(model, "bf16_sign_flip_rate", MAX_BF16_SIGN_FLIP_RATE / 2)
    assert EagerBackend(model, device="cpu", precision="auto").precision == "bf16"
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: False)
    assert EagerBackend(model, device="cpu", precision="auto").precision == "fp32"


def test_explicit_bf16_without_bf16_units_is_honoured_with_a_warning(model, monkeypatch):
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: False)
    with pytest.warns(RuntimeWarning, match="no bf16 matrix units.*--precision auto or fp32"):
        assert EagerBackend(model, device="cpu", precision="bf16").precision == "bf16"
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert EagerBackend(model, device="cpu", precision="bf16").precision == "bf16"


def test_bf16_where_native_needs_both_the_wish_and_the_units(monkeypatch):
    cpu = torch.device("cpu")
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: False)
    assert not hardware.bf16_where_native(True, cpu)
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: True)
    assert hardware.bf16_where_native(True, cpu) and not hardware.bf16_where_native(False, cpu)


def test_older_autocast_spelling_still_works(model):
    assert EagerBackend(model, device="cpu", autocast_bf16=True).precision == "bf16"


def test_the_bundled_checkpoint_is_measured():
    rate = measured_sign_flip_rate(default_checkpoint_dir())
    assert rate is not None, (
        "new default weights: run benchmarks/precision.py and record them in splice_neural/precision"
    )
    assert 0 <= rate <= 1
    assert load_model().bf16_sign_flip_rate == rate
    assert measured_sign_flip_rate("/nonexistent") is None


def test_cpu_flags_parse_cpuinfo(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx512f amx_bf16 amx_tile\n\nprocessor\t: 1\n")
    assert {"amx_bf16", "avx512f"} <= cpu_flags(info)
    assert cpu_flags(tmp_path / "missing") == frozenset()
    assert isinstance(hardware.cpu_has_bf16_units(), bool)


def test_cpu_description_names_the_model_and_its_bf16_units(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu avx512f avx512_bf16\n")
    assert cpu_description(info) == {"model": "AMD EPYC", "amx_bf16": False, "avx512_bf16": True}
    assert cpu_description(tmp_path / "missing") == {"model": "unknown", "amx_bf16": False, "avx512_bf16": False}

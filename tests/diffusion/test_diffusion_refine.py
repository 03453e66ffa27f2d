import attrs
import numpy as np
import pytest

from splice_core.errors import InvalidValueError, MissingServiceError, PartIndexError
from splice_core.geometry import is_rotation_matrix
from splice_core.op import OpContext
from splice_ops.refine import RefineOp


def _ctx(model, seed=0):
    return OpContext(seed=seed, services={"diffusion": model})


def _assert_valid(shape):
    for part in shape.parts:
        assert is_rotation_matrix(part.g.rotation)
        assert np.all(part.g.radii > 0)


def test_refine_is_replayable_and_seed_dependent(model, chairs):
    op = RefineOp(t=40, steps=10)
    a = op.apply(chairs[0], _ctx(model, seed=1))
    b = op.apply(chairs[0], _ctx(model, seed=1))
    c = op.apply(chairs[0], _ctx(model, seed=2))
    assert a == b
    assert a != c
    assert a != chairs[0]
    _assert_valid(a)
    assert a.labels == chairs[0].labels


def test_keep_parts_are_bit_identical(model, chairs):
    shape = chairs[1]
    out = RefineOp(t=60, steps=6, keep_parts=["seat", 1]).apply(shape, _ctx(model))
    kept = {i for i, part in enumerate(shape.parts) if part.label == "seat"} | {1}
    for i, (before, after) in enumerate(zip(shape.parts, out.parts, strict=True)):
        if i in kept:
            assert after is before
        else:
            assert after != before


def test_keep_positions_keeps_centres(model, chairs):
    shape = chairs[2]
    out = RefineOp(t=80, steps=8, keep="positions").apply(shape, _ctx(model))
    for before, after in zip(shape.parts, out.parts, strict=True):
        assert np.array_equal(after.g.center, before.g.center)
        assert not np.array_equal(after.z, before.z)
    _assert_valid(out)


def test_refine_holds_centres_by_default_and_moves_them_only_when_free(model, chairs):
    shape = chairs[2]
    default = RefineOp(t=80, steps=8).apply(shape, _ctx(model))
    assert default == RefineOp(t=80, steps=8, keep="plausible").apply(shape, _ctx(model))
    free = RefineOp(t=80, steps=8, keep="none").apply(shape, _ctx(model))
    assert all(np.array_equal(a.g.center, b.g.center) for a, b in zip(shape.parts, default.parts, strict=True))
    assert not all(np.array_equal(a.g.center, b.g.center) for a, b in zip(shape.parts, free.parts, strict=True))
    assert RefineOp.from_params({}).params()["keep"] == "plausible"


def test_the_default_refine_holds_exactly_the_plausible_parts(model, chairs, monkeypatch):
    import splice_neural.diffusion.plausibility as plausibility

    shape = chairs[2]
    monkeypatch.setattr(plausibility, "plausible_parts", lambda model, shape, seed=0: (0, 2))
    out = RefineOp(t=80, steps=8).apply(shape, _ctx(model))
    positions = RefineOp(t=80, steps=8, keep="positions").apply(shape, _ctx(model))
    for index, (before, after) in enumerate(zip(shape.parts, out.parts, strict=True)):
        if index in (0, 2):
            assert after == before  # held whole
        else:
            assert np.array_equal(after.g.center, before.g.center) and not np.array_equal(after.z, before.z)
    assert out != positions
    every = tuple(shape.valid_indices)
    monkeypatch.setattr(plausibility, "plausible_parts", lambda model, shape, seed=0: every)
    assert RefineOp(t=80, steps=8).apply(shape, _ctx(model)) is shape  # nothing to refine


def test_keep_poses_refines_only_the_codes(model, chairs):
    shape = chairs[2]
    out = RefineOp(t=80, steps=8, keep="poses").apply(shape, _ctx(model))
    for before, after in zip(shape.parts, out.parts, strict=True):
        assert after.g == before.g
        assert not np.array_equal(after.z, before.z)
    assert out.labels == shape.labels


def test_hold_keeps_exactly_the_named_components(model, chairs):
    from splice_neural.diffusion.refine import refine_shape

    shape = chairs[2]
    out = refine_shape(model, shape, t=80, steps=8, hold=("z", "radii"))
    for before, after in zip(shape.parts, out.parts, strict=True):
        assert np.array_equal(after.z, before.z) and np.array_equal(after.g.radii, before.g.radii)
        assert not np.array_equal(after.g.center, before.g.center)
    _assert_valid(out)
    with pytest.raises(InvalidValueError, match="hold"):
        refine_shape(model, shape, t=10, hold=("centre",))


class _ServiceWithoutKeepPoses:
    """A diffusion service written before ``keep_poses`` existed."""

    def __init__(self, model):
        self.model = model

    def refine(self, shape, t, steps=None, keep_positions=False, keep_parts=(), seed=0, eta=1.0):
        return self.model.refine(shape, t, steps, keep_positions, keep_parts, seed, eta)

    def vary(self, shape, parts, seed=0, steps=50):
        return self.model.vary(shape, parts, seed, steps)


def test_a_service_without_keep_poses_still_serves_the_other_modes(model, chairs):
    old = _ServiceWithoutKeepPoses(model)
    assert RefineOp(t=40, steps=4, keep="positions").apply(chairs[0], _ctx(old)) != chairs[0]
    with pytest.raises(InvalidValueError, match="keep=poses.*does not support it"):
        RefineOp(t=40, steps=4, keep="poses").apply(chairs[0], _ctx(old))
    # the default (keep=plausible) refines such a service as keep=positions
    default = RefineOp(t=40, steps=4).apply(chairs[0], _ctx(old))
    assert default == RefineOp(t=40, steps=4, keep="positions").apply(chairs[0], _ctx(old))


def test_deleted_parts_stay_deleted(model, chairs):
    shape = chairs[3].replace_parts({0: attrs.evolve(chairs[3].parts[0], valid=False)})
    out = RefineOp(t=30, steps=5).apply(shape, _ctx(model))
    assert len(out) == len(shape)
    assert out.parts[0] is shape.parts[0]
    assert [p.valid for p in out.parts] == [p.valid for p in shape.parts]
    with pytest.raises(PartIndexError):
        RefineOp(keep_parts=[0]).apply(shape, _ctx(model))


def test_t0_is_the_identity(model, chairs):
    assert RefineOp(t=0).apply(chairs[0], _ctx(model)) is chairs[0]


def test_missing_service_is_a_clear_error(chairs):
    with pytest.raises(MissingServiceError, match="refine needs a diffusion model"):
        RefineOp().apply(chairs[0], OpContext(seed=0))


def test_parameters_validate_and_round_trip():
    op = RefineOp(t="50", steps=10, keep="positions", keep_parts="leg", eta=0)
    assert RefineOp.from_params(op.params()) == op
    for bad in ({"t": -1}, {"t": 1.5}, {"steps": 0}, {"keep": "centres"}, {"eta": -1}):
        with pytest.raises(InvalidValueError):
            RefineOp(**bad)


def test_bad_t_or_latent_size_fails_clearly(model, chairs):
    with pytest.raises(InvalidValueError, match="0..1000"):
        RefineOp(t=5000).apply(chairs[0], _ctx(model))
    from splice_core.samples import geometric_chair

    with pytest.raises(InvalidValueError, match="latent size"):
        RefineOp().apply(geometric_chair(dim_z=16), _ctx(model))

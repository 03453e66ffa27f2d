import argparse
import json

import pytest
import torch
from safetensors.torch import load_file

from splice_core.errors import InvalidValueError
from splice_neural.model.checkpoint import load_checkpoint, read_checkpoint_config
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel
from splice_neural.torch_state import torch_run_state
from splice_neural.train.distill import (
    DistillConfig,
    Distiller,
    distillation_losses,
    make_student,
    student_config,
    teacher_targets,
)
from splice_neural.train.distill_command import build_config
from splice_neural.train.synthetic_records import sample_box_points
from tests.tiny_models import TINY_MODEL

STUDENT = {"width": 8, "heads": 2, "cross_attention_layers": 1, "occupancy_mlp_layers": 2}


@pytest.fixture
def teacher():
    with torch_run_state(1, seed=3):
        model = SpliceModel(ModelConfig(**TINY_MODEL)).eval()
    with torch.no_grad():  # a decided teacher (logits of several units), not one near 0.5 everywhere
        model.decoder.occupancy_mlp[-1].weight.mul_(30.0)
    return model


def _distiller(teacher, tiny_train, records, out, resume=False, **overrides):
    settings = dict(
        student=STUDENT,
        minutes=1000.0,
        lr=3e-3,
        lr_warmup_steps=0,
        lr_final_fraction=1.0,  # constant: resumed and straight runs see the same rates
        batch_shapes=3,
        n_uniform=64,
        n_surface=64,
        checkpoint_every_minutes=1000.0,
        log_every_steps=2,
        num_threads=1,
    )
    config = DistillConfig(**(settings | overrides))
    return Distiller(
        teacher, tiny_train(), config, records, out, resume=resume, teacher_name="tiny", sampler=sample_box_points
    )


def test_a_student_may_change_only_decoder_fields():
    teacher = ModelConfig(**TINY_MODEL)
    student = student_config(teacher, STUDENT)
    assert student.width == 8 and student.cross_attention_layers == 1
    assert student.latent_dim == teacher.latent_dim and student.embed_dim == teacher.embed_dim
    with pytest.raises(InvalidValueError, match="latent_dim"):
        student_config(teacher, {"latent_dim": 4})


def test_the_student_reads_the_teachers_codes_with_the_teachers_encoder_and_mixer(teacher):
    student = make_student(teacher, STUDENT, seed=0)
    for name, value in teacher.encoder.state_dict().items():
        assert torch.equal(student.encoder.state_dict()[name], value)
    z, g = torch.randn(1, 3, teacher.config.latent_dim), torch.zeros(1, 3, 15)
    g[..., 3:6] = 0.1
    g[..., 6:15] = torch.eye(3).reshape(9)
    valid = torch.ones(1, 3, dtype=torch.bool)
    with torch.no_grad():
        assert torch.equal(student.embed(z, g, valid), teacher.embed(z, g, valid))
    trainable = {name for name, p in student.named_parameters() if p.requires_grad}
    assert trainable and all(name.startswith("decoder.") for name in trainable)


def test_distillation_brings_the_student_towards_the_teacher(teacher, tiny_train, records, tmp_path):
    distiller = _distiller(teacher, tiny_train, records, tmp_path)
    probe = teacher_targets(teacher, distiller.make_batch(10_000))  # a batch it never trains on
    p = torch.sigmoid(probe.logits)
    floor = -(p * torch.log(p.clamp_min(1e-7)) + (1 - p) * torch.log((1 - p).clamp_min(1e-7))).mean()

    def gap(student):
        with torch.no_grad():
            logits, _ = student.decode(probe.h, probe.batch.valid, probe.batch.points)
        return (torch.sigmoid(logits) - p).abs().mean()

    before, gap_before = distillation_losses(distiller.student, probe, distiller.config)[1], gap(distiller.student)
    distiller.run(max_steps=60)
    student = distiller.averaged_student()
    after = distillation_losses(student, probe, distiller.config)[1]
    assert after[1] - floor < 0.7 * (before[1] - floor)  # the distillation term's KL part
    assert gap(student) < 0.7 * gap_before  # occupancy probabilities closer to the teacher's


def test_the_checkpoint_is_an_ordinary_checkpoint_folder(teacher, tiny_train, records, tmp_path):
    _distiller(teacher, tiny_train, records, tmp_path).run(max_steps=2)
    model = load_checkpoint(tmp_path / "checkpoint")
    assert model.config == student_config(teacher.config, STUDENT)
    metadata = read_checkpoint_config(tmp_path / "checkpoint")["metadata"]
    assert metadata["distilled_from"] == "tiny" and metadata["step"] == 2
    assert metadata["distill"]["student"] == STUDENT
    rows = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert [row["step"] for row in rows] == [2]


def test_resume_reproduces_the_uninterrupted_run(teacher, tiny_train, records, tmp_path):
    _distiller(teacher, tiny_train, records, tmp_path / "straight").run(max_steps=5)
    _distiller(teacher, tiny_train, records, tmp_path / "split").run(max_steps=3)
    resumed = _distiller(teacher, tiny_train, records, tmp_path / "split", resume=True)
    assert resumed.step == 3
    resumed.run(max_steps=2)
    a = load_file(str(tmp_path / "straight" / "checkpoint" / "weights.safetensors"))
    b = load_file(str(tmp_path / "split" / "checkpoint" / "weights.safetensors"))
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=1e-5, atol=1e-6)


def test_resuming_with_a_student_of_another_shape_is_an_error(teacher, tiny_train, records, tmp_path):
    _distiller(teacher, tiny_train, records, tmp_path).run(max_steps=1)
    with pytest.raises(InvalidValueError, match="another shape"):
        _distiller(teacher, tiny_train, records, tmp_path, resume=True, student=STUDENT | {"width": 16})


def test_the_command_merges_student_fields_and_rejects_bad_json(tmp_path):
    args = argparse.Namespace(out=str(tmp_path), resume=False, config='{"student": {"width": 96}}', minutes=5.0)
    config = build_config(args)
    assert config.student["width"] == 96 and config.student["cross_attention_layers"] == 2
    assert config.minutes == 5.0
    args.config = "{not json"
    with pytest.raises(InvalidValueError, match="invalid JSON"):
        build_config(args)
    args.config = '{"no_such_field": 1}'
    with pytest.raises(InvalidValueError, match="no_such_field"):
        build_config(args)


def test_augment_changes_reach_the_batches_and_unknown_ones_are_named(teacher, tiny_train, records, tmp_path):
    wide = {"part_rotate_prob": 0.9, "rotate_max_angle": 1.5}
    distiller = _distiller(teacher, tiny_train, records, tmp_path, augment=wide)
    assert distiller.batch_config.augment.part_rotate_prob == 0.9
    assert distiller.batch_config.augment.rotate_max_angle == 1.5
    assert distiller.batch_config.augment.part_edit_prob == tiny_train().augment.part_edit_prob
    with pytest.raises(InvalidValueError, match="augment.*no_such_knob"):
        _distiller(teacher, tiny_train, records, tmp_path / "bad", augment={"no_such_knob": 1})


def test_resumed_augment_changes_merge_with_the_stored_ones(tmp_path):
    state = tmp_path / "checkpoint" / "distill_state.json"
    state.parent.mkdir()
    stored = DistillConfig(augment={"part_rotate_prob": 0.4}).to_dict()
    state.write_text(json.dumps({"step": 3, "elapsed_s": 1.0, "config": stored}))
    args = argparse.Namespace(
        out=str(tmp_path), resume=True, config='{"augment": {"rotate_max_angle": 1.2}}', minutes=None
    )
    config = build_config(args)
    assert config.augment == {"part_rotate_prob": 0.4, "rotate_max_angle": 1.2}


def test_a_student_starts_from_another_students_decoder(teacher, tiny_train, records, tmp_path):
    _distiller(teacher, tiny_train, records, tmp_path / "first").run(max_steps=2)
    first = load_file(str(tmp_path / "first" / "checkpoint" / "weights.safetensors"))
    windowed = STUDENT | {"attention_window": 3.0}
    again = _distiller(
        teacher, tiny_train, records, tmp_path / "again", student=windowed, init=str(tmp_path / "first" / "checkpoint")
    )
    # Every decoder weight but the window's new "nothing here" key comes from the first student.
    assert again.init_missing and all("null_" in name for name in again.init_missing)
    for name, value in again.student.state_dict().items():
        if name.startswith("decoder.") and "null_" not in name:
            assert torch.equal(value, first[name]), name
            assert torch.equal(again.ema[name], value)  # the average starts there too
    with pytest.raises(InvalidValueError, match="init: .* of another shape: .*"):
        _distiller(
            teacher,
            tiny_train,
            records,
            tmp_path / "bad",
            student=STUDENT | {"width": 16},
            init=str(tmp_path / "first" / "checkpoint"),
        )

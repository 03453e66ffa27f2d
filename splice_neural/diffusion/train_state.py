"""Resumable training state without pickles: ``train_state.safetensors`` + ``train_state.json``.

The tensors (raw weights, EMA weights, AdamW moments, the data generator's state) go to
safetensors; the rest (step, elapsed time, optimiser hyper-parameters, train config) to
JSON. Both are written atomically, the tensors first.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import attrs
import torch
from safetensors.torch import load_file

from splice_core.atomic import write_atomic, write_text_atomic
from splice_core.errors import InvalidValueError
from splice_neural.checkpoint_files import state_blob

STATE_TENSORS = "train_state.safetensors"
STATE_JSON = "train_state.json"
STATE_FORMAT = "splice-diffusion-train-state"


@attrs.define(eq=False)
class TrainState:
    """What a resumed run needs.

    Attributes:
        step: optimisation steps done so far.
        elapsed_s: training seconds spent so far (all runs).
        weights: raw (non-averaged) model state dict.
        ema: EMA state dict (the weights saved for inference).
        optimizer: ``torch.optim.AdamW.state_dict()``.
        generator: ``torch.Generator.get_state()`` (uint8 tensor).
        info: extra JSON-able facts (train config, data summary).
    """

    step: int
    elapsed_s: float
    weights: dict[str, torch.Tensor]
    ema: dict[str, torch.Tensor]
    optimizer: dict[str, Any]
    generator: torch.Tensor
    info: dict[str, Any] = attrs.field(factory=dict)


def save_train_state(state: TrainState, directory: str | os.PathLike[str]) -> None:
    """Write ``state`` into ``directory`` (atomically, tensors first)."""
    directory = Path(directory)
    tensors: dict[str, torch.Tensor] = {"generator": state.generator}
    tensors.update({f"weights.{k}": v for k, v in state.weights.items()})
    tensors.update({f"ema.{k}": v for k, v in state.ema.items()})
    moments: dict[str, list[str]] = {}
    for param_id, entries in state.optimizer["state"].items():
        moments[str(param_id)] = sorted(entries)
        for name, value in entries.items():
            tensors[f"optim.{param_id}.{name}"] = torch.as_tensor(value)
    blob = state_blob(tensors, STATE_FORMAT, version=1)
    write_atomic(directory / STATE_TENSORS, lambda file: file.write(blob))
    groups = [
        {k: list(v) if isinstance(v, tuple) else v for k, v in group.items()}
        for group in state.optimizer["param_groups"]
    ]
    document = {
        "format": STATE_FORMAT,
        "step": state.step,
        "elapsed_s": state.elapsed_s,
        "param_groups": groups,
        "moments": moments,
        "info": state.info,
    }
    write_text_atomic(directory / STATE_JSON, json.dumps(document, indent=2, sort_keys=True) + "\n")


def has_train_state(directory: str | os.PathLike[str]) -> bool:
    return (Path(directory) / STATE_JSON).is_file() and (Path(directory) / STATE_TENSORS).is_file()


def load_train_state(directory: str | os.PathLike[str]) -> TrainState:
    """Inverse of :func:`save_train_state` (safetensors + JSON only)."""
    directory = Path(directory)
    document = json.loads((directory / STATE_JSON).read_text(encoding="utf-8"))
    if document.get("format") != STATE_FORMAT:
        raise InvalidValueError(f"{directory / STATE_JSON}: not a diffusion training state")
    tensors = load_file(str(directory / STATE_TENSORS), device="cpu")
    weights = {k.removeprefix("weights."): v for k, v in tensors.items() if k.startswith("weights.")}
    ema = {k.removeprefix("ema."): v for k, v in tensors.items() if k.startswith("ema.")}
    optim_state = {}
    for param_id, names in document["moments"].items():
        entries = {}
        for name in names:
            entries[name] = tensors[f"optim.{param_id}.{name}"]
        optim_state[int(param_id)] = entries
    groups = [{k: tuple(v) if k == "betas" else v for k, v in g.items()} for g in document["param_groups"]]
    return TrainState(
        step=int(document["step"]),
        elapsed_s=float(document["elapsed_s"]),
        weights=weights,
        ema=ema,
        optimizer={"state": optim_state, "param_groups": groups},
        generator=tensors["generator"],
        info=dict(document.get("info") or {}),
    )

"""``refine``: let the diffusion model make an edited shape coherent again.

Noises the shape's part tokens to step ``t`` and denoises them (paper: 100 + 100 steps).
Needs a diffusion model in ``ctx.services["diffusion"]``: anything following
:class:`splice_core.diffusion_service.DiffusionService`, such as
``splice_neural.diffusion.load_diffusion()``; the editor passes it through
``Editor(shape, services={"diffusion": model})``.
"""

from __future__ import annotations

import inspect
from typing import Any

import attrs

from splice_core.diffusion_service import DIFFUSION_SERVICE, diffusion_service
from splice_core.errors import InvalidValueError
from splice_core.op import OpContext, Operation, finite_float
from splice_core.selection import normalize_selector, select_parts
from splice_core.shape import PartShape

KEEP_NONE = "none"
KEEP_POSITIONS = "positions"
KEEP_POSES = "poses"
KEEP_PLAUSIBLE = "plausible"
_KEEPS = (KEEP_PLAUSIBLE, KEEP_NONE, KEEP_POSITIONS, KEEP_POSES)


def _keep(value: Any) -> str:
    text = KEEP_PLAUSIBLE if value is None else str(value)
    if text not in _KEEPS:
        raise InvalidValueError(f"keep: expected one of {list(_KEEPS)}, got {value!r}")
    return text


def _optional_selector(value: Any) -> tuple | None:
    if value is None or (isinstance(value, list | tuple) and len(value) == 0):
        return None
    return normalize_selector(value)


def _int_at_least(name: str, low: int, optional: bool = False) -> Any:
    def convert(value: Any) -> int | None:
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise InvalidValueError(f"{name}: expected an integer, got {value!r}")
        try:
            number = float(value)
        except ValueError:
            raise InvalidValueError(f"{name}: expected an integer, got {value!r}") from None
        if not number.is_integer() or number < low:
            raise InvalidValueError(f"{name}: expected an integer >= {low}, got {value!r}")
        return int(number)

    return convert


def _eta(value: Any) -> float:
    number = finite_float("eta")(value)
    if number < 0:
        raise InvalidValueError(f"eta: must be >= 0, got {number}")
    return number


@attrs.frozen
class RefineOp(Operation):
    """Noise to step ``t`` and denoise with the diffusion model.

    ``keep="plausible"`` (the default) holds whole every part the model finds plausible
    (``splice_neural.diffusion.plausibility``) and refines the others with their centres
    held: an unedited shape keeps its parts (mean IoU to the input 0.96 on the 21 real test
    shapes, against 0.72 for ``positions``) while the parts of an extreme edit are all
    re-drawn. ``keep="positions"`` holds every part's centre and lets the model re-draw
    every part's size, orientation and code: the paper's repair of extreme edits, which
    fixes the parts where the user put them. ``keep="none"`` lets it move the centres
    too; the bundled model denoises centres no better than the noise it is given, so a
    free refine scatters an unedited shape (mean IoU to the input 0.22 against 0.66 with
    the centres held, 8 real test shapes, ``benchmarks/diffusion_components.py``).
    ``keep="poses"`` holds every part's whole pose and refines only the codes (IoU 0.90,
    but it cannot close the gaps of an extreme edit). ``keep_parts`` holds whole parts
    (bit-identical). Which parts exist never changes, and labels survive.
    """

    name = "refine"
    summary = "make the shape coherent with the diffusion model (noise to step t, denoise)"
    services = (DIFFUSION_SERVICE,)

    t: int = attrs.field(
        default=100, converter=_int_at_least("t", 0), metadata={"help": "noise level 0..1000 (0: no change)"}
    )
    steps: int | None = attrs.field(
        default=None,
        converter=_int_at_least("steps", 1, optional=True),
        metadata={"help": "denoising steps (default t: every step)", "type": "int"},
    )
    keep: str = attrs.field(
        default=KEEP_PLAUSIBLE,
        converter=_keep,
        metadata={
            "help": "plausible (default: hold the parts the model finds plausible, centres of the rest) | "
            "positions (hold centres) | poses (hold every pose, refine codes) | none"
        },
    )
    keep_parts: tuple | None = attrs.field(
        default=None,
        converter=_optional_selector,
        metadata={"help": "parts to hold unchanged: indices and/or labels", "type": "parts"},
    )
    eta: float = attrs.field(default=1.0, converter=_eta, metadata={"help": "sampling noise (1: DDPM, 0: DDIM)"})

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        model = diffusion_service(ctx.services, self.name)
        kept = select_parts(shape, self.keep_parts) if self.keep_parts is not None else ()
        options = {}
        accepts = inspect.signature(model.refine).parameters
        if self.keep == KEEP_POSES:
            if "keep_poses" not in accepts:
                raise InvalidValueError(
                    f"refine keep=poses: the diffusion service {type(model).__name__} does not support it"
                )
            options = {"keep_poses": True}
        if self.keep == KEEP_PLAUSIBLE and "keep_plausible" in accepts:
            options = {"keep_plausible": True}  # a service without it refines as keep=positions
        return model.refine(
            shape,
            t=self.t,
            steps=self.steps,
            keep_positions=self.keep in (KEEP_POSITIONS, KEEP_PLAUSIBLE),
            keep_parts=kept,
            seed=ctx.seed,
            eta=self.eta,
            **options,
        )

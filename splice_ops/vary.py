"""``vary``: new shape codes for some parts, their poses and everything else held.

A designer's "show me another seat like this": the diffusion model regenerates the
chosen parts' codes ``z`` conditioned on every pose and on the other parts' codes
(inpainting in code space), so the new part fits the rest of the shape. Seeded from the
session like every op, so a session with variations replays exactly; undo brings the
old part back. Needs ``ctx.services["diffusion"]`` as ``refine`` does.
"""

from __future__ import annotations

import attrs

from splice_core.diffusion_service import DIFFUSION_SERVICE, diffusion_service
from splice_core.op import OpContext, Operation, parts_field
from splice_core.selection import select_parts
from splice_core.shape import PartShape
from splice_ops.refine import _int_at_least


@attrs.frozen
class VaryOp(Operation):
    """Regenerate the codes of ``parts`` with the diffusion model (poses unchanged)."""

    name = "vary"
    summary = "new shape codes for parts from the diffusion model, poses and other parts held"
    services = (DIFFUSION_SERVICE,)

    parts: tuple = parts_field()
    steps: int = attrs.field(
        default=50, converter=_int_at_least("steps", 1), metadata={"help": "denoising steps (DDIM-style, from noise)"}
    )

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        model = diffusion_service(ctx.services, self.name)
        return model.vary(shape, select_parts(shape, self.parts), seed=ctx.seed, steps=self.steps)

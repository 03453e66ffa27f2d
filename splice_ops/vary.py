"""``vary``: new shape codes for some parts, their poses and everything else held.

A designer's "show me another seat like this": the diffusion model regenerates the
chosen parts' codes ``z`` conditioned on every pose and on the other parts' codes
(inpainting in code space), so the new part fits the rest of the shape. Seeded from the
session like every op, so a session with variations replays exactly; undo brings the
old part back. Needs ``ctx.services["diffusion"]`` as ``refine`` does.
"""

from __future__ import annotations

import attrs

from splice_core.op import OpContext, Operation, parts_field
from splice_core.selection import select_parts
from splice_core.shape import PartShape
from splice_ops.refine import DIFFUSION_SERVICE, _int_at_least, diffusion_service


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
        model = diffusion_service(ctx, self.name)
        from splice_core.diffusion.generate import vary_parts

        return vary_parts(model, shape, select_parts(shape, self.parts), seed=ctx.seed, steps=self.steps)

"""What an op may ask of a diffusion model: the service protocol behind ``refine`` and ``vary``.

Ops find services by name in :attr:`splice_core.op.OpContext.services`; the editor
passes them in (``Editor(shape, services={"diffusion": model})``). The core only knows
this protocol, so ops that use diffusion import no torch; the learned stack's
:class:`splice_neural.diffusion.DiffusionModel` follows it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from splice_core.errors import MissingServiceError
from splice_core.shape import PartShape

#: Service name under which ops find the diffusion model.
DIFFUSION_SERVICE = "diffusion"


@runtime_checkable
class DiffusionService(Protocol):
    """A latent diffusion model over part sets, as the ops use it."""

    def refine(
        self,
        shape: PartShape,
        t: int,
        steps: int | None = None,
        keep_positions: bool = False,
        keep_parts: Sequence[int] = (),
        seed: int = 0,
        eta: float = 1.0,
        keep_poses: bool = False,
        keep_plausible: bool = False,
    ) -> PartShape:
        """Noise ``shape`` to step ``t`` and denoise it; ``keep_parts`` come back bit-identical,
        ``keep_positions`` holds every part's centre, ``keep_poses`` every part's whole
        Gaussian (only the codes change), ``keep_plausible`` also holds whole every part the
        model finds plausible. Which parts exist never changes. The refine op passes
        ``keep_poses`` and ``keep_plausible`` only when set, so a service without them still
        serves the other modes (without ``keep_plausible`` the default refine is
        ``keep_positions`` alone; without ``keep_poses``, ``keep=poses`` is an error)."""
        ...

    def vary(self, shape: PartShape, parts: Sequence[int], seed: int = 0, steps: int = 50) -> PartShape:
        """New codes ``z`` for ``parts`` (valid indices); every pose and every other code held."""
        ...


def diffusion_service(services: Any, op: str) -> DiffusionService:
    """The diffusion model an op needs from ``services``, or a clear error saying how to provide one.

    Raises:
        MissingServiceError: no diffusion model was given to the editor.
    """
    model = services.get(DIFFUSION_SERVICE)
    if model is None:
        raise MissingServiceError(
            f"{op} needs a diffusion model, and none is available: pass "
            "services={'diffusion': splice_neural.diffusion.load_diffusion()} to the Editor "
            "(on the command line: the bundled model loads unless --no-diffusion is given; "
            "train one with 'splice diffusion-train')"
        )
    return model

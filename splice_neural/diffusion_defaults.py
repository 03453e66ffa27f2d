"""Defaults of diffusion sampling, in a module without torch.

:func:`~splice_neural.diffusion.complete_shapes` takes its default from here, and so
does ``splice generate --complete``, whose argument parser must name the number without
importing torch (importing any module of :mod:`splice_neural.diffusion` does).
"""

from __future__ import annotations

#: RePaint resampling per step of a completion: the held parts are re-noised and the
#: step denoised again this many times, so the new parts are made to fit them. On the 9
#: real test chairs kept to seat and back (4 tries each, ``splice eval --diffusion``),
#: tries that added a part below the seat: 25 of 36 with 1 (none), 28 with 5, 27 with
#: 10; a completion takes about 2 s with 5 on 2 cores instead of 0.3 s.
COMPLETION_RESAMPLE = 5

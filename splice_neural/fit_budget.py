"""The default fitting budget of an import, in a module without torch.

:class:`~splice_neural.fitting.FitConfig` takes its default from here, and so do the
command line (``splice import --fit``) and the browser editor's import, whose argument
parsers must be able to name the number without importing torch.
"""

from __future__ import annotations

#: Seconds of latent optimisation an import gets unless told otherwise.
DEFAULT_FIT_SECONDS = 20.0

"""Defaults of diffusion sampling, in a module without torch.

:func:`~splice_neural.diffusion.complete_shapes` and
:func:`~splice_neural.diffusion.generate_shapes` take their defaults from here, and so
does ``splice generate``, whose argument parser must name the number without
importing torch (importing any module of :mod:`splice_neural.diffusion` does).
"""

from __future__ import annotations

#: RePaint resampling per step of a completion: the held parts are re-noised and the
#: step denoised again this many times, so the new parts are made to fit them. On the 9
#: real test chairs kept to seat and back (4 tries each, ``splice eval --diffusion``),
#: tries that added a part below the seat: 25 of 36 with 1 (none), 28 with 5, 27 with
#: 10; a completion takes about 2 s with 5 on 2 cores instead of 0.3 s.
COMPLETION_RESAMPLE = 5

#: Classifier-free guidance scale of random shapes of a named category (1 = none): each
#: denoising step mixes the category's output with the "any category" one,
#: ``u + w (c - u)``. On 16 shapes per category (chair, table, airplane) and two seeds,
#: 96 in all, the share of well-formed shapes (>= 4 parts, one component holding >= 90%
#: of the area) was 0.76 with 1, 0.81 with 1.5 and 0.82 with 2; 3 was worse (0.79 on
#: seed 0: chairs grow stray parts). Each step runs the denoiser twice.
GENERATION_GUIDANCE = 2.0

#: The same for completion, towards the completed shape's ``category``: 1, none. On the 9
#: real test chairs kept to seat and back (4 tries each), 2 added a part below the seat in
#: 30 tries of 36 against 28, but 9.2 parts per try against 7.3, and in the evaluation's
#: picture partnet_2320 got a scatter of small pieces under its seat where 1 gives four
#: legs: a count of parts below the seat rewards fragments.
COMPLETION_GUIDANCE = 1.0

#: Draws a random shape may take with a well-formedness check (``splice generate
#: --tries``; :func:`~splice_neural.diffusion.generate_shapes` ``tries``): a shape the
#: check refuses is drawn again with a new seed, up to this many draws in all.
GENERATION_TRIES = 4

#: A generated shape is well formed with at least this many valid parts ...
WELL_FORMED_MIN_PARTS = 4
#: ... and at least this share of its decoded mesh's area in one connected component.
WELL_FORMED_LARGEST_SHARE = 0.9
#: The check meshes at this resolution with the bundled ``fast`` decoder (same codes as
#: the default). On 96 generated shapes (16 per category and seed, seeds 0 and 1) its
#: verdict agreed with the default decoder's at 64³ on 92, and 76 of the 77 it passed
#: were well formed there (32³: 82 agreed, 69 of 73); a check took 0.08 s on 2 cores.
WELL_FORMED_CHECK_RESOLUTION = 48

#: Noise level and seeded draws at which :mod:`splice_neural.diffusion.plausibility`
#: probes each part.
PLAUSIBLE_PROBE_T = 50
PLAUSIBLE_PROBE_DRAWS = 8
#: A part is plausible at or below this residual (radii and rotation columns of the
#: clean-token prediction, mean squared error): the 99th percentile over the 708 parts of
#: the 82 real training shapes the bundled model takes, with the bundled model (0.00272 on
#: the model fine-tuned on real airplanes, 0.0027 on the one before). With it 1.4 % of
#: those parts, 11 % of the parts of the 21 real test shapes and all parts of the extreme
#: edit (8 test shapes, ``stretch_edit``) are implausible (``benchmarks/plausibility.py``,
#: ``docs/benchmarks/plausibility_december22b.json``; the model before: 1.1 %, 7.7 %, all).
PLAUSIBLE_RESIDUAL = 0.0027

"""Editor release-to-mesh through the server's HTTP API, printed as one JSON object.

What the browser does when a gizmo drag is released: ``POST /api/transform`` (one move
of the part) and then ``GET /api/mesh``; the time from sending the first request to
having read the whole mesh reply is one release-to-mesh. Measured on a real
:class:`~splice_apps.server.server.EditorServer` (uvicorn on a thread, loopback TCP) for
the smallest and the largest part of each shape, alternating the direction of the move
so the shape stays near where it started. The first mesh is fetched before timing (the
page does that when it opens).

With ``--preview CHECKPOINT`` the server also has a preview decoder, and each release
is timed as the page then does it: ``GET /api/mesh?quality=preview`` (release-to-preview)
and then ``GET /api/mesh`` (release-to-final).

    python benchmarks/editor_latency.py [--resolution 64] [--repeats 5] [--backend eager]
    python benchmarks/editor_latency.py --preview fast --shape ../shared/data/chair/test/partnet_3223.npz

Also imported by ``benchmarks/meshing.py`` for its ``editor`` section. Timings are
only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import http.client
import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch

#: Size of each move (world units): a short drag, the common case.
MOVE = 0.03


def _request(connection: http.client.HTTPConnection, token: str, method: str, path: str, body: dict | None = None):
    headers = {"X-Splice-Token": token}
    data = None
    if body is not None:
        data = json.dumps(body).encode()
        headers["Content-Type"] = "application/json"
    connection.request(method, path, body=data, headers=headers)
    response = connection.getresponse()
    payload = response.read()
    if response.status != 200:
        raise RuntimeError(f"{method} {path}: HTTP {response.status}: {payload[:200]!r}")
    return payload


def part_volumes(shape) -> dict[int, float]:
    """Ellipsoid volume proxy (product of radii) of every valid part, by index."""
    return {i: float(np.prod(shape.parts[i].g.radii)) for i in shape.valid_indices}


def smallest_and_largest(shape) -> dict[str, int]:
    """Indices of the valid parts with the smallest and the largest :func:`part_volumes`."""
    volumes = part_volumes(shape)
    return {"smallest": min(volumes, key=volumes.get), "largest": max(volumes, key=volumes.get)}


def release_to_mesh(
    backend, shape, name: str, resolution: int = 64, repeats: int = 5, preview_backend=None
) -> list[dict]:
    """Release-to-mesh rows for the smallest and the largest part of ``shape``.

    Returns:
        one row per part: ``shape``, ``part``, ``label``, ``which``, ``seconds`` (the
        ``repeats`` timings to the final mesh), ``median_seconds``, ``decode_seconds``
        (the server's own decode time of the last one) and ``mesh_bytes``; with a
        ``preview_backend`` also ``preview_seconds`` and ``median_preview_seconds``
        (release to the preview mesh read).
    """
    from splice_apps.server.app import EditorApp
    from splice_apps.server.server import EditorServer
    from splice_apps.server.state import EditorState
    from splice_core.editor import Editor

    chosen = smallest_and_largest(shape)
    state = EditorState(Editor(shape), backend, resolution=resolution, preview_backend=preview_backend)
    rows = []
    with EditorServer(EditorApp(state), port=0) as server:
        connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=120)
        _request(connection, server.token, "GET", "/api/mesh")
        for which, part in chosen.items():
            seconds, previews, size = [], [], 0
            for k in range(repeats):
                sign = 1.0 if k % 2 == 0 else -1.0
                delta = {"offset": [sign * MOVE, 0.0, 0.0]}
                start = time.perf_counter()
                _request(
                    connection,
                    server.token,
                    "POST",
                    "/api/transform",
                    {"mode": "translate", "part": part, "delta": delta},
                )
                if preview_backend is not None:
                    _request(connection, server.token, "GET", "/api/mesh?quality=preview")
                    previews.append(round(time.perf_counter() - start, 4))
                size = len(_request(connection, server.token, "GET", "/api/mesh"))
                seconds.append(round(time.perf_counter() - start, 4))
            rows.append(
                {
                    "shape": name,
                    "part": part,
                    "label": shape.parts[part].label,
                    "which": which,
                    "seconds": seconds,
                    "median_seconds": round(statistics.median(seconds), 4),
                    "decode_seconds": round(state.mesh().seconds, 4),
                    "mesh_bytes": size,
                }
            )
            if previews:
                median = round(statistics.median(previews), 4)
                rows[-1] |= {"preview_seconds": previews, "median_preview_seconds": median}
        connection.close()
    return rows


def main() -> None:
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.samples import encode_sample

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--backend", default="eager")
    parser.add_argument("--precision", default="auto")
    parser.add_argument("--preview", default=None, metavar="CHECKPOINT", help="a preview decoder (e.g. fast)")
    parser.add_argument("--shape", default=None, help="a data record (.npz) to encode instead of the sample chair")
    args = parser.parse_args()
    model = load_model(args.checkpoint)
    backend = make_backend(args.backend, model=model, device="cpu", precision=args.precision)
    preview = None
    if args.preview:
        preview = make_backend(args.backend, model=load_model(args.preview), device="cpu", precision=args.precision)
    if args.shape:
        from splice_neural.encoding import encode_file

        shape, name = encode_file(model, args.shape), Path(args.shape).stem
    else:
        shape, name = encode_sample(model), "sample-chair"
    rows = release_to_mesh(backend, shape, name, args.resolution, args.repeats, preview)
    report = {
        "threads": torch.get_num_threads(),
        "checkpoint": args.checkpoint or "default",
        "preview": args.preview,
        "backend": backend.name,
        "precision": getattr(backend, "precision", "fp32"),
        "resolution": args.resolution,
        "rows": rows,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()

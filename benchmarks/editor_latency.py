"""Editor release-to-mesh through the server's HTTP API, printed as one JSON object.

What the browser does when a gizmo drag is released: ``POST /api/transform`` (one move
of the part) and then ``GET /api/mesh``; the time from sending the first request to
having read the whole mesh reply is one release-to-mesh. Measured on a real
:class:`~splice_apps.server.server.EditorServer` (uvicorn on a thread, loopback TCP) for
the smallest and the largest part of each shape, alternating the direction of the move
so the shape stays near where it started. The first mesh is fetched before timing (the
page does that when it opens).

    python benchmarks/editor_latency.py [--resolution 64] [--repeats 5] [--backend eager]

Also imported by ``benchmarks/meshing.py`` for its ``editor`` section. Timings are
only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import http.client
import json
import statistics
import time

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


def release_to_mesh(backend, shape, name: str, resolution: int = 64, repeats: int = 5) -> list[dict]:
    """Release-to-mesh rows for the smallest and the largest part of ``shape``.

    Returns:
        one row per part: ``shape``, ``part``, ``label``, ``which``, ``seconds`` (the
        ``repeats`` timings), ``median_seconds``, ``decode_seconds`` (the server's own
        decode time of the last one) and ``mesh_bytes``.
    """
    from splice_apps.server.app import EditorApp
    from splice_apps.server.server import EditorServer
    from splice_apps.server.state import EditorState
    from splice_core.editor import Editor

    chosen = smallest_and_largest(shape)
    state = EditorState(Editor(shape), backend, resolution=resolution)
    rows = []
    with EditorServer(EditorApp(state), port=0) as server:
        connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=120)
        _request(connection, server.token, "GET", "/api/mesh")
        for which, part in chosen.items():
            seconds, size = [], 0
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
    args = parser.parse_args()
    model = load_model(args.checkpoint)
    backend = make_backend(args.backend, model=model, device="cpu", precision=args.precision)
    rows = release_to_mesh(backend, encode_sample(model), "sample-chair", args.resolution, args.repeats)
    report = {
        "threads": torch.get_num_threads(),
        "backend": backend.name,
        "precision": getattr(backend, "precision", "fp32"),
        "resolution": args.resolution,
        "rows": rows,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()

// The editor server's JSON API (see splice_apps/server/app.py for the routes).

export class ApiError extends Error {}

async function parse(response) {
  const data = await response.json().catch(() => ({ error: `HTTP ${response.status}` }));
  if (!response.ok) throw new ApiError(data.error || `HTTP ${response.status}`);
  return data;
}

/** GET a JSON route. */
export async function get(path) {
  return parse(await fetch(path, { cache: 'no-store' }));
}

/** POST a JSON body; resolves to the reply (which carries the new `state`). */
export async function post(path, body = {}) {
  return parse(await fetch(path, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  }));
}

function bytes(base64) {
  const text = atob(base64);
  const out = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) out[i] = text.charCodeAt(i);
  return out;
}

/** Decode /api/mesh: base64 little-endian arrays -> typed arrays. */
export function decodeMesh(payload) {
  return {
    version: payload.version,
    nFaces: payload.n_faces,
    seconds: payload.seconds,
    vertices: new Float32Array(bytes(payload.vertices).buffer),
    faces: new Uint32Array(bytes(payload.faces).buffer),
    facePart: new Int32Array(bytes(payload.face_part).buffer),
    colors: bytes(payload.colors),
  };
}

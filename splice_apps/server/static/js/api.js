// The editor server's JSON API (see splice_apps/server/app.py for the routes).
//
// Every API call carries the per-run token from the page's own URL (the one
// `splice serve` prints ends in ?token=...) as the X-Splice-Token header; the server
// refuses /api requests without it. `referrerPolicy: 'same-origin'` makes the browser
// send this page's Origin on POSTs: under the page's no-referrer policy the Fetch
// standard has it send "null", which the server's Origin check refuses.

export class ApiError extends Error {}

const TOKEN = new URLSearchParams(window.location.search).get('token') || '';

function options(extra = {}) {
  return {
    cache: 'no-store',
    referrerPolicy: 'same-origin',
    ...extra,
    headers: { 'X-Splice-Token': TOKEN, ...(extra.headers || {}) },
  };
}

async function parse(response) {
  const data = await response.json().catch(() => ({ error: `HTTP ${response.status}` }));
  if (!response.ok) throw new ApiError(data.error || `HTTP ${response.status}`);
  return data;
}

/** GET a JSON route. */
export async function get(path) {
  return parse(await fetch(path, options()));
}

/** POST a JSON body; resolves to the reply (which carries the new `state`). */
export async function post(path, body = {}) {
  return parse(await fetch(path, options({
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  })));
}

/** POST a file as the raw body (`application/octet-stream`), with `params` in the query string. */
export async function upload(path, file, params = {}) {
  return parse(await fetch(`${path}?${new URLSearchParams(params)}`, options({
    method: 'POST',
    headers: { 'Content-Type': 'application/octet-stream' },
    body: file,
  })));
}

/** Download a file route (a plain link cannot send the token header) as `filename`. */
export async function download(path, filename) {
  const response = await fetch(path, options());
  if (!response.ok) await parse(response);
  const url = URL.createObjectURL(await response.blob());
  const link = Object.assign(document.createElement('a'), { href: url, download: filename });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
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
    quality: payload.quality || 'final', // 'preview': the faster decoder's, the final one follows
    nFaces: payload.n_faces,
    seconds: payload.seconds,
    vertices: new Float32Array(bytes(payload.vertices).buffer),
    faces: new Uint32Array(bytes(payload.faces).buffer),
    facePart: new Int32Array(bytes(payload.face_part).buffer),
    colors: bytes(payload.colors),
  };
}

/** Decode /api/attention/P: the decoder's attention to part P at every vertex of mesh `version`. */
export function decodeAttention(payload) {
  return {
    version: payload.version,
    part: payload.part,
    max: payload.max,
    weights: new Float32Array(bytes(payload.attention).buffer),
    colors: bytes(payload.colors),
    scale: payload.scale,
  };
}

// Wiring: server state -> sidebar and 3D view; user actions -> API calls.
//
// The server is the one source of truth: every action POSTs, gets the new state back
// and redraws from it. The mesh is fetched whenever the state's version moves past the
// mesh on screen (one request at a time; the newest version wins). When the server has a
// preview decoder (state.preview), its faster mesh is shown first and the final one
// replaces it as soon as it is decoded. With the attention
// view on, the selected part's attention at the mesh's vertices is fetched the same way
// whenever the part or the mesh changes, and drawn as a heat map. An import uploads the
// file and waits while the server encodes and fits it (the status line counts the
// seconds against the fitting budget), then shows the new session it opened.

import { decodeAttention, decodeMesh, download, get, post, upload } from './api.js';
import { Panels } from './panels.js';
import { Viewer } from './viewer.js';

const $ = (id) => document.getElementById(id);

class EditorPage {
  constructor() {
    this.state = null;
    this.meshVersion = -1;
    this.meshQuality = 'final'; // of the mesh on screen: 'preview' until the final one lands
    this.meshLoading = false;
    this.pending = 0; // requests in flight
    this.attentionOn = false;
    this.attention = null; // decoded /api/attention/P on screen, or null
    this.attentionLoading = false;
    this.importing = null; // {name, started, budget} while an import runs
    this.viewer = new Viewer($('view'), {
      onPick: (face) => this.#pick(face),
      onTransformEnd: (mode, delta) => this.#transform(mode, delta),
    });
    this.panels = new Panels({
      selectPart: (part) => this.#post('/api/select', { part }),
      undo: () => this.#post('/api/undo'),
      redo: () => this.#post('/api/redo'),
      goto: (cursor) => this.#post('/api/goto', { cursor }),
      copy: () => this.#post('/api/copy'),
      remove: () => this.#post('/api/delete'),
      mix: (body) => this.#post('/api/mix', body),
      interpolate: (body) => this.#post('/api/interpolate', body),
      setAttention: (on) => this.setAttention(on),
      loadSource: (spec) => this.#post('/api/sources', { spec }),
      apply: (op, params) => this.#post('/api/apply', { op, params, raw: true }),
      refine: (params) => this.#post('/api/apply', { op: 'refine', params }),
      vary: () => this.#post('/api/apply', { op: 'vary', params: {} }),
      save: (path) => this.#post('/api/save', { path }).then((r) => r && this.#note(`saved ${r.saved}`)),
      exportMesh: (path) => this.#post('/api/export', { path }).then((r) => r && this.#note(`exported ${r.exported}`)),
      download: () => download('/api/export.glb', 'splice-shape.glb').then(() => this.#error(null), (error) => this.#error(error)),
      setMode: (mode) => this.setMode(mode),
      importMesh: (options) => this.importMesh(options),
    });
    this.setMode('translate');
    this.#keyboard();
  }

  async start() {
    try {
      this.#show(await get('/api/state'));
    } catch (error) {
      this.#error(error);
    }
  }

  setMode(mode) {
    this.viewer.setMode(mode);
    this.panels.setMode(mode);
  }

  /** Show (or stop showing) the selected part's attention as a heat map. */
  setAttention(on) {
    this.attentionOn = Boolean(on);
    $('attention-toggle').checked = this.attentionOn;
    this.#refreshAttention();
  }

  /**
   * Upload a mesh file and open it as a new session (POST /api/import).
   * `fit`: seconds of fitting (0: none), or null for the server's default budget.
   */
  async importMesh({ file, segment, split, fit }) {
    const settings = (this.state && this.state.import) || {};
    if (this.importing) return;
    if (!settings.available) { this.#error('import is not available in this editor'); return; }
    if (!file) { this.#error(`choose a ${settings.suffixes.join(', ')} file to import`); return; }
    if (file.size > settings.max_bytes) {
      this.#error(`${file.name} is over the import limit of ${(settings.max_bytes / 1048576).toFixed(0)} MiB`);
      return;
    }
    if (fit !== null && !(fit >= 0 && fit <= settings.max_fit_seconds)) {
      this.#error(`fit: give 0 (no fitting) to ${settings.max_fit_seconds} seconds`);
      return;
    }
    const prompt = 'This session has unsaved edits. Importing opens the mesh as a new session and does not '
      + 'keep them (the current shape stays available as a mix source). Import anyway?';
    if (this.state.unsaved && !window.confirm(prompt)) return;
    const params = { name: file.name, segment: segment ? 'components' : '', split: split ? '1' : '0' };
    if (fit !== null) params.fit = String(fit);
    this.importing = { name: file.name, started: performance.now(), budget: fit === null ? settings.fit_seconds : fit };
    this.panels.setImporting(true);
    document.body.dataset.importing = '1';
    const ticker = setInterval(() => this.#status(), 250);
    this.pending++;
    this.#status();
    try {
      const reply = await upload('/api/import', file, params);
      this.#error(null);
      this.panels.showImported(reply.imported);
      this.#show(reply.state);
    } catch (error) {
      this.#error(error);
    } finally {
      clearInterval(ticker);
      this.importing = null;
      this.panels.setImporting(false);
      document.body.dataset.importing = '0';
      this.pending--;
      this.#status();
    }
  }

  /** POST an action; show the new state or the error. Resolves to the reply, or null on error. */
  async #post(path, body = {}) {
    this.pending++;
    this.#status();
    try {
      const reply = await post(path, body);
      this.#error(null);
      this.#show(reply.state);
      return reply;
    } catch (error) {
      this.#error(error);
      if (this.state) this.#syncSelection(); // undo any gizmo preview of a refused edit
      return null;
    } finally {
      this.pending--;
      this.#status();
    }
  }

  #pick(face) {
    if (face === null) this.#post('/api/select', { part: null });
    else this.#post('/api/select', { face, version: this.meshVersion, quality: this.meshQuality });
  }

  async #transform(mode, delta) {
    const part = this.state && this.state.selection;
    if (part === null || part === undefined) return;
    const reply = await this.#post('/api/transform', { mode, part, delta });
    if (reply && !reply.applied) this.#syncSelection();
  }

  #show(state) {
    this.state = state;
    this.panels.render(state);
    // A new shape: keep the gizmo's preview until its mesh arrives (#loadMesh syncs then).
    if (state.version !== this.meshVersion) this.#loadMesh();
    else this.#syncSelection();
    this.#gizmoWhenCurrent();
    document.body.dataset.version = String(state.version);
    this.#refreshAttention();
  }

  /** The attention the view should show: {part, version}, or null. */
  #wantedAttention() {
    const part = this.state ? this.state.selection : null;
    if (!this.attentionOn || part === null || !this.state || this.state.version !== this.meshVersion) return null;
    if (this.meshQuality !== 'final') return null; // attention is read on the final mesh
    return { part, version: this.meshVersion };
  }

  async #refreshAttention() {
    const wanted = this.#wantedAttention();
    const shown = this.attention;
    if (!wanted) {
      // Off, nothing selected, or a new mesh on its way (it refreshes this when it lands).
      if (shown && (!this.attentionOn || !this.state || this.state.selection === null)) this.#showAttention(null);
      return;
    }
    if (shown && shown.part === wanted.part && shown.version === wanted.version) return;
    if (this.attentionLoading) return; // the request in flight re-checks when it lands
    this.attentionLoading = true;
    this.#status();
    let failed = false;
    try {
      const attention = decodeAttention(await get(`/api/attention/${wanted.part}`));
      const now = this.#wantedAttention();
      if (now && now.part === attention.part && now.version === attention.version) this.#showAttention(attention);
    } catch (error) {
      failed = true;
      this.#error(error);
    } finally {
      this.attentionLoading = false;
      this.#status();
    }
    if (!failed) this.#refreshAttention();
  }

  #showAttention(attention) {
    this.attention = attention;
    this.viewer.setAttention(attention);
    const legend = $('attention-legend');
    legend.hidden = !attention;
    if (attention) {
      const part = this.state.parts[attention.part];
      $('attention-title').textContent = `attention: ${part.label || 'part'} #${part.index} (max ${attention.max.toFixed(2)})`;
      $('attention-bar').style.background = `linear-gradient(to right, ${attention.scale.join(', ')})`;
    }
    document.body.dataset.attention = attention ? String(attention.part) : '';
  }

  /** Drags start only from an up-to-date mesh, so a gizmo's start pose is always the part's. */
  #gizmoWhenCurrent() {
    this.viewer.setGizmoEnabled(Boolean(this.state) && this.state.version === this.meshVersion);
  }

  /** Attach the gizmo to the selected part as the current mesh shows it. */
  #syncSelection() {
    const index = this.state.selection;
    this.viewer.setSelection(index === null ? null : { index, ...this.state.parts[index] });
  }

  async #loadMesh() {
    if (this.meshLoading) return;
    this.meshLoading = true;
    this.#status();
    let failed = false;
    try {
      if (this.state && this.state.preview) {
        this.#showMesh(decodeMesh(await get('/api/mesh?quality=preview')));
        // Then the final mesh, unless the preview request got it already (the server had
        // it) or the shape moved on meanwhile (the next round previews the newer one).
        if (this.meshQuality === 'preview' && this.state.version === this.meshVersion) {
          this.#showMesh(decodeMesh(await get('/api/mesh')));
        }
      } else {
        this.#showMesh(decodeMesh(await get('/api/mesh')));
      }
    } catch (error) {
      failed = true;
      this.#error(error);
    } finally {
      this.meshLoading = false;
      this.#gizmoWhenCurrent();
      this.#status();
    }
    if (!this.state) return;
    if (this.state.version !== this.meshVersion || (!failed && this.meshQuality !== 'final')) this.#loadMesh();
  }

  #showMesh(mesh) {
    this.meshVersion = mesh.version;
    this.meshQuality = mesh.quality;
    this.lastMesh = mesh;
    this.viewer.setMesh(mesh);
    // A drag may have started on the preview; the final mesh must not move the gizmo under it.
    if (this.state && mesh.version === this.state.version && !this.viewer.isDragging()) this.#syncSelection();
    document.body.dataset.meshVersion = String(mesh.version);
    document.body.dataset.meshQuality = mesh.quality;
    if (mesh.quality === 'preview') document.body.dataset.previews = String(Number(document.body.dataset.previews || 0) + 1);
    if (this.attention) this.#showAttention(null); // its colours belong to the old mesh
    this.#gizmoWhenCurrent(); // a drag may start from a preview: the gizmo reads the state's pose
    this.#refreshAttention();
    this.#status();
  }

  #status() {
    const status = $('status');
    const busy = this.meshLoading || this.attentionLoading || this.pending > 0;
    status.classList.toggle('busy', busy);
    document.body.dataset.busy = busy ? '1' : '0';
    if (this.importing) {
      const { name, started, budget } = this.importing;
      const elapsed = ((performance.now() - started) / 1000).toFixed(0);
      status.textContent = budget > 0
        ? `importing ${name}: encoding and fitting, ${elapsed} s (fit budget ${budget} s)…`
        : `importing ${name}: encoding, ${elapsed} s…`;
    } else if (this.meshLoading && this.meshQuality === 'preview' && this.state && this.meshVersion === this.state.version) {
      status.textContent = `preview in ${this.lastMesh.seconds.toFixed(2)} s · decoding the final mesh…`;
    } else if (this.meshLoading) status.textContent = 'decoding…';
    else if (this.attentionLoading) status.textContent = 'reading attention…';
    else if (this.pending > 0) status.textContent = 'working…';
    else if (this.lastMesh) {
      status.textContent = `${this.lastMesh.nFaces.toLocaleString()} faces · decoded in ${this.lastMesh.seconds.toFixed(2)} s · ${this.state.history.cursor} edit(s)`;
    }
  }

  #note(text) {
    $('status').textContent = text;
  }

  #error(error) {
    $('error').hidden = !error;
    $('error').textContent = error ? String(error.message || error) : '';
  }

  #keyboard() {
    window.addEventListener('keydown', (event) => {
      if (event.target.closest('input, select, textarea')) return;
      const key = event.key.toLowerCase();
      if ((event.ctrlKey || event.metaKey) && key === 'z') { event.preventDefault(); this.#post(event.shiftKey ? '/api/redo' : '/api/undo'); return; }
      if ((event.ctrlKey || event.metaKey) && key === 'y') { event.preventDefault(); this.#post('/api/redo'); return; }
      if (event.ctrlKey || event.metaKey || event.altKey) return;
      const modes = { w: 'translate', e: 'rotate', r: 'scale' };
      if (modes[key]) this.setMode(modes[key]);
      else if (key === 'a' && this.state && this.state.selection !== null) this.setAttention(!this.attentionOn);
      else if (key === 'escape') this.#post('/api/select', { part: null });
      else if ((key === 'delete' || key === 'backspace') && this.state && this.state.selection !== null) this.#post('/api/delete');
      else if (key === 'c' && this.state && this.state.selection !== null) this.#post('/api/copy');
      else if (key === 'v' && this.state && this.state.vary && this.state.selection !== null) {
        this.#post('/api/apply', { op: 'vary', params: {} });
      }
    });
  }
}

const page = new EditorPage();
// For tests and the console: the page object and the view's helpers.
window.splice = { page, viewer: page.viewer, get state() { return page.state; } };
page.start();

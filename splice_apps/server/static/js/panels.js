// The sidebar: draws the server's state into the DOM. No network calls here; user
// actions go to the `actions` object main.js passes in.

const $ = (id) => document.getElementById(id);

function element(tag, props = {}, children = []) {
  const node = Object.assign(document.createElement(tag), props);
  for (const child of children) node.append(child);
  return node;
}

/** One line for a history entry, leaving out parameters at their defaults: `move parts=[2] offset=[0.1,0,0]`. */
export function describeEdit(entry, ops = []) {
  const round = (value) => (typeof value === 'number' ? Number(value.toFixed(3)) : Array.isArray(value) ? value.map(round) : value);
  const defaults = Object.fromEntries(((ops.find((op) => op.name === entry.op) || {}).params || [])
    .filter((p) => !p.required).map((p) => [p.name, JSON.stringify(p.default)]));
  const params = Object.entries(entry.params)
    .filter(([name, value]) => value !== null && defaults[name] !== JSON.stringify(value))
    .map(([name, value]) => `${name}=${JSON.stringify(round(value))}`);
  return `${entry.op} ${params.join(' ')}`;
}

function partName(part) {
  return `${part.label || 'part'} #${part.index}`;
}

export class Panels {
  constructor(actions) {
    this.actions = actions;
    this.opName = null;
    this.lastOpsKey = '';
    // The interpolation slider's session: {part, source, towards, pose, cursor} after its
    // last release, or null. A release within a session replaces the session's edit.
    this.slider = null;
    this.#wire();
  }

  /** Redraw from a state snapshot (GET /api/state). */
  render(state) {
    this.state = state;
    $('shape-name').textContent = `${state.name || 'shape'} · ${state.parts.filter((p) => p.valid).length} parts`;
    const preview = state.preview ? ` · previews: ${state.preview}` : '';
    $('backend').textContent = `decoder: ${state.backend} · ${state.resolution}³${preview}`;
    $('selection-label').textContent = state.selection === null ? 'nothing selected: click a part' : state.selection_label;
    $('selection-label').dataset.part = state.selection === null ? '' : String(state.selection);
    for (const id of ['copy', 'delete', 'deselect', 'mode-translate', 'mode-rotate', 'mode-scale']) {
      $(id).disabled = state.selection === null;
    }
    $('refine-all').disabled = !state.refine;
    $('refine-positions').disabled = !state.refine;
    $('refine-poses').disabled = !state.refine;
    $('refine-others').disabled = !state.refine || state.selection === null;
    $('vary').disabled = !state.vary || state.selection === null;
    $('refine-note').textContent = state.refine ? '' : 'no diffusion checkpoint loaded (splice serve --diffusion DIR)';
    $('attention-toggle').disabled = state.selection === null;
    $('undo').disabled = !state.history.can_undo;
    $('redo').disabled = !state.history.can_redo;
    this.#renderParts(state);
    this.#renderHistory(state);
    this.#renderSources(state);
    this.#renderInterpolation(state);
    this.#renderOps(state);
    this.#renderImport(state);
    if (document.activeElement !== $('save-path')) $('save-path').value = state.session_path;
    if (document.activeElement !== $('export-path')) $('export-path').value = state.export_path;
  }

  /** While an import runs its button is off (the server takes one at a time). */
  setImporting(on) {
    this.importing = Boolean(on);
    $('import').disabled = this.importing || !(this.state && this.state.import && this.state.import.available);
  }

  /** What an import gave (the `imported` field of POST /api/import's reply). */
  showImported(imported) {
    let fit = 'not fitted';
    if (imported.fit) {
      // seconds counts the judge's meshes too; the budget bounds only the steps (as `splice import` says it)
      const judging = imported.fit.judge_seconds || 0;
      const judged = judging > 0 ? `, judged its mesh in ${judging.toFixed(1)} s` : '';
      fit = `fitted ${imported.fit.steps} steps in ${(imported.fit.seconds - judging).toFixed(1)} s${judged} (loss ${imported.fit.initial_loss.toFixed(3)} → ${imported.fit.final_loss.toFixed(3)})`;
      if (imported.fit.verdict) fit += `; ${imported.fit.verdict}`;
    }
    const note = $('import-note');
    note.textContent = `${imported.file}: ${imported.parts} parts, ${fit} → ${imported.session}${imported.note ? ` · ${imported.note}` : ''}`;
    note.dataset.parts = String(imported.parts);
  }

  setMode(mode) {
    for (const button of document.querySelectorAll('[data-mode]')) button.classList.toggle('active', button.dataset.mode === mode);
  }

  #renderParts(state) {
    $('parts').replaceChildren(...state.parts.map((part) => {
      const item = element('li', { className: [part.valid ? '' : 'deleted', part.index === state.selection ? 'selected' : ''].join(' ') }, [
        element('span', { className: 'swatch', style: `background:${part.color}` }),
        partName(part),
      ]);
      item.dataset.part = String(part.index);
      if (part.valid) item.addEventListener('click', () => this.actions.selectPart(part.index));
      return item;
    }));
  }

  #renderHistory(state) {
    const { cursor, entries } = state.history;
    const rows = [{ step: 0, text: 'original', applied: true }, ...entries.map((e) => ({ step: e.step, text: describeEdit(e, state.ops), applied: e.applied }))];
    $('history').replaceChildren(...rows.map((row) => {
      const item = element('li', { className: [row.applied ? 'applied' : 'undone', row.step === cursor ? 'current' : ''].join(' '), textContent: row.text, title: 'go back to this step' });
      item.dataset.step = String(row.step);
      item.addEventListener('click', () => this.actions.goto(row.step));
      return item;
    }));
    $('history').dataset.cursor = String(cursor);
    $('history').dataset.length = String(entries.length);
  }

  #renderSources(state) {
    const select = $('mix-source');
    const chosen = select.value;
    select.replaceChildren(...state.sources.map((s) => element('option', { value: s.name, textContent: s.name })));
    if (state.sources.some((s) => s.name === chosen)) select.value = chosen;
    this.#renderTake();
  }

  #renderTake() {
    const source = (this.state.sources || []).find((s) => s.name === $('mix-source').value);
    const take = $('mix-take');
    const chosen = take.value;
    const options = [];
    if (source) {
      const labels = [...new Set(source.parts.filter((p) => p.valid && p.label).map((p) => p.label))];
      for (const label of labels) options.push(element('option', { value: JSON.stringify(label), textContent: `every ${label}` }));
      for (const part of source.parts.filter((p) => p.valid)) options.push(element('option', { value: JSON.stringify([part.index]), textContent: partName(part) }));
    }
    take.replaceChildren(...options);
    if (options.some((o) => o.value === chosen)) take.value = chosen;
  }

  #renderInterpolation(state) {
    const select = $('interp-source');
    const chosen = select.value;
    select.replaceChildren(...state.sources.map((s) => element('option', { value: s.name, textContent: s.name })));
    if (state.sources.some((s) => s.name === chosen)) select.value = chosen;
    this.#renderTowards();
    const session = this.slider;
    if (session && (state.selection !== session.part || state.history.cursor !== session.cursor)) this.#endSlider();
    $('interp-t').disabled = state.selection === null || !state.sources.length;
  }

  #renderTowards() {
    const source = (this.state.sources || []).find((s) => s.name === $('interp-source').value);
    const towards = $('interp-towards');
    const chosen = towards.value;
    const options = [element('option', { value: '', textContent: 'the part with the same label' })];
    for (const part of source ? source.parts.filter((p) => p.valid) : []) {
      options.push(element('option', { value: String(part.index), textContent: partName(part) }));
    }
    towards.replaceChildren(...options);
    if (options.some((o) => o.value === chosen)) towards.value = chosen;
  }

  /** The slider's current settings, as POST /api/interpolate takes them (without replace). */
  #sliderBody() {
    const towards = $('interp-towards').value;
    return {
      source: $('interp-source').value,
      t: Number($('interp-t').value),
      pose: $('interp-pose').checked,
      towards: towards === '' ? null : Number(towards),
    };
  }

  #showT() {
    $('interp-value').textContent = `t = ${Number($('interp-t').value).toFixed(2)}`;
  }

  /** Back to t = 0: the next release starts a new edit. */
  #endSlider() {
    this.slider = null;
    $('interp-t').value = '0';
    this.#showT();
  }

  async #releaseSlider() {
    const body = this.#sliderBody();
    const session = this.slider;
    const same = session && session.part === this.state.selection && session.source === body.source
      && session.towards === body.towards && session.pose === body.pose;
    const reply = await this.actions.interpolate({ ...body, replace: Boolean(same) });
    if (reply) {
      this.slider = { part: reply.state.selection, source: body.source, towards: body.towards, pose: body.pose, cursor: reply.state.history.cursor };
    }
  }

  #renderImport(state) {
    const settings = state.import || { available: false };
    $('import').disabled = Boolean(this.importing) || !settings.available;
    if (!settings.available) {
      $('import-note').textContent = 'import unavailable: this editor has no network to encode meshes with';
      return;
    }
    $('import-file').accept = settings.suffixes.join(',');
    $('import-fit').max = String(settings.max_fit_seconds);
    if ($('import-fit').value === '' && document.activeElement !== $('import-fit')) $('import-fit').value = String(settings.fit_seconds);
  }

  #renderOps(state) {
    const key = state.ops.map((op) => op.name).join(',');
    if (key !== this.lastOpsKey) {
      this.lastOpsKey = key;
      $('op-select').replaceChildren(...state.ops.map((op) => element('option', { value: op.name, textContent: op.name })));
      if (!state.ops.some((op) => op.name === this.opName)) this.opName = state.ops.length ? state.ops[0].name : null;
      $('op-select').value = this.opName;
      this.#renderOpParams();
    }
  }

  #renderOpParams() {
    const op = this.state.ops.find((o) => o.name === this.opName);
    $('op-summary').textContent = op ? op.summary : '';
    $('op-params').replaceChildren(...(op ? op.params : []).map((param) => {
      const input = element('input', { name: param.name, title: param.help });
      input.dataset.param = param.name;
      if (param.type === 'parts') input.placeholder = 'the selected part';
      else if (param.required) input.placeholder = 'required';
      else input.placeholder = JSON.stringify(param.default);
      return element('label', { className: 'param', title: param.help }, [element('span', { textContent: param.name }), input]);
    }));
  }

  #wire() {
    $('undo').addEventListener('click', () => this.actions.undo());
    $('redo').addEventListener('click', () => this.actions.redo());
    $('copy').addEventListener('click', () => this.actions.copy());
    $('delete').addEventListener('click', () => this.actions.remove());
    $('deselect').addEventListener('click', () => this.actions.selectPart(null));
    $('refine-all').addEventListener('click', () => this.actions.refine({ t: 100, keep: 'none' }));
    $('refine-positions').addEventListener('click', () => this.actions.refine({ t: 100, keep: 'plausible' }));
    $('refine-poses').addEventListener('click', () => this.actions.refine({ t: 100, keep: 'poses' }));
    $('refine-others').addEventListener('click', () => this.actions.refine({ t: 100, keep_parts: [this.state.selection] }));
    $('vary').addEventListener('click', () => this.actions.vary());
    for (const button of document.querySelectorAll('[data-mode]')) button.addEventListener('click', () => this.actions.setMode(button.dataset.mode));
    $('mix-source').addEventListener('change', () => this.#renderTake());
    $('mix-apply').addEventListener('click', () => this.actions.mix({
      source: $('mix-source').value,
      take: $('mix-take').value ? JSON.parse($('mix-take').value) : null,
      replace_selected: $('mix-replace').checked,
      fit: $('mix-fit').value,
    }));
    $('source-load').addEventListener('click', () => this.actions.loadSource($('source-spec').value));
    $('attention-toggle').addEventListener('change', () => this.actions.setAttention($('attention-toggle').checked));
    $('interp-source').addEventListener('change', () => { this.#renderTowards(); this.#endSlider(); });
    $('interp-towards').addEventListener('change', () => this.#endSlider());
    $('interp-pose').addEventListener('change', () => this.#endSlider());
    $('interp-t').addEventListener('input', () => this.#showT());
    $('interp-t').addEventListener('change', () => this.#releaseSlider());
    $('op-select').addEventListener('change', () => { this.opName = $('op-select').value; this.#renderOpParams(); });
    $('op-apply').addEventListener('click', () => {
      const params = {};
      for (const input of $('op-params').querySelectorAll('input')) if (input.value.trim()) params[input.dataset.param] = input.value;
      this.actions.apply(this.opName, params);
    });
    $('import').addEventListener('click', () => {
      const fit = $('import-fit').value.trim();
      this.actions.importMesh({
        file: $('import-file').files[0] || null,
        segment: $('import-segment').checked,
        split: $('import-split').checked,
        fit: fit === '' ? null : Number(fit),
      });
    });
    $('save').addEventListener('click', () => this.actions.save($('save-path').value));
    $('export').addEventListener('click', () => this.actions.exportMesh($('export-path').value));
    $('download').addEventListener('click', (event) => { event.preventDefault(); this.actions.download(); });
  }
}

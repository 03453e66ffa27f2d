// The 3D view: the part-coloured mesh, click-to-pick, and the transform gizmo.
//
// The mesh is drawn as two flat-shaded meshes: the selected part's faces, parented to a
// pivot at the part's centre (oriented along its axes), and every other face. The gizmo
// moves the pivot, so the part follows the drag at once; when the drag ends the viewer
// reports the pivot's change once (onTransformEnd), and the server turns it into one edit.
// In the attention view the faces take per-vertex heat-map colours instead of part colours.

import * as THREE from '../vendor/three-bundle.min.js';

const HIGHLIGHT = 0.28; // how far the selected part's colour is lightened
const CLICK_SLOP = 5; // pixels a pointer may travel and still count as a click
const BOX_SIGMAS = Math.sqrt(3); // half-extent of a part's box, in standard deviations

// Vertex colours are taken as linear light and the output is sRGB, so the heat scale's
// sRGB bytes are linearised first: the mesh then shows the legend's (CSS, sRGB) colours.
const SRGB_TO_LINEAR = Float32Array.from({ length: 256 }, (_, i) => {
  const c = i / 255;
  return c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4;
});

export class Viewer {
  /**
   * @param {HTMLElement} container where the canvas goes
   * @param {{onPick: (face: number|null) => void,
   *          onTransformEnd: (mode: string, delta: object) => void}} handlers
   */
  constructor(container, handlers) {
    this.handlers = handlers;
    this.container = container;
    this.mesh = null; // decoded mesh (api.decodeMesh)
    this.attention = null; // decoded attention of one part (api.decodeAttention), or null
    this.selection = null; // {index, pose} or null
    this.mode = 'translate';
    this.renderRequested = false;

    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.prepend(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xe9ecef);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 50);
    this.camera.position.set(1.45, 0.95, 1.75);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d939c, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1.5, 2.5, 1.8);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(1.5, 15, 0xb4bac2, 0xcfd4da);
    grid.position.y = -0.55;
    this.scene.add(grid);

    this.material = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.75, metalness: 0.0, flatShading: true });
    this.restMesh = new THREE.Mesh(new THREE.BufferGeometry(), this.material);
    this.pivot = new THREE.Object3D();
    this.partMesh = new THREE.Mesh(new THREE.BufferGeometry(), this.material);
    this.partBox = new THREE.LineSegments(
      new THREE.EdgesGeometry(new THREE.BoxGeometry(1, 1, 1)),
      new THREE.LineBasicMaterial({ color: 0x1f3b5a, transparent: true, opacity: 0.55 }),
    );
    this.pivot.add(this.partMesh, this.partBox);
    this.scene.add(this.restMesh, this.pivot);
    this.restFaces = new Int32Array(0); // face of restMesh -> face of the decoded mesh
    this.partFaces = new Int32Array(0);

    // Transform controls first, so their pointerdown runs before the orbit controls'.
    this.gizmo = new THREE.TransformControls(this.camera, this.renderer.domElement);
    this.gizmo.setSize(0.9);
    this.scene.add(this.gizmo.getHelper());
    this.orbit = new THREE.OrbitControls(this.camera, this.renderer.domElement);
    this.orbit.target.set(0, -0.02, 0);
    this.orbit.update();
    this.gizmo.addEventListener('dragging-changed', (event) => this.#onDragging(event.value));
    this.gizmo.addEventListener('change', () => this.requestRender());
    this.orbit.addEventListener('change', () => this.requestRender());

    this.raycaster = new THREE.Raycaster();
    this.#listenForClicks();
    new ResizeObserver(() => this.#resize()).observe(container);
    this.#resize();
  }

  /** Redraw on the next animation frame (the view renders on demand). */
  requestRender() {
    if (this.renderRequested) return;
    this.renderRequested = true;
    requestAnimationFrame(() => {
      this.renderRequested = false;
      this.renderer.render(this.scene, this.camera);
    });
  }

  /** Show a newly decoded mesh (api.decodeMesh output). */
  setMesh(mesh) {
    this.mesh = mesh;
    this.#rebuild();
  }

  /** Colour the mesh by one part's attention (api.decodeAttention output), or back to part colours with null. */
  setAttention(attention) {
    this.attention = attention;
    this.#rebuild();
  }

  /**
   * Select a part: {index, center: [3], radii: [3], quaternion: [w, x, y, z]}, or null.
   * Resets the pivot to the part's pose (ends any preview of an unfinished edit).
   */
  setSelection(part) {
    this.selection = part;
    if (part) {
      const [w, x, y, z] = part.quaternion;
      this.pivot.position.fromArray(part.center);
      this.pivot.quaternion.set(x, y, z, w);
      this.pivot.scale.set(1, 1, 1);
      this.partBox.scale.fromArray(part.radii.map((r) => 2 * BOX_SIGMAS * r));
      this.gizmo.attach(this.pivot);
    } else {
      this.gizmo.detach();
    }
    this.partBox.visible = Boolean(part);
    this.#rebuild();
  }

  /** Let the gizmo be dragged or not (it is held still while the mesh on screen is out of date). */
  setGizmoEnabled(enabled) {
    this.gizmo.enabled = enabled;
  }

  /** Whether a gizmo drag is in progress (its pose must not be reset under the pointer). */
  isDragging() {
    return Boolean(this.dragStart);
  }

  /** Gizmo mode: translate, rotate or scale (scale always works in the part's axes). */
  setMode(mode) {
    this.mode = mode;
    this.gizmo.setMode(mode);
    this.gizmo.setSpace(mode === 'scale' ? 'local' : 'world');
    this.requestRender();
  }

  // --- test and tooling helpers ---------------------------------------------------

  /** Client pixel {x, y} where a click hits part `index`, or null when no face of it is visible. */
  pixelOfPart(index) {
    if (!this.mesh) return null;
    const { faces, vertices, facePart } = this.mesh;
    const step = Math.max(1, Math.floor(facePart.length / 4000));
    const point = new THREE.Vector3();
    for (let f = 0; f < facePart.length; f += step) {
      if (facePart[f] !== index) continue;
      point.set(0, 0, 0);
      for (let k = 0; k < 3; k++) {
        const v = faces[3 * f + k];
        point.x += vertices[3 * v] / 3; point.y += vertices[3 * v + 1] / 3; point.z += vertices[3 * v + 2] / 3;
      }
      if (this.selection && this.selection.index === index) point.applyMatrix4(this.#previewMatrix());
      const pixel = this.#toPixel(point);
      if (pixel && this.faceAt(pixel.x, pixel.y) !== null && this.mesh.facePart[this.faceAt(pixel.x, pixel.y)] === index) {
        return pixel;
      }
    }
    return null;
  }

  /** Client pixel over gizmo handle `axis` ('X', 'Y', 'Z', ...) in the current mode, or null. */
  pixelOfGizmoHandle(axis) {
    if (!this.selection) return null;
    this.renderer.render(this.scene, this.camera); // gizmo matrices follow the camera
    const origin = this.#toPixel(this.pivot.position);
    const rect = this.renderer.domElement.getBoundingClientRect();
    for (let radius = 6; radius < 220; radius += 3) {
      for (let a = 0; a < 48; a++) {
        const x = origin.x + radius * Math.cos((a / 48) * 2 * Math.PI);
        const y = origin.y + radius * Math.sin((a / 48) * 2 * Math.PI);
        this.gizmo.pointerHover(this.#pointer(x, y, rect));
        if (this.gizmo.axis === axis) {
          this.gizmo.axis = null;
          return { x, y };
        }
      }
    }
    this.gizmo.axis = null;
    return null;
  }

  /** Sum of every colour channel drawn (a cheap fingerprint of what the view shows, for tests). */
  colorSum() {
    let sum = 0;
    for (const target of [this.restMesh, this.partMesh]) {
      const color = target.geometry.getAttribute('color');
      if (color) for (let i = 0; i < color.array.length; i++) sum += color.array[i];
    }
    return sum;
  }

  /** Index (into the decoded mesh) of the face under client pixel (x, y), or null. */
  faceAt(x, y) {
    this.raycaster.setFromCamera(this.#pointer(x, y, this.renderer.domElement.getBoundingClientRect()), this.camera);
    const hits = this.raycaster.intersectObjects([this.restMesh, this.partMesh], false);
    if (!hits.length) return null;
    const hit = hits[0];
    return (hit.object === this.partMesh ? this.partFaces : this.restFaces)[hit.faceIndex];
  }

  // --- internals ------------------------------------------------------------------

  #pointer(x, y, rect) {
    return { x: ((x - rect.left) / rect.width) * 2 - 1, y: -((y - rect.top) / rect.height) * 2 + 1, button: 0 };
  }

  #toPixel(point) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = point.clone().project(this.camera);
    if (Math.abs(ndc.x) > 1 || Math.abs(ndc.y) > 1) return null;
    return { x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height };
  }

  /** World matrix that carries the selected part's decoded faces to where the gizmo has them now. */
  #previewMatrix() {
    const start = new THREE.Matrix4().compose(
      new THREE.Vector3().fromArray(this.selection.center),
      new THREE.Quaternion(this.selection.quaternion[1], this.selection.quaternion[2], this.selection.quaternion[3], this.selection.quaternion[0]),
      new THREE.Vector3(1, 1, 1),
    );
    this.pivot.updateMatrixWorld();
    return this.pivot.matrixWorld.clone().multiply(start.invert());
  }

  #rebuild() {
    const mesh = this.mesh;
    const selected = this.selection ? this.selection.index : null;
    if (!mesh) return;
    const toLocal = this.selection
      ? new THREE.Matrix4().compose(
        new THREE.Vector3().fromArray(this.selection.center),
        new THREE.Quaternion(this.selection.quaternion[1], this.selection.quaternion[2], this.selection.quaternion[3], this.selection.quaternion[0]),
        new THREE.Vector3(1, 1, 1),
      ).invert()
      : null;
    const rest = [];
    const part = [];
    for (let f = 0; f < mesh.facePart.length; f++) (mesh.facePart[f] === selected ? part : rest).push(f);
    this.restFaces = Int32Array.from(rest);
    this.partFaces = Int32Array.from(part);
    // Attention colours belong to one mesh version; never paint them on another.
    const heat = this.attention && this.attention.version === mesh.version
      && this.attention.colors.length === mesh.vertices.length ? this.attention.colors : null;
    this.#fill(this.restMesh, this.restFaces, null, 0, heat);
    this.#fill(this.partMesh, this.partFaces, toLocal, heat ? 0 : HIGHLIGHT, heat);
    this.requestRender();
  }

  /** Faces `faceList` into `target`: face colours, or with `heat` (V*3 bytes) per-vertex colours. */
  #fill(target, faceList, matrix, lighten, heat) {
    const { vertices, faces, colors } = this.mesh;
    const positions = new Float32Array(faceList.length * 9);
    const rgb = new Float32Array(faceList.length * 9);
    const v = new THREE.Vector3();
    for (let i = 0; i < faceList.length; i++) {
      const f = faceList[i];
      for (let k = 0; k < 3; k++) {
        const index = faces[3 * f + k];
        v.set(vertices[3 * index], vertices[3 * index + 1], vertices[3 * index + 2]);
        if (matrix) v.applyMatrix4(matrix);
        positions.set([v.x, v.y, v.z], 9 * i + 3 * k);
        for (let c = 0; c < 3; c++) {
          const value = heat ? SRGB_TO_LINEAR[heat[3 * index + c]] : colors[3 * f + c] / 255;
          rgb[9 * i + 3 * k + c] = value + (1 - value) * lighten;
        }
      }
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(rgb, 3));
    geometry.computeVertexNormals();
    target.geometry.dispose();
    target.geometry = geometry;
  }

  #onDragging(dragging) {
    this.orbit.enabled = !dragging;
    if (dragging) {
      this.dragStart = { position: this.pivot.position.clone(), quaternion: this.pivot.quaternion.clone(), scale: this.pivot.scale.clone() };
      return;
    }
    const start = this.dragStart;
    if (!start) return;
    this.dragStart = null;
    let delta;
    if (this.mode === 'translate') delta = { offset: this.pivot.position.clone().sub(start.position).toArray() };
    else if (this.mode === 'rotate') {
      const q = this.pivot.quaternion.clone().multiply(start.quaternion.clone().invert());
      delta = { quaternion: [q.w, q.x, q.y, q.z] };
    } else delta = { factors: this.pivot.scale.clone().divide(start.scale).toArray() };
    this.dragJustEnded = true;
    this.handlers.onTransformEnd(this.mode, delta);
  }

  #listenForClicks() {
    const canvas = this.renderer.domElement;
    let down = null;
    canvas.addEventListener('pointerdown', (event) => {
      down = { x: event.clientX, y: event.clientY, onGizmo: this.gizmo.axis !== null };
      this.dragJustEnded = false;
    });
    canvas.addEventListener('pointerup', (event) => {
      if (!down) return;
      const moved = Math.hypot(event.clientX - down.x, event.clientY - down.y);
      const wasGizmo = down.onGizmo || this.dragJustEnded;
      down = null;
      if (moved > CLICK_SLOP || wasGizmo || event.button !== 0) return;
      this.handlers.onPick(this.faceAt(event.clientX, event.clientY));
    });
  }

  #resize() {
    const { clientWidth: width, clientHeight: height } = this.container;
    if (!width || !height) return;
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }
}

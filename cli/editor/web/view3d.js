// The design editor's 3D view (three.js): the mesh translucent, every piece as a board of the real
// thickness, the clipped-away parts and unplaced candidates as red ghosts, step labels and slide
// arrows, the selected plane as a translucent square with a drag handle. Renders on demand only
// (nothing runs while the view is still). Pointer input: clicks (add a plane on the mesh, select a
// board) and the handle drag are reported to the editor through the callbacks given to the View.
import * as THREE from './three.module.js';
import { OrbitControls } from './OrbitControls.js';
import { inPlaneAxes, project } from './planes.js';

const BOARD = new THREE.Color(0xc9a46c);
const SELECTED = new THREE.Color(0x6fa8dc);
const STEP = new THREE.Color(0xffa726);
const BLOCKER = new THREE.Color(0xd14fd1);
const GHOST = 0xff3030;

/// (s,t) point lists -> THREE.Vector2 lists.
const v2 = (ring) => ring.map(([s, t]) => new THREE.Vector2(s, t));

/// A shape from an outer ring and hole rings.
function shapeOf(outer, holes) {
  const shape = new THREE.Shape(v2(outer));
  for (const h of holes || []) shape.holes.push(new THREE.Path(v2(h)));
  return shape;
}

/// The frame's matrix: (s, t, w) -> origin + s*u + t*v + w*normal.
function frameMatrix(f) {
  const m = new THREE.Matrix4().makeBasis(new THREE.Vector3(...f.u), new THREE.Vector3(...f.v), new THREE.Vector3(...f.normal));
  return m.setPosition(new THREE.Vector3(...f.origin));
}

/// A point well inside the ring (for the label): the middle of the widest chord of the
/// horizontal line through the area centroid.
function labelPoint(ring) {
  let a = 0, cs = 0, ct = 0;
  for (let i = 0; i < ring.length; i++) {
    const [s0, t0] = ring[i], [s1, t1] = ring[(i + 1) % ring.length];
    const c = s0 * t1 - s1 * t0;
    a += c, cs += (s0 + s1) * c, ct += (t0 + t1) * c;
  }
  if (Math.abs(a) < 1e-9) return ring[0];
  const t = ct / (3 * a);
  const xs = [];
  for (let i = 0; i < ring.length; i++) {
    const [s0, t0] = ring[i], [s1, t1] = ring[(i + 1) % ring.length];
    if ((t0 <= t) !== (t1 <= t)) xs.push(s0 + ((t - t0) / (t1 - t0)) * (s1 - s0));
  }
  xs.sort((p, q) => p - q);
  let best = [cs / (3 * a), 0];
  for (let i = 0; i + 1 < xs.length; i += 2) if (xs[i + 1] - xs[i] > best[1]) best = [(xs[i] + xs[i + 1]) / 2, xs[i + 1] - xs[i]];
  return [best[0], t];
}

export class View {
  /// callbacks: addPoint(point, normal) in add mode; selectPlane(i) when a board is clicked;
  /// drag('start'|'move'|'end', offset) while the handle (or a Shift-drag) moves the selected plane;
  /// hover(point|null, normal) in add mode.
  constructor(container, callbacks) {
    this.container = container;
    this.cb = callbacks;
    this.mode = 'select';
    this.step = Infinity;
    this.visible = { mesh: true, ghosts: true, labels: true, arrows: true };
    this.highlight = new Set();
    this.selectedPlane = -1;
    this.boards = [];          // {mesh, edges, piece, material}
    this.labelTextures = new Map();
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(0xf4f5f7);
    this.canvas = this.renderer.domElement;
    container.appendChild(this.canvas);

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 1, 10000);
    this.camera.up.set(0, 0, 1);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8070, 1.6));
    this.light = new THREE.DirectionalLight(0xffffff, 1.6);
    this.camera.add(this.light);
    this.light.position.set(0.3, 0.6, 1);
    this.scene.add(this.camera);

    this.design = new THREE.Group();     // boards, edges, labels, arrows, ghosts
    this.overlay = new THREE.Group();    // selection square, handle, add preview
    this.scene.add(this.design, this.overlay);
    this.raycaster = new THREE.Raycaster();

    this.installPointer();                // before the controls: our pointerdown runs first
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.addEventListener('change', () => this.render());
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  // ---- the scene's content -------------------------------------------------------------------

  /// The mesh: positions (float32, V*3) and triangle indices (uint32, T*3), design coordinates.
  setMesh(positions, indices) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    g.setIndex(new THREE.BufferAttribute(indices, 1));
    g.computeVertexNormals();
    g.computeBoundingBox();
    g.computeBoundingSphere();
    this.meshObject = new THREE.Mesh(g, new THREE.MeshStandardMaterial({
      color: 0x8ea9c8, transparent: true, opacity: 0.22, depthWrite: false, side: THREE.DoubleSide, roughness: 0.8,
    }));
    this.meshObject.renderOrder = 5;
    this.scene.add(this.meshObject);
    this.box = g.boundingBox.clone();
    this.centre = this.box.getCenter(new THREE.Vector3());
    this.diag = this.box.getSize(new THREE.Vector3()).length();
    const grid = new THREE.GridHelper(Math.ceil(this.diag * 1.5 / 10) * 10, 30, 0xc4c8cf, 0xdde0e5);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(this.centre.x, this.centre.y, this.box.min.z);
    this.scene.add(grid);
    this.camera.near = this.diag / 200;
    this.camera.far = this.diag * 20;
    this.fit();
  }

  /// Puts the camera so the whole mesh is in view, from the front-left, a little above.
  fit() {
    if (!this.box) return;
    const r = this.meshObject.geometry.boundingSphere.radius;
    const fov = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const dist = r / Math.sin(Math.min(fov, Math.atan(Math.tan(fov) * this.camera.aspect))) * 0.92;
    const dir = new THREE.Vector3(0.9, -1.3, 0.75).normalize();
    this.camera.position.copy(this.centre).addScaledVector(dir, dist);
    this.controls.target.copy(this.centre);
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.render();
  }

  /// Rebuilds the boards, ghosts, labels and arrows of a /api/plan answer.
  setPlan(plan) {
    for (const o of [...this.design.children]) {
      this.design.remove(o);
      // (ArrowHelper's geometries are shared by every arrow: only its materials go.)
      o.traverse((x) => {
        if (x.geometry && !o.isArrowHelper) x.geometry.dispose();
        if (x.material) x.material.dispose();
      });
    }
    this.boards = [];
    const th = plan.thickness_mm;
    const L = this.diag * 0.12;
    for (const p of plan.pieces) {
      const m = frameMatrix(p.frame);
      const entry = { piece: p, parts: [] };
      try {
        const g = new THREE.ExtrudeGeometry(shapeOf(p.outline, p.holes), { depth: th, bevelEnabled: false, curveSegments: 1 });
        g.translate(0, 0, -th / 2);
        g.applyMatrix4(m);
        entry.material = new THREE.MeshStandardMaterial({ color: BOARD.clone(), roughness: 0.9, metalness: 0, side: THREE.DoubleSide });
        entry.mesh = new THREE.Mesh(g, entry.material);
        entry.mesh.userData.piece = p;
        entry.edges = new THREE.LineSegments(new THREE.EdgesGeometry(g, 25), new THREE.LineBasicMaterial({ color: 0x6b5430 }));
        entry.parts.push(entry.mesh, entry.edges);
      } catch (e) {
        console.warn(`piece ${p.id}: no board (${e})`);
      }
      for (const r of p.clipped || []) entry.parts.push(this.ghost(r, m, 'clipped'));
      const [ls, lt] = labelPoint(p.outline);
      const label = new THREE.Sprite(new THREE.SpriteMaterial({ map: this.labelTexture(p.step), depthTest: false, sizeAttenuation: false }));
      label.scale.set(0.032, 0.032, 1);
      label.position.set(ls, lt, 0).applyMatrix4(m);
      label.renderOrder = 30;
      label.userData.kind = 'label';
      entry.parts.push(label);
      if (p.direction && p.pivot_point) {
        const f = p.frame;
        const d = new THREE.Vector3(...f.u).multiplyScalar(p.direction[0]).addScaledVector(new THREE.Vector3(...f.v), p.direction[1]).normalize();
        const end = new THREE.Vector3(...p.pivot_point);
        const arrow = new THREE.ArrowHelper(d, end.clone().addScaledVector(d, -L), L, 0x0d3c8c, L * 0.3, L * 0.16);
        arrow.userData.kind = 'arrow';
        // Drawn over the boards: the arrow ends at the pivot point, on the board it slides onto.
        for (const part of [arrow.line, arrow.cone]) {
          part.material.depthTest = false;
          part.material.transparent = true;
          part.material.opacity = 0.85;
          part.renderOrder = 25;
        }
        entry.parts.push(arrow);
      }
      for (const o of entry.parts) this.design.add(o);
      this.boards.push(entry);
    }
    for (const u of plan.unplaced || []) {
      const m = frameMatrix(u.frame);
      for (const r of u.regions) {
        const g = this.ghost(r, m, 'unplaced');
        g.userData.unplaced = true;
        this.design.add(g);
      }
    }
    this.restyle();
  }

  ghost(region, matrix, kind) {
    const g = new THREE.ShapeGeometry(shapeOf(region.outer, region.holes), 1);
    g.applyMatrix4(matrix);
    const o = new THREE.Mesh(g, new THREE.MeshBasicMaterial({
      color: GHOST, transparent: true, opacity: kind === 'unplaced' ? 0.2 : 0.32, side: THREE.DoubleSide, depthWrite: false,
    }));
    o.userData.kind = 'ghost';
    o.renderOrder = 8;
    return o;
  }

  labelTexture(step) {
    let t = this.labelTextures.get(step);
    if (t) return t;
    const c = document.createElement('canvas');
    c.width = c.height = 64;
    const g = c.getContext('2d');
    g.fillStyle = 'rgba(255,255,255,0.92)';
    g.strokeStyle = '#5d4520';
    g.lineWidth = 4;
    g.beginPath();
    g.arc(32, 32, 28, 0, 2 * Math.PI);
    g.fill();
    g.stroke();
    g.fillStyle = '#3a2a10';
    g.font = `bold ${step > 99 ? 24 : 30}px sans-serif`;
    g.textAlign = 'center';
    g.textBaseline = 'middle';
    g.fillText(String(step), 32, 34);
    t = new THREE.CanvasTexture(c);
    t.colorSpace = THREE.SRGBColorSpace;
    this.labelTextures.set(step, t);
    return t;
  }

  /// Shows pieces with step <= k; step k highlighted.
  setStep(k) {
    this.step = k;
    this.restyle();
  }

  /// Boards of these piece ids drawn in the "blocker" colour.
  setHighlight(ids) {
    this.highlight = new Set(ids);
    this.restyle();
  }

  setVisibility(v) {
    Object.assign(this.visible, v);
    if (this.meshObject) this.meshObject.visible = this.visible.mesh;
    this.restyle();
  }

  restyle() {
    for (const b of this.boards) {
      const p = b.piece;
      const shown = p.step <= this.step;
      for (const o of b.parts) {
        const kind = o.userData.kind;
        o.visible = shown && (kind === 'ghost' ? this.visible.ghosts : kind === 'label' ? this.visible.labels : kind === 'arrow' ? this.visible.arrows : true);
      }
      if (!b.material) continue;
      const c = this.highlight.has(p.id) ? BLOCKER : p.step === this.step ? STEP : p.plane === this.selectedPlane ? SELECTED : BOARD;
      b.material.color.copy(c);
      b.material.emissive.set(p.step === this.step ? 0x3a2000 : 0x000000);
    }
    for (const o of this.design.children) if (o.userData.unplaced) o.visible = this.visible.ghosts;
    this.render();
  }

  // ---- the selected plane --------------------------------------------------------------------

  /// The translucent square and its handle for plane `plane` (index i), or nothing (null).
  setSelection(i, plane) {
    this.selectedPlane = i;
    this.clearOverlay('selection');
    this.selection = null;
    if (plane && this.box) {
      this.selection = { plane, centre: project(plane, this.centre.toArray()) };
      const sq = this.square(plane, 0x2196f3, 0.13);
      sq.userData.kind = 'selection';
      const r = this.diag * 0.016;
      const handle = new THREE.Group();
      handle.userData.kind = 'selection';
      const mat = new THREE.MeshBasicMaterial({ color: 0x0d47a1, depthTest: false, transparent: true, opacity: 0.9 });
      const ball = new THREE.Mesh(new THREE.SphereGeometry(r, 20, 12), mat);
      const n = new THREE.Vector3(...plane.normal);
      const cone = (sign) => {
        const c = new THREE.Mesh(new THREE.ConeGeometry(r * 0.8, r * 2, 16), mat);
        c.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), n.clone().multiplyScalar(sign));
        c.position.copy(n).multiplyScalar(sign * r * 2.6);
        return c;
      };
      handle.add(ball, cone(1), cone(-1));
      handle.position.set(...this.selection.centre);
      handle.traverse((x) => (x.renderOrder = 40));
      this.handle = handle;
      this.overlay.add(sq, handle);
    }
    this.restyle();
  }

  /// Preview of the plane a click in add mode would make (null: none).
  setPreview(plane) {
    this.clearOverlay('preview');
    if (plane && this.box) {
      const sq = this.square(plane, 0x43a047, 0.18);
      sq.userData.kind = 'preview';
      this.overlay.add(sq);
    }
    this.render();
  }

  clearOverlay(kind) {
    for (const o of [...this.overlay.children]) {
      if (o.userData.kind !== kind) continue;
      this.overlay.remove(o);
      o.traverse((x) => x.geometry && x.geometry.dispose());
    }
    if (kind === 'selection') this.handle = null;
  }

  /// A rectangle on the plane covering the mesh's bounding box seen along the normal (with a
  /// margin), around the plane point nearest the mesh centre.
  square(plane, color, opacity) {
    const { a, b } = inPlaneAxes(plane.normal);
    const c = project(plane, this.centre.toArray());
    let ea = 0, eb = 0;
    for (let k = 0; k < 8; k++) {
      const q = [k & 1 ? this.box.max.x : this.box.min.x, k & 2 ? this.box.max.y : this.box.min.y, k & 4 ? this.box.max.z : this.box.min.z];
      const d = [q[0] - c[0], q[1] - c[1], q[2] - c[2]];
      ea = Math.max(ea, Math.abs(d[0] * a[0] + d[1] * a[1] + d[2] * a[2]));
      eb = Math.max(eb, Math.abs(d[0] * b[0] + d[1] * b[1] + d[2] * b[2]));
    }
    const margin = this.diag * 0.04;
    const m = new THREE.Matrix4().makeBasis(new THREE.Vector3(...a), new THREE.Vector3(...b), new THREE.Vector3(...plane.normal));
    m.setPosition(new THREE.Vector3(...c));
    const g = new THREE.PlaneGeometry(2 * ea + margin, 2 * eb + margin);
    g.applyMatrix4(m);
    const group = new THREE.Group();
    const face = new THREE.Mesh(g, new THREE.MeshBasicMaterial({ color, transparent: true, opacity, side: THREE.DoubleSide, depthWrite: false }));
    face.renderOrder = 12;
    const edge = new THREE.LineSegments(new THREE.EdgesGeometry(g), new THREE.LineBasicMaterial({ color, transparent: true, opacity: 0.7 }));
    group.add(face, edge);
    return group;
  }

  /// The handle's centre in client (CSS pixel) coordinates, with (nx, ny) the unit screen
  /// direction that drags the plane along +normal; null when no plane is selected.
  handleScreenPosition() {
    if (!this.handle) return null;
    const p = this.toClient(this.handle.position);
    const d = this.startDrag({ clientX: p.x, clientY: p.y }).axis;
    const l = Math.hypot(d.x, d.y);
    return { x: p.x, y: p.y, nx: d.x / l, ny: d.y / l };
  }

  toClient(p) {
    const v = p.clone().project(this.camera);
    const r = this.canvas.getBoundingClientRect();
    return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height };
  }

  /// A client point where a click hits the mesh (nearest the mesh centre on screen), or null.
  meshScreenPoint() {
    if (!this.meshObject) return null;
    const c = this.toClient(this.centre);
    const r = this.canvas.getBoundingClientRect();
    const stepPx = Math.max(4, Math.min(r.width, r.height) / 60);
    for (let ring = 0; ring < 30; ring++) {
      for (let k = 0; k < Math.max(1, ring * 8); k++) {
        const ang = (k / Math.max(1, ring * 8)) * 2 * Math.PI;
        const x = c.x + Math.cos(ang) * ring * stepPx, y = c.y + Math.sin(ang) * ring * stepPx;
        if (x < r.left || y < r.top || x > r.right || y > r.bottom) continue;
        if (this.hitMesh(x, y)) return { x, y };
      }
    }
    return null;
  }

  // ---- pointer input -------------------------------------------------------------------------

  ray(clientX, clientY) {
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    return this.raycaster;
  }

  /// The nearest mesh hit: {point, normal} (world frame), or null.
  hitMesh(clientX, clientY) {
    if (!this.meshObject) return null;
    const hit = this.ray(clientX, clientY).intersectObject(this.meshObject, false)[0];
    if (!hit || !hit.face) return null;
    const n = hit.face.normal.clone().transformDirection(this.meshObject.matrixWorld);
    return { point: hit.point.toArray(), normal: n.toArray() };
  }

  /// The plane index of the nearest visible board under the pointer, or -1.
  hitBoard(clientX, clientY) {
    const meshes = this.boards.filter((b) => b.mesh && b.mesh.visible).map((b) => b.mesh);
    const hit = this.ray(clientX, clientY).intersectObjects(meshes, false)[0];
    return hit ? hit.object.userData.piece.plane : -1;
  }

  hitHandle(clientX, clientY) {
    return !!this.handle && this.ray(clientX, clientY).intersectObject(this.handle, true).length > 0;
  }

  installPointer() {
    const el = this.canvas;
    let down = null;   // {x, y} of a press that may become a click
    let drag = null;   // the handle drag in progress
    el.addEventListener('pointerdown', (e) => {
      if (e.button !== 0) return;
      down = { x: e.clientX, y: e.clientY };
      if (this.mode === 'select' && this.selection && (e.shiftKey || this.hitHandle(e.clientX, e.clientY))) {
        this.controls.enabled = false;
        el.setPointerCapture(e.pointerId);
        drag = this.startDrag(e);
        down = null;
      }
    });
    el.addEventListener('pointermove', (e) => {
      if (drag) {
        const off = this.dragOffset(drag, e);
        if (!drag.moved && Math.hypot(e.clientX - drag.x, e.clientY - drag.y) < 2) return;
        if (!drag.moved) this.cb.drag('start', drag.offset0);
        drag.moved = true;
        this.moveSelection(off);
        this.cb.drag('move', off);
        return;
      }
      if (this.mode === 'add' && e.buttons === 0) this.hoverAt(e.clientX, e.clientY);
      else el.style.cursor = this.mode === 'add' ? 'crosshair' : this.selection && this.hitHandle(e.clientX, e.clientY) ? 'grab' : '';
    });
    const up = (e) => {
      if (drag) {
        el.releasePointerCapture(e.pointerId);
        this.controls.enabled = true;
        if (drag.moved) this.cb.drag('end', this.dragOffset(drag, e));
        drag = null;
        return;
      }
      if (!down || e.button !== 0) return;
      const click = Math.hypot(e.clientX - down.x, e.clientY - down.y) < 5;
      down = null;
      if (!click) return;
      if (this.mode === 'add') {
        const h = this.hitMesh(e.clientX, e.clientY);
        if (h) this.cb.addPoint(h.point, h.normal);
      } else {
        const i = this.hitBoard(e.clientX, e.clientY);
        if (i >= 0) this.cb.selectPlane(i);
      }
    };
    el.addEventListener('pointerup', up);
    el.addEventListener('pointercancel', up);
    el.addEventListener('pointerleave', () => this.mode === 'add' && this.cb.hover(null));
  }

  hoverAt(x, y) {
    if (this.hoverPending) {
      this.hoverPending = { x, y };
      return;
    }
    this.hoverPending = { x, y };
    requestAnimationFrame(() => {
      const p = this.hoverPending;
      this.hoverPending = null;
      if (this.mode !== 'add') return;
      const h = this.hitMesh(p.x, p.y);
      this.canvas.style.cursor = 'crosshair';
      this.cb.hover(h ? h.point : null, h ? h.normal : null);
    });
  }

  /// The drag maps pointer motion along the normal's screen image to offset: a move of the
  /// normal's screen length in its screen direction is `L` mm. Seen head-on (the normal's image
  /// shorter than 12 px) it falls back to vertical motion, up = along the normal.
  startDrag(e) {
    const { plane, centre } = this.selection;
    const L = this.diag * 0.1;
    const c = new THREE.Vector3(...centre);
    const a = this.toClient(c);
    const b = this.toClient(c.clone().addScaledVector(new THREE.Vector3(...plane.normal), L));
    let axis = { x: b.x - a.x, y: b.y - a.y };
    if (Math.hypot(axis.x, axis.y) < 12) axis = { x: 0, y: -100 };
    return { x: e.clientX, y: e.clientY, axis, L, offset0: plane.offset, moved: false };
  }

  dragOffset(d, e) {
    const dx = e.clientX - d.x, dy = e.clientY - d.y;
    const a2 = d.axis.x * d.axis.x + d.axis.y * d.axis.y;
    const off = d.offset0 + ((dx * d.axis.x + dy * d.axis.y) / a2) * d.L;
    return Math.round(off * 10) / 10;
  }

  /// Moves the square and the handle with the drag, before the re-plan answers.
  moveSelection(offset) {
    const plane = { normal: this.selection.plane.normal, offset };
    this.setSelection(this.selectedPlane, plane);
  }

  // ---- rendering -----------------------------------------------------------------------------

  resize() {
    const w = Math.max(1, this.container.clientWidth), h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  /// Draws at the next animation frame (many changes in one frame draw once).
  render() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.renderer.render(this.scene, this.camera);
    });
  }

  /// Draws now (for a screenshot right after a change).
  renderNow() {
    this.renderer.render(this.scene, this.camera);
  }
}

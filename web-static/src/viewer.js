// The 3D view: the skull (STL from the API), a clip plane to see the tables, the bone
// thickness as a colour map, picking the window centre with the surface normal, T_main
// coloured by turn, T_aux, the contours, tool frames at a stride, and the live tool. A plan
// brings the camera to its window.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { STLLoader } from 'three/examples/jsm/loaders/STLLoader.js';
import { PCDLoader } from 'three/examples/jsm/loaders/PCDLoader.js';

export class Viewer {
  constructor(el) {
    this.el = el;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.localClippingEnabled = true;
    this.renderer.setPixelRatio(window.devicePixelRatio);
    el.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1b1f24);
    this.camera = new THREE.PerspectiveCamera(40, 1, 1, 5000);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(250, -250, 220);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(200, -300, 400);
    this.scene.add(sun);
    this.clip = new THREE.Plane(new THREE.Vector3(0, 0, -1), 1000);
    this.plan = new THREE.Group();
    this.scene.add(this.plan);
    this.tool = new THREE.Mesh(new THREE.SphereGeometry(1.2, 16, 12),
      new THREE.MeshStandardMaterial({ color: 0xffcc00, emissive: 0x664400 }));
    this.tool.visible = false;
    this.scene.add(this.tool);
    this.raycaster = new THREE.Raycaster();
    this.onPick = null;
    this.stats = { mainPoints: 0, auxPoints: 0, meshTriangles: 0 };
    new ResizeObserver(() => this.resize()).observe(el);
    this.renderer.domElement.addEventListener('dblclick', (e) => this.pick(e));
    this.renderer.domElement.addEventListener('click', (e) => { if (e.detail === 1) this.pick(e); });
    const loop = () => { this.controls.update(); this.renderer.render(this.scene, this.camera); requestAnimationFrame(loop); };
    loop();
  }

  resize() {
    const w = this.el.clientWidth, h = this.el.clientHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / Math.max(1, h);
    this.camera.updateProjectionMatrix();
  }

  setMesh(stlBuffer) {
    if (this.mesh) this.scene.remove(this.mesh);
    const geometry = new STLLoader().parse(stlBuffer);
    geometry.computeVertexNormals();
    geometry.computeBoundingBox();
    const material = new THREE.MeshStandardMaterial({
      color: 0xe8dcc0, roughness: 0.8, side: THREE.DoubleSide, clippingPlanes: [this.clip],
    });
    this.mesh = new THREE.Mesh(geometry, material);
    this.scene.add(this.mesh);
    delete this.el.dataset.thicknessColored;
    this.stats.meshTriangles = geometry.attributes.position.count / 3;
    const box = geometry.boundingBox;
    this.zRange = [box.min.z, box.max.z];
    this.home = box.getCenter(new THREE.Vector3());
    this.viewAll();
    this.el.dataset.meshTriangles = String(this.stats.meshTriangles);
  }

  // The whole skull, from the front left above (landmarks are picked from here).
  viewAll() {
    if (!this.home) return;
    this.controls.target.copy(this.home);
    this.camera.position.copy(this.home).add(new THREE.Vector3(250, -250, 220));
    this.controls.update();
    delete this.el.dataset.zoomedTo;
  }

  // values: the model's thickness (GET /api/v1/models/{id}/thickness), one float per STL
  // corner, NaN where unknown. Thin bone red, thick blue, unknown in the bone colour.
  setThickness(values, maxMm = 12) {
    const g = this.mesh && this.mesh.geometry;
    if (!g || values.length !== g.attributes.position.count) return false;
    const colors = new Float32Array(3 * values.length), c = new THREE.Color(), bone = new THREE.Color(0xe8dcc0);
    let colored = 0;
    for (let i = 0; i < values.length; ++i) {
      const t = values[i];
      if (Number.isNaN(t)) c.copy(bone);
      else { c.setHSL(0.66 * Math.min(1, Math.max(0, (t - 1) / (maxMm - 1))), 0.85, 0.5); ++colored; }
      colors.set([c.r, c.g, c.b], 3 * i);
    }
    g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    this.el.dataset.thicknessColored = String(colored);
    return true;
  }
  showThickness(on) {
    if (!this.mesh) return;
    const m = this.mesh.material;
    m.vertexColors = on && !!this.mesh.geometry.attributes.color;
    m.color.set(m.vertexColors ? 0xffffff : 0xe8dcc0);
    m.needsUpdate = true;
  }

  setClip(fraction) {  // 1: nothing clipped, -1: everything
    if (!this.zRange) return;
    const [lo, hi] = this.zRange;
    this.clip.constant = lo + (hi - lo) * (fraction + 1) / 2 + 0.01;
  }

  pick(event) {
    if (!this.mesh || !this.onPick) return;
    const r = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - r.left) / r.width) * 2 - 1,
      -((event.clientY - r.top) / r.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const hit = this.raycaster.intersectObject(this.mesh)[0];
    if (!hit) return;
    const n = hit.face.normal.clone().transformDirection(this.mesh.matrixWorld).normalize();
    if (n.dot(this.raycaster.ray.direction) > 0) n.negate();  // towards the viewer: outward
    this.onPick(hit.point, n);
  }

  // plan: the full result (GET /api/v1/plans/{id}).
  setPlan(plan) {
    this.plan.clear();
    const result = plan.result;
    const cols = result.main.columns;
    const ix = cols.indexOf('x_mm'), iturn = cols.indexOf('turn');
    const rows = result.main.rows;
    const turns = Math.max(1, ...rows.map((r) => r[iturn])) + 1;
    const positions = [], colors = [];
    const color = new THREE.Color();
    for (const r of rows) {
      positions.push(r[ix], r[ix + 1], r[ix + 2]);
      color.setHSL(0.66 * (1 - r[iturn] / turns), 0.9, 0.55);
      colors.push(color.r, color.g, color.b);
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    this.plan.add(new THREE.Line(g, new THREE.LineBasicMaterial({ vertexColors: true })));
    const aux = result.aux.rows.map((r) => new THREE.Vector3(r[ix], r[ix + 1], r[ix + 2]));
    this.plan.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(aux),
      new THREE.LineBasicMaterial({ color: 0xff3355 })));
    for (const [name, hex] of [['outer', 0x33ddff], ['inner', 0x9966ff]]) {
      const c = result.contours[name];
      const cx = c.columns.indexOf('x_mm');
      const pts = c.rows.map((r) => new THREE.Vector3(r[cx], r[cx + 1], r[cx + 2]));
      if (pts.length) pts.push(pts[0]);
      this.plan.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts),
        new THREE.LineDashedMaterial({ color: hex, dashSize: 0.8, gapSize: 0.4 })).computeLineDistances());
    }
    // Tool frames (the Y axis is the tool axis) at a stride.
    const stride = Math.max(1, Math.floor(rows.length / 24));
    const iq = cols.indexOf('qw');
    for (let k = 0; k < rows.length; k += stride) {
      const r = rows[k];
      const q = new THREE.Quaternion(r[iq + 1], r[iq + 2], r[iq + 3], r[iq]);
      const axes = new THREE.AxesHelper(3);
      axes.position.set(r[ix], r[ix + 1], r[ix + 2]);
      axes.quaternion.copy(q);
      this.plan.add(axes);
    }
    this.stats.mainPoints = rows.length;
    this.stats.auxPoints = aux.length;
    this.el.dataset.mainPoints = String(rows.length);
    this.el.dataset.auxPoints = String(aux.length);
    // To the window: looking down its axis from a few window widths away.
    const c = result.frame.origin_mm, n = result.frame.n;
    const oc = result.contours.outer, ox = oc.columns.indexOf('x_mm');
    const radius = Math.max(3, ...oc.rows.map((r) => Math.hypot(r[ox] - c[0], r[ox + 1] - c[1], r[ox + 2] - c[2])));
    const dist = Math.max(60, 14 * radius);
    this.controls.target.set(c[0], c[1], c[2]);
    this.camera.position.set(c[0] + dist * n[0], c[1] + dist * n[1] + 0.3 * dist, c[2] + dist * n[2]);
    this.controls.update();
    this.el.dataset.zoomedTo = c.map((x) => x.toFixed(1)).join(',');
  }

  // A camera cloud (PCD bytes, `scale` to mm) drawn in the model frame through a 4x4
  // T_model_camera (rows): `which` is "before" (the initial guess) or "after" (registered).
  setCloud(which, pcdBuffer, scale, T_model_camera) {
    this.clouds = this.clouds || {};
    if (this.clouds[which]) this.scene.remove(this.clouds[which]);
    const points = new PCDLoader().parse(pcdBuffer);
    const m = new THREE.Matrix4().set(...T_model_camera.flat());
    points.geometry.applyMatrix4(new THREE.Matrix4().makeScale(scale, scale, scale));
    points.geometry.applyMatrix4(m);
    points.material = new THREE.PointsMaterial({ size: 1.2, color: which === 'after' ? 0x40ff80 : 0xff4040 });
    this.clouds[which] = points;
    this.scene.add(points);
    this.el.dataset[`cloud${which === 'after' ? 'After' : 'Before'}`] =
      String(points.geometry.attributes.position.count);
    return points;
  }
  removeCloud(which) {
    if (this.clouds && this.clouds[which]) this.scene.remove(this.clouds[which]);
    if (this.clouds) delete this.clouds[which];
  }
  showCloud(which, visible) {
    if (this.clouds && this.clouds[which]) this.clouds[which].visible = visible;
  }

  // Picked landmarks on the model: a numbered marker each.
  setLandmarks(points) {
    if (this.landmarks) this.scene.remove(this.landmarks);
    this.landmarks = new THREE.Group();
    for (const p of points) {
      const m = new THREE.Mesh(new THREE.SphereGeometry(1.6, 12, 8),
        new THREE.MeshStandardMaterial({ color: 0x40c0ff, emissive: 0x103050 }));
      m.position.set(p[0], p[1], p[2]);
      this.landmarks.add(m);
    }
    this.scene.add(this.landmarks);
    this.el.dataset.landmarks = String(points.length);
  }

  // The live tool in the model frame.
  setTool(p) {
    this.tool.visible = true;
    this.tool.position.set(p[0], p[1], p[2]);
  }
}

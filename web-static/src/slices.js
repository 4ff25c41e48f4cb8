// The surgeon's slice views of a CT model: axial, coronal and sagittal slices from the API
// (GET /api/v1/models/{id}/slice), with the plan (outer and inner contours, T_main) and the
// live tool tip drawn where they lie. Each slice says where its pixels are in the model frame
// (corner + c·u + r·v), so anything known in that frame is projected onto it exactly.
import { api } from './api.js';

export const AXES = ['axial', 'coronal', 'sagittal'];
const FIXED = { axial: 2, coronal: 1, sagittal: 0 };  // the voxel axis a slice holds fixed
const NEAR_MM = 1.5;  // plan points this close to a slice's plane are drawn on it
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

export class SliceViews {
  constructor(root) {
    this.root = root;
    this.views = {};
    for (const axis of AXES) {
      const fig = document.createElement('figure');
      fig.className = 'slice';
      const canvas = document.createElement('canvas');
      canvas.id = `slice-${axis}`;
      canvas.setAttribute('aria-label', `${axis} CT slice`);
      const range = document.createElement('input');
      range.type = 'range';
      range.id = `slice-${axis}-index`;
      range.setAttribute('aria-label', `${axis} slice index`);
      const cap = document.createElement('figcaption');
      fig.append(canvas, range, cap);
      root.append(fig);
      range.addEventListener('input', () => this.load(axis, Number(range.value)));
      this.views[axis] = { canvas, range, cap, slice: null, image: null, pending: null };
    }
    this.model = null;
    this.plan = { outer: [], inner: [], main: [] };
    this.tool = null;
    this.root.hidden = true;
  }

  // model: GET /api/v1/models/{id}. Only a CT has slices; a mesh hides the panel.
  async setModel(model) {
    // A slice of the previous model still on its way is dropped by load()'s ticket check.
    for (const axis of AXES) this.views[axis].pending = null;
    this.model = model.kind === 'ct' && model.slice_href ? model : null;
    this.plan = { outer: [], inner: [], main: [] };
    this.tool = null;
    this.root.hidden = !this.model;
    this.root.dataset.drawn = '0';
    if (!this.model) return;
    const dims = model.volume.dims;
    await Promise.all(AXES.map((axis) => {
      const n = dims[FIXED[axis]];
      const v = this.views[axis];
      v.range.min = '0'; v.range.max = String(n - 1); v.range.value = String(Math.floor(n / 2));
      return this.load(axis, Math.floor(n / 2));
    }));
  }

  // The voxel index (fractional) of a model-frame point: D^T (p − origin) / spacing.
  voxelOf(p) {
    const vol = this.model.volume, D = vol.direction, d = sub(p, vol.origin_mm);
    return [0, 1, 2].map((a) => (D[a] * d[0] + D[3 + a] * d[1] + D[6 + a] * d[2]) / vol.spacing_mm[a]);
  }

  // Moves every slice through `p` (model frame): the plan's centre, the tool.
  async goTo(p) {
    if (!this.model) return;
    const ijk = this.voxelOf(p), dims = this.model.volume.dims;
    await Promise.all(AXES.map((axis) => {
      const k = Math.min(dims[FIXED[axis]] - 1, Math.max(0, Math.round(ijk[FIXED[axis]])));
      this.views[axis].range.value = String(k);
      return this.load(axis, k);
    }));
  }

  // plan: GET /api/v1/plans/{id}; the slices jump to the window's centre.
  async setPlan(plan) {
    const r = plan.result;
    const points = (t) => {
      const ix = t.columns.indexOf('x_mm');
      return t.rows.map((row) => [row[ix], row[ix + 1], row[ix + 2]]);
    };
    this.plan = { outer: points(r.contours.outer), inner: points(r.contours.inner), main: points(r.main) };
    await this.goTo(r.frame.origin_mm);
  }

  setTool(p) {
    this.tool = p;
    if (this.raf || !this.model) return;
    this.raf = requestAnimationFrame(() => { this.raf = null; for (const axis of AXES) this.draw(axis); });
  }

  async load(axis, index) {
    if (!this.model) return;
    const v = this.views[axis];
    const ticket = {};
    v.pending = ticket;
    const s = await api('GET', `${this.model.slice_href}?axis=${axis}&index=${index}&max_px=256`);
    // A newer request for this view, or another model, went out meanwhile.
    if (v.pending !== ticket || !this.model || s.model_id !== this.model.id) return;
    const bytes = Uint8Array.from(atob(s.pixels), (c) => c.charCodeAt(0));
    const img = new ImageData(s.width, s.height);
    for (let i = 0; i < bytes.length; ++i) {
      img.data[4 * i] = img.data[4 * i + 1] = img.data[4 * i + 2] = bytes[i];
      img.data[4 * i + 3] = 255;
    }
    const n = cross(s.u_mm, s.v_mm), len = Math.hypot(...n);
    v.slice = { ...s, n: n.map((x) => x / len) };
    v.image = img;
    v.cap.textContent = `${axis} ${s.index + 1}/${s.count}`;
    this.draw(axis);
    this.root.dataset.drawn = String(AXES.filter((a) => this.views[a].slice).length);
  }

  // Pixel coordinates of p on the slice, and its distance to the slice's plane (mm).
  project(s, p) {
    const d = sub(p, s.corner_mm);
    return [dot(d, s.u_mm) / dot(s.u_mm, s.u_mm), dot(d, s.v_mm) / dot(s.v_mm, s.v_mm), Math.abs(dot(d, s.n))];
  }

  draw(axis) {
    const v = this.views[axis], s = v.slice;
    if (!s) return;
    const c = v.canvas;
    // Square pixels in mm: the canvas is scaled by the slice's own pixel size.
    const pu = Math.hypot(...s.u_mm), pv = Math.hypot(...s.v_mm);
    const scale = Math.min(256 / (s.width * pu), 256 / (s.height * pv));
    c.width = Math.round(s.width * pu * scale);
    c.height = Math.round(s.height * pv * scale);
    const g = c.getContext('2d');
    const tmp = new OffscreenCanvas(s.width, s.height);
    tmp.getContext('2d').putImageData(v.image, 0, 0);
    g.imageSmoothingEnabled = true;
    g.drawImage(tmp, 0, 0, c.width, c.height);
    const sx = c.width / s.width, sy = c.height / s.height;
    let planDrawn = 0;
    for (const [name, color, size] of [['main', 'rgba(255,170,40,0.8)', 1.2], ['outer', '#33ddff', 2], ['inner', '#b080ff', 2]]) {
      g.fillStyle = color;
      for (const p of this.plan[name]) {
        const [x, y, dist] = this.project(s, p);
        if (dist > NEAR_MM) continue;
        g.fillRect((x + 0.5) * sx - size / 2, (y + 0.5) * sy - size / 2, size, size);
        ++planDrawn;
      }
    }
    c.dataset.planPoints = String(planDrawn);
    if (this.tool) {
      const [x, y, dist] = this.project(s, this.tool);
      const px = (x + 0.5) * sx, py = (y + 0.5) * sy;
      // Solid when the tip is within 3 mm of this slice, faint when it is further.
      g.strokeStyle = dist < 3 ? '#ffdd00' : 'rgba(255,221,0,0.35)';
      g.lineWidth = 1.5;
      g.beginPath();
      g.moveTo(px - 8, py); g.lineTo(px + 8, py); g.moveTo(px, py - 8); g.lineTo(px, py + 8);
      g.stroke();
      c.dataset.tool = `${px.toFixed(1)},${py.toFixed(1)}`;
    }
  }
}

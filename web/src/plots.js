// Small canvas plots for the report: a static layer drawn once, a time cursor drawn on top.

const FONT = '11px system-ui, -apple-system, "DejaVu Sans", sans-serif';

function niceTicks(lo, hi, target = 5) {
  if (!(hi > lo) || !isFinite(lo) || !isFinite(hi)) return [];
  const raw = (hi - lo) / target;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  let step = mag;
  for (const m of [1, 2, 5, 10]) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  const ticks = [];
  for (let t = Math.ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step) {
    ticks.push(Math.abs(t) < 1e-12 * step ? 0 : t);
  }
  return ticks;
}

function fmt(v) {
  return Math.abs(v) >= 1000 || (Math.abs(v) < 0.01 && v !== 0) ? v.toExponential(0) : String(+v.toPrecision(4));
}

/** A plot on `canvas`: limits, axes, and `draw(ctx, X, Y)` for the static content. */
export class Plot {
  constructor(canvas, { title, xlabel, ylabel, xlim, ylim, equal = false, legend = [] }) {
    this.canvas = canvas;
    this.title = title;
    this.xlabel = xlabel;
    this.ylabel = ylabel;
    this.xlim = xlim;
    this.ylim = ylim;
    this.equal = equal;
    this.legend = legend;
    this.layers = [];
    this.cursor = null;
    this.marks = null;
    this.staticLayer = null;
  }

  add(layer) {
    this.layers.push(layer);
    return this;
  }

  layout() {
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    const w = this.canvas.clientWidth || 360, h = this.canvas.clientHeight || 240;
    this.canvas.width = Math.round(w * dpr);
    this.canvas.height = Math.round(h * dpr);
    this.dpr = dpr;
    this.w = w;
    this.h = h;
    this.area = { left: 52, top: 24, width: w - 64, height: h - 62 };
    let [x0, x1] = this.xlim, [y0, y1] = this.ylim;
    if (!(x1 > x0)) [x0, x1] = [x0 - 1, x0 + 1];
    if (!(y1 > y0)) [y0, y1] = [y0 - 1, y0 + 1];
    if (this.equal) {
      const sx = (x1 - x0) / this.area.width, sy = (y1 - y0) / this.area.height, s = Math.max(sx, sy);
      const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
      [x0, x1] = [cx - (s * this.area.width) / 2, cx + (s * this.area.width) / 2];
      [y0, y1] = [cy - (s * this.area.height) / 2, cy + (s * this.area.height) / 2];
    }
    this.lim = { x0, x1, y0, y1 };
    const a = this.area;
    this.X = (v) => a.left + ((v - x0) / (x1 - x0)) * a.width;
    this.Y = (v) => a.top + a.height - ((v - y0) / (y1 - y0)) * a.height;
    this.renderStatic();
  }

  renderStatic() {
    const c = document.createElement('canvas');
    c.width = this.canvas.width;
    c.height = this.canvas.height;
    const ctx = c.getContext('2d');
    ctx.scale(this.dpr, this.dpr);
    const { X, Y, area: a, lim } = this;
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, this.w, this.h);
    ctx.font = FONT;
    ctx.strokeStyle = '#e3e3e3';
    ctx.lineWidth = 1;
    const xt = niceTicks(lim.x0, lim.x1, 6), yt = niceTicks(lim.y0, lim.y1, 5);
    ctx.beginPath();
    for (const t of xt) {
      ctx.moveTo(X(t), a.top);
      ctx.lineTo(X(t), a.top + a.height);
    }
    for (const t of yt) {
      ctx.moveTo(a.left, Y(t));
      ctx.lineTo(a.left + a.width, Y(t));
    }
    ctx.stroke();
    ctx.save();
    ctx.beginPath();
    ctx.rect(a.left, a.top, a.width, a.height);
    ctx.clip();
    for (const layer of this.layers) layer(ctx, X, Y);
    ctx.restore();
    ctx.strokeStyle = '#333';
    ctx.strokeRect(a.left, a.top, a.width, a.height);
    ctx.fillStyle = '#333';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    for (const t of xt) ctx.fillText(fmt(t), X(t), a.top + a.height + 4);
    ctx.fillText(this.xlabel, a.left + a.width / 2, a.top + a.height + 20);
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const t of yt) ctx.fillText(fmt(t), a.left - 4, Y(t));
    ctx.save();
    ctx.translate(12, a.top + a.height / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = 'center';
    ctx.fillText(this.ylabel, 0, 0);
    ctx.restore();
    ctx.font = 'bold ' + FONT;
    ctx.textAlign = 'left';
    ctx.textBaseline = 'top';
    ctx.fillText(this.title, a.left, 5);
    // Legend, top right inside the plot.
    if (this.legend.length) {
      ctx.font = FONT;
      let y = a.top + 6;
      const wmax = Math.max(...this.legend.map((l) => ctx.measureText(l.label).width));
      ctx.fillStyle = 'rgba(255,255,255,0.85)';
      ctx.fillRect(a.left + a.width - wmax - 34, a.top + 2, wmax + 30, this.legend.length * 14 + 6);
      for (const l of this.legend) {
        ctx.strokeStyle = l.color;
        ctx.lineWidth = 2;
        ctx.setLineDash(l.dash || []);
        ctx.beginPath();
        ctx.moveTo(a.left + a.width - wmax - 30, y + 6);
        ctx.lineTo(a.left + a.width - wmax - 12, y + 6);
        ctx.stroke();
        ctx.setLineDash([]);
        ctx.fillStyle = '#222';
        ctx.textBaseline = 'middle';
        ctx.fillText(l.label, a.left + a.width - wmax - 8, y + 6);
        y += 14;
      }
    }
    this.staticLayer = c;
  }

  /** Redraws with a vertical cursor at x (null: none) and `marks(ctx, X, Y)` on top. */
  show(x, marks) {
    if (!this.staticLayer) return;
    const ctx = this.canvas.getContext('2d');
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(this.staticLayer, 0, 0);
    ctx.scale(this.dpr, this.dpr);
    const a = this.area;
    if (x != null) {
      ctx.strokeStyle = 'rgba(0,0,0,0.55)';
      ctx.lineWidth = 1;
      ctx.beginPath();
      ctx.moveTo(this.X(x), a.top);
      ctx.lineTo(this.X(x), a.top + a.height);
      ctx.stroke();
    }
    if (marks) {
      ctx.save();
      ctx.beginPath();
      ctx.rect(a.left, a.top, a.width, a.height);
      ctx.clip();
      marks(ctx, this.X, this.Y);
      ctx.restore();
    }
  }
}

/** A layer: polyline through (xs[i], ys[i]) skipping non-finite values. */
export function lineLayer(xs, ys, color, { width = 1.5, dash = null, stride = 1, offset = 0, count = null } = {}) {
  return (ctx, X, Y) => {
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.setLineDash(dash || []);
    ctx.beginPath();
    let down = false;
    const n = count ?? xs.length;
    for (let i = 0; i < n; ++i) {
      const x = xs[i], y = ys[i * stride + offset];
      if (!isFinite(x) || !isFinite(y)) {
        down = false;
        continue;
      }
      if (down) ctx.lineTo(X(x), Y(y));
      else ctx.moveTo(X(x), Y(y));
      down = true;
    }
    ctx.stroke();
    ctx.setLineDash([]);
  };
}

export function finiteRange(arrays, lo = Infinity, hi = -Infinity) {
  for (const a of arrays) {
    for (let i = 0; i < a.length; ++i) {
      const v = a[i];
      if (isFinite(v)) {
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
    }
  }
  return [lo, hi];
}

/** Convex hull (counter-clockwise) of 2D points [[x, y], ...]. */
export function hull2d(points) {
  const p = points.slice().sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  if (p.length < 3) return p;
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower = [], upper = [];
  for (const q of p) {
    while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop();
    lower.push(q);
  }
  for (let i = p.length - 1; i >= 0; --i) {
    const q = p[i];
    while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop();
    upper.push(q);
  }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

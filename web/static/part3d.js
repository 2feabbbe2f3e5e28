// A small 3D view of a fitting type on a canvas: body sections as wire cylinders/hex prisms, sealing circles in red.
// Orthographic projection, turned by dragging. Lengths in mm, component frame (+x main axis, +z up).
"use strict";

class PartView {
  constructor(canvas) {
    this.canvas = canvas;
    this.yaw = -0.7;
    this.pitch = 0.45;
    this.type = null;
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      this.yaw += (e.clientX - drag[0]) * 0.01;
      this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      this.draw();
    });
    canvas.addEventListener("pointerup", () => { drag = null; });
  }

  show(type) { this.type = type; this.draw(); }

  project(p) {
    const [x, y, z] = p;
    const cy = Math.cos(this.yaw), sy = Math.sin(this.yaw), cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    const x1 = cy * x - sy * y, y1 = sy * x + cy * y;
    return [x1, -(cp * z - sp * y1)];
  }

  static frame(axis) {
    const a = norm(axis);
    const ref = Math.abs(a[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0];
    const u = norm(cross(a, ref));
    return [a, u, cross(a, u)];
  }

  ring(centre, axis, radius, n) {
    const [, u, w] = PartView.frame(axis);
    const pts = [];
    for (let k = 0; k <= n; k++) {
      const t = (2 * Math.PI * k) / n;
      pts.push([0, 1, 2].map((i) => centre[i] + radius * (Math.cos(t) * u[i] + Math.sin(t) * w[i])));
    }
    return pts;
  }

  draw() {
    const c = this.canvas, g = c.getContext("2d");
    const W = (c.width = c.clientWidth * devicePixelRatio), H = (c.height = c.clientHeight * devicePixelRatio);
    g.clearRect(0, 0, W, H);
    if (!this.type) return;
    const lines = []; // [points, colour, width]
    const body = this.type.body;
    if (body && body.kind === "parametric") {
      for (const s of body.sections) {
        const axis = sub(s.end, s.start);
        const n = s.shape === "hex" ? 6 : 24;
        const a = this.ring(s.start, axis, s.radius * (s.shape === "hex" ? 2 / Math.sqrt(3) : 1), n);
        const b = this.ring(s.end, axis, s.radius * (s.shape === "hex" ? 2 / Math.sqrt(3) : 1), n);
        lines.push([a, "#8a94a6", 1], [b, "#8a94a6", 1]);
        for (let k = 0; k < n; k += s.shape === "hex" ? 1 : 3) lines.push([[a[k], b[k]], "#b8c0cc", 1]);
      }
    } else if (body && body.kind === "mesh" && body.bounds) {
      const [lo, hi] = body.bounds;
      const corners = [];
      for (const x of [lo[0], hi[0]]) for (const y of [lo[1], hi[1]]) for (const z of [lo[2], hi[2]]) corners.push([x, y, z]);
      for (const [i, j] of [[0,1],[0,2],[0,4],[1,3],[1,5],[2,3],[2,6],[3,7],[4,5],[4,6],[5,7],[6,7]]) lines.push([[corners[i], corners[j]], "#b8c0cc", 1]);
    }
    for (const p of this.type.ports || []) lines.push([[p.position, p.position.map((v, i) => v + 6 * p.direction[i])], "#1e78e6", 2]);
    for (const f of this.type.sealing_features || []) {
      const q = f.params || {};
      if (f.kind === "circle" && q.centre && q.axis && q.radius > 0) lines.push([this.ring(q.centre, q.axis, q.radius, 48), "#dc1e1e", 2.5]);
    }
    lines.push([[[0, 0, 0], [10, 0, 0]], "#e53935", 1], [[[0, 0, 0], [0, 10, 0]], "#43a047", 1], [[[0, 0, 0], [0, 0, 10]], "#1e88e5", 1]);
    const flat = lines.flatMap(([pts]) => pts.map((p) => this.project(p)));
    const xs = flat.map((p) => p[0]), ys = flat.map((p) => p[1]);
    const minx = Math.min(...xs), maxx = Math.max(...xs), miny = Math.min(...ys), maxy = Math.max(...ys);
    const scale = 0.85 * Math.min(W / Math.max(maxx - minx, 1e-6), H / Math.max(maxy - miny, 1e-6));
    const ox = W / 2 - scale * (minx + maxx) / 2, oy = H / 2 - scale * (miny + maxy) / 2;
    for (const [pts, colour, width] of lines) {
      g.strokeStyle = colour; g.lineWidth = width * devicePixelRatio; g.beginPath();
      pts.forEach((p, k) => { const [x, y] = this.project(p); (k ? g.lineTo : g.moveTo).call(g, ox + scale * x, oy + scale * y); });
      g.stroke();
    }
    g.fillStyle = "#5b6475"; g.font = `${12 * devicePixelRatio}px system-ui`;
    g.fillText(`${(this.type.sealing_features || []).length} sealing circle(s) in red · drag to turn`, 8 * devicePixelRatio, H - 8 * devicePixelRatio);
  }
}

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function norm(a) { const n = Math.hypot(...a) || 1; return a.map((v) => v / n); }

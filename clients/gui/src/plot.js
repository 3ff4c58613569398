// Coverage of M_gp over mission time, drawn on a 2D canvas.
export class CoveragePlot {
  constructor(canvas) {
    this.canvas = canvas;
    this.samples = [];
  }

  reset() {
    this.samples = [];
    this.draw();
  }

  add(samples) {
    this.samples.push(...samples);
    this.draw();
  }

  draw() {
    const c = this.canvas;
    const ratio = window.devicePixelRatio || 1;
    c.width = c.clientWidth * ratio;
    c.height = c.clientHeight * ratio;
    const g = c.getContext('2d');
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    const w = c.clientWidth;
    const h = c.clientHeight;
    const left = 34;
    const bottom = 18;
    g.clearRect(0, 0, w, h);
    g.font = '10px sans-serif';
    g.fillStyle = '#8b93a1';
    g.strokeStyle = '#3a4150';
    const tMax = Math.max(10, ...this.samples.map((s) => s.time_s));
    for (const pct of [0, 50, 100]) {
      const y = (h - bottom) * (1 - pct / 100) + 2;
      g.beginPath();
      g.moveTo(left, y);
      g.lineTo(w - 4, y);
      g.stroke();
      g.fillText(`${pct}%`, 2, y + 3);
    }
    g.fillText('0 s', left, h - 4);
    g.fillText(`${tMax.toFixed(0)} s`, w - 40, h - 4);
    if (this.samples.length < 1) return;
    g.strokeStyle = '#2fbf5a';
    g.lineWidth = 2;
    g.beginPath();
    this.samples.forEach((s, i) => {
      const x = left + (w - left - 4) * (s.time_s / tMax);
      const y = (h - bottom) * (1 - s.coverage_gp_pct / 100) + 2;
      if (i === 0) g.moveTo(x, y);
      else g.lineTo(x, y);
    });
    g.stroke();
  }
}

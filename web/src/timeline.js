// The timeline under the 3D view, drawn on a 2D canvas: the per-frame recognition label
// (a colour band) and votes per class with the number of voting paths (the paper's figures 4
// and 5), the hoof strikes, and the footfall (Hildebrand) diagram: one row per hoof in the
// order LH, LF, RF, RH with a bar for every ground contact.
export const CLASS_COLOURS = ['#d9822b', '#2b7bd9', '#3aa35a', '#a33ab0', '#c23b3b', '#8a7b2b', '#2ba3a3'];
const UNKNOWN = '#b8bcc8';
const LEFT = 24;
const HOOF_ROWS = [['lh', 'LH'], ['lf', 'LF'], ['rf', 'RF'], ['rh', 'RH']];

export class Timeline {
  constructor(canvas) {
    this.canvas = canvas;
    this.frames = 0;
    this.recognition = null;  // the /api/recognize answer
    this.cycles = null;       // the /api/trials/ID/cycles answer
    this.cursor = 0;
    this.range = null;        // [first, last] source frames
    this.idleText = 'recognising...';  // shown while there are no votes
  }

  // The first LEFT pixels hold the row names.
  xOf(frame) { return LEFT + (this.frames > 1 ? (frame / (this.frames - 1)) * (this.width - LEFT) : 0); }
  frameAt(clientX) {
    const r = this.canvas.getBoundingClientRect();
    const t = Math.min(1, Math.max(0, (clientX - r.left - LEFT) / (r.width - LEFT)));
    return Math.round(t * Math.max(0, this.frames - 1));
  }

  resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    this.width = w;
    this.height = h;
    this.dpr = dpr;
  }

  // The static part (labels, votes, footfalls) is drawn once into an offscreen canvas; each
  // animation frame only copies it and draws the cursor.
  redraw() {
    this.resize();
    const off = document.createElement('canvas');
    off.width = this.canvas.width;
    off.height = this.canvas.height;
    const g = off.getContext('2d');
    g.scale(this.dpr, this.dpr);
    g.fillStyle = '#fff';
    g.fillRect(0, 0, this.width, this.height);
    g.font = '10px system-ui, sans-serif';
    const W = this.width;
    const rec = this.recognition;
    if (rec && this.frames > 0) {
      const classes = rec.classes;
      const fr = rec.frames;
      const ratio = rec.source_fps / rec.fps;
      const step = (W - LEFT) / Math.max(1, fr.length);
      // Label band.
      for (let i = 0; i < fr.length; ++i) {
        const ci = classes.indexOf(fr[i].label);
        g.fillStyle = ci < 0 ? UNKNOWN : CLASS_COLOURS[ci % CLASS_COLOURS.length];
        const x0 = this.xOf(fr[i].frame * ratio);
        g.fillRect(x0, 0, Math.max(1, step + 0.5), 14);
      }
      // Votes per class and voting paths, scaled to the largest number of voters.
      let maxVoters = 1;
      for (const f of fr) maxVoters = Math.max(maxVoters, f.paths);
      const top = 18, h = 58;
      g.strokeStyle = '#e3e6ec';
      g.strokeRect(LEFT + 0.5, top + 0.5, W - LEFT - 1, h);
      const series = [...classes.map((c, ci) => [c, CLASS_COLOURS[ci % CLASS_COLOURS.length]]), ['paths', '#555']];
      for (const [name, colour] of series) {
        g.beginPath();
        g.strokeStyle = colour;
        g.setLineDash(name === 'paths' ? [3, 2] : []);
        fr.forEach((f, i) => {
          const v = name === 'paths' ? f.paths : (f.votes[name] || 0);
          const x = this.xOf(f.frame * ratio), y = top + h - (v / maxVoters) * (h - 2);
          if (i === 0) g.moveTo(x, y); else g.lineTo(x, y);
        });
        g.stroke();
      }
      g.setLineDash([]);
      g.fillStyle = '#48506a';
      g.fillText(`${rec.method.toUpperCase()} votes per class, dashed: voters (max ${maxVoters})`, LEFT + 4, top + 10);
      g.fillText('class', 0, 11);
    } else {
      g.fillStyle = '#7a8296';
      g.fillText(this.frames > 0 ? this.idleText : '', LEFT + 4, 11);
    }
    // Footfall diagram and hoof strikes.
    const ftop = 82, rowH = 16;
    const hooves = this.cycles ? this.cycles.detected.hooves : null;
    HOOF_ROWS.forEach(([key, name], r) => {
      const y = ftop + r * rowH;
      g.fillStyle = '#48506a';
      g.fillText(name, 2, y + 11);
      const hv = hooves ? hooves.find((h) => h.hoof === key) : null;
      if (!hv) return;
      g.fillStyle = '#4d5670';
      for (const [a, b] of hv.contacts) g.fillRect(this.xOf(a), y + 3, Math.max(1, this.xOf(b + 1) - this.xOf(a)), rowH - 6);
      g.fillStyle = '#e0302b';
      for (const s of hv.strikes) g.fillRect(this.xOf(s) - 0.75, y + 1, 1.5, rowH - 2);
    });
    this.background = off;
    const ctx = this.canvas.getContext('2d');
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(off, 0, 0);
  }

  // Per animation frame only two absolutely placed elements move (the cursor and the range),
  // so playback never repaints the canvas.
  draw() {
    if (!this.cursorEl) {
      const parent = this.canvas.parentElement;
      this.cursorEl = document.createElement('div');
      this.cursorEl.className = 'tl-cursor';
      this.rangeEl = document.createElement('div');
      this.rangeEl.className = 'tl-range';
      parent.append(this.rangeEl, this.cursorEl);
    }
    const top = this.canvas.offsetTop, left = this.canvas.offsetLeft;
    const x = left + this.xOf(this.cursor);
    if (x !== this.lastX || top !== this.lastTop) {
      this.cursorEl.style.transform = `translate(${x - 1}px, ${top}px)`;
      this.cursorEl.style.height = `${this.height}px`;
      this.lastX = x;
      this.lastTop = top;
    }
    const range = this.range ? `${this.range[0]}-${this.range[1]}-${top}-${this.width}` : '';
    if (range !== this.lastRange) {
      this.lastRange = range;
      this.rangeEl.style.display = this.range ? 'block' : 'none';
      if (this.range) {
        const a = this.xOf(this.range[0]), b = this.xOf(this.range[1]);
        this.rangeEl.style.transform = `translate(${left + a}px, ${top}px)`;
        this.rangeEl.style.width = `${Math.max(1, b - a)}px`;
        this.rangeEl.style.height = `${this.height}px`;
      }
    }
  }
}

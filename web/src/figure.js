// A stick figure in the three.js scene: the marker set's edges as line segments and the
// markers as points. Positions are millimetres, Z up (the library's convention), drawn in
// metres. A missing marker (NaN) collapses its edges onto the other end, or hides them.
import * as THREE from 'three';

export const MM = 0.001;

export class Figure {
  constructor(scene, edges, nMarkers, { color = 0x1f3f8f, opacity = 1, pointSize = 0.035 } = {}) {
    this.edges = edges;
    this.n = nMarkers;
    this.offset = [0, 0, 0];
    const transparent = opacity < 1;
    this.linePos = new Float32Array(Math.max(1, edges.length) * 6);
    const lg = new THREE.BufferGeometry();
    lg.setAttribute('position', new THREE.BufferAttribute(this.linePos, 3));
    this.lines = new THREE.LineSegments(
      lg, new THREE.LineBasicMaterial({ color, transparent, opacity, depthWrite: !transparent }));
    this.pointPos = new Float32Array(Math.max(1, nMarkers) * 3);
    const pg = new THREE.BufferGeometry();
    pg.setAttribute('position', new THREE.BufferAttribute(this.pointPos, 3));
    this.points = new THREE.Points(pg, new THREE.PointsMaterial({
      color, size: pointSize, sizeAttenuation: true, transparent, opacity, depthWrite: !transparent }));
    // The positions change every frame and may hold collapsed (hidden) markers: bounding
    // spheres are never computed, so culling is off.
    this.lines.frustumCulled = false;
    this.points.frustumCulled = false;
    this.group = new THREE.Group();
    this.group.add(this.lines, this.points);
    scene.add(this.group);
  }

  setVisible(v) { this.group.visible = v; }

  dispose(scene) {
    scene.remove(this.group);
    this.lines.geometry.dispose();
    this.lines.material.dispose();
    this.points.geometry.dispose();
    this.points.material.dispose();
  }

  // pose: markers x 3 floats (mm) starting at `base` in `data`.
  set(data, base = 0) {
    const [ox, oy, oz] = this.offset;
    const far = -1000;  // hidden points go below the floor, out of the way
    for (let m = 0; m < this.n; ++m) {
      const i = base + m * 3;
      const x = data[i], y = data[i + 1], z = data[i + 2];
      const ok = Number.isFinite(x) && Number.isFinite(y) && Number.isFinite(z);
      this.pointPos[m * 3] = ok ? x * MM + ox : 0;
      this.pointPos[m * 3 + 1] = ok ? y * MM + oy : 0;
      this.pointPos[m * 3 + 2] = ok ? z * MM + oz : far;
    }
    for (let e = 0; e < this.edges.length; ++e) {
      const [a, b] = this.edges[e];
      const aOk = this.pointPos[a * 3 + 2] !== far, bOk = this.pointPos[b * 3 + 2] !== far;
      const A = aOk ? a : b, B = bOk ? b : a;
      for (let k = 0; k < 3; ++k) {
        this.linePos[e * 6 + k] = this.pointPos[A * 3 + k];
        this.linePos[e * 6 + 3 + k] = this.pointPos[B * 3 + k];
      }
    }
    this.lines.geometry.attributes.position.needsUpdate = true;
    this.points.geometry.attributes.position.needsUpdate = true;
  }
}

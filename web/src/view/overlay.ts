// Translucent dots showing a stroke on the surface: the one being painted or moved, or the
// selected one. Each point is a sphere of the stroke's world radius, so it reads as a disc.

import * as THREE from "three";
import type { Vec3 } from "../protocol.gen";

export class StrokeOverlay {
  readonly object = new THREE.Group();
  private mesh: THREE.InstancedMesh;
  private rim: THREE.InstancedMesh;
  private readonly geometry = new THREE.SphereGeometry(1, 16, 10);
  private readonly rimGeometry = new THREE.SphereGeometry(1.15, 16, 10);
  private readonly material: THREE.MeshBasicMaterial;
  // a dark back-face shell a little larger than each dot: an outline that reads on any colour
  private readonly rimMaterial = new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.45, side: THREE.BackSide, depthWrite: false, toneMapped: false });
  private readonly matrix = new THREE.Matrix4();

  constructor(opacity = 0.6) {
    this.material = new THREE.MeshBasicMaterial({ transparent: true, opacity, depthWrite: false, toneMapped: false });
    this.mesh = this.makeMesh(256, this.geometry, this.material, 11);
    this.rim = this.makeMesh(256, this.rimGeometry, this.rimMaterial, 10);
  }

  private makeMesh(capacity: number, geometry: THREE.BufferGeometry, material: THREE.Material, order: number): THREE.InstancedMesh {
    const mesh = new THREE.InstancedMesh(geometry, material, capacity);
    mesh.count = 0;
    mesh.frustumCulled = false;
    mesh.renderOrder = order;
    mesh.raycast = () => {}; // the overlay never catches the tools' rays
    this.object.add(mesh);
    return mesh;
  }

  /** Shows `points` as dots of `radius` in `cssColour`. */
  show(points: readonly Vec3[], radius: number, cssColour: string): void {
    if (points.length > this.mesh.instanceMatrix.count) {
      const capacity = Math.max(points.length, 2 * this.mesh.instanceMatrix.count);
      for (const m of [this.mesh, this.rim]) { this.object.remove(m); m.dispose(); }
      this.mesh = this.makeMesh(capacity, this.geometry, this.material, 11);
      this.rim = this.makeMesh(capacity, this.rimGeometry, this.rimMaterial, 10);
    }
    points.forEach((p, k) => {
      this.matrix.makeScale(radius, radius, radius).setPosition(p[0], p[1], p[2]);
      this.mesh.setMatrixAt(k, this.matrix);
      this.rim.setMatrixAt(k, this.matrix);
    });
    for (const m of [this.mesh, this.rim]) {
      m.count = points.length;
      m.instanceMatrix.needsUpdate = true;
    }
    this.material.color.set(cssColour);
    this.object.visible = points.length > 0;
  }

  /** How many dots are shown. */
  get count(): number {
    return this.mesh.count;
  }

  clear(): void {
    this.mesh.count = 0;
    this.rim.count = 0;
    this.object.visible = false;
  }

  dispose(): void {
    this.mesh.dispose();
    this.rim.dispose();
    this.geometry.dispose();
    this.rimGeometry.dispose();
    this.material.dispose();
    this.rimMaterial.dispose();
  }
}

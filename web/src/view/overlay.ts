// Translucent dots showing a stroke on the surface: the one being painted or moved, or the
// selected one. Each point is a sphere of the stroke's world radius, so it reads as a disc.

import * as THREE from "three";
import type { Vec3 } from "../protocol.gen";

export class StrokeOverlay {
  readonly object = new THREE.Group();
  private mesh: THREE.InstancedMesh;
  private readonly geometry = new THREE.SphereGeometry(1, 16, 10);
  private readonly material: THREE.MeshBasicMaterial;
  private readonly matrix = new THREE.Matrix4();

  constructor(opacity = 0.45) {
    this.material = new THREE.MeshBasicMaterial({ transparent: true, opacity, depthWrite: false, toneMapped: false });
    this.mesh = this.makeMesh(256);
  }

  private makeMesh(capacity: number): THREE.InstancedMesh {
    const mesh = new THREE.InstancedMesh(this.geometry, this.material, capacity);
    mesh.count = 0;
    mesh.frustumCulled = false;
    mesh.renderOrder = 10;
    mesh.raycast = () => {}; // the overlay never catches the tools' rays
    this.object.add(mesh);
    return mesh;
  }

  /** Shows `points` as dots of `radius` in `cssColour`. */
  show(points: readonly Vec3[], radius: number, cssColour: string): void {
    if (points.length > this.mesh.instanceMatrix.count) {
      this.object.remove(this.mesh);
      this.mesh.dispose();
      this.mesh = this.makeMesh(Math.max(points.length, 2 * this.mesh.instanceMatrix.count));
    }
    points.forEach((p, k) => {
      this.matrix.makeScale(radius, radius, radius).setPosition(p[0], p[1], p[2]);
      this.mesh.setMatrixAt(k, this.matrix);
    });
    this.mesh.count = points.length;
    this.mesh.instanceMatrix.needsUpdate = true;
    this.material.color.set(cssColour);
    this.object.visible = points.length > 0;
  }

  clear(): void {
    this.mesh.count = 0;
    this.object.visible = false;
  }

  dispose(): void {
    this.mesh.dispose();
    this.geometry.dispose();
    this.material.dispose();
  }
}

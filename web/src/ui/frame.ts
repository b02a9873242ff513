// F: frame the object. The camera keeps its direction and moves so the non-ground objects'
// bounding sphere fills the view (the ground would frame a 6 m plane instead).

import * as THREE from "three";
import type { Vec3 } from "../protocol.gen";
import type { Viewport } from "../view/viewport";

/** The eye and target that frame the non-ground objects, or null without any. */
export function framing(view: Viewport): { eye: Vec3; target: Vec3 } | null {
  const box = new THREE.Box3();
  for (const mesh of view.prt?.meshes ?? []) {
    if ((mesh.userData.prt as { ground?: boolean } | undefined)?.ground) continue;
    mesh.geometry.computeBoundingBox();
    box.union(mesh.geometry.boundingBox!.clone().applyMatrix4(mesh.matrixWorld));
  }
  if (box.isEmpty()) return null;
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  const eye = new THREE.Vector3(...view.eye), target = new THREE.Vector3(...view.target);
  const back = eye.sub(target).normalize();
  const half = THREE.MathUtils.degToRad(Math.min(view.camera.fov, view.camera.fov * view.camera.aspect) / 2);
  const distance = (1.15 * Math.max(sphere.radius, 1e-3)) / Math.sin(half);
  const c = sphere.center;
  const e = c.clone().addScaledVector(back, distance);
  return { eye: [e.x, e.y, e.z], target: [c.x, c.y, c.z] };
}

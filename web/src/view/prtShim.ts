// TEMPORARY stand-in for ../prt until the PRT module lands: flat grey shading, no transfer.
import * as THREE from "three";
import type { DecodedArrays } from "../net/frames";

export interface PrtScene {
  group: THREE.Group;
  meshes: THREE.Mesh[];
  setLighting(coeffs: Float32Array, extra?: DecodedArrays): void;
  setExposure(stops: number): void;
  readbackRadiance(renderer: THREE.WebGLRenderer, camera: THREE.Camera): Float32Array;
  dispose(): void;
}

export function buildPrtScene(_meta: unknown, arrays: DecodedArrays): PrtScene {
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(arrays.positions.data as Float32Array, 3));
  g.setAttribute("normal", new THREE.BufferAttribute(arrays.normals.data as Float32Array, 3));
  g.setIndex(new THREE.BufferAttribute(arrays.indices.data as Uint32Array, 1));
  const mesh = new THREE.Mesh(g, new THREE.MeshNormalMaterial());
  const group = new THREE.Group();
  group.add(mesh);
  return {
    group, meshes: [mesh],
    setLighting() {}, setExposure() {},
    readbackRadiance: () => new Float32Array(arrays.positions.data.length),
    dispose: () => g.dispose(),
  };
}

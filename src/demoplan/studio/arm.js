// The robot arm in the studio's 3D view: one mesh per link, all posed by one call per frame.
import { THREE, STLLoader } from "nicegui-scene";

const loader = new STLLoader();

export default class Arm {
  async create_mesh(parts) {
    this.mesh = new THREE.Group();
    this.links = [];
    for (const part of parts) {
      const geometry = await loader.loadAsync(part.url);
      geometry.computeVertexNormals();
      const link = new THREE.Mesh(
        geometry,
        new THREE.MeshPhongMaterial({ color: part.colour, flatShading: true }),
      );
      this.mesh.add(link);
      if (part.moves) this.links.push(link);
    }
    return this.mesh;
  }

  // poses: [x, y, z, qw, qx, qy, qz] per moving link, in the order they were given.
  set_poses(poses) {
    poses.forEach((pose, i) => {
      const link = this.links[i];
      if (!link) return;
      link.position.set(pose[0], pose[1], pose[2]);
      link.quaternion.set(pose[4], pose[5], pose[6], pose[3]);
    });
  }
}

"""Ray-cast renderer: RGB, metric depth and instance ids for any camera pose.

>>> from signscene.sim.generate import generate_world
>>> from signscene.types import Intrinsics
>>> world = generate_world("mall_a", 1)
>>> renderer = Renderer(world)
>>> k = Intrinsics(fx=100.0, fy=100.0, cx=79.5, cy=59.5, width=160, height=120)
>>> pose = look_at(np.array([0.0, 0.0, 1.5]), np.array([1.0, 0.0, 1.5]))
>>> out = renderer.render(k, pose)
>>> out.rgb.shape, out.depth.dtype, out.instance_ids.dtype
((120, 160, 3), dtype('float32'), dtype('int32'))

One embree ray cast per frame, then everything per pixel is vectorised: the hit point from the hit face's
plane, texture lookup in the world's mip-mapped atlas, Lambertian shading with a fixed light
plus ambient, distance haze, and a sky gradient outdoors. The ray cast uses embreex, the
Embree binding behind ``trimesh.ray.ray_pyembree.RayMeshIntersector``, directly: the same
engine without trimesh's per-call float64 copies and re-normalisation (about 15 ms a VGA
frame). Without embreex the renderer refuses to start rather than fall back to trimesh's
pure-numpy ray caster, which is about a hundred times slower. Cameras use OpenCV axes (x right,
y down, z forward); depth is the camera-frame z of the hit, 0 where nothing is hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from signscene.errors import BackendError, DataError
from signscene.sim.instances import (
    InstanceKind,
    InstanceRef,
    decode_instance,
    encode_instance,
    kind_mask,
)
from signscene.sim.meshbuilder import SceneMesh
from signscene.sim.meshes import SIGN_PX_PER_M, build_scene_mesh
from signscene.sim.world import World
from signscene.types import Intrinsics

__all__ = ["RenderResult", "Renderer", "look_at"]

_CHUNK = 16384


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class RenderResult:
    """One rendered view.

    Attributes:
        rgb: (H, W, 3) uint8.
        depth: (H, W) float32 metres along the camera z axis, 0 where nothing was hit.
        instance_ids: (H, W) int32, see :mod:`signscene.sim.instances`.
        world_from_camera: (4, 4) the pose it was rendered from.
        intrinsics: The camera.
    """

    rgb: np.ndarray
    depth: np.ndarray
    instance_ids: np.ndarray
    world_from_camera: np.ndarray
    intrinsics: Intrinsics

    @property
    def path_mask(self) -> np.ndarray:
        """(H, W) bool: walkable floor or path surface."""
        return kind_mask(self.instance_ids, InstanceKind.WALKABLE)

    def mask(self, kind: InstanceKind, object_id: int | None = None) -> np.ndarray:
        """(H, W) bool mask of one object (``object_id``) or of every object of a kind."""
        if object_id is None:
            return kind_mask(self.instance_ids, kind)
        return self.instance_ids == encode_instance(kind, object_id)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """``world_from_camera`` (OpenCV axes) of a camera at ``eye`` looking at ``target``.

    Raises:
        DataError: ``target`` equals ``eye`` or lies straight above or below it.
    """
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    norm = np.linalg.norm(forward)
    if norm < 1e-9:
        raise DataError("look_at target must differ from eye")
    z = forward / norm
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:
        raise DataError("look_at direction is parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2], out[:3, 3] = x, y, z, eye
    return out


def _embree_scene(vertices: np.ndarray, faces: np.ndarray) -> object:
    try:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
    except ImportError as exc:
        raise BackendError("the simulator's renderer needs Embree ray casting: "
                           "pip install embreex") from exc
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene=scene, vertices=np.ascontiguousarray(vertices, dtype=np.float32),
                 indices=np.ascontiguousarray(faces, dtype=np.int32))
    return scene


class Renderer:
    """Renders one world from any pose; build once, call :meth:`render` per frame.

    Args:
        world: The world.
        sign_px_per_m: Sign texture resolution.
        light_dir: (3,) direction towards the light, world; default from above at an angle.
    """

    def __init__(self, world: World, *, sign_px_per_m: float = SIGN_PX_PER_M,
                 light_dir: np.ndarray | None = None) -> None:
        self.world = world
        self.mesh: SceneMesh = build_scene_mesh(world, sign_px_per_m=sign_px_per_m)
        self._scene = _embree_scene(self.mesh.vertices, self.mesh.faces)
        v = self.mesh.vertices[self.mesh.faces]
        normals = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        uv = self.mesh.face_uv.astype(np.float64)
        # Per face, the rows (normal, u axis, v axis): their products with a ray direction
        # give the plane distance rate and the texture coordinate rates along the ray.
        self._axes = np.stack([normals, uv[:, 1], uv[:, 2]], axis=1).astype(np.float32)
        self._plane = np.einsum("fi,fi->f", normals, v[:, 0])
        self._uv_origin = uv[:, 0]
        light = np.array([0.35, 0.25, 0.9]) if light_dir is None else np.asarray(light_dir, float)
        light = light / np.linalg.norm(light)
        ambient, diffuse = (0.5, 0.62) if world.outdoor else (0.62, 0.45)
        facing = normals @ light
        emissive = self.mesh.emissive[self.mesh.face_material][:, None]
        # Shading of each side of each face (faces are two-sided), folded into the tint:
        # index 0 for rays hitting the side the normal points to, 1 for the other side.
        self._tint = np.stack([
            np.maximum(ambient + diffuse * np.maximum(facing, 0.0)[:, None], emissive),
            np.maximum(ambient + diffuse * np.maximum(-facing, 0.0)[:, None], emissive),
        ], axis=1) * self.mesh.face_tint[:, None, :]
        self._tint = self._tint.astype(np.float32).reshape(-1, 3)
        self._material = self.mesh.face_material
        self._instance = self.mesh.face_instance
        self._haze_m = 400.0 if world.outdoor else 45.0
        look = world.look
        self._sky_top = np.asarray(look.sky_top_rgb, dtype=np.float32)
        self._sky_horizon = np.asarray(look.sky_horizon_rgb, dtype=np.float32)
        self._rays: dict[Intrinsics, tuple[np.ndarray, np.ndarray]] = {}

    def instance(self, instance_id: int) -> InstanceRef:
        """What an instance id refers to in this world."""
        return decode_instance(instance_id)

    def _camera_rays(self, k: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        if k not in self._rays:
            v, u = np.mgrid[0:k.height, 0:k.width].astype(np.float64)
            d = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], axis=-1)
            d = d.reshape(-1, 3)
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            self._rays[k] = (d.astype(np.float32), d[:, 2].astype(np.float32))
        return self._rays[k]

    def _shade(self, tri: np.ndarray, dirs: np.ndarray, cos_axis: np.ndarray,
               plane_gap: np.ndarray, uv_at_eye: np.ndarray, scale: np.float32,
               rgb: np.ndarray, depth: np.ndarray, ids: np.ndarray) -> None:
        """Colour, depth and ids of one chunk of rays, written into the given views."""
        hit_mask = tri >= 0
        everything = bool(hit_mask.all())
        if everything:
            hit: slice | np.ndarray = slice(None)
            ft, d = tri, dirs
        else:
            hit = np.flatnonzero(hit_mask)
            ft, d = tri[hit], dirs[hit]
            miss = np.flatnonzero(~hit_mask)
            elevation = np.clip(dirs[miss, 2] * 2.5, 0.0, 1.0)[:, None]
            rgb[miss] = self._sky_horizon + (self._sky_top - self._sky_horizon) * elevation
        rates = np.einsum("kij,kj->ki", self._axes[ft], d)
        denom = rates[:, 0]
        back = denom > 0
        denom[np.abs(denom) < 1e-6] = 1e-6
        t = np.maximum(plane_gap[ft] / denom, 0.0)
        uv = rates[:, 1:] * t[:, None]
        uv += uv_at_eye[ft]
        footprint = t * scale / np.sqrt(np.maximum(np.abs(denom), 0.05))
        colour = self.mesh.atlas.sample(self._material[ft], uv, footprint)
        colour *= self._tint[2 * ft + back]
        haze = np.exp(-t / np.float32(self._haze_m))[:, None]
        colour -= self._sky_horizon
        colour *= haze
        colour += self._sky_horizon
        rgb[hit] = colour
        depth[hit] = t * cos_axis[hit]
        ids[hit] = self._instance[ft]

    def render(self, intrinsics: Intrinsics, world_from_camera: np.ndarray, *,
               rng: np.random.Generator | None = None, noise_sigma: float = 2.0) -> RenderResult:
        """Render a view.

        Args:
            intrinsics: Pinhole camera (its width and height are the image size).
            world_from_camera: (4, 4) pose, OpenCV camera axes, z-up world.
            rng: If given, adds image noise of standard deviation ``noise_sigma`` (0..255
                scale; the sum of two uniform variates, a near-Gaussian).
            noise_sigma: Noise standard deviation.
        """
        pose = np.asarray(world_from_camera, dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise DataError(f"world_from_camera must be a finite 4x4, got {pose.shape}")
        k = intrinsics
        d_cam, cos_axis = self._camera_rays(k)
        rot = pose[:3, :3].astype(np.float32)
        origin = pose[:3, 3].astype(np.float32)
        if not np.allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-5):
            raise DataError("world_from_camera rotation is not orthonormal")
        # einsum, not matmul: BLAS threads fight over the cores for this tiny product.
        dirs = np.einsum("ij,kj->ik", d_cam, rot)
        n_rays = len(dirs)
        tri = self._scene.run(np.broadcast_to(origin, dirs.shape), dirs)
        # Per face (cheap, a few hundred faces): distance of the camera to the plane and
        # texture coordinates of the camera's foot point; per hit only the rates along d.
        plane_gap = (self._plane - self._axes[:, 0].astype(np.float64) @ pose[:3, 3]).astype(np.float32)
        uv_at_eye = np.einsum("fki,fi->fk", self._axes[:, 1:].astype(np.float64),
                              pose[:3, 3] - self._uv_origin).astype(np.float32)
        rgb = np.empty((n_rays, 3), dtype=np.float32)
        depth = np.zeros(n_rays, dtype=np.float32)
        ids = np.zeros(n_rays, dtype=np.int32)
        scale = np.float32(2.0 / (k.fx + k.fy))
        # Shade in chunks that stay in cache: the same arithmetic, about twice as fast.
        for start in range(0, n_rays, _CHUNK):
            stop = min(start + _CHUNK, n_rays)
            self._shade(tri[start:stop], dirs[start:stop], cos_axis[start:stop], plane_gap,
                        uv_at_eye, scale, rgb[start:stop], depth[start:stop], ids[start:stop])
        if rng is not None and noise_sigma > 0:
            # Sum of two uniform bytes: triangular noise, close to Gaussian, and cheap.
            grain = rng.integers(0, 256, size=rgb.shape, dtype=np.uint8).astype(np.float32)
            grain += rng.integers(0, 256, size=rgb.shape, dtype=np.uint8)
            grain -= 255.0
            grain *= np.float32(noise_sigma / 104.5)
            rgb += grain
        rgb += np.float32(0.5)
        np.clip(rgb, 0.0, 255.0, out=rgb)
        shape = (k.height, k.width)
        return RenderResult(
            rgb=rgb.astype(np.uint8).reshape(*shape, 3),
            depth=depth.reshape(shape), instance_ids=ids.reshape(shape),
            world_from_camera=pose, intrinsics=k)

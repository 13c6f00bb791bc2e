"""Type stubs of the vdb_bake module (python/vdb_bake_module.cpp). Units: positions in world
units, irradiance in W/m^2, radiance in W/(sr m^2), point-light power in W, spot intensity in
W/sr, directional irradiance in W/m^2, angles of spot cones in radians, fields of view in
degrees."""
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy
import numpy.typing

__version__: str

Vec3 = Sequence[float]
Progress = Callable[[str, int, int], Any]
"""progress(stage, done, total): total 0 for a stage that cannot count its work."""


class Error(RuntimeError):
    """A vdb_bake error; str(e) is the CLI's one-line message (without "vdb_bake: error: ")."""


class InputError(Error):
    """A file that cannot be read or written, or whose contents are invalid."""


class UsageError(Error, ValueError):
    """An argument out of range or inconsistent with the others."""


class Scene:
    """World-space triangles with diffuse materials, lights and cameras."""

    @staticmethod
    def load(path: str) -> "Scene":
        """A .json scene file or a mesh (.obj, .ply, .gltf, .glb). InputError names the file."""

    @staticmethod
    def from_arrays(
        vertices: numpy.typing.NDArray[numpy.float32],
        triangles: numpy.typing.NDArray[numpy.uint32],
        material_indices: Optional[numpy.typing.NDArray[numpy.uint32]] = None,
        materials: Optional[Sequence[Dict[str, Any]]] = None,
        point_lights: Sequence[Dict[str, Any]] = (),
        spot_lights: Sequence[Dict[str, Any]] = (),
        directional_lights: Sequence[Dict[str, Any]] = (),
        environment: Optional[Vec3] = None,
        cameras: Sequence[Dict[str, Any]] = (),
        meters_per_unit: float = 1.0,
        name: str = "<arrays>",
    ) -> "Scene":
        """A scene from arrays (copied). vertices (V, 3) float32, world units; triangles (T, 3)
        uint32, counter-clockwise = front; material_indices (T,) uint32 (None: material 0).
        materials: {name, albedo [0, 1] per channel, emission W/(sr m^2)}; point_lights:
        {name, position, power W}; spot_lights: {name, position, direction, intensity W/sr,
        inner_angle, outer_angle radians}; directional_lights: {name, direction of travel,
        irradiance W/m^2}; environment: radiance W/(sr m^2); cameras: {name, eye, target, up,
        fov degrees}. Unknown keys are errors; InputError names the array and row."""

    @property
    def source(self) -> str: ...
    @property
    def triangle_count(self) -> int: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def skipped_degenerate(self) -> int:
        """Zero-area triangles dropped at import."""
    @property
    def meters_per_unit(self) -> float: ...
    @property
    def cameras(self) -> List[str]:
        """Camera names in order; render() uses the first by default."""
    @property
    def bounds(self) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]:
        """((xmin, ymin, zmin), (xmax, ymax, zmax)), world units."""
    @property
    def content_hash(self) -> int:
        """64-bit hash of geometry, materials and lights (a cache file's scene_hash)."""


class Cache:
    """A bake in memory (octree cache or kd-tree photon map) and the scene it lights."""

    @staticmethod
    def load(path: str, scene: Optional[Scene] = None, knn: int = 50, threads: int = 0,
             progress: Optional[Progress] = None) -> "Cache":
        """Reads a bake of scene; InputError when it was baked from another scene. Without a
        scene: an octree cache for queries, checked against the scene render() is given."""

    def save(self, path: str, half: bool = False, grid_style: str = "blender") -> None:
        """Writes the octree cache as .vdb, atomically (no file on error or Ctrl-C)."""

    @property
    def info(self) -> Dict[str, Any]:
        """Metadata: cache_backend, voxel_size (world units), resolution, scene_file,
        scene_hash, meters_per_unit, photons, radius (world units), seed, max_depth,
        mip_levels, voxels, clusters, irradiance_units."""
    @property
    def stats(self) -> Dict[str, Any]:
        """The stats JSON of `vdb_bake bake --stats` as a dict."""
    @property
    def backend(self) -> str: ...
    @property
    def scene(self) -> Optional[Scene]: ...

    def query(
        self,
        points: numpy.typing.NDArray[numpy.float32],
        normals: numpy.typing.NDArray[numpy.float32],
        filter: str = "nearest",
        footprints: Optional[numpy.typing.NDArray[numpy.float32]] = None,
        mip_bias: float = 0.0,
        threads: int = 0,
        out: Optional[numpy.typing.NDArray[numpy.float32]] = None,
    ) -> numpy.typing.NDArray[numpy.float32]:
        """Irradiance (W/m^2), (N, 3) float32, at world-space points (N, 3) float32 on the side
        the unit normals (N, 3) float32 point to; C-contiguous arrays are read in place, others
        refused (UsageError naming the argument). filter 'nearest', 'trilinear' or 'mip'
        (footprints (N,) float32, world units). Runs without the GIL, in parallel."""


def bake(
    scene: Scene,
    photons: int = 1000000,
    resolution: int = 256,
    voxel_size: float = 0.0,
    radius: float = 0.0,
    max_depth: int = 100,
    seed: int = 1,
    mip_levels: int = 0,
    target_error: float = 0.0,
    threads: int = 0,
    output: Optional[str] = None,
    half: bool = False,
    grid_style: str = "blender",
    stats: Optional[str] = None,
    progress: Optional[Progress] = None,
) -> Cache:
    """Bakes scene as `vdb_bake bake` (voxel_size, radius in world units; 0 = automatic).
    Ctrl-C raises KeyboardInterrupt and leaves no file."""


def render(
    scene: Scene,
    cache: Optional[Cache] = None,
    camera: Union[None, str, Dict[str, Any]] = None,
    mode: str = "gather",
    spp: int = 64,
    width: int = 512,
    height: int = 512,
    shade_spp: int = 0,
    gather_rays: int = 4,
    light_samples: int = 1,
    path_depth: int = 64,
    seed: int = 1,
    filter: str = "nearest",
    mip_bias: Optional[float] = None,
    threads: int = 0,
    output: Union[None, str, Sequence[str]] = None,
    half: bool = False,
    progress: Optional[Progress] = None,
) -> numpy.typing.NDArray[numpy.float32]:
    """An (height, width, 3) float32 image of linear radiance, W/(sr m^2), top row first."""

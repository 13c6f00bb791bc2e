"""Type stubs of the vdb_bake module (python/vdb_bake_module.cpp). Units: positions in world
units, irradiance in W/m^2, radiance in W/(sr m^2), point-light power in W, spot intensity in
W/sr, directional irradiance in W/m^2, angles of spot cones in radians, fields of view in
degrees."""
import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy
import numpy.typing

__version__: str

Vec3 = Sequence[float]
Path = Union[str, bytes, "os.PathLike[str]", "os.PathLike[bytes]"]
"""A file path (as os.fsencode takes it); an empty one, or one holding a NUL, is refused (UsageError)."""
Progress = Callable[[str, int, int], Any]
"""progress(stage, done, total): total 0 for a stage that cannot count its work."""
MemoryLimit = Union[None, int, str]
"""A size as the CLI's --memory-limit takes it ("512M", "4G", "1.5G"), or bytes; None: no limit."""


class Error(RuntimeError):
    """A vdb_bake error; str(e) is the one-line message the CLI prints (without "vdb_bake:
    error: "), naming an option by its keyword here ("photons: must be >= 1") where the CLI
    names its flag ("--photons: must be >= 1")."""


class InputError(Error):
    """A file that cannot be read or written, or whose contents are invalid."""


class UsageError(Error, ValueError):
    """An argument out of range, of a wrong type (named: "spp: must be a whole number (int), got
    bool"; a bool is no number, and None only where the signature says Optional) or inconsistent
    with the others."""


class Scene:
    """World-space triangles with diffuse materials, lights and cameras."""

    @staticmethod
    def load(path: Path) -> "Scene":
        """A .json scene file or a mesh (.obj, .ply, .gltf, .glb). InputError names the file.
        A .json FIFO is read as the CLI reads it; Ctrl-C stops the wait for its writer."""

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
        area_lights: Sequence[Dict[str, Any]] = (),
    ) -> "Scene":
        """A scene from arrays (copied). vertices (V, 3) float32, world units; triangles (T, 3)
        uint32, counter-clockwise = front; material_indices (T,) uint32 (None: material 0).
        materials: {name, albedo [0, 1] per channel, emission W/(sr m^2), metallic, roughness,
        specular, transmission [0, 1], ior [1, 1e6]}; point_lights: {name, position, power W, radius world units, soft_falloff}; spot_lights:
        {name, position, direction, intensity W/sr, inner_angle, outer_angle radians or blend,
        radius, soft_falloff}; directional_lights: {name, direction of travel, irradiance W/m^2,
        angle radians}; area_lights: {name, position, direction, x_axis, shape, size, size_y,
        power W}; environment: radiance W/(sr m^2); cameras: {name, eye, target, up,
        fov degrees}. Unknown keys and values of the wrong type (a name that is not a str, an
        angle that is not a number) are UsageErrors naming the key; InputError names the array
        and row."""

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
    def load(path: Path, scene: Optional[Scene] = None, knn: Optional[int] = None, threads: int = 0,
             memory_limit: MemoryLimit = None, progress: Optional[Progress] = None) -> "Cache":
        """Reads a bake of scene; InputError when it was baked from another scene. Without a
        scene: an octree cache for queries, checked against the scene render() is given. knn
        (None: 50) applies to a kd-tree bake only, in [1, 100000], as --knn. memory_limit as
        bake()'s."""

    def save(self, path: Path, half: bool = False, grid_style: str = "blender") -> None:
        """Writes the octree cache as .vdb, atomically (no file on error or Ctrl-C). Refused
        (UsageError): a path not ending in .vdb, a file of the cache's scene, and for a cache
        read by Cache.load (no albedo, so no color/emission grids) the file it was read from."""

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

    def light_mesh(
        self,
        vertices: numpy.typing.NDArray[numpy.float32],
        triangles: numpy.typing.NDArray[numpy.uint32],
        tolerance: Optional[float] = None,
        max_triangles: Optional[int] = None,
        refine: bool = True,
        filter: Optional[str] = None,
        threads: int = 0,
        progress: Optional[Callable[[str, int, int], None]] = None,
    ) -> Dict[str, Any]:
        """The baked light of a triangle mesh (world-space vertices (V, 3) float32, triangles
        (T, 3) uint32, counter-clockwise front), refined where the light changes faster than
        the corners hold. Returns vertices, triangles, parent, barycentric (T', 3, 3), light
        (T', 3, 3): each corner's E/pi in W/(sr m^2), back_side and stats."""
        ...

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
        (footprints (N,) float32, world units). Runs without the GIL, in parallel. A point or
        normal that is not finite or not unit (length more than 1e-3 from 1), or a footprint that is
        negative or not finite is a UsageError naming its row (nothing is written to out)."""


def bake(
    scene: Scene,
    photons: Union[int, float] = 1000000,
    resolution: Optional[int] = None,
    voxel_size: Optional[float] = None,
    radius: Optional[float] = None,
    max_depth: int = 100,
    seed: int = 1,
    mip_levels: Optional[int] = None,
    target_error: Optional[float] = None,
    threads: int = 0,
    memory_limit: MemoryLimit = None,
    output: Optional[Path] = None,
    half: Optional[bool] = None,
    grid_style: Optional[str] = None,
    stats: Optional[Path] = None,
    progress: Optional[Progress] = None,
    voxels: Optional[Path] = None,
) -> Cache:
    """Bakes scene as `vdb_bake bake` (voxel_size, radius in world units; radius None =
    automatic, a radius given must be > 0; photons a whole number in [1, 2^40], 1e6 as a float too,
    as --photons 1e6). None = not given, as a flag left out: resolution 256, mip_levels 0; half=True
    and grid_style only with output (half=False is no --half). The rules are the CLI's (the pipeline's validate). Ctrl-C or
    an exception of progress stops it and leaves no file. memory_limit: as --memory-limit (a
    size such as "4G" or "1.5G", or bytes; None: no limit); a job whose estimated peak is over
    it (or over the machine's memory) is refused before it allocates, with the base
    vdb_bake.Error (neither a bad file nor a bad argument; the CLI exits 1). voxels: as --voxels,
    the unlit cache `vdb_bake voxelize -o` wrote for this scene, read instead of voxelizing (the
    same bits; resolution and voxel_size may be None: the file's grid)."""


def render(
    scene: Scene,
    cache: Optional[Cache] = None,
    camera: Union[None, str, Dict[str, Any]] = None,
    mode: str = "gather",
    spp: int = 64,
    width: int = 512,
    height: int = 512,
    shade_spp: int = 0,
    gather_rays: Optional[int] = None,
    light_samples: Optional[int] = None,
    path_depth: Optional[int] = None,
    seed: int = 1,
    filter: str = "nearest",
    mip_bias: Optional[float] = None,
    threads: int = 0,
    memory_limit: MemoryLimit = None,
    output: Union[None, Path, Sequence[Path]] = None,
    half: bool = False,
    progress: Optional[Progress] = None,
    stats: Union[None, Path, Dict[str, Any]] = None,
) -> numpy.typing.NDArray[numpy.float32]:
    """An (height, width, 3) float32 image of linear radiance, W/(sr m^2), top row first.
    gather_rays, light_samples (gather mode; None: 4, 1) and path_depth (path mode; None: 64)
    are refused in the other modes; half needs an .exr output; a cache is refused in path mode
    and when it is unlit (voxelized). Without a cache the in-memory bake uses seed too. stats:
    a path to write the stats JSON of `render --stats` to, or a dict to fill with it (rays,
    cache queries, threads, memory, time per stage).
    memory_limit as bake()'s."""


def export(
    bake: Union[str, os.PathLike],
    scene: Optional[Union[str, os.PathLike]] = None,
    output: Optional[Union[str, os.PathLike]] = None,
    tolerance: Optional[float] = None,
    max_triangles: Optional[int] = None,
    refine: bool = True,
    filter: Optional[str] = None,
    knn: Optional[int] = None,
    lightmap: bool = True,
    lightmap_size: Optional[int] = None,
    threads: int = 0,
    progress: Optional[Callable[[str, int, int], None]] = None,
    stats: Optional[Union[str, os.PathLike, Dict[str, Any]]] = None,
) -> None:
    """Writes the bake where other renderers use it, as `vdb_bake export`: output's extension
    picks .glb (meshes with the baked light as COLOR_0, or a lightmap texture for meshes with a
    second UV set unless lightmap is False), .usda (USD stage with a volume) or .nvdb (NanoVDB
    grids). scene is needed for .glb and .usda."""
    ...

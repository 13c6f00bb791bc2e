"""Imports a vdb_bake bake as a Blender volume object that shows the baked light.

Transform (docs/USER_GUIDE.md, "Opening a bake in Blender", the manual recipe this automates):
vdb_bake's scene space is Y-up in scene units (the add-on's scene file and a glTF file: metres, as Blender's glTF exporter
writes them, converting Blender's Z-up to Y-up); Blender is Z-up in metres. The object gets
  * rotation +90 deg about X: scene (x, y, z) -> Blender (x, -z, y), the inverse of the
    exporter's Y-up conversion, as Blender's own glTF importer does;
  * scale meters_per_unit (file metadata);
  * location R * S * (-voxel/2, -voxel/2, -voxel/2): Cycles (Blender 4.5) draws a voxel's value
    at index (i, j, k) + 1/2, half a voxel off OpenVDB's voxel centre (measured:
    tests/integration/blender_voxel_offset.py, test clients.blender_voxel_offset).
Material: an absorbing shell (Principled Volume, Density k on the `density` grid, Color and
Absorption Color black) that emits the radiance grid with Emission Strength k * density_value,
so emission / extinction = the baked radiance in W/(sr m^2) whatever the scene's scale (Space
Object: per scene unit, like the grids). The radiance grid is `emission` (cache_format 2, both
grid styles); files written before it hold it in `color` / `Cd` (metadata `color_grid`).
"""
import math
import os
import struct

import bpy
from mathutils import Matrix, Vector

from .scene_writer import uses_nodes
from .vdb_meta import VdbMetadataError, read_file_metadata

DENSITY_SCALE = 2.0  # k: optical depth 3k = 6 across one voxel, 99.75 % opaque


class BakeImportError(Exception):
    pass


def radiance_grid(meta, grid_names):
    """The name of the grid holding the baked outgoing radiance in this file."""
    name = meta.get("emission_grid") or ""
    if name and name in grid_names:
        return name
    if "emission_grid" not in meta:  # cache_format 1: the colour grid held the radiance
        old = meta.get("color_grid") or ""
        if old and old in grid_names:
            return old
    raise BakeImportError("no baked radiance grid (an unlit `vdb_bake voxelize` output?); grids: "
                          + ", ".join(sorted(grid_names)))


def scene_to_blender(meters_per_unit):
    return Matrix.Rotation(math.radians(90.0), 4, "X") @ Matrix.Scale(meters_per_unit, 4)


def make_material(name, grid, density_value, k=DENSITY_SCALE):
    mat = bpy.data.materials.new(name)
    if not uses_nodes(mat):  # Blender 4.5: a new material's Use Nodes is off; 5.x: always on
        mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    pv = nodes.new("ShaderNodeVolumePrincipled")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = grid
    attr.location = (-300, 0)
    out.location = (300, 0)
    pv.inputs["Density Attribute"].default_value = "density"
    pv.inputs["Density"].default_value = k
    pv.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    pv.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    pv.inputs["Emission Strength"].default_value = k * density_value
    links.new(attr.outputs["Color"], pv.inputs["Emission Color"])
    links.new(pv.outputs["Volume"], out.inputs["Volume"])
    mat.cycles.volume_interpolation = "LINEAR"
    return mat


# Blender stores scales, locations and shader values as float32: a double that is finite in the
# file can be infinite (or 0) there.
FLOAT32_MAX = 3.4028234663852886e38
FLOAT32_MIN = 1.1754943508222875e-38  # the smallest normal float32


def _number(path, meta, types, key):
    """Metadata @key as a float; a string, vector or bool there is refused naming the key (it
    gave a Python traceback from float())."""
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = types.get(key) or type(value).__name__
        raise BakeImportError(f"{path}: metadata {key} has type {kind}, not a number")
    return float(value)


def _positive(path, key, value, label=None):
    """@value, finite, > 0 and within float32's normal range (Blender's), or BakeImportError
    naming the file and the key (@label for a value that is not the file's)."""
    where = label or f"{path}: metadata {key}"
    if not (math.isfinite(value) and value > 0):  # a corrupt file's NaN scaled the volume to NaN
        raise BakeImportError(f"{where} = {value} is not a positive finite number")
    if not FLOAT32_MIN <= value <= FLOAT32_MAX:
        raise BakeImportError(f"{where} = {value} is outside Blender's float range "
                              "(1.2e-38 to 3.4e+38)")
    return value


# meters_per_unit's range in vdb_bake's scene format (a bake of any scene is inside it).
METERS_PER_UNIT_RANGE = (1e-6, 1e6)


def _float32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def _meters_per_unit(where, value):
    """@value (already _positive) within the scene format's range, or BakeImportError. A scale
    of 1e30 imported, and Blender's glTF export of the scene failed from then on."""
    lo, hi = METERS_PER_UNIT_RANGE
    # Blender keeps the operator's value in float32: 1e-6 typed is 9.99999997e-07.
    if not min(lo, _float32(lo)) <= value <= max(hi, _float32(hi)):
        raise BakeImportError(f"{where} = {value:g} is outside [{lo:g}, {hi:g}], the range of "
                              "meters_per_unit (micrometre to 1000 km units)")
    return value


def _photon_count(path, meta, types):
    """The file's photons (None when it has no such key): 0 is an unlit `vdb_bake voxelize`
    output, refused as `vdb_bake render --cache` refuses it (it showed a black volume)."""
    if "photons" not in meta:
        return None
    photons = meta["photons"]
    if isinstance(photons, bool) or not isinstance(photons, int):
        kind = types.get("photons") or type(photons).__name__
        raise BakeImportError(f"{path}: metadata photons has type {kind}, not a whole number")
    if photons < 0:
        raise BakeImportError(f"{path}: metadata photons = {photons} is not a photon count")
    if photons == 0:
        raise BakeImportError(f"{path}: an unlit cache (voxelized, no photons traced); bake it "
                              "with `vdb_bake bake`")
    return photons


def import_bake(context, path, meters_per_unit=0.0, name=None, check=None):
    """Adds the bake at @path to the active collection; returns the object. meters_per_unit 0:
    from the file's metadata. @check(path), when given, is vdb_bake's own check of the file (run
    after the metadata checks, before Blender reads a grid); it raises BakeImportError. Raises
    BakeImportError with a one-line reason."""
    path = os.path.abspath(bpy.path.abspath(path))
    if not os.path.exists(path):
        raise BakeImportError(f"{path}: no such file")
    if not os.path.isfile(path):  # a directory, or a FIFO that would block the read
        raise BakeImportError(f"{path}: not a regular file (a directory, device or FIFO)")
    types = {}
    try:
        meta = read_file_metadata(path, types)
    except (OSError, VdbMetadataError) as e:
        raise BakeImportError(str(e)) from e
    if "vdb_bake_version" not in meta:
        raise BakeImportError(f"{path}: not a vdb_bake bake (no vdb_bake_version metadata)")
    if "voxel_size" not in meta or "density_value" not in meta:
        raise BakeImportError(f"{path}: not an octree bake (a kd-tree photon map or a photon dump?)")
    if not (math.isfinite(meters_per_unit) and meters_per_unit >= 0):  # NaN read as "from the file"
        raise BakeImportError(f"Metres per unit: {meters_per_unit} is no scale (0: from the file's metadata)")
    _photon_count(path, meta, types)
    if meters_per_unit > 0:
        mpu = _meters_per_unit("Metres per unit", _positive(path, "meters_per_unit", float(meters_per_unit),
                                                           label="Metres per unit"))
    elif "meters_per_unit" in meta:
        mpu = _meters_per_unit(f"{path}: metadata meters_per_unit",
                               _positive(path, "meters_per_unit", _number(path, meta, types, "meters_per_unit")))
    else:  # files written before the key: metres
        mpu = 1.0
    voxel = _positive(path, "voxel_size", _number(path, meta, types, "voxel_size"))
    # vdb_bake writes density_value = 3 / voxel_size (float, world units^-1): > 0.
    density_value = _positive(path, "density_value", _number(path, meta, types, "density_value"))
    if 0.5 * voxel * mpu > FLOAT32_MAX:
        raise BakeImportError(f"{path}: metadata voxel_size = {voxel} at meters_per_unit {mpu} puts "
                              "the volume outside Blender's float range")
    if DENSITY_SCALE * density_value > FLOAT32_MAX:
        raise BakeImportError(f"{path}: metadata density_value = {density_value} makes the emission "
                              "strength overflow Blender's float range")
    if check is not None:
        check(path)

    name = name or os.path.splitext(os.path.basename(path))[0]
    volume = bpy.data.volumes.new(name)
    volume.filepath = path
    if not volume.grids.load():
        err = volume.grids.error_message
        bpy.data.volumes.remove(volume)
        raise BakeImportError(f"{path}: Blender cannot read it: {err}")
    grids = {g.name for g in volume.grids}
    try:
        grid = radiance_grid(meta, grids)
        if "density" not in grids:
            raise BakeImportError("no density grid; grids: " + ", ".join(sorted(grids)))
        # The two grids the material reads, read now: a block that does not decompress is
        # refused here, not drawn as an empty volume (OpenVDB reads trees only when asked).
        for g in ("density", grid):
            if not volume.grids[g].load():
                raise BakeImportError(f"Blender cannot read grid '{g}' (the file is corrupt)")
            volume.grids[g].unload()
    except BakeImportError as e:
        bpy.data.volumes.remove(volume)
        raise BakeImportError(f"{path}: {e}") from None
    obj = bpy.data.objects.new(name, volume)
    context.collection.objects.link(obj)
    obj.rotation_euler = (math.radians(90.0), 0.0, 0.0)
    obj.scale = (mpu, mpu, mpu)
    obj.location = scene_to_blender(mpu) @ Vector((-0.5 * voxel,) * 3)
    volume.render.space = "OBJECT"
    volume.materials.append(make_material(f"{name} baked light", grid, density_value))
    obj["vdb_bake_radiance_grid"] = grid
    obj["vdb_bake_meters_per_unit"] = mpu
    obj["vdb_bake_voxel_size"] = voxel
    return obj

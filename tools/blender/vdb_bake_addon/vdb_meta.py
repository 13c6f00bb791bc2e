"""Reads the file-level metadata of an OpenVDB file without OpenVDB (Blender's Python has no
pyopenvdb): the header and the metadata map that precede the grids, both stored uncompressed.

Layout (OpenVDB io/Archive.cc readHeader and MetaMap::readMeta, file versions 222 and later,
all little-endian): int64 magic 0x56444220, uint32 file version, uint32 library major and
minor, uint8 "has grid offsets", 36 bytes of UUID text; then int32 count and per entry:
name and type name (uint32 length + bytes each), uint32 value size, the value. vdb_bake writes
the types decoded here; any other type is kept as its raw bytes.
"""
import struct

_MAGIC = 0x56444220
_DECODERS = {
    "string": lambda b: b.decode("utf-8", "replace"),
    "bool": lambda b: b != b"\x00",
    "float": lambda b: struct.unpack("<f", b)[0],
    "double": lambda b: struct.unpack("<d", b)[0],
    "int32": lambda b: struct.unpack("<i", b)[0],
    "int64": lambda b: struct.unpack("<q", b)[0],
}


class VdbMetadataError(Exception):
    pass


def read_file_metadata(path, types=None):
    """The file's metadata as a dict (name -> str, bool, float, int, or bytes for other types).
    With @types (a dict), also each entry's OpenVDB type name ("double", "string", "vec3d", ...).
    Raises VdbMetadataError naming the file when it is not an OpenVDB file of version 222+."""
    with open(path, "rb") as f:
        data = f.read(1 << 20)  # the header and metadata; the cluster_pieces text may be long
        def take(n, what):
            nonlocal data
            if len(data) < n:
                more = f.read(max(n, 1 << 20))
                data += more
            if len(data) < n:
                raise VdbMetadataError(f"{path}: truncated in the {what}")
            out, data = data[:n], data[n:]
            return out
        magic, version = struct.unpack("<qI", take(12, "header"))
        if magic != _MAGIC:
            raise VdbMetadataError(f"{path}: not an OpenVDB file")
        if version < 222:
            raise VdbMetadataError(f"{path}: OpenVDB file version {version} is older than 222")
        take(8 + 1 + 36, "header")
        (count,) = struct.unpack("<i", take(4, "metadata"))
        if count < 0 or count > 100000:
            raise VdbMetadataError(f"{path}: bad metadata count {count}")
        meta = {}
        for _ in range(count):
            (n,) = struct.unpack("<I", take(4, "metadata"))
            name = take(n, "metadata").decode("utf-8", "replace")
            (n,) = struct.unpack("<I", take(4, "metadata"))
            type_name = take(n, "metadata").decode("utf-8", "replace")
            (n,) = struct.unpack("<I", take(4, "metadata"))
            raw = take(n, f"metadata '{name}'")
            decode = _DECODERS.get(type_name)
            try:
                meta[name] = decode(raw) if decode else raw
            except struct.error:  # a size that is not the type's: a corrupt entry
                raise VdbMetadataError(f"{path}: metadata '{name}' of type {type_name} holds "
                                       f"{len(raw)} bytes") from None
            if types is not None:
                types[name] = type_name
        return meta
